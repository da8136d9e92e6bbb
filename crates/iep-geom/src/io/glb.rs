//! A motion as one glTF 2.0 binary file (`.glb`): the first frame is the mesh, every frame is a
//! morph target (its displacement from the first), and one animation steps the morph weights
//! through the frames at a given rate (one-hot at each frame's time, linear in between), so
//! that Blender or any glTF viewer plays it.

use std::borrow::Cow;
use std::io::Write;
use std::path::Path;

use glam::Vec3;
use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use crate::error::{GeomError, Result};
use crate::fs::write_atomically;
use crate::mesh::Mesh;

/// Writes `frames` (one topology) as a morph-target animation at `fps` frames a second,
/// atomically; `names` name the morph targets.
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let sphere = iep_geom::primitives::icosphere(1);
/// let grown = sphere.with_positions(sphere.positions().iter().map(|p| *p * 2.0).collect()).unwrap();
/// let path = dir.path().join("motion.glb");
/// iep_geom::io::write_motion_glb(&path, &[sphere, grown], &["0".into(), "1".into()], 24.0).unwrap();
/// assert_eq!(&std::fs::read(&path).unwrap()[..4], b"glTF");
/// ```
pub fn write_motion_glb(path: &Path, frames: &[Mesh], names: &[String], fps: f32) -> Result<()> {
    let invalid = |message: String| GeomError::Format {
        path: path.to_path_buf(),
        message,
    };
    let Some(first) = frames.first() else {
        return Err(invalid("no frames to write".into()));
    };
    if names.len() != frames.len() {
        return Err(invalid(format!(
            "{} names for {} frames",
            names.len(),
            frames.len()
        )));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(invalid(format!(
            "{fps} frames a second: the rate must be positive"
        )));
    }
    for (k, frame) in frames.iter().enumerate() {
        first
            .same_topology(frame)
            .map_err(|e| invalid(format!("frame {k} ({}): {e}", names[k])))?;
    }
    let glb = motion_glb(frames, names, fps)
        .map_err(|e| invalid(format!("cannot encode the glTF file: {e}")))?;
    write_atomically(path, |out| out.write_all(&glb))
}

/// The bytes of the `.glb` file.
fn motion_glb(
    frames: &[Mesh],
    names: &[String],
    fps: f32,
) -> std::result::Result<Vec<u8>, gltf::Error> {
    let first = &frames[0];
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some("iep-geom".into()),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut bin = Vec::new();
    let buffer = json::Index::new(0);

    let positions = points_accessor(&mut root, &mut bin, buffer, first.positions(), "frame 0");
    let indices: Vec<u32> = first.faces().iter().flatten().copied().collect();
    let view = push_view(
        &mut root,
        &mut bin,
        buffer,
        le_bytes_u32(&indices),
        json::buffer::Target::ElementArrayBuffer,
    );
    let indices = root.push(accessor(
        view,
        indices.len(),
        json::accessor::Type::Scalar,
        json::accessor::ComponentType::U32,
        None,
        None,
    ));

    let targets = frames
        .iter()
        .zip(names)
        .map(|(frame, name)| {
            let delta: Vec<Vec3> = frame
                .positions()
                .iter()
                .zip(first.positions())
                .map(|(p, q)| *p - *q)
                .collect();
            json::mesh::MorphTarget {
                positions: Some(points_accessor(&mut root, &mut bin, buffer, &delta, name)),
                normals: None,
                tangents: None,
            }
        })
        .collect::<Vec<_>>();
    let count = frames.len();
    let mesh = root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some("motion".into()),
        primitives: vec![json::mesh::Primitive {
            attributes: [(Valid(json::mesh::Semantic::Positions), positions)].into(),
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: None,
            mode: Valid(json::mesh::Mode::Triangles),
            targets: Some(targets),
        }],
        weights: Some((0..count).map(|k| if k == 0 { 1.0 } else { 0.0 }).collect()),
    });
    let node = root.push(json::Node {
        mesh: Some(mesh),
        name: Some("motion".into()),
        ..Default::default()
    });
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: vec![node],
    });
    root.scene = Some(scene);

    // The animation: at frame k's time, weight k is 1 and every other 0.
    let times: Vec<f32> = (0..count).map(|k| k as f32 / fps).collect();
    let weights: Vec<f32> = (0..count * count)
        .map(|i| if i / count == i % count { 1.0 } else { 0.0 })
        .collect();
    let view = push_view(&mut root, &mut bin, buffer, le_bytes_f32(&times), None);
    let (t0, t1) = (times[0], times[count - 1]);
    let input = root.push(accessor(
        view,
        count,
        json::accessor::Type::Scalar,
        json::accessor::ComponentType::F32,
        Some(json::Value::from(vec![t0])),
        Some(json::Value::from(vec![t1])),
    ));
    let view = push_view(&mut root, &mut bin, buffer, le_bytes_f32(&weights), None);
    let output = root.push(accessor(
        view,
        weights.len(),
        json::accessor::Type::Scalar,
        json::accessor::ComponentType::F32,
        None,
        None,
    ));
    root.push(json::Animation {
        extensions: None,
        extras: Default::default(),
        name: Some("motion".into()),
        channels: vec![json::animation::Channel {
            sampler: json::Index::new(0),
            target: json::animation::Target {
                extensions: None,
                extras: Default::default(),
                node,
                path: Valid(json::animation::Property::MorphTargetWeights),
            },
            extensions: None,
            extras: Default::default(),
        }],
        samplers: vec![json::animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input,
            interpolation: Valid(json::animation::Interpolation::Linear),
            output,
        }],
    });
    root.push(json::Buffer {
        byte_length: USize64::from(bin.len()),
        extensions: None,
        extras: Default::default(),
        name: None,
        uri: None,
    });

    let json = root.to_vec()?;
    gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0, // to_vec computes it
        },
        json: Cow::Owned(json),
        bin: Some(Cow::Owned(bin)),
    }
    .to_vec()
}

/// A `VEC3` float accessor of `points` (with the bounds glTF requires of positions).
fn points_accessor(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    buffer: json::Index<json::Buffer>,
    points: &[Vec3],
    name: &str,
) -> json::Index<json::Accessor> {
    let (min, max) = crate::mesh::bounding_box(points);
    let flat: Vec<f32> = points.iter().flat_map(Vec3::to_array).collect();
    let view = push_view(
        root,
        bin,
        buffer,
        le_bytes_f32(&flat),
        json::buffer::Target::ArrayBuffer,
    );
    let mut a = accessor(
        view,
        points.len(),
        json::accessor::Type::Vec3,
        json::accessor::ComponentType::F32,
        Some(json::Value::from(min.to_array().to_vec())),
        Some(json::Value::from(max.to_array().to_vec())),
    );
    a.name = Some(name.to_string());
    root.push(a)
}

/// Appends `bytes` to the buffer (4-byte aligned) as a new view.
fn push_view(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    buffer: json::Index<json::Buffer>,
    bytes: Vec<u8>,
    target: impl Into<Option<json::buffer::Target>>,
) -> json::Index<json::buffer::View> {
    let offset = bin.len();
    bin.extend_from_slice(&bytes);
    bin.resize(bin.len().next_multiple_of(4), 0);
    root.push(json::buffer::View {
        buffer,
        byte_length: USize64::from(bytes.len()),
        byte_offset: Some(USize64::from(offset)),
        byte_stride: None,
        name: None,
        target: target.into().map(Valid),
        extensions: None,
        extras: Default::default(),
    })
}

fn accessor(
    view: json::Index<json::buffer::View>,
    count: usize,
    type_: json::accessor::Type,
    component: json::accessor::ComponentType,
    min: Option<json::Value>,
    max: Option<json::Value>,
) -> json::Accessor {
    json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(type_),
        min,
        max,
        name: None,
        normalized: false,
        sparse: None,
    }
}

fn le_bytes_f32(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn le_bytes_u32(values: &[u32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::icosphere;

    #[test]
    fn the_file_reads_back_with_the_gltf_crate_frame_for_frame() {
        let dir = tempfile::tempdir().unwrap();
        let sphere = icosphere(2);
        let frames: Vec<Mesh> = (0..5)
            .map(|k| {
                let moved = sphere
                    .positions()
                    .iter()
                    .map(|p| *p * (1.0 + 0.25 * k as f32) + Vec3::new(0.1 * k as f32, 0.0, 0.0))
                    .collect();
                sphere.with_positions(moved).unwrap()
            })
            .collect();
        let names: Vec<String> = (0..5).map(|k| format!("f{k}")).collect();
        let path = dir.path().join("motion.glb");
        write_motion_glb(&path, &frames, &names, 10.0).unwrap();

        let (document, buffers, _) = gltf::import(&path).unwrap();
        let mesh = document.meshes().next().unwrap();
        let primitive = mesh.primitives().next().unwrap();
        let reader = primitive.reader(|b| Some(&buffers[b.index()]));
        let base: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        assert_eq!(
            indices,
            sphere.faces().iter().flatten().copied().collect::<Vec<_>>()
        );
        let targets: Vec<Vec<Vec3>> = reader
            .read_morph_targets()
            .map(|(positions, _, _)| positions.unwrap().map(Vec3::from).collect())
            .collect();
        assert_eq!(targets.len(), frames.len());
        for (frame, delta) in frames.iter().zip(&targets) {
            for ((b, d), p) in base.iter().zip(delta).zip(frame.positions()) {
                assert!((*b + *d - *p).length() < 1e-5);
            }
        }
        let animation = document.animations().next().unwrap();
        let channel = animation.channels().next().unwrap();
        assert_eq!(
            channel.target().property(),
            gltf::animation::Property::MorphTargetWeights
        );
        let times: Vec<f32> = match channel.reader(|b| Some(&buffers[b.index()])).read_inputs() {
            Some(t) => t.collect(),
            None => panic!("no times"),
        };
        assert_eq!(times, [0.0, 0.1, 0.2, 0.3, 0.4]);
    }

    #[test]
    fn frames_of_another_topology_or_a_bad_rate_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.glb");
        let names = ["a".to_string(), "b".to_string()];
        let err = write_motion_glb(&path, &[icosphere(1), icosphere(2)], &names, 24.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("frame 1 (b)") && err.contains("m.glb"),
            "{err}"
        );
        let err = write_motion_glb(&path, &[icosphere(1), icosphere(1)], &names, 0.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("rate"), "{err}");
        assert!(!path.exists());
    }
}
