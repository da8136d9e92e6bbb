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

use glam::{Mat4, Quat, Vec3};
use gltf::animation::util::ReadOutputs;
use gltf::animation::{Interpolation, Property};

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

/// What poses the scene: its nodes, mesh parts and animations.
#[derive(Debug, Clone)]
struct Rig {
    nodes: Vec<Node>,
    /// The scene's root nodes.
    roots: Vec<usize>,
    parts: Vec<Part>,
    clips: Vec<Clip>,
}

/// A node's place in the hierarchy and its default transform.
#[derive(Debug, Clone)]
struct Node {
    children: Vec<usize>,
    transform: Trs,
    /// Its default morph weights (the node's, else its mesh's).
    weights: Vec<f32>,
}

/// A translation, rotation and scale.
#[derive(Debug, Clone, Copy)]
struct Trs {
    translation: Vec3,
    rotation: Quat,
    scale: Vec3,
}

impl Trs {
    fn matrix(self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One mesh instance: its node, welded vertices, skin and morph targets.
#[derive(Debug, Clone)]
struct Part {
    node: usize,
    positions: Vec<Vec3>,
    /// Each vertex's four joints (indices into `joints`) and weights, for a skinned part.
    skin: Option<Skin>,
    /// Each morph target's displacement of every vertex.
    targets: Vec<Vec<Vec3>>,
}

#[derive(Debug, Clone)]
struct Skin {
    /// The joints' nodes and inverse bind matrices.
    joints: Vec<(usize, Mat4)>,
    influences: Vec<([u16; 4], [f32; 4])>,
}

/// An animation: its name and channels.
#[derive(Debug, Clone)]
struct Clip {
    name: String,
    channels: Vec<Channel>,
}

#[derive(Debug, Clone)]
struct Channel {
    node: usize,
    property: Property,
    interpolation: Interpolation,
    times: Vec<f32>,
    /// The outputs, `width` values a key (three times as many for a cubic spline: in-tangent,
    /// value, out-tangent).
    values: Vec<f32>,
    width: usize,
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

impl Rig {
    /// Every part's vertices with the nodes' transforms (animated by `clip` at `t`); `rest`
    /// carries skinned parts by their node, as unskinned ones, instead of by their joints.
    fn positions(&self, clip: Option<usize>, t: f32, rest: bool) -> Vec<Vec3> {
        let mut local: Vec<Trs> = self.nodes.iter().map(|n| n.transform).collect();
        let mut weights: Vec<Vec<f32>> = self.nodes.iter().map(|n| n.weights.clone()).collect();
        if let Some(clip) = clip {
            for channel in &self.clips[clip].channels {
                let value = channel.sample(t);
                let trs = &mut local[channel.node];
                match channel.property {
                    Property::Translation => trs.translation = Vec3::from_slice(&value),
                    Property::Scale => trs.scale = Vec3::from_slice(&value),
                    Property::Rotation => {
                        trs.rotation = Quat::from_slice(&value).normalize();
                    }
                    Property::MorphTargetWeights => weights[channel.node] = value,
                }
            }
        }
        let mut world = vec![Mat4::IDENTITY; self.nodes.len()];
        let mut stack: Vec<(usize, Mat4)> =
            self.roots.iter().map(|&r| (r, Mat4::IDENTITY)).collect();
        while let Some((node, parent)) = stack.pop() {
            world[node] = parent * local[node].matrix();
            stack.extend(self.nodes[node].children.iter().map(|&c| (c, world[node])));
        }
        let mut out = Vec::new();
        for part in &self.parts {
            let w = &weights[part.node];
            let morphed = part.positions.iter().enumerate().map(|(v, &p)| {
                part.targets
                    .iter()
                    .zip(w)
                    .fold(p, |p, (target, &w)| p + target[v] * w)
            });
            match (&part.skin, rest) {
                (Some(skin), false) => {
                    let joints: Vec<Mat4> = skin
                        .joints
                        .iter()
                        .map(|&(node, inverse_bind)| world[node] * inverse_bind)
                        .collect();
                    out.extend(morphed.zip(&skin.influences).map(|(p, (j, w))| {
                        let total: f32 = w.iter().sum();
                        let m = (0..4).fold(Mat4::ZERO, |m, k| m + joints[j[k] as usize] * w[k]);
                        let m = if total > 0.0 {
                            m * (1.0 / total)
                        } else {
                            world[part.node]
                        };
                        m.transform_point3(p)
                    }));
                }
                _ => out.extend(morphed.map(|p| world[part.node].transform_point3(p))),
            }
        }
        out
    }
}

/// The nodes reachable from `roots`, parents before children.
fn in_order(nodes: &[Node], roots: &[usize]) -> Vec<usize> {
    let mut order = Vec::new();
    let mut stack: Vec<usize> = roots.iter().rev().copied().collect();
    while let Some(n) = stack.pop() {
        if order.contains(&n) {
            continue; // a node listed twice (an invalid file) is read once
        }
        order.push(n);
        stack.extend(nodes[n].children.iter().rev());
    }
    order
}

/// The animation `a`'s channels, read.
fn read_clip<'s>(
    a: &gltf::Animation,
    get: impl Clone + Fn(gltf::Buffer) -> Option<&'s [u8]>,
    invalid: &impl Fn(String) -> GeomError,
) -> Result<Clip> {
    let name = a
        .name()
        .map_or_else(|| format!("animation {}", a.index()), str::to_owned);
    let mut channels = Vec::new();
    for channel in a.channels() {
        let reader = channel.reader(get.clone());
        let bad = |m: &str| {
            invalid(format!(
                "animation {name:?}, channel {}: {m}",
                channel.index()
            ))
        };
        let times: Vec<f32> = reader
            .read_inputs()
            .ok_or_else(|| bad("no key times"))?
            .collect();
        let (values, width): (Vec<f32>, usize) =
            match reader.read_outputs().ok_or_else(|| bad("no values"))? {
                ReadOutputs::Translations(t) => (t.flatten().collect(), 3),
                ReadOutputs::Scales(s) => (s.flatten().collect(), 3),
                ReadOutputs::Rotations(r) => (r.into_f32().flatten().collect(), 4),
                ReadOutputs::MorphTargetWeights(w) => {
                    let all: Vec<f32> = w.into_f32().collect();
                    let width = if times.is_empty() {
                        0
                    } else {
                        all.len() / times.len()
                    };
                    (all, width)
                }
            };
        let interpolation = channel.sampler().interpolation();
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let width = if matches!(channel.target().property(), Property::MorphTargetWeights) {
            width / per_key
        } else {
            width
        };
        if times.is_empty() || values.len() != times.len() * width * per_key {
            return Err(bad(&format!(
                "{} values for {} keys of {width}",
                values.len(),
                times.len()
            )));
        }
        if !times.iter().all(|t| t.is_finite()) || times.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad("key times that do not increase"));
        }
        channels.push(Channel {
            node: channel.target().node().index(),
            property: channel.target().property(),
            interpolation,
            times,
            values,
            width,
        });
    }
    Ok(Clip { name, channels })
}

/// A clip's own frame rate: that of its densest channel (keys over time), or 30 where no
/// channel spans any time.
fn own_rate(clip: &Clip) -> f32 {
    let rate = clip
        .channels
        .iter()
        .filter_map(|c| {
            let span = c.times[c.times.len() - 1] - c.times[0];
            (span > 0.0).then(|| (c.times.len() - 1) as f32 / span)
        })
        .fold(0.0, f32::max);
    if rate > 0.0 {
        // Key times are stored in f32: 23.9999 is 24.
        let round = rate.round();
        if (rate - round).abs() < 1e-2 {
            round
        } else {
            rate
        }
    } else {
        30.0
    }
}

impl Channel {
    /// The channel's value at `t` (its ends held outside its keys).
    fn sample(&self, t: f32) -> Vec<f32> {
        let w = self.width;
        let cubic = self.interpolation == Interpolation::CubicSpline;
        // The value of key k (its middle third for a cubic spline).
        let value = |k: usize| -> &[f32] {
            if cubic {
                &self.values[(3 * k + 1) * w..(3 * k + 2) * w]
            } else {
                &self.values[k * w..(k + 1) * w]
            }
        };
        let last = self.times.len() - 1;
        if t <= self.times[0] {
            return value(0).to_vec();
        }
        if t >= self.times[last] {
            return value(last).to_vec();
        }
        let k = self.times.partition_point(|&key| key <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = if dt > 0.0 { (t - t0) / dt } else { 0.0 };
        let (a, b) = (value(k), value(k + 1));
        match self.interpolation {
            Interpolation::Step => a.to_vec(),
            Interpolation::Linear if self.property == Property::Rotation => {
                let (qa, qb) = (Quat::from_slice(a), Quat::from_slice(b));
                qa.slerp(qb, s).to_array().to_vec()
            }
            Interpolation::Linear => a.iter().zip(b).map(|(a, b)| a + (b - a) * s).collect(),
            Interpolation::CubicSpline => {
                let out_a = &self.values[(3 * k + 2) * w..(3 * k + 3) * w];
                let in_b = &self.values[(3 * (k + 1)) * w..(3 * (k + 1) + 1) * w];
                let (s2, s3) = (s * s, s * s * s);
                (0..w)
                    .map(|i| {
                        (2.0 * s3 - 3.0 * s2 + 1.0) * a[i]
                            + (s3 - 2.0 * s2 + s) * dt * out_a[i]
                            + (-2.0 * s3 + 3.0 * s2) * b[i]
                            + (s3 - s2) * dt * in_b[i]
                    })
                    .collect()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `.gltf` with its buffer in a `.bin` beside it: a strip of two quads along x (x = 0, 1,
    /// 2; y = 0, 1) skinned to two joints (the root at the origin, its child at x = 1: each
    /// vertex to the joint at or left of it, the middle ones half and half), and an animation
    /// that turns the child a quarter about z from t = 0 to t = 1, linearly (or by `step`).
    fn two_bone_strip(dir: &Path, interpolation: &str) -> PathBuf {
        let positions: [[f32; 3]; 6] = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
            [2.0, 1.0, 0.0],
        ];
        let indices: [u16; 12] = [0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4];
        let row_joints = [[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]];
        let joints: [[u8; 4]; 6] = [row_joints, row_joints].concat().try_into().unwrap();
        let row_weights = [
            [1.0, 0.0, 0.0, 0.0],
            [0.5, 0.5, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
        ];
        let weights: [[f32; 4]; 6] = [row_weights, row_weights].concat().try_into().unwrap();
        // Inverse bind matrices: the root's is the identity, the child's moves x = 1 to 0.
        let ibm: [[f32; 16]; 2] = [
            Mat4::IDENTITY.to_cols_array(),
            Mat4::from_translation(-Vec3::X).to_cols_array(),
        ];
        let (s, c) = std::f32::consts::FRAC_PI_4.sin_cos();
        let times: [f32; 2] = [0.0, 1.0];
        let rotations: [[f32; 4]; 2] = [[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, s, c]];
        let mut bin = Vec::new();
        let mut views = Vec::new();
        let mut push = |bytes: &[u8]| {
            while bin.len() % 4 != 0 {
                bin.push(0);
            }
            views.push(format!(
                r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#,
                bin.len(),
                bytes.len()
            ));
            bin.extend_from_slice(bytes);
        };
        let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        push(&f32s(positions.as_flattened()));
        push(
            &indices
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect::<Vec<u8>>(),
        );
        push(joints.as_flattened());
        push(&f32s(weights.as_flattened()));
        push(&f32s(ibm.as_flattened()));
        push(&f32s(&times));
        push(&f32s(rotations.as_flattened()));
        std::fs::write(dir.join("strip.bin"), &bin).unwrap();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,2]}}],
            "nodes":[{{"children":[1]}},{{"translation":[1,0,0]}},{{"mesh":0,"skin":0}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"JOINTS_0":2,"WEIGHTS_0":3}},"indices":1}}]}}],
            "skins":[{{"joints":[0,1],"inverseBindMatrices":4}}],
            "animations":[{{"name":"bend","channels":[{{"sampler":0,"target":{{"node":1,"path":"rotation"}}}}],
              "samplers":[{{"input":5,"output":6,"interpolation":"{interpolation}"}}]}}],
            "buffers":[{{"uri":"strip.bin","byteLength":{}}}],
            "bufferViews":[{}],
            "accessors":[
              {{"bufferView":0,"componentType":5126,"count":6,"type":"VEC3","min":[0,0,0],"max":[2,1,0]}},
              {{"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}},
              {{"bufferView":2,"componentType":5121,"count":6,"type":"VEC4"}},
              {{"bufferView":3,"componentType":5126,"count":6,"type":"VEC4"}},
              {{"bufferView":4,"componentType":5126,"count":2,"type":"MAT4"}},
              {{"bufferView":5,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]}},
              {{"bufferView":6,"componentType":5126,"count":2,"type":"VEC4"}}]}}"#,
            bin.len(),
            views.join(",")
        );
        let path = dir.join("strip.gltf");
        std::fs::write(&path, json).unwrap();
        path
    }

    #[test]
    fn a_two_bone_strip_bends_at_its_joint() {
        let dir = tempfile::tempdir().unwrap();
        let scene = GltfScene::read(two_bone_strip(dir.path(), "LINEAR")).unwrap();
        assert_eq!(scene.clip_names(), ["bend"]);
        let rest = scene.rest();
        assert_eq!((rest.vertex_count(), rest.face_count()), (6, 4));
        assert_eq!(rest.positions()[2], Vec3::new(2.0, 0.0, 0.0));
        // At t = 1 the child has turned 90° about z at x = 1: the far end (2, 0) goes to
        // (1, 1), (2, 1) to (0, 1); the middle, half on each joint, to the mean of both.
        let bent = scene.posed(0, 1.0).unwrap();
        let p = bent.positions();
        assert!(p[2].distance(Vec3::new(1.0, 1.0, 0.0)) < 1e-5, "{}", p[2]);
        assert!(p[5].distance(Vec3::new(0.0, 1.0, 0.0)) < 1e-5, "{}", p[5]);
        assert!(p[4].distance(Vec3::new(0.5, 0.5, 0.0)) < 1e-5, "{}", p[4]); // (1, 1) and (0, 0)
        assert_eq!(p[0], Vec3::ZERO);
        // Half-way, a turn of 45° (slerp): the far end at 1 + (cos 45°, sin 45°).
        let half = scene.posed(0, 0.5).unwrap().positions()[2];
        let r = std::f32::consts::FRAC_1_SQRT_2;
        assert!(half.distance(Vec3::new(1.0 + r, r, 0.0)) < 1e-5, "{half}");
        // Past the last key, the last pose holds; the motion at 4 frames a second has 5.
        assert_eq!(scene.posed(0, 9.0).unwrap().positions()[2], p[2]);
        let motion = scene.motion(Some("bend"), Some(4.0)).unwrap();
        assert_eq!(motion.len(), 5);
        assert!(motion.frames()[2].positions()[2].distance(half) < 1e-5);
        // Its own rate: two keys a second apart.
        let own = scene.motion(None, None).unwrap();
        assert_eq!((own.len(), own.fps()), (2, Some(1.0)));
    }

    #[test]
    fn a_step_sampler_holds_each_key_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = two_bone_strip(dir.path(), "STEP");
        let scene = GltfScene::read(&path).unwrap();
        assert_eq!(
            scene.posed(0, 0.99).unwrap().positions()[2],
            Vec3::new(2.0, 0.0, 0.0)
        );
        let error = scene.motion(Some("run"), None).unwrap_err().to_string();
        assert!(
            error.contains("strip.gltf") && error.contains("no animation \"run\""),
            "{error}"
        );
        std::fs::remove_file(dir.path().join("strip.bin")).unwrap();
        let error = GltfScene::read(&path).unwrap_err().to_string();
        assert!(error.contains("strip.bin"), "{error}");
        std::fs::write(&path, "{ not json").unwrap();
        let error = GltfScene::read(&path).unwrap_err().to_string();
        assert!(error.contains("strip.gltf: not glTF"), "{error}");
    }

    #[test]
    fn our_own_motion_files_read_back_frame_for_frame() {
        let dir = tempfile::tempdir().unwrap();
        let sphere = crate::primitives::icosphere(2);
        let frames: Vec<Mesh> = (0..5)
            .map(|k| {
                let turn = Quat::from_rotation_z(0.3 * k as f32);
                let p = sphere
                    .positions()
                    .iter()
                    .map(|&p| turn * p + Vec3::X * k as f32);
                sphere.with_positions(p.collect()).unwrap()
            })
            .collect();
        let names: Vec<String> = (0..5).map(|k| k.to_string()).collect();
        let path = dir.path().join("motion.glb");
        super::super::write_motion_glb(&path, &frames, &names, 12.0).unwrap();
        let motion = Sequence::open(path.to_str().unwrap()).unwrap();
        assert_eq!(motion.len(), 5);
        for (read, written) in motion.frames().iter().zip(&frames) {
            assert_eq!(read.faces(), written.faces());
            for (a, b) in read.positions().iter().zip(written.positions()) {
                assert!(a.distance(*b) < 1e-5);
            }
        }
        assert_eq!(
            crate::load_mesh(&path).unwrap().positions(),
            frames[0].positions()
        );
    }

    /// The rigged characters and animals of the shared data folder, against its README's
    /// figures (measured there, with other tools): each rest mesh's welded vertices and
    /// triangles (within 0.5 %), the characters' bind-pose heights (within 1 %), and every
    /// first clip read through, frames of the rest mesh's topology.
    #[test]
    fn the_shared_characters_and_animals_read_as_their_readme_says() {
        let files = [
            (
                "characters/quaternius_platformer_Character.glb",
                1525,
                2908,
                Some(3.75),
            ),
            (
                "characters/quaternius_cyberpunk_Character.glb",
                3932,
                7520,
                Some(1.40),
            ),
            (
                "characters/quaternius_mech_Stan.glb",
                3185,
                6110,
                Some(6.46),
            ),
            (
                "characters/kenney_platformer_character.glb",
                310,
                550,
                Some(1.10),
            ),
            ("animals/quaternius_Horse.glb", 1093, 2182, None),
            ("animals/quaternius_Stag.glb", 1845, 3667, None),
            ("animals/quaternius_Alpaca.glb", 1032, 2060, None),
            ("animals/quaternius_ShibaInu.glb", 977, 1950, None),
            ("animals/khronos_Fox.glb", 290, 576, None),
        ];
        let near = |a: usize, b: usize| (a as f32 - b as f32).abs() <= 0.005 * b as f32;
        for (file, vertices, faces, height) in files {
            let Some(path) = crate::shared_data::shared_file(file) else {
                continue;
            };
            let scene = GltfScene::read(&path).unwrap();
            let rest = scene.rest();
            assert!(
                near(rest.vertex_count(), vertices),
                "{file}: {}",
                rest.vertex_count()
            );
            assert!(
                near(rest.face_count(), faces),
                "{file}: {}",
                rest.face_count()
            );
            if let Some(height) = height {
                let (lo, hi) = rest.bounding_box();
                assert!(
                    ((hi.y - lo.y) / height - 1.0).abs() < 0.01,
                    "{file}: {}",
                    hi.y - lo.y
                );
            }
            let motion = scene.motion(None, None).unwrap();
            assert!(motion.len() >= 2, "{file}");
            for frame in motion.frames() {
                rest.same_topology(frame).unwrap();
            }
        }
    }
}
