//! Body frames and units: the rotation that brings a mesh or point set into the models'
//! canonical frame, and the power of ten that brings it into a model's units.

use iep_geom::{Axes, Axis};
use numpy::ndarray::Array2;
use numpy::{PyArray2, ToPyArray};
use pyo3::prelude::*;

use crate::convert::*;

/// frame_rotation(P, F=None, up=None, front=None) -> float64[3,3]: the rotation that turns
/// the mesh (P, F) or, with F None, the point set P into the canonical frame (z up, facing
/// −y), by the one policy `iep` and the viewer follow: `up` and `front` ("+x" … "-z") where
/// given, detected from the body's surface where not (a point set: the canonical axes where
/// not given). Row vectors: `P @ R.T` is P in the canonical frame.
#[pyfunction]
#[pyo3(signature = (p, f = None, up = None, front = None))]
pub(crate) fn frame_rotation<'py>(
    py: Python<'py>,
    p: Positions<'py>,
    f: Option<Faces<'py>>,
    up: Option<&str>,
    front: Option<&str>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let axes = axes(up, front)?;
    let frame = match f {
        Some(f) => axes.frame_of(&mesh(&p, &f)?),
        None => axes.frame_of_points(),
    }
    .map_err(to_py_err)?;
    let r = frame.rotation().transpose().to_cols_array_2d();
    Ok(Array2::from_shape_fn((3, 3), |(i, j)| r[i][j]).to_pyarray(py))
}

/// The axes `up` and `front` ("+x" … "-z") name, where given.
fn axes(up: Option<&str>, front: Option<&str>) -> PyResult<Axes> {
    let axis = |a: Option<&str>| a.map(str::parse::<Axis>).transpose().map_err(to_py_err);
    Ok(Axes {
        up: axis(up)?,
        front: axis(front)?,
    })
}

/// nearest_pose(frames, F, S, FS, up=None, front=None) -> int: the index of the frame of a
/// motion (`frames`: a list of float[n, 3], one topology, faces F) posed most like the mesh
/// (S, FS), as `iep retarget` anchors a motion: every mesh turned into the canonical frame
/// (`up`, `front` where given, detected where not; the motion's from its first frame), each
/// frame matched at S's area, both centred, compared by their mean two-way nearest distance.
#[pyfunction]
#[pyo3(signature = (frames, f, s, fs, up = None, front = None))]
pub(crate) fn nearest_pose(
    py: Python<'_>,
    frames: Vec<Positions<'_>>,
    f: Faces<'_>,
    s: Positions<'_>,
    fs: Faces<'_>,
    up: Option<&str>,
    front: Option<&str>,
) -> PyResult<usize> {
    let axes = axes(up, front)?;
    let shape = mesh(&s, &fs)?;
    let meshes = frames
        .iter()
        .map(|p| mesh(p, &f))
        .collect::<PyResult<Vec<_>>>()?;
    py.detach(|| iep_geom::nearest_pose(&meshes, &shape, axes))
        .map_err(to_py_err)
}

/// unit_factor(P, reference) -> float: the power of ten by which the points P (in the
/// canonical frame) are multiplied to be in the units of a model whose normalisation scale is
/// `reference` (its training bodies' half largest extent): 1 in its units, 0.1 for decimetres,
/// 0.01 for centimetres; the units are kept within a factor of √10 of `reference`. The rule
/// `iep` and the viewer follow.
#[pyfunction]
pub(crate) fn unit_factor(p: Positions<'_>, reference: f64) -> PyResult<f64> {
    Ok(iep_geom::unit_factor(&positions(&p, "P")?, reference))
}
