//! Motion sequences: frames of one topology, read from a folder of meshes in name order, from
//! one `{subject}_{sequence}` entry of a DFAUST `registrations_*.hdf5` file (a dataset of
//! shape `[vertices, 3, frames]` beside a `faces` dataset of shape `[faces, 3]`), or from an
//! animation of a glTF file (`walk.glb`, `walk.glb:CLIP`; [`crate::io::GltfScene`]), sampled
//! at its own rate.
//!
//! ```
//! # let dir = tempfile::tempdir().unwrap();
//! let body = iep_geom::primitives::icosphere(1);
//! for k in 0..3 {
//!     let moved: Vec<_> = body.positions().iter().map(|p| *p * (1.0 + k as f32)).collect();
//!     iep_geom::save_mesh(dir.path().join(format!("{k:02}.obj")), &body.with_positions(moved).unwrap()).unwrap();
//! }
//! let motion = iep_geom::Sequence::open(dir.path().to_str().unwrap()).unwrap();
//! assert_eq!(motion.len(), 3);
//! assert_eq!(motion.names()[2], "02");
//! assert_eq!(motion.frames()[2].faces(), body.faces());
//! ```

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::error::{GeomError, Result};
use crate::io::GltfScene;
use crate::mesh::Mesh;

/// The frames of a motion, one topology (each frame shares the first frame's).
#[derive(Debug, Clone)]
pub struct Sequence {
    source: String,
    frames: Vec<Mesh>,
    names: Vec<String>,
    /// The rate the frames were sampled at, where the source has one (a glTF animation).
    fps: Option<f32>,
}

impl Sequence {
    /// Reads `spec`: a folder of OBJ/PLY frames, `FILE.hdf5:KEY` (a DFAUST entry), or
    /// `FILE.glb` / `FILE.glb:CLIP` (a glTF animation, the first where none is named, at its
    /// own frame rate; `.gltf` alike).
    pub fn open(spec: &str) -> Result<Sequence> {
        Sequence::open_at(spec, None)
    }

    /// [`Sequence::open`], a glTF animation sampled at `fps` frames a second where given (other
    /// sources have frames of their own).
    pub fn open_at(spec: &str, fps: Option<f32>) -> Result<Sequence> {
        if let Some((file, key)) = split_spec(spec, &[".hdf5", ".h5"]) {
            return Sequence::read_dfaust(Path::new(file), key);
        }
        if let Some((file, clip)) = split_spec(spec, &[".glb", ".gltf"]) {
            return GltfScene::read(file)?.motion(Some(clip), fps);
        }
        let lower = spec.to_ascii_lowercase();
        if lower.ends_with(".glb") || lower.ends_with(".gltf") {
            return GltfScene::read(spec)?.motion(None, fps);
        }
        Sequence::read_folder(Path::new(spec))
    }

    /// Every `.obj` and `.ply` file of `dir`, in name order, as frames; an error names the frame
    /// that cannot be read or whose faces differ from the first frame's.
    pub fn read_folder(dir: &Path) -> Result<Sequence> {
        let listing = std::fs::read_dir(dir).map_err(crate::io::io_error(dir))?;
        let mut paths: Vec<PathBuf> = listing
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| e.eq_ignore_ascii_case("obj") || e.eq_ignore_ascii_case("ply"))
            })
            .collect();
        paths.sort();
        let source = dir.display().to_string();
        let mut frames: Vec<Mesh> = Vec::with_capacity(paths.len());
        let mut names = Vec::with_capacity(paths.len());
        for (index, path) in paths.iter().enumerate() {
            let name = path
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            let frame_error = |error| GeomError::Frame {
                sequence: source.clone(),
                frame: index,
                name: name.clone(),
                error: Box::new(error),
            };
            let mesh = crate::load_mesh(path).map_err(frame_error)?;
            let mesh = match frames.first() {
                // Share the first frame's topology (one copy of the faces, one factorisation).
                Some(first) => {
                    first.same_topology(&mesh).map_err(frame_error)?;
                    first.with_positions(mesh.positions().to_vec())?
                }
                None => mesh,
            };
            frames.push(mesh);
            names.push(name);
        }
        Sequence::new(source, frames, names)
    }

    /// The DFAUST entry `key` of `file` (e.g. `50002_running_on_spot` of
    /// `registrations_m.hdf5`): its `[vertices, 3, frames]` dataset with the file's `faces`.
    pub fn read_dfaust(file: &Path, key: &str) -> Result<Sequence> {
        let format_error = |message: String| GeomError::Format {
            path: file.to_path_buf(),
            message,
        };
        let hdf5 = |e: hdf5_pure::Error| format_error(e.to_string());
        let h5 = hdf5_pure::File::open(file).map_err(|e| match e {
            hdf5_pure::Error::Io(error) => GeomError::Io {
                path: file.to_path_buf(),
                error,
            },
            other => hdf5(other),
        })?;
        let faces_in = h5.dataset("faces").map_err(|_| {
            format_error("no `faces` dataset (a DFAUST registrations file has one)".into())
        })?;
        let entry = h5.dataset(key).map_err(|_| {
            let entries = h5.root().datasets().unwrap_or_default();
            let entries: Vec<&str> = entries
                .iter()
                .map(String::as_str)
                .filter(|n| *n != "faces")
                .collect();
            format_error(format!(
                "no entry {key:?} (entries: {})",
                entries.join(", ")
            ))
        })?;
        let faces_shape = faces_in.shape().map_err(hdf5)?;
        let [face_count, 3] = faces_shape[..] else {
            return Err(format_error(format!(
                "`faces` has shape {faces_shape:?}, not [faces, 3]"
            )));
        };
        let shape = entry.shape().map_err(hdf5)?;
        let [n, 3, frame_count] = shape[..] else {
            return Err(format_error(format!(
                "{key:?} has shape {shape:?}, not [vertices, 3, frames]"
            )));
        };
        let (n, frame_count) = (n as usize, frame_count as usize);
        let mut faces = Vec::with_capacity(face_count as usize);
        for (f, corners) in faces_in
            .read_i64()
            .map_err(hdf5)?
            .chunks_exact(3)
            .enumerate()
        {
            let corner = |c: i64| {
                u32::try_from(c).map_err(|_| {
                    format_error(format!("face {f} has corner {c}, not a vertex index"))
                })
            };
            faces.push([
                corner(corners[0])?,
                corner(corners[1])?,
                corner(corners[2])?,
            ]);
        }
        let values = entry.read_f32().map_err(hdf5)?;
        let source = format!("{}:{key}", file.display());
        let at = |v: usize, c: usize, t: usize| values[(v * 3 + c) * frame_count + t];
        let mut frames: Vec<Mesh> = Vec::with_capacity(frame_count);
        for t in 0..frame_count {
            let positions: Vec<Vec3> = (0..n)
                .map(|v| Vec3::new(at(v, 0, t), at(v, 1, t), at(v, 2, t)))
                .collect();
            let frame_error = |error| GeomError::Frame {
                sequence: source.clone(),
                frame: t,
                name: format!("{t}"),
                error: Box::new(error),
            };
            // Both check the coordinates are finite.
            let mesh = match frames.first() {
                Some(first) => first.with_positions(positions),
                None => Mesh::from_parts(positions, faces.clone(), &source),
            }
            .map_err(frame_error)?;
            frames.push(mesh);
        }
        let names = (0..frame_count).map(|t| format!("{t:04}")).collect();
        Sequence::new(source, frames, names)
    }

    /// A sequence of `frames` (all of the first frame's topology) named `names`, read from
    /// `source`.
    pub fn new(source: String, frames: Vec<Mesh>, names: Vec<String>) -> Result<Sequence> {
        if frames.is_empty() {
            return Err(GeomError::Format {
                path: PathBuf::from(&source),
                message: "no frames (a sequence is a folder of .obj/.ply files, or FILE.hdf5:KEY)"
                    .into(),
            });
        }
        if frames.len() != names.len() {
            return Err(GeomError::InvalidArgument(format!(
                "{source}: {} frames but {} names (one name a frame)",
                frames.len(),
                names.len()
            )));
        }
        for (index, frame) in frames.iter().enumerate().skip(1) {
            frames[0]
                .same_topology(frame)
                .map_err(|error| GeomError::Frame {
                    sequence: source.clone(),
                    frame: index,
                    name: names[index].clone(),
                    error: Box::new(error),
                })?;
        }
        Ok(Sequence {
            source,
            frames,
            names,
            fps: None,
        })
    }

    /// The sequence, its frames sampled at `fps` frames a second (what a glTF reader knows).
    pub fn sampled_at(self, fps: f32) -> Sequence {
        Sequence {
            fps: Some(fps),
            ..self
        }
    }

    /// The rate the frames were sampled at, where the source gave one (a glTF animation).
    pub fn fps(&self) -> Option<f32> {
        self.fps
    }

    /// Where it was read from (a folder, or `FILE.hdf5:KEY`).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The frames in order.
    pub fn frames(&self) -> &[Mesh] {
        &self.frames
    }

    /// Each frame's name: its file's stem, or its number in an HDF5 entry.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The number of frames (at least one).
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Never true: a sequence has a frame at least (for clippy's `len` rule).
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

/// `FILE.EXT:KEY` split into the file and the key, if `spec` is one for one of `extensions`.
fn split_spec<'s>(spec: &'s str, extensions: &[&str]) -> Option<(&'s str, &'s str)> {
    let lower = spec.to_ascii_lowercase();
    extensions.iter().find_map(|ext| {
        let at = lower.rfind(&format!("{ext}:"))? + ext.len();
        Some((&spec[..at], &spec[at + 1..]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::icosphere;

    fn scaled(mesh: &Mesh, s: f32) -> Mesh {
        mesh.with_positions(mesh.positions().iter().map(|p| *p * s).collect())
            .unwrap()
    }

    /// An HDF5 file in DFAUST's layout with `frames` of `mesh` scaled by 1, 2, …
    fn dfaust_file(path: &Path, key: &str, mesh: &Mesh, frames: usize) {
        let n = mesh.vertex_count();
        let mut values = vec![0f32; n * 3 * frames];
        for t in 0..frames {
            for (v, p) in mesh.positions().iter().enumerate() {
                for c in 0..3 {
                    values[(v * 3 + c) * frames + t] = p[c] * (t + 1) as f32;
                }
            }
        }
        let faces: Vec<i64> = mesh
            .faces()
            .iter()
            .flatten()
            .map(|&i| i64::from(i))
            .collect();
        let mut builder = hdf5_pure::FileBuilder::new();
        builder
            .create_dataset("faces")
            .with_i64_data(&faces)
            .with_shape(&[mesh.face_count() as u64, 3]);
        builder
            .create_dataset(key)
            .with_f32_data(&values)
            .with_shape(&[n as u64, 3, frames as u64]);
        builder.write(path).unwrap();
    }

    #[test]
    fn a_dfaust_entry_reads_as_frames_with_the_files_faces() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("registrations_m.hdf5");
        let sphere = icosphere(1);
        dfaust_file(&path, "50000_kicks", &sphere, 4);
        let spec = format!("{}:50000_kicks", path.display());
        let motion = Sequence::open(&spec).unwrap();
        assert_eq!(motion.len(), 4);
        assert_eq!(motion.source(), spec);
        for (t, frame) in motion.frames().iter().enumerate() {
            assert_eq!(frame.faces(), sphere.faces());
            assert_eq!(
                frame.positions(),
                scaled(&sphere, (t + 1) as f32).positions()
            );
        }
        let err = Sequence::open(&format!("{}:50000_knees", path.display()))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("no entry \"50000_knees\"") && err.contains("50000_kicks"),
            "{err}"
        );
    }

    #[test]
    fn a_broken_or_foreign_frame_in_a_folder_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let sphere = icosphere(1);
        for k in 0..4 {
            crate::save_mesh(
                dir.path().join(format!("f{k}.obj")),
                &scaled(&sphere, 1.0 + k as f32),
            )
            .unwrap();
        }
        assert_eq!(Sequence::read_folder(dir.path()).unwrap().len(), 4);

        std::fs::write(dir.path().join("f2.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap();
        let err = Sequence::read_folder(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("frame 2 (f2)") && err.contains("f2.obj"),
            "{err}"
        );

        crate::save_mesh(dir.path().join("f2.obj"), &icosphere(2)).unwrap();
        let err = Sequence::read_folder(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("frame 2 (f2)") && err.contains("topology"),
            "{err}"
        );

        let empty = tempfile::tempdir().unwrap();
        let err = Sequence::read_folder(empty.path()).unwrap_err().to_string();
        assert!(err.contains("no frames"), "{err}");
    }

    #[test]
    fn frames_and_names_of_other_counts_are_an_error_not_a_panic() {
        let sphere = icosphere(1);
        let err = Sequence::new(
            "kick".into(),
            vec![sphere.clone(), sphere],
            vec!["0".into()],
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid argument: kick: 2 frames but 1 names (one name a frame)"
        );
    }

    #[test]
    fn specs_split_at_the_extension() {
        let hdf5 = [".hdf5", ".h5"];
        assert_eq!(
            split_spec("a/b.hdf5:50000_x", &hdf5),
            Some(("a/b.hdf5", "50000_x"))
        );
        assert_eq!(split_spec("c:/d.H5:k", &hdf5), Some(("c:/d.H5", "k")));
        assert_eq!(split_spec("frames/", &hdf5), None);
        let gltf = [".glb", ".gltf"];
        assert_eq!(
            split_spec("m/walk.glb:Run", &gltf),
            Some(("m/walk.glb", "Run"))
        );
        assert_eq!(split_spec("m/walk.glb", &gltf), None);
    }
}
