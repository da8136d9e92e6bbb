//! The `PathTrees` class: every patch pair's shortest path as trees, measured on other link
//! lengths, with the intrinsic loss and its gradient.

use std::borrow::Cow;

use iep_geom::PathTrees;
use numpy::ndarray::Array1;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::marker::Ungil;
use pyo3::prelude::*;

use crate::convert::*;

/// PathTrees: every pair's shortest path inside the patches of some meshes, as trees (from
/// `GeodesicGraph.path_trees`). Pairs `(i, j)`, `i < j`, in `np.triu_indices(k, 1)` order,
/// patch after patch, mesh after mesh; `links [L, 2]` are vertex pairs into the meshes'
/// vertices concatenated (`v.reshape(-1, 3)` of the batch), patch after patch.
/// `path_lengths(link_lengths [L]) -> [P]` measures the paths on other link lengths,
/// `backward(grad [P]) -> [L]` is its transpose (the gradient of `grad · path_lengths`), and
/// `relative_error` / `relative_error_backward` are the intrinsic loss of each mesh and its
/// gradient, without a `[P]` array leaving Rust on the way back.
#[pyclass(name = "PathTrees", frozen)]
pub(crate) struct PyPathTrees {
    pub(crate) trees: PathTrees,
}

#[pymethods]
impl PyPathTrees {
    /// Number of pairs over all patches.
    #[getter]
    fn pair_count(&self) -> usize {
        self.trees.pair_count()
    }

    /// int64[B+1]: where each mesh's pairs start, and the pair count.
    #[getter]
    fn mesh_pair_offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        Array1::from_iter(self.trees.mesh_pair_offsets().iter().map(|&o| o as i64)).into_pyarray(py)
    }

    /// int64[L, 2]: every patch's links as vertex pairs, patch after patch.
    #[getter]
    fn links<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        pairs_array(py, self.trees.links())
    }

    /// float32[P]: each path's length on its own mesh (its geodesic inside the patch).
    #[getter]
    fn targets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        Array1::from_vec(self.trees.targets().to_vec()).into_pyarray(py)
    }

    /// path_lengths(link_lengths float32[L]) -> float32[P]: each pair's path length when the
    /// links have these lengths.
    fn path_lengths<'py>(
        &self,
        py: Python<'py>,
        link_lengths: PyArrayLike1<'py, f32, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let lengths = contiguous(&link_lengths);
        released(py, || self.trees.path_lengths(&lengths))
    }

    /// relative_error(paths float32[P]) -> float32[B]: each mesh's mean |path − target|
    /// relative to its mean target (the intrinsic loss), from `path_lengths`'s answer.
    fn relative_error<'py>(
        &self,
        py: Python<'py>,
        paths: PyArrayLike1<'py, f32, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let paths = contiguous(&paths);
        released(py, || self.trees.relative_error(&paths))
    }

    /// relative_error_backward(paths float32[P], grad float32[B]) -> float32[L]: the
    /// gradient of `Σ grad · relative_error(paths)` with respect to each link length.
    fn relative_error_backward<'py>(
        &self,
        py: Python<'py>,
        paths: PyArrayLike1<'py, f32, AllowTypeChange>,
        grad: PyArrayLike1<'py, f32, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (paths, grad) = (contiguous(&paths), contiguous(&grad));
        released(py, || self.trees.relative_error_backward(&paths, &grad))
    }

    /// backward(grad float32[P]) -> float32[L]: the gradient of `Σ grad · path_lengths`
    /// with respect to each link length.
    fn backward<'py>(
        &self,
        py: Python<'py>,
        grad: PyArrayLike1<'py, f32, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let grad = contiguous(&grad);
        released(py, || self.trees.backward(&grad))
    }
}

/// Runs `work` with the GIL released and hands its answer to numpy.
fn released<'py>(
    py: Python<'py>,
    work: impl Ungil + FnOnce() -> iep_geom::Result<Vec<f32>>,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let out = py.detach(work).map_err(to_py_err)?;
    Ok(Array1::from_vec(out).into_pyarray(py))
}

/// A one-dimensional array's values: borrowed where it is contiguous, else copied.
fn contiguous<'a>(array: &'a PyArrayLike1<'_, f32, AllowTypeChange>) -> Cow<'a, [f32]> {
    match array.as_slice() {
        Ok(slice) => Cow::Borrowed(slice),
        Err(_) => Cow::Owned(array.as_array().iter().copied().collect()),
    }
}
