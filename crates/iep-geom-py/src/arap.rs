//! ARAP: the `Arap` solver class and the pose transfer through vertex correspondence.

use iep_geom::glam::DMat3;
use iep_geom::{Arap, Constraints, Method, Route, TransferOptions};
use numpy::ndarray::Array3;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArray3, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::*;

/// route(method, P, FP, S, FS) -> "geometric" | "model": the route `method` ("geometric",
/// "model" or "auto") takes for the pose source (P, FP; FP None for a point set) on the shape
/// source (S, FS), by the one policy `iep` and the viewer follow: geometric where the two
/// share faces. ValueError for the geometric method on other faces, or another method name.
#[pyfunction]
pub(crate) fn route(
    method: &str,
    p: Positions<'_>,
    fp: Option<Faces<'_>>,
    s: Positions<'_>,
    fs: Faces<'_>,
) -> PyResult<&'static str> {
    let method: Method = method.parse().map_err(to_py_err)?;
    let pose = fp.map(|fp| mesh(&p, &fp)).transpose()?;
    let route = method
        .route(pose.as_ref(), &mesh(&s, &fs)?)
        .map_err(to_py_err)?;
    Ok(match route {
        Route::Geometric => "geometric",
        Route::Model => "model",
    })
}

/// correspondence_transfer(P, S, F, iterations=1, position_weight=1e-5) -> float32[n,3]: the
/// shape source S in the pose of the pose source P, two meshes of one topology (faces F):
/// ARAP rotations from S's one-rings to P's, then one cotangent solve with S's own edges.
/// `link_parts` links the parts of an S made of several into one body (for carrying S onto a
/// model's result). To refine a model's result (P) onto S, pass
/// `iterations=REFINE_ITERATIONS, position_weight=REFINE_POSITION_WEIGHT,
/// link_parts=REFINE_LINK_PARTS`.
#[pyfunction]
#[pyo3(signature = (p, s, f, iterations = 1, position_weight = 1e-5, link_parts = false))]
pub(crate) fn correspondence_transfer<'py>(
    py: Python<'py>,
    p: Positions<'py>,
    s: Positions<'py>,
    f: Faces<'py>,
    iterations: usize,
    position_weight: f64,
    link_parts: bool,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let shape = mesh(&s, &f)?;
    let pose = shape
        .with_positions(positions(&p, "P")?)
        .map_err(to_py_err)?;
    let options = TransferOptions {
        iterations,
        position_weight,
        link_parts,
    };
    let result = py
        .detach(|| iep_geom::correspondence_transfer(&pose, &shape, &options))
        .map_err(to_py_err)?;
    Ok(vec3_array(py, result.positions()))
}

/// Arap(V, F, hard=None, soft=None, soft_weights=1.0): an as-rigid-as-possible solver for the
/// rest shape (V, F), factored once for these constrained vertices: `hard` (int[h]) are held
/// exactly at their targets, `soft` (int[s]) pulled towards them with `soft_weights` (a float
/// or float[s]) relative to the stiffness matrix's mean diagonal.
#[pyclass(name = "Arap", frozen)]
pub(crate) struct PyArap {
    arap: Arap,
}

#[pymethods]
impl PyArap {
    #[new]
    #[pyo3(signature = (v, f, hard = None, soft = None, soft_weights = None))]
    fn new(
        py: Python<'_>,
        v: Positions<'_>,
        f: Faces<'_>,
        hard: Option<PyArrayLike1<'_, i64, AllowTypeChange>>,
        soft: Option<PyArrayLike1<'_, i64, AllowTypeChange>>,
        soft_weights: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let rest = mesh(&v, &f)?;
        let hard = match hard {
            Some(h) => vertex_list(&h, "hard vertex")?,
            None => Vec::new(),
        };
        let soft = match soft {
            Some(s) => vertex_list(&s, "soft vertex")?,
            None => Vec::new(),
        };
        let weights: Vec<f64> = match soft_weights {
            None => vec![1.0; soft.len()],
            Some(w) if w.extract::<f64>().is_ok() => vec![w.extract::<f64>()?; soft.len()],
            Some(w) => {
                let w = w.extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()?;
                let w = w.as_array().to_vec();
                match w.len() {
                    1 => vec![w[0]; soft.len()],
                    n if n == soft.len() => w,
                    n => {
                        return Err(PyValueError::new_err(format!(
                            "soft_weights has {n} entries for {} soft vertices",
                            soft.len()
                        )));
                    }
                }
            }
        };
        let constraints = Constraints {
            hard,
            soft: soft.into_iter().zip(weights).collect(),
        };
        let arap = py
            .detach(|| Arap::new(&rest, &constraints))
            .map_err(to_py_err)?;
        Ok(Self { arap })
    }

    /// The mean over vertices of Σ_j w_ij: the unit of the soft weights.
    #[getter]
    fn mean_diagonal(&self) -> f64 {
        self.arap.mean_diagonal()
    }

    /// rotations(X) -> float64[n,3,3]: the local step, every vertex's rotation from the rest
    /// shape's one-ring to X's (R @ (s_i − s_j) ≈ x_i − x_j).
    fn rotations<'py>(
        &self,
        py: Python<'py>,
        x: Positions<'py>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let x = positions(&x, "X")?;
        let rotations = py.detach(|| self.arap.rotations(&x)).map_err(to_py_err)?;
        let flat: Vec<f64> = rotations
            .iter()
            .flat_map(|r| r.transpose().to_cols_array())
            .collect();
        Ok(Array3::from_shape_vec((rotations.len(), 3, 3), flat)
            .expect("n × 3 × 3")
            .into_pyarray(py))
    }

    /// solve(rotations, targets) -> float32[n,3]: the global step with these per-vertex
    /// rotations (float[n,3,3]); targets (float[n,3]) are read at the constrained vertices.
    fn solve<'py>(
        &self,
        py: Python<'py>,
        rotations: numpy::PyArrayLike3<'py, f64, AllowTypeChange>,
        targets: Positions<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let view = rotations.as_array();
        if view.shape()[1..] != [3, 3] {
            return Err(PyValueError::new_err(format!(
                "rotations must have shape (n, 3, 3), got {:?}",
                view.shape()
            )));
        }
        let rotations: Vec<DMat3> = view
            .outer_iter()
            .map(|r| {
                DMat3::from_cols_array(&[
                    r[[0, 0]],
                    r[[1, 0]],
                    r[[2, 0]],
                    r[[0, 1]],
                    r[[1, 1]],
                    r[[2, 1]],
                    r[[0, 2]],
                    r[[1, 2]],
                    r[[2, 2]],
                ])
            })
            .collect();
        let targets = positions(&targets, "targets")?;
        let x = py
            .detach(|| self.arap.solve(&rotations, &targets))
            .map_err(to_py_err)?;
        Ok(vec3_array(py, &x))
    }

    /// deform(initial, targets, iterations=1) -> float32[n,3]: local–global iterations from
    /// `initial` positions, with the constrained vertices at or towards `targets`.
    #[pyo3(signature = (initial, targets, iterations = 1))]
    fn deform<'py>(
        &self,
        py: Python<'py>,
        initial: Positions<'py>,
        targets: Positions<'py>,
        iterations: usize,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (initial, targets) = (
            positions(&initial, "initial")?,
            positions(&targets, "targets")?,
        );
        let x = py
            .detach(|| self.arap.deform(&initial, &targets, iterations))
            .map_err(to_py_err)?;
        Ok(vec3_array(py, &x))
    }
}

/// MappedTransfer(A, FA, S, FS, X, position_weight=1e-3): the deformations of the pose source
/// (A, FA: its rest pose, a motion's first frame) carried to the shape source (S, FS), which
/// has other faces, given X (float[n, 3]), the shape source's vertices in A's pose (a
/// registered result, on A's surface): each vertex of S mapped to A's surface, then for a
/// frame of A its own local rotations blended at the mapped points, composed with S's
/// rotations into X, and solved on S's edges, each vertex pulled to its mapped point with
/// `position_weight` (relative to the stiffness's mean diagonal). Both systems are factored
/// once; `transfer(frame)` answers each frame (float[m, 3], A's vertex order).
#[pyclass(name = "MappedTransfer", frozen)]
pub(crate) struct PyMappedTransfer {
    transfer: iep_geom::MappedTransfer,
}

#[pymethods]
impl PyMappedTransfer {
    #[new]
    #[pyo3(signature = (a, fa, s, fs, x, position_weight = 1e-3))]
    fn new(
        py: Python<'_>,
        a: Positions<'_>,
        fa: Faces<'_>,
        s: Positions<'_>,
        fs: Faces<'_>,
        x: Positions<'_>,
        position_weight: f64,
    ) -> PyResult<Self> {
        let (pose, shape) = (mesh(&a, &fa)?, mesh(&s, &fs)?);
        let posed = positions(&x, "X")?;
        let options = TransferOptions {
            position_weight,
            ..TransferOptions::default()
        };
        let transfer = py
            .detach(|| iep_geom::MappedTransfer::new(&pose, &shape, &posed, options))
            .map_err(to_py_err)?;
        Ok(Self { transfer })
    }

    /// transfer(frame) -> float32[n, 3]: the shape source in the pose of `frame` (the pose
    /// source's vertices in another pose).
    fn transfer<'py>(
        &self,
        py: Python<'py>,
        frame: Positions<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let frame = positions(&frame, "frame")?;
        let result = py
            .detach(|| self.transfer.transfer(&frame))
            .map_err(to_py_err)?;
        Ok(vec3_array(py, result.positions()))
    }
}
