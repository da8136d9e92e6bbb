//! A loaded pose-transfer model: the model contract's methods over iep-geom meshes.

use std::path::{Path, PathBuf};

use iep_geom::Mesh;
use iep_geom::glam::Vec3;
use tch::{CModule, IValue, Kind, Tensor};

use crate::device::Device;
use crate::error::{InferError, Result, first_line};
use crate::metadata::Metadata;
use crate::pose::PoseCode;

/// The fewest vertices a mesh given to a model may have: the networks normalise over the
/// points, which one point cannot (libtorch fails on it with no useful message).
pub const MIN_VERTICES: usize = 3;
/// The metadata `format` this version reads.
pub const FORMAT: i64 = 2;

/// A TorchScript model that follows the model contract (`docs/MODEL_CONTRACT.md`), in eval mode,
/// without gradient tracking. `Send + Sync`: it can be moved to, or shared with, a background
/// thread.
///
/// ```no_run
/// use iep_infer::{Device, Model};
/// let model = Model::load("assets/model.pt", Device::best_available())?;
/// let pose = iep_geom::load_mesh("assets/a.obj")?;
/// let shape = iep_geom::load_mesh("assets/b.obj")?;
/// let result = model.transfer(&pose, &shape)?; // b's body in a's pose, b's faces
/// iep_geom::save_mesh("result.obj", &result)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Model {
    module: CModule,
    device: Device,
    metadata: Metadata,
    path: PathBuf,
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("path", &self.path)
            .field("device", &self.device)
            .field("pose_dim", &self.metadata.pose_dim)
            .finish()
    }
}

impl Model {
    /// Loads a model onto `device` and checks it against the contract: a TorchScript archive
    /// whose `metadata()` is the contract's JSON in [`FORMAT`], and whose `encode_pose`,
    /// `decode`, `forward` and `fit_pose` run on a small probe with the contract's output
    /// shapes.
    pub fn load(path: impl AsRef<Path>, device: Device) -> Result<Model> {
        let path = path.as_ref().to_path_buf();
        let device = device.check()?;
        std::fs::File::open(&path).map_err(|error| InferError::Io {
            path: path.clone(),
            error,
        })?;
        if path.is_dir() {
            return Err(InferError::NotTorchScript {
                path,
                message: "it is a folder".into(),
            });
        }
        let mut module = CModule::load_on_device(&path, device.to_tch()).map_err(|e| {
            InferError::NotTorchScript {
                path: path.clone(),
                message: first_line(&e.to_string()),
            }
        })?;
        module.set_eval();
        let json = match module.method_is::<IValue>("metadata", &[]) {
            Ok(IValue::String(json)) => json,
            Ok(_) => {
                return Err(InferError::Metadata {
                    path,
                    message: "metadata() does not return a string".into(),
                });
            }
            Err(e) => {
                return Err(InferError::MissingMethod {
                    path,
                    method: "metadata",
                    message: first_line(&e.to_string()),
                });
            }
        };
        let bad = |message: String| InferError::Metadata {
            path: path.clone(),
            message,
        };
        // The format first, so that a model of another version says so, whatever else differs.
        let value: serde_json::Value =
            serde_json::from_str(&json).map_err(|e| bad(e.to_string()))?;
        let found = value
            .get("format")
            .and_then(serde_json::Value::as_i64)
            .ok_or_else(|| bad("no integer `format`".into()))?;
        if found != FORMAT {
            return Err(InferError::Format {
                path,
                expected: FORMAT,
                found,
            });
        }
        let metadata = Metadata::parse(&json).map_err(bad)?;
        let model = Model {
            module,
            device,
            metadata,
            path,
        };
        model.probe()?;
        Ok(model)
    }

    /// The parsed metadata.
    pub fn metadata(&self) -> &Metadata {
        &self.metadata
    }

    /// Where the model runs.
    pub fn device(&self) -> Device {
        self.device
    }

    /// The file it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The pose code of `pose`.
    pub fn encode_pose(&self, pose: &Mesh) -> Result<PoseCode> {
        Ok(self.encode_poses(&[pose])?.remove(0))
    }

    /// The pose code of a point set (the pose encoder reads points only: a scan or a point
    /// cloud without faces is a pose source too; see [`iep_geom::load_points`]).
    pub fn encode_points(&self, points: &[Vec3]) -> Result<PoseCode> {
        let z = self.call("encode_pose", &[self.points(&[points])?])?;
        self.expect_shape(&z, "encode_pose's result", &[1, self.pose_dim()])?;
        Ok(PoseCode(to_vec(&z)?))
    }

    /// Pose codes of several meshes, batched where their vertex counts agree.
    pub fn encode_poses(&self, poses: &[&Mesh]) -> Result<Vec<PoseCode>> {
        let mut codes = Vec::with_capacity(poses.len());
        for group in same_vertex_count_runs(poses) {
            let z = self.call("encode_pose", &[self.vertices(group)?])?;
            self.expect_shape(&z, "encode_pose's result", &[group.len(), self.pose_dim()])?;
            let flat = to_vec(&z)?;
            codes.extend(flat.chunks(self.pose_dim()).map(|c| PoseCode(c.to_vec())));
        }
        Ok(codes)
    }

    /// `shape` re-posed by `code`, with `shape`'s faces.
    pub fn decode(&self, code: &PoseCode, shape: &Mesh) -> Result<Mesh> {
        Ok(self
            .decode_batch(std::slice::from_ref(code), &[shape])?
            .remove(0))
    }

    /// [`Self::decode`] for pairs of codes and shapes, batched where the shapes' vertex counts
    /// agree.
    pub fn decode_batch(&self, codes: &[PoseCode], shapes: &[&Mesh]) -> Result<Vec<Mesh>> {
        self.expect_pairs(codes.len(), shapes.len())?;
        let mut out = Vec::with_capacity(shapes.len());
        let mut start = 0;
        for group in same_vertex_count_runs(shapes) {
            let z = self.codes(&codes[start..start + group.len()])?;
            start += group.len();
            out.extend(self.reposed("decode", &[z, self.vertices(group)?], group)?);
        }
        Ok(out)
    }

    /// `shape` in the pose of `pose` (the contract's `forward`), with `shape`'s faces.
    pub fn transfer(&self, pose: &Mesh, shape: &Mesh) -> Result<Mesh> {
        Ok(self.transfer_batch(&[pose], &[shape])?.remove(0))
    }

    /// [`Self::transfer`] for pairs, batched where both sides' vertex counts agree.
    pub fn transfer_batch(&self, poses: &[&Mesh], shapes: &[&Mesh]) -> Result<Vec<Mesh>> {
        self.expect_pairs(poses.len(), shapes.len())?;
        let uniform = |m: &[&Mesh]| {
            m.windows(2)
                .all(|w| w[0].vertex_count() == w[1].vertex_count())
        };
        if uniform(poses) && uniform(shapes) {
            let inputs = [self.vertices(poses)?, self.vertices(shapes)?];
            return self.reposed("forward", &inputs, shapes);
        }
        let mut out = Vec::with_capacity(shapes.len());
        for (pose, shape) in poses.iter().zip(shapes) {
            out.push(self.transfer(pose, shape)?);
        }
        Ok(out)
    }

    /// `code` fitted so that `shape` re-posed by it lies on the points `target` (the pose
    /// source, where the model reads it) scaled by `scale` to the shape source's size: the
    /// contract's `fit_pose`, a few dozen gradient steps on the code through the generator
    /// (docs/MODEL_CONTRACT.md). The pipeline runs it before refining
    /// ([`crate::Settings::fit`]).
    pub fn fit_pose(
        &self,
        code: &PoseCode,
        shape: &Mesh,
        target: &[Vec3],
        scale: f64,
    ) -> Result<PoseCode> {
        let inputs = vec![
            IValue::Tensor(self.codes(std::slice::from_ref(code))?),
            IValue::Tensor(self.vertices(&[shape])?),
            IValue::Tensor(self.points(&[target])?),
            IValue::Double(scale),
        ];
        // With autograd: the fit differentiates the generator.
        let z = self.run("fit_pose", &inputs, true)?;
        self.expect_shape(&z, "fit_pose's result", &[1, self.pose_dim()])?;
        Ok(PoseCode(to_vec(&z)?))
    }

    fn pose_dim(&self) -> usize {
        self.metadata.pose_dim
    }

    /// Runs `method` on tensors without gradient tracking.
    fn call(&self, method: &str, inputs: &[Tensor]) -> Result<Tensor> {
        let inputs: Vec<IValue> = inputs
            .iter()
            .map(|t| IValue::Tensor(t.shallow_clone()))
            .collect();
        self.run(method, &inputs, false)
    }

    /// Runs `method`, with gradient tracking where `autograd`; libtorch errors become
    /// [`InferError::Torch`].
    fn run(&self, method: &str, inputs: &[IValue], autograd: bool) -> Result<Tensor> {
        let out = if autograd {
            self.module.method_is(method, inputs)?
        } else {
            tch::no_grad(|| self.module.method_is(method, inputs))?
        };
        match out {
            IValue::Tensor(t) => Ok(t),
            _ => Err(InferError::Torch(format!(
                "{method} did not return a tensor"
            ))),
        }
    }

    /// Runs a method that returns re-posed shapes, and makes meshes of the shapes' faces.
    fn reposed(&self, method: &str, inputs: &[Tensor], shapes: &[&Mesh]) -> Result<Vec<Mesh>> {
        let out = self.call(method, inputs)?;
        let n = shapes[0].vertex_count();
        self.expect_shape(&out, &format!("{method}'s result"), &[shapes.len(), n, 3])?;
        let flat = to_vec(&out)?;
        shapes
            .iter()
            .zip(flat.chunks(n * 3))
            .map(|(shape, coords)| {
                let positions = coords.chunks(3).map(Vec3::from_slice).collect();
                Ok(shape.with_positions(positions)?)
            })
            .collect()
    }

    /// `[B, N, 3]` vertices of meshes of one vertex count, on the model's device.
    fn vertices(&self, meshes: &[&Mesh]) -> Result<Tensor> {
        let points: Vec<&[Vec3]> = meshes.iter().map(|m| m.positions()).collect();
        self.points(&points)
    }

    /// `[B, N, 3]` point sets of one size, on the model's device.
    fn points(&self, sets: &[&[Vec3]]) -> Result<Tensor> {
        let n = sets[0].len();
        if n < MIN_VERTICES {
            return Err(InferError::Shape {
                what: "a mesh given to the model".into(),
                expected: format!(
                    "at least {MIN_VERTICES} vertices (the networks normalise over the points)"
                ),
                found: vec![sets.len() as i64, n as i64, 3],
            });
        }
        let flat: Vec<f32> = sets
            .iter()
            .flat_map(|p| p.iter().flat_map(Vec3::to_array))
            .collect();
        Ok(Tensor::f_from_slice(&flat)?
            .f_view([sets.len() as i64, n as i64, 3])?
            .f_to_device(self.device.to_tch())?)
    }

    /// `[B, P]` codes on the model's device.
    fn codes(&self, codes: &[PoseCode]) -> Result<Tensor> {
        if let Some(code) = codes.iter().find(|c| c.0.len() != self.pose_dim()) {
            return Err(InferError::Shape {
                what: "a pose code".into(),
                expected: format!("{} values (the model's pose_dim)", self.pose_dim()),
                found: vec![code.0.len() as i64],
            });
        }
        let flat: Vec<f32> = codes.iter().flat_map(|c| c.0.iter().copied()).collect();
        Ok(Tensor::f_from_slice(&flat)?
            .f_view([codes.len() as i64, self.pose_dim() as i64])?
            .f_to_device(self.device.to_tch())?)
    }

    fn expect_shape(&self, t: &Tensor, what: &str, expected: &[usize]) -> Result<()> {
        let found = t.size();
        if found
            .iter()
            .map(|&d| d as usize)
            .eq(expected.iter().copied())
            && t.kind() == Kind::Float
        {
            Ok(())
        } else {
            Err(InferError::Shape {
                what: format!("{}: {what}", self.path.display()),
                expected: format!("{expected:?} float32"),
                found,
            })
        }
    }

    fn expect_pairs(&self, codes: usize, shapes: usize) -> Result<()> {
        if codes == shapes && shapes > 0 {
            Ok(())
        } else {
            Err(InferError::Shape {
                what: "a batch".into(),
                expected: "as many pose sources (or codes) as shape sources, at least one".into(),
                found: vec![codes as i64, shapes as i64],
            })
        }
    }

    /// Runs each contract method once on a small tetrahedron pair of different vertex counts.
    fn probe(&self) -> Result<()> {
        let pose = probe_mesh(4);
        let shape = probe_mesh(5);
        let missing = |method: &'static str| {
            move |e: InferError| match e {
                InferError::Torch(message) => InferError::MissingMethod {
                    path: self.path.clone(),
                    method,
                    message,
                },
                other => other,
            }
        };
        let code = self.encode_pose(&pose).map_err(missing("encode_pose"))?;
        self.decode(&code, &shape).map_err(missing("decode"))?;
        self.transfer(&pose, &shape).map_err(missing("forward"))?;
        self.fit_pose(&code, &shape, pose.positions(), 1.0)
            .map_err(missing("fit_pose"))?;
        Ok(())
    }
}

/// Consecutive runs of meshes with one vertex count.
fn same_vertex_count_runs<'a, 'b>(meshes: &'a [&'b Mesh]) -> Vec<&'a [&'b Mesh]> {
    meshes
        .chunk_by(|a, b| a.vertex_count() == b.vertex_count())
        .collect()
}

fn to_vec(t: &Tensor) -> Result<Vec<f32>> {
    let cpu = t
        .f_to_device(tch::Device::Cpu)?
        .f_contiguous()?
        .f_flatten(0, -1)?;
    Ok(Vec::<f32>::try_from(&cpu)?)
}

/// A small closed mesh: a tetrahedron, with extra vertices on its edges past the fourth.
fn probe_mesh(vertices: usize) -> Mesh {
    let mut positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
    while positions.len() < vertices {
        let k = positions.len();
        positions.push((positions[k % 4] + positions[(k + 1) % 4]) * 0.5);
    }
    Mesh::new(positions, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
        .expect("a tetrahedron is a valid mesh")
}
