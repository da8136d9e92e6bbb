//! Reading and writing meshes: OBJ and PLY, chosen by the file's extension; glTF scenes
//! (`.glb`, `.gltf`) read at rest, or posed by their animations ([`GltfScene`], feature
//! `motion`).
//!
//! Vertex order is kept exactly as in the file, unreferenced vertices included: across meshes
//! of one topology, vertex `i` is the correspondence. Writes are atomic (a temporary file in
//! the same folder, then a rename: [`crate::fs::write_atomically`]), so an interrupted write
//! never leaves half a mesh.

#[cfg(test)]
mod corpus_tests;
#[cfg(feature = "motion")]
mod glb;
#[cfg(feature = "motion")]
mod gltf_scene;
#[cfg(test)]
mod mutation_tests;
mod obj;
mod ply;

use std::fs::File;
use std::path::Path;

use glam::Vec3;

#[cfg(feature = "motion")]
pub use glb::write_motion_glb;
#[cfg(feature = "motion")]
pub use gltf_scene::GltfScene;
pub use obj::{read_obj, write_obj};
pub use ply::{PlyEncoding, read_ply, write_ply};

use crate::error::{GeomError, MeshProblem, Result};
use crate::mesh::Mesh;

/// Reads an `.obj` or `.ply` mesh (extension case-insensitive), or a `.glb` / `.gltf` scene
/// at rest ([`GltfScene::rest`]).
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("tri.obj");
/// std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
/// let mesh = iep_geom::load_mesh(&path).unwrap();
/// assert_eq!((mesh.vertex_count(), mesh.face_count()), (3, 1));
/// ```
pub fn load_mesh(path: impl AsRef<Path>) -> Result<Mesh> {
    let path = path.as_ref();
    match MeshFormat::of(path)? {
        MeshFormat::Obj => read_obj(path),
        MeshFormat::Ply => read_ply(path),
        MeshFormat::Gltf => read_gltf_rest(path),
    }
}

/// A glTF scene at rest.
#[cfg(feature = "motion")]
fn read_gltf_rest(path: &Path) -> Result<Mesh> {
    Ok(GltfScene::read(path)?.rest().clone())
}

/// Without the `motion` feature, no glTF is read.
#[cfg(not(feature = "motion"))]
fn read_gltf_rest(path: &Path) -> Result<Mesh> {
    Err(GeomError::Format {
        path: path.to_path_buf(),
        message: "this build reads no glTF (iep-geom's feature `motion` is off)".into(),
    })
}

/// Reads the vertices of an `.obj` or `.ply` file, with or without faces: for callers that
/// accept a point set (the model's pose encoder reads points only). Coordinates must be
/// finite, and faces, where the file has them, must name vertices that exist.
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("points.ply");
/// std::fs::write(
///     &path,
///     "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
///      property float z\nend_header\n0 0 0\n1 2 3\n",
/// )
/// .unwrap();
/// assert!(iep_geom::load_mesh(&path).unwrap_err().to_string().contains("a point set"));
/// let points = iep_geom::load_points(&path).unwrap();
/// assert_eq!(points, [glam::Vec3::ZERO, glam::Vec3::new(1.0, 2.0, 3.0)]);
/// ```
pub fn load_points(path: impl AsRef<Path>) -> Result<Vec<Vec3>> {
    let path = path.as_ref();
    let positions = match MeshFormat::of(path)? {
        MeshFormat::Obj => obj::read_obj_parts(path)?.positions,
        MeshFormat::Ply => ply::read_ply_parts(path)?.positions,
        MeshFormat::Gltf => read_gltf_rest(path)?.positions().to_vec(),
    };
    crate::mesh::check_finite(&positions).map_err(|problem| GeomError::InvalidMesh {
        origin: origin(path),
        problem,
    })?;
    Ok(positions)
}

/// Writes a mesh as `.obj` or `.ply` (binary little-endian) by the extension, atomically.
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let mesh = iep_geom::primitives::icosphere(1);
/// let path = dir.path().join("sphere.ply");
/// iep_geom::save_mesh(&path, &mesh).unwrap();
/// assert_eq!(iep_geom::load_mesh(&path).unwrap().positions(), mesh.positions());
/// ```
pub fn save_mesh(path: impl AsRef<Path>, mesh: &Mesh) -> Result<()> {
    let path = path.as_ref();
    match MeshFormat::of(path)? {
        MeshFormat::Obj => write_obj(path, mesh),
        MeshFormat::Ply => write_ply(path, mesh, PlyEncoding::BinaryLittleEndian),
        MeshFormat::Gltf => Err(GeomError::Format {
            path: path.to_path_buf(),
            message: "a mesh is written as .obj or .ply (glTF files are written as motions)".into(),
        }),
    }
}

/// What a reader found: the vertices, and the triangles (`None`: a PLY without a `face`
/// element). Face corners are checked; nothing else is.
struct Parts {
    positions: Vec<Vec3>,
    faces: Option<Vec<[u32; 3]>>,
}

enum MeshFormat {
    Obj,
    Ply,
    Gltf,
}

impl MeshFormat {
    fn of(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(Self::Obj),
            Some("ply") => Ok(Self::Ply),
            Some("glb" | "gltf") => Ok(Self::Gltf),
            _ => Err(GeomError::Format {
                path: path.to_path_buf(),
                message: "unknown mesh format: the extension must be .obj, .ply, .glb or .gltf"
                    .into(),
            }),
        }
    }
}

pub(crate) fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> GeomError + '_ {
    use std::io::ErrorKind::{FileTooLarge, StorageFull};
    move |error| match error.kind() {
        StorageFull | FileTooLarge => GeomError::NoSpace {
            path: path.to_path_buf(),
            error,
        },
        _ => GeomError::Io {
            path: path.to_path_buf(),
            error,
        },
    }
}

fn open(path: &Path) -> Result<File> {
    File::open(path).map_err(io_error(path))
}

fn origin(path: &Path) -> String {
    path.display().to_string()
}

/// Appends polygon `face`'s triangles to `faces`, a fan around its first corner, once every
/// corner (0-based, as read) is checked to name one of `vertex_count` vertices: the one check
/// and triangulation both readers use. The error names the face and its first bad corner.
fn fan(
    faces: &mut Vec<[u32; 3]>,
    face: usize,
    corners: &[i64],
    vertex_count: usize,
) -> std::result::Result<(), MeshProblem> {
    if let Some(&index) = corners
        .iter()
        .find(|&&c| c < 0 || c as usize >= vertex_count)
    {
        return Err(MeshProblem::FaceIndexOutOfRange {
            face,
            index,
            vertex_count,
        });
    }
    let corner = |i: usize| corners[i] as u32;
    faces.extend(
        (1..corners.len().saturating_sub(1)).map(|i| [corner(0), corner(i), corner(i + 1)]),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_extension_is_an_error_naming_the_file() {
        let err = load_mesh("body.stl").unwrap_err().to_string();
        assert!(
            err.contains("body.stl") && err.contains(".obj, .ply, .glb or .gltf"),
            "{err}"
        );
    }

    #[test]
    fn missing_file_is_an_io_error_naming_the_file() {
        let err = load_mesh("/nonexistent/body.obj").unwrap_err();
        assert!(matches!(err, GeomError::Io { .. }));
        assert!(err.to_string().contains("/nonexistent/body.obj"));
    }

    #[test]
    fn write_into_missing_folder_fails_cleanly() {
        let mesh = crate::primitives::grid(1, 1, 1.0);
        let err = save_mesh("/nonexistent/dir/out.obj", &mesh).unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent/dir/out.obj"),
            "{err}"
        );
    }

    #[test]
    fn points_load_from_point_sets_and_meshes_and_keep_their_checks() {
        let dir = tempfile::tempdir().unwrap();
        let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus");
        let point_set = corpus.join("err_point_set.ply");
        assert!(load_mesh(&point_set).is_err());
        let points = load_points(&point_set).unwrap();
        assert!(!points.is_empty());

        // A mesh's points are its vertices, in order; an OBJ of `v` lines only is a point set.
        let mesh = crate::primitives::icosphere(1);
        let path = dir.path().join("sphere.ply");
        save_mesh(&path, &mesh).unwrap();
        assert_eq!(load_points(&path).unwrap(), mesh.positions());
        let obj = dir.path().join("points.obj");
        std::fs::write(&obj, "v 0 0 0\nv 1 2 3\n").unwrap();
        assert_eq!(load_points(&obj).unwrap()[1], Vec3::new(1.0, 2.0, 3.0));

        // Not finite, or a face naming a missing vertex: errors naming the file.
        for (name, text) in [
            ("inf.obj", "v 0 0 0\nv inf 0 0\n"),
            ("face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"),
        ] {
            let path = dir.path().join(name);
            std::fs::write(&path, text).unwrap();
            let err = load_points(&path).unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
    }
}
