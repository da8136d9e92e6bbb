//! Conversions between numpy arrays and iep-geom's types, and iep-geom's errors as Python
//! exceptions.

use std::sync::Mutex;

use iep_geom::glam::Vec3;
use iep_geom::sprs::CsMat;
use iep_geom::{Connectivity, GeomError, Mesh};
use numpy::ndarray::{Array1, Array2, Array3, ArrayView2};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArray4, PyArrayLike1,
    PyArrayLike2, PyArrayLike3,
};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

pub(crate) type Positions<'py> = PyArrayLike2<'py, f32, AllowTypeChange>;
pub(crate) type Faces<'py> = PyArrayLike2<'py, i64, AllowTypeChange>;
/// `(V float32[n,3], F int64[m,3])`.
pub(crate) type MeshArrays<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<i64>>);
/// Several poses of one topology, `[B, n, 3]`.
pub(crate) type Poses<'py> = PyArrayLike3<'py, f32, AllowTypeChange>;
/// Each pose's seeds, `[B, S]`.
pub(crate) type SeedRows<'py> = PyArrayLike2<'py, i64, AllowTypeChange>;
/// `(vertices int64[B,S,k], distances float32[B,S,k,k])`.
pub(crate) type BatchPatches<'py> = (Bound<'py, PyArray3<i64>>, Bound<'py, PyArray4<f32>>);
/// `(iterations int64[count], copies float32[count,n,3])`.
pub(crate) type GroupArrays<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray3<f32>>);

pub(crate) fn to_py_err(err: GeomError) -> PyErr {
    match err {
        GeomError::Io { .. } | GeomError::NoSpace { .. } => PyOSError::new_err(err.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

pub(crate) fn positions(array: &Positions<'_>, name: &str) -> PyResult<Vec<Vec3>> {
    let view = array.as_array();
    if view.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, 3), got {:?}",
            view.shape()
        )));
    }
    Ok(points(view))
}

/// The rows of an `n × 3` array as points.
pub(crate) fn points(view: ArrayView2<'_, f32>) -> Vec<Vec3> {
    view.rows()
        .into_iter()
        .map(|r| Vec3::new(r[0], r[1], r[2]))
        .collect()
}

pub(crate) fn faces(array: &Faces<'_>) -> PyResult<Vec<[u32; 3]>> {
    let view = array.as_array();
    if view.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "F must have shape (m, 3), got {:?}",
            view.shape()
        )));
    }
    view.rows()
        .into_iter()
        .enumerate()
        .map(|(f, r)| {
            let mut face = [0u32; 3];
            for (out, &index) in face.iter_mut().zip(r.iter()) {
                *out = u32::try_from(index).map_err(|_| {
                    PyValueError::new_err(format!("face {f} has an invalid vertex index {index}"))
                })?;
            }
            Ok(face)
        })
        .collect()
}

/// The mesh of the face array seen last: its topology (edges, adjacency and the elimination
/// order that the ARAP factorisations use) is shared with the next mesh of the same faces and
/// vertex count. A script calls the binding again and again with one face array (a training
/// loop's teacher, an evaluation over pairs of one body model); each call then skips building
/// the connectivity, about a third of a 6,890-vertex transfer.
static LAST_TOPOLOGY: Mutex<Option<Mesh>> = Mutex::new(None);

pub(crate) fn mesh(v: &Positions<'_>, f: &Faces<'_>) -> PyResult<Mesh> {
    let (positions, faces) = (positions(v, "V")?, faces(f)?);
    let mut last = LAST_TOPOLOGY
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    match last.as_ref() {
        Some(seen) if seen.vertex_count() == positions.len() && seen.faces() == faces => {
            seen.with_positions(positions)
        }
        _ => Mesh::new(positions, faces).inspect(|new| *last = Some(new.clone())),
    }
    .map_err(to_py_err)
}

/// Two meshes of one topology: `b` shares `a`'s faces.
pub(crate) fn mesh_pair(
    va: &Positions<'_>,
    vb: &Positions<'_>,
    f: &Faces<'_>,
) -> PyResult<(Mesh, Mesh)> {
    let a = mesh(va, f)?;
    let b = a.with_positions(positions(vb, "Vb")?).map_err(to_py_err)?;
    Ok((a, b))
}

pub(crate) fn connectivity(name: &str) -> PyResult<Connectivity> {
    match name {
        "edges" => Ok(Connectivity::Edges),
        "edges+opposite" => Ok(Connectivity::EdgesAndOpposite),
        other => Err(PyValueError::new_err(format!(
            "connectivity must be 'edges' or 'edges+opposite', got {other:?}"
        ))),
    }
}

/// A mesh as `(V float32[n,3], F int64[m,3])`.
pub(crate) fn mesh_arrays<'py>(py: Python<'py>, mesh: &Mesh) -> MeshArrays<'py> {
    let flat: Vec<i64> = mesh
        .faces()
        .iter()
        .flatten()
        .map(|&i| i64::from(i))
        .collect();
    let f = Array2::from_shape_vec((mesh.face_count(), 3), flat).expect("m × 3");
    (vec3_array(py, mesh.positions()), f.into_pyarray(py))
}

pub(crate) fn vec3_array<'py>(py: Python<'py>, points: &[Vec3]) -> Bound<'py, PyArray2<f32>> {
    let flat: Vec<f32> = points.iter().flat_map(Vec3::to_array).collect();
    Array2::from_shape_vec((points.len(), 3), flat)
        .expect("n × 3")
        .into_pyarray(py)
}

/// Poses of `n` vertices each (every slice in `poses` of length `n`) as `float32[k, n, 3]`.
pub(crate) fn poses_array<'py, 'p>(
    py: Python<'py>,
    n: usize,
    poses: impl ExactSizeIterator<Item = &'p [Vec3]>,
) -> Bound<'py, PyArray3<f32>> {
    let k = poses.len();
    let flat: Vec<f32> = poses
        .flat_map(|p| p.iter().flat_map(Vec3::to_array))
        .collect();
    Array3::from_shape_vec((k, n, 3), flat)
        .expect("k × n × 3")
        .into_pyarray(py)
}

pub(crate) fn index_array<'py>(py: Python<'py>, indices: &[u32]) -> Bound<'py, PyArray1<i64>> {
    Array1::from_iter(indices.iter().map(|&i| i64::from(i))).into_pyarray(py)
}

pub(crate) fn pairs_array<'py>(py: Python<'py>, pairs: &[[u32; 2]]) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = pairs.iter().flatten().map(|&i| i64::from(i)).collect();
    Array2::from_shape_vec((pairs.len(), 2), flat)
        .expect("e × 2")
        .into_pyarray(py)
}

pub(crate) fn square_array<'py>(
    py: Python<'py>,
    size: usize,
    data: Vec<f32>,
) -> Bound<'py, PyArray2<f32>> {
    Array2::from_shape_vec((size, size), data)
        .expect("square")
        .into_pyarray(py)
}

/// A `scipy.sparse.csr_matrix` sharing the CSR arrays of `matrix`.
pub(crate) fn csr_matrix<'py, T: numpy::Element>(
    py: Python<'py>,
    matrix: CsMat<T>,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = matrix.shape();
    let (indptr, indices, data) = matrix.into_raw_storage();
    let as_i64 = |v: Vec<usize>| Array1::from_iter(v.into_iter().map(|i| i as i64));
    let arrays = PyTuple::new(
        py,
        [
            Array1::from_vec(data).into_pyarray(py).into_any(),
            as_i64(indices).into_pyarray(py).into_any(),
            as_i64(indptr).into_pyarray(py).into_any(),
        ],
    )?;
    py.import("scipy.sparse")?
        .getattr("csr_matrix")?
        .call1((arrays, shape))
}

pub(crate) fn vertex_list(
    array: &PyArrayLike1<'_, i64, AllowTypeChange>,
    what: &str,
) -> PyResult<Vec<u32>> {
    array
        .as_array()
        .iter()
        .map(|&i| {
            u32::try_from(i).map_err(|_| PyValueError::new_err(format!("invalid {what} {i}")))
        })
        .collect()
}
