//! `iep_geom`: the Python binding of iep-geom, over numpy arrays.
//!
//! Positions `V` are `float[n, 3]` and faces `F` are `int[m, 3]` (any float or integer dtype;
//! they are converted). Positions and geodesic distances come back as `float32` (iep-geom's
//! storage), vertex indices as `int64`, Laplacians as `scipy.sparse.csr_matrix` of `float64`.
//! Every function that does more than a pass over its arrays releases the GIL while the Rust
//! work runs. Bad input raises `ValueError`
//! (a file that cannot be read or written: `OSError`) with iep-geom's message, which names the
//! file, line or element.

use std::path::PathBuf;

use iep_geom::glam::{DMat3, Vec3};
use iep_geom::sprs::CsMat;
use iep_geom::{Arap, Connectivity, Constraints, GeodesicGraph, GeomError, Mesh, TransferOptions};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLike1, PyArrayLike2,
};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

type Positions<'py> = PyArrayLike2<'py, f32, AllowTypeChange>;
type Faces<'py> = PyArrayLike2<'py, i64, AllowTypeChange>;
/// `(V float32[n,3], F int64[m,3])`.
type MeshArrays<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<i64>>);
/// `(iterations int64[count], copies float32[count,n,3])`.
type GroupArrays<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray3<f32>>);

fn to_py_err(err: GeomError) -> PyErr {
    match err {
        GeomError::Io { .. } => PyOSError::new_err(err.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn positions(array: &Positions<'_>, name: &str) -> PyResult<Vec<Vec3>> {
    let view = array.as_array();
    if view.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, 3), got {:?}",
            view.shape()
        )));
    }
    Ok(view
        .rows()
        .into_iter()
        .map(|r| Vec3::new(r[0], r[1], r[2]))
        .collect())
}

fn faces(array: &Faces<'_>) -> PyResult<Vec<[u32; 3]>> {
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

fn mesh(v: &Positions<'_>, f: &Faces<'_>) -> PyResult<Mesh> {
    Mesh::new(positions(v, "V")?, faces(f)?).map_err(to_py_err)
}

/// Two meshes of one topology: `b` shares `a`'s faces.
fn mesh_pair(va: &Positions<'_>, vb: &Positions<'_>, f: &Faces<'_>) -> PyResult<(Mesh, Mesh)> {
    let a = mesh(va, f)?;
    let b = a.with_positions(positions(vb, "Vb")?).map_err(to_py_err)?;
    Ok((a, b))
}

fn connectivity(name: &str) -> PyResult<Connectivity> {
    match name {
        "edges" => Ok(Connectivity::Edges),
        "edges+opposite" => Ok(Connectivity::EdgesAndOpposite),
        other => Err(PyValueError::new_err(format!(
            "connectivity must be 'edges' or 'edges+opposite', got {other:?}"
        ))),
    }
}

fn vec3_array<'py>(py: Python<'py>, points: &[Vec3]) -> Bound<'py, PyArray2<f32>> {
    let flat: Vec<f32> = points.iter().flat_map(Vec3::to_array).collect();
    Array2::from_shape_vec((points.len(), 3), flat)
        .expect("n × 3")
        .into_pyarray(py)
}

fn index_array<'py>(py: Python<'py>, indices: &[u32]) -> Bound<'py, PyArray1<i64>> {
    Array1::from_iter(indices.iter().map(|&i| i64::from(i))).into_pyarray(py)
}

fn pairs_array<'py>(py: Python<'py>, pairs: &[[u32; 2]]) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = pairs.iter().flatten().map(|&i| i64::from(i)).collect();
    Array2::from_shape_vec((pairs.len(), 2), flat)
        .expect("e × 2")
        .into_pyarray(py)
}

fn square_array<'py>(py: Python<'py>, size: usize, data: Vec<f32>) -> Bound<'py, PyArray2<f32>> {
    Array2::from_shape_vec((size, size), data)
        .expect("square")
        .into_pyarray(py)
}

/// A `scipy.sparse.csr_matrix` sharing the CSR arrays of `matrix`.
fn csr_matrix<'py, T: numpy::Element>(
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

/// load_mesh(path) -> (V float32[n,3], F int64[m,3]): an OBJ or PLY file, vertex order kept.
#[pyfunction]
fn load_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<MeshArrays<'py>> {
    let mesh = py
        .detach(|| iep_geom::load_mesh(&path))
        .map_err(to_py_err)?;
    let flat: Vec<i64> = mesh
        .faces()
        .iter()
        .flatten()
        .map(|&i| i64::from(i))
        .collect();
    let f = Array2::from_shape_vec((mesh.face_count(), 3), flat).expect("m × 3");
    Ok((vec3_array(py, mesh.positions()), f.into_pyarray(py)))
}

/// save_mesh(path, V, F): writes OBJ or PLY (binary) by the extension, atomically.
#[pyfunction]
#[pyo3(name = "save_mesh")]
fn save_mesh_py(py: Python<'_>, path: PathBuf, v: Positions<'_>, f: Faces<'_>) -> PyResult<()> {
    let mesh = mesh(&v, &f)?;
    py.detach(|| iep_geom::save_mesh(&path, &mesh))
        .map_err(to_py_err)
}

/// validate(V, F) -> dict: degenerate faces, unreferenced vertices, non-manifold edges,
/// boundary edge count, components, and whether it is a clean closed manifold.
#[pyfunction]
fn validate<'py>(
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
fn mesh_matrix<'py>(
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
fn uniform_laplacian<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    mesh_matrix(py, &v, &f, iep_geom::uniform_laplacian)
}

/// cotan_laplacian(V, F) -> csr_matrix: w_ij = (cot α + cot β) / 2, negative semi-definite.
#[pyfunction]
fn cotan_laplacian<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    mesh_matrix(py, &v, &f, iep_geom::cotan_laplacian)
}

/// mass_matrix(V, F) -> csr_matrix: the lumped (barycentric) mass matrix, diagonal.
#[pyfunction]
fn mass_matrix<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    mesh_matrix(py, &v, &f, iep_geom::mass_matrix)
}

/// smooth(V, F, iterations, lam=0.5) -> float32[n,3]: `x ← x + lam (mean of one-ring − x)`.
#[pyfunction]
#[pyo3(signature = (v, f, iterations, lam = iep_geom::DEFAULT_LAMBDA))]
fn smooth<'py>(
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
fn smoothing_group<'py>(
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
    let flat: Vec<f32> = group
        .iter()
        .flat_map(|c| c.positions.iter().flat_map(Vec3::to_array))
        .collect();
    let copies = Array3::from_shape_vec((count, n, 3), flat).expect("count × n × 3");
    Ok((iterations.into_pyarray(py), copies.into_pyarray(py)))
}

/// distortion_ranking(V, F) -> float64[n]: r_j = Σ over the one-ring of ‖p_j − u‖².
#[pyfunction]
fn distortion_ranking<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let mesh = mesh(&v, &f)?;
    Ok(Array1::from_vec(py.detach(|| iep_geom::distortion_ranking(&mesh))).into_pyarray(py))
}

/// distortion_ranking_pair(Va, Vb, F) -> float64[n]: r_j = Σ_u (‖p_j − u‖_a − ‖p_j − u‖_b)².
#[pyfunction]
fn distortion_ranking_pair<'py>(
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

/// top_n(scores, n) -> int64[n]: the highest-scoring indices, highest first.
#[pyfunction]
fn top_n<'py>(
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
fn edges<'py>(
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

fn vertex_list(array: &PyArrayLike1<'_, i64, AllowTypeChange>, what: &str) -> PyResult<Vec<u32>> {
    array
        .as_array()
        .iter()
        .map(|&i| {
            u32::try_from(i).map_err(|_| PyValueError::new_err(format!("invalid {what} {i}")))
        })
        .collect()
}

/// GeodesicGraph(V, F, connectivity="edges"): the weighted graph of a mesh, built once and
/// queried many times ("edges+opposite" also links the two vertices opposite each edge:
/// several times closer to exact geodesics, about twice the cost).
///
/// It keeps the mesh's topology, so that rankings of other poses of the same topology (the
/// training loop's per-iteration re-ranking) need not rebuild it.
#[pyclass(name = "GeodesicGraph", frozen)]
struct PyGeodesicGraph {
    mesh: Mesh,
    graph: GeodesicGraph,
}

#[pymethods]
impl PyGeodesicGraph {
    #[new]
    #[pyo3(signature = (v, f, connectivity = "edges"))]
    fn new(py: Python<'_>, v: Positions<'_>, f: Faces<'_>, connectivity: &str) -> PyResult<Self> {
        let mode = self::connectivity(connectivity)?;
        let mesh = mesh(&v, &f)?;
        let graph = py.detach(|| GeodesicGraph::new(&mesh, mode));
        Ok(Self { mesh, graph })
    }

    /// distortion_ranking(v=None) -> float64[n]: the one-mesh score of this mesh, or of
    /// another pose `v` of its topology.
    #[pyo3(signature = (v = None))]
    fn distortion_ranking<'py>(
        &self,
        py: Python<'py>,
        v: Option<Positions<'py>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let posed = match v {
            Some(v) => Some(self.pose(&v, "v")?),
            None => None,
        };
        let mesh = posed.as_ref().unwrap_or(&self.mesh);
        Ok(Array1::from_vec(py.detach(|| iep_geom::distortion_ranking(mesh))).into_pyarray(py))
    }

    /// distortion_ranking_pair(va, vb) -> float64[n]: the two-mesh score between two poses of
    /// this mesh's topology.
    fn distortion_ranking_pair<'py>(
        &self,
        py: Python<'py>,
        va: Positions<'py>,
        vb: Positions<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (a, b) = (self.pose(&va, "va")?, self.pose(&vb, "vb")?);
        let scores = py
            .detach(|| iep_geom::distortion_ranking_pair(&a, &b))
            .map_err(to_py_err)?;
        Ok(Array1::from_vec(scores).into_pyarray(py))
    }

    /// Number of vertices.
    #[getter]
    fn vertex_count(&self) -> usize {
        self.mesh.vertex_count()
    }

    /// Number of links (columns of `path_incidence`).
    #[getter]
    fn link_count(&self) -> usize {
        self.graph.link_count()
    }

    /// dijkstra(source) -> float32[n]: geodesics from one vertex; inf where unreachable.
    fn dijkstra<'py>(&self, py: Python<'py>, source: u32) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let d = py
            .detach(|| self.graph.single_source(source))
            .map_err(to_py_err)?;
        Ok(Array1::from_vec(d).into_pyarray(py))
    }

    /// patch(seed, k=300) -> int64[k]: the k vertices nearest `seed`, nearest first.
    #[pyo3(signature = (seed, k = iep_geom::DEFAULT_PATCH_SIZE))]
    fn patch<'py>(
        &self,
        py: Python<'py>,
        seed: u32,
        k: usize,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let vertices = py
            .detach(|| self.graph.nearest(seed, k))
            .map_err(to_py_err)?;
        Ok(index_array(py, &vertices))
    }

    /// patch_geodesics(seeds, k=300) -> list[(int64[k], float32[k,k])]: each seed's patch and
    /// the all-pairs geodesics inside it, all patches in parallel.
    #[pyo3(signature = (seeds, k = iep_geom::DEFAULT_PATCH_SIZE))]
    fn patch_geodesics<'py>(
        &self,
        py: Python<'py>,
        seeds: PyArrayLike1<'py, i64, AllowTypeChange>,
        k: usize,
    ) -> PyResult<Bound<'py, PyList>> {
        let seeds = vertex_list(&seeds, "seed")?;
        let patches = py
            .detach(|| self.graph.regional(&seeds, k))
            .map_err(to_py_err)?;
        let items = patches
            .into_iter()
            .map(|p| {
                let size = p.distances.size();
                PyTuple::new(
                    py,
                    [
                        index_array(py, &p.vertices).into_any(),
                        square_array(py, size, p.distances.into_vec()).into_any(),
                    ],
                )
            })
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }

    /// all_pairs(budget_bytes=2 GiB) -> float32[n,n]; ValueError over the budget.
    #[pyo3(signature = (budget_bytes = iep_geom::DEFAULT_ALL_PAIRS_BUDGET))]
    fn all_pairs<'py>(
        &self,
        py: Python<'py>,
        budget_bytes: u64,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let d = py
            .detach(|| self.graph.all_pairs(budget_bytes))
            .map_err(to_py_err)?;
        let size = d.size();
        Ok(square_array(py, size, d.into_vec()))
    }

    /// path_incidence(patch_indices) -> csr_matrix float32[k(k−1)/2, links]: row r is the
    /// pair `np.triu_indices(k, 1)` gives at r, with a 1 on each link of its shortest path.
    fn path_incidence<'py>(
        &self,
        py: Python<'py>,
        patch_indices: PyArrayLike1<'py, i64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let patch = vertex_list(&patch_indices, "vertex")?;
        let paths = py
            .detach(|| self.graph.path_incidence(&patch))
            .map_err(to_py_err)?;
        csr_matrix(py, paths.matrix)
    }
}

impl PyGeodesicGraph {
    /// Another pose of this mesh's topology, sharing it.
    fn pose(&self, v: &Positions<'_>, name: &str) -> PyResult<Mesh> {
        self.mesh
            .with_positions(positions(v, name)?)
            .map_err(to_py_err)
    }
}

/// dijkstra(V, F, source, connectivity="edges") -> float32[n]: `GeodesicGraph(V, F).dijkstra`.
#[pyfunction]
#[pyo3(signature = (v, f, source, connectivity = "edges"))]
fn dijkstra<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    source: u32,
    connectivity: &str,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    PyGeodesicGraph::new(py, v, f, connectivity)?.dijkstra(py, source)
}

/// patch(V, F, seed, k=300) -> int64[k]: the k vertices nearest `seed`, nearest first.
#[pyfunction]
#[pyo3(signature = (v, f, seed, k = iep_geom::DEFAULT_PATCH_SIZE, connectivity = "edges"))]
fn patch<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    seed: u32,
    k: usize,
    connectivity: &str,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    PyGeodesicGraph::new(py, v, f, connectivity)?.patch(py, seed, k)
}

/// patch_geodesics(V, F, seeds, k=300) -> list[(int64[k], float32[k,k])].
#[pyfunction]
#[pyo3(signature = (v, f, seeds, k = iep_geom::DEFAULT_PATCH_SIZE, connectivity = "edges"))]
fn patch_geodesics<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    seeds: PyArrayLike1<'py, i64, AllowTypeChange>,
    k: usize,
    connectivity: &str,
) -> PyResult<Bound<'py, PyList>> {
    PyGeodesicGraph::new(py, v, f, connectivity)?.patch_geodesics(py, seeds, k)
}

/// all_pairs_geodesics(V, F) -> float32[n,n]; refuses (ValueError) over `budget_bytes`.
#[pyfunction]
#[pyo3(signature = (v, f, connectivity = "edges", budget_bytes = iep_geom::DEFAULT_ALL_PAIRS_BUDGET))]
fn all_pairs_geodesics<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    connectivity: &str,
    budget_bytes: u64,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    PyGeodesicGraph::new(py, v, f, connectivity)?.all_pairs(py, budget_bytes)
}

/// path_incidence(V, F, patch_indices) -> csr_matrix float32[k(k−1)/2, links]: row r is the
/// pair `np.triu_indices(k, 1)` gives at r, with a 1 on each link of its shortest path
/// (columns follow `edges(F, connectivity)`), so `P @ link_lengths` gives the path lengths.
#[pyfunction]
#[pyo3(signature = (v, f, patch_indices, connectivity = "edges"))]
fn path_incidence<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    patch_indices: PyArrayLike1<'py, i64, AllowTypeChange>,
    connectivity: &str,
) -> PyResult<Bound<'py, PyAny>> {
    PyGeodesicGraph::new(py, v, f, connectivity)?.path_incidence(py, patch_indices)
}

/// geodesic_distortion(Va, Vb, F, samples=256, seed=0) -> float: mean |d_a − d_b| over pairs
/// of a fixed vertex sample, relative to mean d_a.
#[pyfunction]
#[pyo3(signature = (va, vb, f, samples = iep_geom::DEFAULT_DISTORTION_SAMPLES, seed = 0))]
fn geodesic_distortion(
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
fn pmd(py: Python<'_>, a: Positions<'_>, b: Positions<'_>) -> PyResult<f64> {
    let (a, b) = (positions(&a, "A")?, positions(&b, "B")?);
    py.detach(|| iep_geom::pmd(&a, &b)).map_err(to_py_err)
}

/// disentanglement_error(A, B) -> float: after the same centring, the mean vertex L2 distance.
#[pyfunction]
fn disentanglement_error(py: Python<'_>, a: Positions<'_>, b: Positions<'_>) -> PyResult<f64> {
    let (a, b) = (positions(&a, "A")?, positions(&b, "B")?);
    py.detach(|| iep_geom::disentanglement_error(&a, &b))
        .map_err(to_py_err)
}

/// edge_length_error(A, B, F) -> float: the mean over edges of |ℓ_A − ℓ_B| / ℓ_B (B is the
/// reference, the ground truth in an evaluation).
#[pyfunction]
fn edge_length_error(
    py: Python<'_>,
    a: Positions<'_>,
    b: Positions<'_>,
    f: Faces<'_>,
) -> PyResult<f64> {
    let (a, b) = mesh_pair(&a, &b, &f)?;
    py.detach(|| iep_geom::edge_length_error(&a, &b))
        .map_err(to_py_err)
}

/// correspondence_transfer(P, S, F, iterations=1, position_weight=1e-5) -> float32[n,3]: the
/// shape source S in the pose of the pose source P, two meshes of one topology (faces F):
/// ARAP rotations from S's one-rings to P's, then one cotangent solve with S's own edges.
/// To refine a model's result (P) onto S, pass `iterations=REFINE_ITERATIONS,
/// position_weight=REFINE_POSITION_WEIGHT`.
#[pyfunction]
#[pyo3(signature = (p, s, f, iterations = 1, position_weight = 1e-5))]
fn correspondence_transfer<'py>(
    py: Python<'py>,
    p: Positions<'py>,
    s: Positions<'py>,
    f: Faces<'py>,
    iterations: usize,
    position_weight: f64,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let shape = mesh(&s, &f)?;
    let pose = shape
        .with_positions(positions(&p, "P")?)
        .map_err(to_py_err)?;
    let options = TransferOptions {
        iterations,
        position_weight,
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
struct PyArap {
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

/// The geometry of IEP-GAN pose transfer (iep-geom), over numpy arrays.
#[pymodule]
#[pyo3(name = "iep_geom")]
fn iep_geom_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("REFINE_ITERATIONS", TransferOptions::REFINE.iterations)?;
    m.add(
        "REFINE_POSITION_WEIGHT",
        TransferOptions::REFINE.position_weight,
    )?;
    m.add_class::<PyGeodesicGraph>()?;
    m.add_class::<PyArap>()?;
    m.add_function(wrap_pyfunction!(correspondence_transfer, m)?)?;
    m.add_function(wrap_pyfunction!(edge_length_error, m)?)?;
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(save_mesh_py, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(uniform_laplacian, m)?)?;
    m.add_function(wrap_pyfunction!(cotan_laplacian, m)?)?;
    m.add_function(wrap_pyfunction!(mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(smooth, m)?)?;
    m.add_function(wrap_pyfunction!(smoothing_group, m)?)?;
    m.add_function(wrap_pyfunction!(distortion_ranking, m)?)?;
    m.add_function(wrap_pyfunction!(distortion_ranking_pair, m)?)?;
    m.add_function(wrap_pyfunction!(top_n, m)?)?;
    m.add_function(wrap_pyfunction!(edges, m)?)?;
    m.add_function(wrap_pyfunction!(dijkstra, m)?)?;
    m.add_function(wrap_pyfunction!(patch, m)?)?;
    m.add_function(wrap_pyfunction!(patch_geodesics, m)?)?;
    m.add_function(wrap_pyfunction!(all_pairs_geodesics, m)?)?;
    m.add_function(wrap_pyfunction!(path_incidence, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic_distortion, m)?)?;
    m.add_function(wrap_pyfunction!(pmd, m)?)?;
    m.add_function(wrap_pyfunction!(disentanglement_error, m)?)?;
    Ok(())
}
