//! The free functions: mesh files, validation, Laplacians, smoothing, the distortion ranking,
//! edges and the metrics.

use std::path::PathBuf;

use iep_geom::sprs::CsMat;
use iep_geom::{GeomError, Mesh};
use numpy::ndarray::Array1;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::*;

/// load_mesh(path) -> (V float32[n,3], F int64[m,3]): an OBJ or PLY file, vertex order kept,
/// or a glTF file (.glb, .gltf) at rest (see GltfScene).
#[pyfunction]
pub(crate) fn load_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<MeshArrays<'py>> {
    let mesh = py
        .detach(|| iep_geom::load_mesh(&path))
        .map_err(to_py_err)?;
    Ok(mesh_arrays(py, &mesh))
}

/// load_points(path) -> V float32[n,3]: the vertices of an OBJ or PLY file, faces or none
/// (a point set).
#[pyfunction]
pub(crate) fn load_points<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let points = py
        .detach(|| iep_geom::load_points(&path))
        .map_err(to_py_err)?;
    Ok(vec3_array(py, &points))
}

/// save_mesh(path, V, F): writes OBJ or PLY (binary) by the extension, atomically.
#[pyfunction]
#[pyo3(name = "save_mesh")]
pub(crate) fn save_mesh_py(
    py: Python<'_>,
    path: PathBuf,
    v: Positions<'_>,
    f: Faces<'_>,
) -> PyResult<()> {
    let mesh = mesh(&v, &f)?;
    py.detach(|| iep_geom::save_mesh(&path, &mesh))
        .map_err(to_py_err)
}

/// validate(V, F) -> dict: degenerate faces, unreferenced vertices, non-manifold edges,
/// boundary edge count, components, and whether it is a clean closed manifold.
#[pyfunction]
pub(crate) fn validate<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyDict>> {
    let mesh = mesh(&v, &f)?;
    let report = py.detach(|| mesh.validate());
    let dict = PyDict::new(py);
    let degenerate: Vec<i64> = report.degenerate_faces.iter().map(|&f| f as i64).collect();
    dict.set_item(
        "degenerate_faces",
        Array1::from_vec(degenerate).into_pyarray(py),
    )?;
    dict.set_item(
        "unreferenced_vertices",
        index_array(py, &report.unreferenced_vertices),
    )?;
    dict.set_item(
        "non_manifold_edges",
        pairs_array(py, &report.non_manifold_edges),
    )?;
    dict.set_item("boundary_edges", report.boundary_edges)?;
    dict.set_item("components", report.components)?;
    dict.set_item("closed_manifold", report.is_clean_closed_manifold())?;
    Ok(dict)
}

/// `build` of the mesh `(v, f)`, as a `csr_matrix`.
pub(crate) fn mesh_matrix<'py>(
    py: Python<'py>,
    v: &Positions<'py>,
    f: &Faces<'py>,
    build: fn(&Mesh) -> CsMat<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let mesh = mesh(v, f)?;
    csr_matrix(py, py.detach(|| build(&mesh)))
}

/// uniform_laplacian(V, F) -> csr_matrix: w_ij = 1 on edges, -degree on the diagonal
/// (negative semi-definite, libigl's sign).
#[pyfunction]
pub(crate) fn uniform_laplacian<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    mesh_matrix(py, &v, &f, iep_geom::uniform_laplacian)
}

/// cotan_laplacian(V, F) -> csr_matrix: w_ij = (cot α + cot β) / 2, negative semi-definite.
#[pyfunction]
pub(crate) fn cotan_laplacian<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    mesh_matrix(py, &v, &f, iep_geom::cotan_laplacian)
}

/// mass_matrix(V, F) -> csr_matrix: the lumped (barycentric) mass matrix, diagonal.
#[pyfunction]
pub(crate) fn mass_matrix<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    mesh_matrix(py, &v, &f, iep_geom::mass_matrix)
}

/// smooth(V, F, iterations, lam=0.5) -> float32[n,3]: `x ← x + lam (mean of one-ring − x)`.
#[pyfunction]
#[pyo3(signature = (v, f, iterations, lam = iep_geom::DEFAULT_LAMBDA))]
pub(crate) fn smooth<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    iterations: u32,
    lam: f64,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let mesh = mesh(&v, &f)?;
    let smoothed = py.detach(|| iep_geom::smooth(&mesh, iterations, lam));
    Ok(vec3_array(py, &smoothed))
}

/// smoothing_group(V, F, count, seed) -> (iterations int64[count], float32[count,n,3]): the
/// Laplacian smoothing group L_group, iteration counts drawn from 1..=100 by `seed`.
#[pyfunction]
pub(crate) fn smoothing_group<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    count: usize,
    seed: u64,
) -> PyResult<GroupArrays<'py>> {
    let mesh = mesh(&v, &f)?;
    let group = py.detach(|| iep_geom::laplacian_group(&mesh, count, seed));
    let n = mesh.vertex_count();
    let iterations = Array1::from_iter(group.iter().map(|c| i64::from(c.iterations)));
    let copies = poses_array(py, n, group.iter().map(|c| &c.positions[..]));
    Ok((iterations.into_pyarray(py), copies))
}

/// distortion_ranking(V, F) -> float64[n]: r_j = Σ over the one-ring of ‖p_j − u‖².
#[pyfunction]
pub(crate) fn distortion_ranking<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let mesh = mesh(&v, &f)?;
    Ok(Array1::from_vec(py.detach(|| iep_geom::distortion_ranking(&mesh))).into_pyarray(py))
}

/// distortion_ranking_pair(Va, Vb, F) -> float64[n]: r_j = Σ_u (‖p_j − u‖_a − ‖p_j − u‖_b)².
#[pyfunction]
pub(crate) fn distortion_ranking_pair<'py>(
    py: Python<'py>,
    va: Positions<'py>,
    vb: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (a, b) = mesh_pair(&va, &vb, &f)?;
    let scores = py
        .detach(|| iep_geom::distortion_ranking_pair(&a, &b))
        .map_err(to_py_err)?;
    Ok(Array1::from_vec(scores).into_pyarray(py))
}

/// keep_freed_memory() -> None: tells glibc's allocator to keep freed memory in the process
/// (for the whole process, torch's buffers too, and for good), so that repeated calls reuse
/// their buffers instead of faulting fresh pages in: about 230 page faults a regional call with
/// glibc's defaults, half of its time on this project's VM. The `iep` binary and the viewer
/// make the same setting at start.
#[pyfunction]
pub(crate) fn keep_freed_memory() {
    iep_geom::keep_freed_memory();
}

/// top_n(scores, n) -> int64[n]: the highest-scoring indices, highest first.
#[pyfunction]
pub(crate) fn top_n<'py>(
    py: Python<'py>,
    scores: PyArrayLike1<'py, f64, AllowTypeChange>,
    n: usize,
) -> Bound<'py, PyArray1<i64>> {
    let scores = scores.as_array().to_vec();
    index_array(py, &py.detach(|| iep_geom::top_n(&scores, n)))
}

/// edges(F, connectivity="edges") -> int64[e,2]: the unique links, the column order of
/// `path_incidence` (mesh edges sorted; then opposite-vertex pairs for "edges+opposite").
#[pyfunction]
#[pyo3(signature = (f, connectivity = "edges"))]
pub(crate) fn edges<'py>(
    py: Python<'py>,
    f: Faces<'py>,
    connectivity: &str,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let mode = self::connectivity(connectivity)?;
    let faces = faces(&f)?;
    let vertex_count = faces.iter().flatten().max().map_or(0, |&m| m as usize + 1);
    let topology = iep_geom::Topology::new(faces, vertex_count).map_err(|problem| {
        to_py_err(GeomError::InvalidMesh {
            origin: "F".into(),
            problem,
        })
    })?;
    Ok(pairs_array(py, &iep_geom::links(&topology, mode)))
}

/// geodesic_distortion(Va, Vb, F, samples=256, seed=0) -> float: mean |d_a − d_b| over pairs
/// of a fixed vertex sample, relative to mean d_a.
#[pyfunction]
#[pyo3(signature = (va, vb, f, samples = iep_geom::DEFAULT_DISTORTION_SAMPLES, seed = 0))]
pub(crate) fn geodesic_distortion(
    py: Python<'_>,
    va: Positions<'_>,
    vb: Positions<'_>,
    f: Faces<'_>,
    samples: usize,
    seed: u64,
) -> PyResult<f64> {
    let (a, b) = mesh_pair(&va, &vb, &f)?;
    py.detach(|| iep_geom::geodesic_distortion(&a, &b, samples, seed))
        .map_err(to_py_err)
}

/// pmd(A, B) -> float: both centred on their bounding-box centres, the mean squared vertex
/// distance.
#[pyfunction]
pub(crate) fn pmd(py: Python<'_>, a: Positions<'_>, b: Positions<'_>) -> PyResult<f64> {
    let (a, b) = (positions(&a, "A")?, positions(&b, "B")?);
    py.detach(|| iep_geom::pmd(&a, &b)).map_err(to_py_err)
}

/// disentanglement_error(A, B) -> float: after the same centring, the mean vertex L2 distance.
#[pyfunction]
pub(crate) fn disentanglement_error(
    py: Python<'_>,
    a: Positions<'_>,
    b: Positions<'_>,
) -> PyResult<f64> {
    let (a, b) = (positions(&a, "A")?, positions(&b, "B")?);
    py.detach(|| iep_geom::disentanglement_error(&a, &b))
        .map_err(to_py_err)
}

/// surface_area(V, F) -> float: the sum of the faces' areas.
#[pyfunction]
pub(crate) fn surface_area(v: Positions<'_>, f: Faces<'_>) -> PyResult<f64> {
    Ok(mesh(&v, &f)?.area())
}

/// area_scale(P, FP, area) -> float: the factor that brings the pose source (P, FP), or the
/// point set P where FP is None, to `area` about any centre (√(area / its area); 1 for a point
/// set): the one rule by which the registration and the model's pose-code fit match a pose
/// source at the shape source's size.
#[pyfunction]
#[pyo3(signature = (p, fp, area))]
pub(crate) fn area_scale(p: Positions<'_>, fp: Option<Faces<'_>>, area: f64) -> PyResult<f64> {
    Ok(match fp {
        Some(fp) => iep_geom::surface::area_scale(mesh(&p, &fp)?.area(), area),
        None => {
            positions(&p, "P")?; // checked, though a point set has no area to match
            1.0
        }
    })
}

/// edge_length_error(A, B, F) -> float: the mean over edges of |ℓ_A − ℓ_B| / ℓ_B (B is the
/// reference, the ground truth in an evaluation).
#[pyfunction]
pub(crate) fn edge_length_error(
    py: Python<'_>,
    a: Positions<'_>,
    b: Positions<'_>,
    f: Faces<'_>,
) -> PyResult<f64> {
    let (a, b) = mesh_pair(&a, &b, &f)?;
    py.detach(|| iep_geom::edge_length_error(&a, &b))
        .map_err(to_py_err)
}
