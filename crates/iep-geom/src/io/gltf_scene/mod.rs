//! Reading a glTF 2.0 scene (`.glb`, or `.gltf` with its buffers in files beside it) as one
//! mesh, at rest or posed by one of its animations: skinned meshes (linear blend skinning with
//! the file's joints and inverse bind matrices), meshes carried by animated nodes (rigid parts
//! of a character without a skin) and morph targets (iep's own motion files), all together.
//!
//! - **The mesh.** Every mesh instance of the default scene (or the first) is one part of it,
//!   its triangles' primitives together; a part's vertices are welded where the file repeats
//!   one position (glTF splits vertices at material and texture seams), and parts are not
//!   welded to each other (a character's separate pieces stay separate). Vertex order: parts in
//!   the scene's node order, each part's vertices in the order of their first use.
//! - **At rest**, each part's vertices (with the mesh's default morph weights) are put where
//!   the node that carries it is in the nodes' default transforms; for a skinned part that is
//!   its bind pose, the pose its inverse bind matrices undo.
//! - **Posed** at time `t` of an animation, every node takes its default transform overridden
//!   by the animation's channels (step, linear, or cubic-spline, as each sampler says; times
//!   outside a channel's hold its ends); a skinned vertex is `Σ wₖ Jₖ Bₖ v`, with `Jₖ` its
//!   joints' world transforms and `Bₖ` their inverse bind matrices (the skinned node's own
//!   transform is ignored, as the specification says), any other vertex goes with its node.
//!
//! Coordinates are the file's: glTF's frame is y up, facing +z, in metres.
//!
//! ```
//! # let dir = tempfile::tempdir().unwrap();
//! use iep_geom::io::{GltfScene, write_motion_glb};
//! let sphere = iep_geom::primitives::icosphere(1);
//! let grown = sphere.with_positions(sphere.positions().iter().map(|p| *p * 2.0).collect()).unwrap();
//! let path = dir.path().join("motion.glb");
//! write_motion_glb(&path, &[sphere.clone(), grown], &["0".into(), "1".into()], 24.0).unwrap();
//! let scene = GltfScene::read(&path).unwrap();
//! assert_eq!(scene.rest().vertex_count(), sphere.vertex_count());
//! let motion = scene.motion(None, None).unwrap();
//! assert_eq!(motion.len(), 2); // the clip's own rate: 24 frames a second
//! assert!(motion.frames()[1].positions()[5].distance(sphere.positions()[5] * 2.0) < 1e-5);
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};

mod animation;
mod rig;
#[cfg(test)]
mod tests;

use glam::{Mat4, Quat, Vec3};

use animation::{Clip, own_rate, read_clip};
use rig::{Node, Part, Rig, Skin, Trs, in_order};

use crate::error::{GeomError, Result};
use crate::mesh::Mesh;
use crate::sequence::Sequence;

/// A glTF scene's meshes as one mesh, with the skins and animations that pose it.
#[derive(Debug, Clone)]
pub struct GltfScene {
    source: PathBuf,
    rig: Rig,
    rest: Mesh,
}

impl GltfScene {
    /// Reads `path`. Errors name the file and what is wrong in it: not glTF, a buffer that is
    /// missing, an accessor out of range, a primitive of no triangles, no mesh at all.
    pub fn read(path: impl AsRef<Path>) -> Result<GltfScene> {
        let path = path.as_ref();
        let invalid = |message: String| GeomError::Format {
            path: path.to_path_buf(),
            message,
        };
        let bytes = std::fs::read(path).map_err(super::io_error(path))?;
        let gltf::Gltf { document, blob } =
            gltf::Gltf::from_slice(&bytes).map_err(|e| invalid(format!("not glTF: {e}")))?;
        let buffers = document
            .buffers()
            .map(|buffer| match buffer.source() {
                gltf::buffer::Source::Bin => blob
                    .clone()
                    .ok_or_else(|| invalid("the binary buffer is missing".into())),
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => Err(invalid(
                    "buffers in data: URIs are not read (save the file as .glb)".into(),
                )),
                gltf::buffer::Source::Uri(uri) => {
                    let file = path.parent().unwrap_or(Path::new(".")).join(uri);
                    std::fs::read(&file).map_err(super::io_error(&file))
                }
            })
            .collect::<Result<Vec<Vec<u8>>>>()?;
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(Vec::as_slice);

        let nodes: Vec<Node> = document
            .nodes()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                let weights = n
                    .weights()
                    .or_else(|| n.mesh().and_then(|m| m.weights()))
                    .unwrap_or_default()
                    .to_vec();
                Node {
                    children: n.children().map(|c| c.index()).collect(),
                    transform: Trs {
                        translation: Vec3::from(t),
                        rotation: Quat::from_array(r),
                        scale: Vec3::from(s),
                    },
                    weights,
                }
            })
            .collect();
        let scene = document
            .default_scene()
            .or_else(|| document.scenes().next())
            .ok_or_else(|| invalid("no scene".into()))?;
        let roots: Vec<usize> = scene.nodes().map(|n| n.index()).collect();

        let mut parts = Vec::new();
        for node in in_order(&nodes, &roots) {
            let gltf_node = document.nodes().nth(node).expect("a node of the document");
            let Some(mesh) = gltf_node.mesh() else {
                continue;
            };
            let what = |m: &str| invalid(format!("mesh {} (node {node}): {m}", mesh.index()));
            let mut part = Part {
                node,
                positions: Vec::new(),
                skin: None,
                targets: Vec::new(),
            };
            let mut faces_of_part = Vec::new();
            let mut welded: HashMap<[u32; 3], u32> = HashMap::new();
            let mut influences = Vec::new();
            for primitive in mesh.primitives() {
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    continue; // lines and points carry no surface
                }
                let reader = primitive.reader(get);
                let positions: Vec<Vec3> = reader
                    .read_positions()
                    .ok_or_else(|| what("a primitive without positions"))?
                    .map(Vec3::from)
                    .collect();
                let joints: Option<Vec<[u16; 4]>> =
                    reader.read_joints(0).map(|j| j.into_u16().collect());
                let weights: Option<Vec<[f32; 4]>> =
                    reader.read_weights(0).map(|w| w.into_f32().collect());
                let targets: Vec<Vec<Vec3>> = reader
                    .read_morph_targets()
                    .map(|(p, _, _)| {
                        p.map(|p| p.map(Vec3::from).collect())
                            .unwrap_or_else(|| vec![Vec3::ZERO; positions.len()])
                    })
                    .collect();
                if part.targets.is_empty() {
                    part.targets = vec![Vec::new(); targets.len()];
                } else if part.targets.len() != targets.len() {
                    return Err(what("primitives with different numbers of morph targets"));
                }
                // glTF vertex → welded vertex of the part.
                let mut index = Vec::with_capacity(positions.len());
                for (v, p) in positions.iter().enumerate() {
                    let next = part.positions.len() as u32;
                    let w = *welded.entry(p.to_array().map(f32::to_bits)).or_insert(next);
                    if w == next {
                        part.positions.push(*p);
                        for (all, target) in part.targets.iter_mut().zip(&targets) {
                            all.push(target[v]);
                        }
                        if let (Some(j), Some(w)) = (&joints, &weights) {
                            influences.push((j[v], w[v]));
                        }
                    }
                    index.push(w);
                }
                let corners: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..positions.len() as u32).collect(),
                };
                for c in corners.chunks_exact(3) {
                    let at = |k: u32| {
                        index.get(k as usize).copied().ok_or_else(|| {
                            what(&format!("an index {k} past its {} vertices", index.len()))
                        })
                    };
                    let face = [at(c[0])?, at(c[1])?, at(c[2])?];
                    if face[0] != face[1] && face[1] != face[2] && face[0] != face[2] {
                        faces_of_part.push(face);
                    }
                }
            }
            if let Some(skin) = gltf_node.skin() {
                if influences.len() != part.positions.len() {
                    return Err(what("a skinned mesh without JOINTS_0 and WEIGHTS_0"));
                }
                let matrices: Vec<Mat4> = skin
                    .reader(get)
                    .read_inverse_bind_matrices()
                    .map(|m| m.map(|m| Mat4::from_cols_array_2d(&m)).collect())
                    .unwrap_or_default();
                let joints = skin
                    .joints()
                    .enumerate()
                    .map(|(k, j)| {
                        (
                            j.index(),
                            matrices.get(k).copied().unwrap_or(Mat4::IDENTITY),
                        )
                    })
                    .collect::<Vec<_>>();
                if let Some(bad) = influences
                    .iter()
                    .flat_map(|(j, _)| j.iter())
                    .find(|&&j| j as usize >= joints.len())
                {
                    return Err(what(&format!(
                        "a vertex weighted to joint {bad} of a skin of {}",
                        joints.len()
                    )));
                }
                part.skin = Some(Skin { joints, influences });
            }
            parts.push((part, faces_of_part));
        }
        if parts.is_empty() {
            return Err(invalid("no triangle mesh in the scene".into()));
        }
        let clips = document
            .animations()
            .map(|a| read_clip(&a, get, &invalid))
            .collect::<Result<Vec<Clip>>>()?;

        let mut faces = Vec::new();
        let mut offset = 0u32;
        for (part, part_faces) in &parts {
            faces.extend(part_faces.iter().map(|f| f.map(|v| v + offset)));
            offset += part.positions.len() as u32;
        }
        let rig = Rig {
            nodes,
            roots,
            parts: parts.into_iter().map(|(p, _)| p).collect(),
            clips,
        };
        let rest = rig.positions(None, 0.0, true);
        Ok(GltfScene {
            source: path.to_path_buf(),
            rest: Mesh::from_parts(rest, faces, &path.display().to_string())?,
            rig,
        })
    }

    /// The scene at rest (see the module's documentation).
    pub fn rest(&self) -> &Mesh {
        &self.rest
    }

    /// The animations' names (`animation {k}` for an unnamed one), in the file's order.
    pub fn clip_names(&self) -> Vec<&str> {
        self.rig.clips.iter().map(|c| c.name.as_str()).collect()
    }

    /// The scene posed at `t` seconds of the animation `clip` (an index of
    /// [`GltfScene::clip_names`]). Errors: no such animation.
    pub fn posed(&self, clip: usize, t: f32) -> Result<Mesh> {
        self.clip(clip)?;
        self.rest
            .with_positions(self.rig.positions(Some(clip), t, false))
    }

    /// The animation named `clip` (the first where `None`) sampled from its first key to its
    /// last at `fps` frames a second (its own rate where `None`: that of its densest channel),
    /// as a motion whose frames are named by their number.
    pub fn motion(&self, clip: Option<&str>, fps: Option<f32>) -> Result<Sequence> {
        let index = match clip {
            None => 0,
            Some(name) => self
                .rig
                .clips
                .iter()
                .position(|c| c.name == name)
                .ok_or_else(|| self.invalid(format!("no animation {name:?}")))?,
        };
        let clip = self.clip(index)?;
        let start = clip
            .channels
            .iter()
            .map(|c| c.times[0])
            .fold(f32::INFINITY, f32::min);
        let end = clip
            .channels
            .iter()
            .map(|c| c.times[c.times.len() - 1])
            .fold(f32::NEG_INFINITY, f32::max);
        let fps = match fps {
            Some(fps) if fps.is_finite() && fps > 0.0 => fps,
            Some(fps) => return Err(self.invalid(format!("{fps} frames a second"))),
            None => own_rate(clip),
        };
        let count = ((end - start) * fps + 1e-3).floor() as usize + 1;
        let frames = (0..count)
            .map(|k| self.posed(index, start + k as f32 / fps))
            .collect::<Result<Vec<Mesh>>>()?;
        let names = (0..count).map(|k| format!("{k:04}")).collect();
        let source = format!("{}:{}", self.source.display(), clip.name);
        Ok(Sequence::new(source, frames, names)?.sampled_at(fps))
    }

    fn invalid(&self, message: String) -> GeomError {
        GeomError::Format {
            path: self.source.clone(),
            message,
        }
    }

    fn clip(&self, index: usize) -> Result<&Clip> {
        let clip = self.rig.clips.get(index).ok_or_else(|| {
            self.invalid(format!(
                "no animation {index} (it has {}: {})",
                self.rig.clips.len(),
                self.clip_names().join(", ")
            ))
        })?;
        if clip.channels.is_empty() {
            return Err(self.invalid(format!("animation {:?} has no channel", clip.name)));
        }
        Ok(clip)
    }
}
