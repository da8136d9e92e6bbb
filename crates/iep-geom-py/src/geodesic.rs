//! Geodesics: the `GeodesicGraph` class and its one-call forms.

use iep_geom::{GeodesicGraph, Mesh, PathTrees, regional_batch};
use numpy::ndarray::{Array1, Array3, Array4};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use crate::convert::*;
use crate::trees::PyPathTrees;

/// GeodesicGraph(V, F, connectivity="edges"): the weighted graph of a mesh, built once and
/// queried many times ("edges+opposite" also links the two vertices opposite each edge:
/// several times closer to exact geodesics, about twice the cost).
///
/// It keeps the mesh's topology, so that rankings of other poses of the same topology (the
/// training loop's per-iteration re-ranking) need not rebuild it.
#[pyclass(name = "GeodesicGraph", frozen)]
pub(crate) struct PyGeodesicGraph {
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

    /// patch_geodesics_batch(v, seeds, k=300) -> (int64[B,S,k], float32[B,S,k,k]): the
    /// regional geodesics of B poses `v [B,n,3]` of this graph's topology around their seeds
    /// `[B,S]`, every patch of every pose in one parallel call (the graph's links are shared:
    /// a pose costs its link lengths, not a new graph).
    #[pyo3(signature = (v, seeds, k = iep_geom::DEFAULT_PATCH_SIZE))]
    fn patch_geodesics_batch<'py>(
        &self,
        py: Python<'py>,
        v: Poses<'py>,
        seeds: SeedRows<'py>,
        k: usize,
    ) -> PyResult<BatchPatches<'py>> {
        let (graphs, seeds) = self.poses(&v, &seeds)?;
        let (b, s) = (graphs.len(), seeds.first().map_or(0, Vec::len));
        let patches = py
            .detach(|| {
                let meshes: Vec<_> = graphs
                    .iter()
                    .zip(&seeds)
                    .map(|(g, s)| (g, &s[..]))
                    .collect();
                regional_batch(&meshes, k)
            })
            .map_err(to_py_err)?;
        let mut vertices = Vec::with_capacity(b * s * k);
        let mut distances = Vec::with_capacity(b * s * k * k);
        for patch in patches.into_iter().flatten() {
            vertices.extend(patch.vertices.iter().map(|&i| i64::from(i)));
            distances.extend_from_slice(patch.distances.as_slice());
        }
        Ok((
            Array3::from_shape_vec((b, s, k), vertices)
                .expect("B × S × k")
                .into_pyarray(py),
            Array4::from_shape_vec((b, s, k, k), distances)
                .expect("B × S × k × k")
                .into_pyarray(py),
        ))
    }

    /// path_trees(v, seeds, k=300) -> PathTrees: the shortest-path trees inside the patches
    /// of B poses `v [B,n,3]` around their seeds `[B,S]` (what the intrinsic loss measures on
    /// another mesh), all patches in parallel.
    #[pyo3(signature = (v, seeds, k = iep_geom::DEFAULT_PATCH_SIZE))]
    fn path_trees(
        &self,
        py: Python<'_>,
        v: Poses<'_>,
        seeds: SeedRows<'_>,
        k: usize,
    ) -> PyResult<PyPathTrees> {
        let (graphs, seeds) = self.poses(&v, &seeds)?;
        let trees = py
            .detach(|| {
                let meshes: Vec<_> = graphs
                    .iter()
                    .zip(&seeds)
                    .map(|(g, s)| (g, &s[..]))
                    .collect();
                PathTrees::regional(&meshes, k)
            })
            .map_err(to_py_err)?;
        Ok(PyPathTrees { trees })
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
    /// The graph of each pose of `v` (`[B, n, 3]`), sharing this one's links, and each pose's
    /// seeds (`[B, S]`).
    fn poses(
        &self,
        v: &Poses<'_>,
        seeds: &SeedRows<'_>,
    ) -> PyResult<(Vec<GeodesicGraph>, Vec<Vec<u32>>)> {
        let (v, seeds) = (v.as_array(), seeds.as_array());
        let n = self.mesh.vertex_count();
        if v.shape()[1..] != [n, 3] {
            return Err(PyValueError::new_err(format!(
                "v must have shape (B, {n}, 3) for this graph, got {:?}",
                v.shape()
            )));
        }
        if seeds.nrows() != v.shape()[0] {
            return Err(PyValueError::new_err(format!(
                "seeds must have one row a mesh: shape ({}, S), got {:?}",
                v.shape()[0],
                seeds.shape()
            )));
        }
        let graphs = v
            .outer_iter()
            .map(|pose| self.graph.with_positions(&points(pose)).map_err(to_py_err))
            .collect::<PyResult<_>>()?;
        let seeds = seeds
            .rows()
            .into_iter()
            .map(|row| {
                row.iter()
                    .map(|&s| {
                        u32::try_from(s)
                            .map_err(|_| PyValueError::new_err(format!("invalid seed {s}")))
                    })
                    .collect()
            })
            .collect::<PyResult<_>>()?;
        Ok((graphs, seeds))
    }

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
pub(crate) fn dijkstra<'py>(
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
pub(crate) fn patch<'py>(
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
pub(crate) fn patch_geodesics<'py>(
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
pub(crate) fn all_pairs_geodesics<'py>(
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
pub(crate) fn path_incidence<'py>(
    py: Python<'py>,
    v: Positions<'py>,
    f: Faces<'py>,
    patch_indices: PyArrayLike1<'py, i64, AllowTypeChange>,
    connectivity: &str,
) -> PyResult<Bound<'py, PyAny>> {
    PyGeodesicGraph::new(py, v, f, connectivity)?.path_incidence(py, patch_indices)
}
