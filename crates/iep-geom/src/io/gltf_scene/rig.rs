//! What poses a glTF scene: its nodes' hierarchy and default transforms, its mesh parts (welded
//! vertices, skins, morph targets), its animations, and every part's vertices at a time of one.

use glam::{Mat4, Quat, Vec3};
use gltf::animation::Property;

use super::animation::Clip;

/// What poses the scene: its nodes, mesh parts and animations.
#[derive(Debug, Clone)]
pub(super) struct Rig {
    pub(super) nodes: Vec<Node>,
    /// The scene's root nodes.
    pub(super) roots: Vec<usize>,
    pub(super) parts: Vec<Part>,
    pub(super) clips: Vec<Clip>,
}

/// A node's place in the hierarchy and its default transform.
#[derive(Debug, Clone)]
pub(super) struct Node {
    pub(super) children: Vec<usize>,
    pub(super) transform: Trs,
    /// Its default morph weights (the node's, else its mesh's).
    pub(super) weights: Vec<f32>,
}

/// A translation, rotation and scale.
#[derive(Debug, Clone, Copy)]
pub(super) struct Trs {
    pub(super) translation: Vec3,
    pub(super) rotation: Quat,
    pub(super) scale: Vec3,
}

impl Trs {
    pub(super) fn matrix(self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One mesh instance: its node, welded vertices, skin and morph targets.
#[derive(Debug, Clone)]
pub(super) struct Part {
    pub(super) node: usize,
    pub(super) positions: Vec<Vec3>,
    /// Each vertex's four joints (indices into `joints`) and weights, for a skinned part.
    pub(super) skin: Option<Skin>,
    /// Each morph target's displacement of every vertex.
    pub(super) targets: Vec<Vec<Vec3>>,
}

#[derive(Debug, Clone)]
pub(super) struct Skin {
    /// The joints' nodes and inverse bind matrices.
    pub(super) joints: Vec<(usize, Mat4)>,
    pub(super) influences: Vec<([u16; 4], [f32; 4])>,
}

impl Rig {
    /// Every part's vertices with the nodes' transforms (animated by `clip` at `t`); `rest`
    /// carries skinned parts by their node, as unskinned ones, instead of by their joints.
    pub(super) fn positions(&self, clip: Option<usize>, t: f32, rest: bool) -> Vec<Vec3> {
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
pub(super) fn in_order(nodes: &[Node], roots: &[usize]) -> Vec<usize> {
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
