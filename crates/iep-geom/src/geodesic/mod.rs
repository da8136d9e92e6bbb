//! Geodesics over a mesh's edge graph (shortest paths along links): single source, patches of
//! the `k` nearest vertices, all pairs inside patches, global all pairs, and every patch
//! pair's shortest path, as trees ([`PathTrees`], what the intrinsic loss measures on another
//! mesh) or as a sparse pair × link incidence matrix ([`PathIncidence`]).
//!
//! Single-source searches, patches and the incidence matrix run Dijkstra
//! (`geodesic/dijkstra.rs`); dense all-pairs and the path trees run label-correcting sweeps over
//! 64 sources at a time (`geodesic/sweep.rs`), several times faster for the same exact
//! distances. A graph's links are shared between poses of one topology
//! ([`GeodesicGraph::with_positions`]), and [`regional_batch`] and [`PathTrees::regional`]
//! take several poses in one parallel call.
//!
//! Distances are `f32`; unreachable vertices are at `f32::INFINITY`, never NaN.

mod dijkstra;
mod incidence;
mod sweep;
mod trees;

pub use incidence::PathIncidence;
pub use trees::PathTrees;

use std::sync::Arc;

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{GeomError, Result};
use crate::mesh::{Mesh, check_finite, link_lengths};
use crate::topology::Topology;
use dijkstra::{Csr, Dijkstra};

/// The paper's patch size k.
pub const DEFAULT_PATCH_SIZE: usize = 300;

/// Default memory budget for dense all-pairs results: 2 GiB.
pub const DEFAULT_ALL_PAIRS_BUDGET: u64 = 2 << 30;

/// Which vertex pairs the graph links.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Connectivity {
    /// Mesh edges only: reads long against exact geodesics (on the bundled body +3.8 % on
    /// random pairs, +10 % inside the top-ranked patches; docs/BENCHMARKS.md).
    #[default]
    Edges,
    /// Edges plus the two vertices opposite each interior edge (see
    /// [`Topology::opposite_pairs`]): several times closer to exact geodesics, about twice the
    /// cost.
    EdgesAndOpposite,
}

/// The vertex pairs a graph of `connectivity` links, in its link (column) order: the mesh's
/// edges, then (for [`Connectivity::EdgesAndOpposite`]) the opposite pairs.
///
/// ```
/// use iep_geom::{Connectivity, Topology, links};
/// let t = Topology::new(vec![[0, 1, 2], [2, 1, 3]], 4).unwrap();
/// assert_eq!(links(&t, Connectivity::Edges).len(), 5);
/// assert_eq!(links(&t, Connectivity::EdgesAndOpposite).last(), Some(&[0, 3]));
/// ```
pub fn links(topology: &Topology, connectivity: Connectivity) -> Vec<[u32; 2]> {
    let mut links = topology.edges().to_vec();
    if connectivity == Connectivity::EdgesAndOpposite {
        links.extend_from_slice(topology.opposite_pairs());
    }
    links
}

/// A weighted graph over a mesh's vertices (CSR), built once and queried many times.
///
/// ```
/// use iep_geom::{Connectivity, GeodesicGraph, primitives};
/// let grid = primitives::grid(4, 4, 1.0);
/// let graph = GeodesicGraph::new(&grid, Connectivity::Edges);
/// let d = graph.single_source(0).unwrap();
/// assert_eq!(d[4], 4.0); // along the bottom row
/// assert!((d[24] - 4.0 * 2f32.sqrt()).abs() < 1e-5); // along the diagonal
/// ```
#[derive(Debug, Clone)]
pub struct GeodesicGraph {
    graph: Csr,
    /// The linked vertex pairs, in link (column) order; shared between poses.
    links: Arc<[[u32; 2]]>,
    /// For each CSR entry, its link index (column of [`PathIncidence::matrix`]).
    link_ids: Arc<[u32]>,
}

/// A square matrix of distances, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMatrix {
    size: usize,
    data: Vec<f32>,
}

/// One patch of the regional geodesics: its vertices (seed first, in order of distance from
/// the seed) and the all-pairs distances inside it, indexed like `vertices`.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// Mesh vertex indices.
    pub vertices: Vec<u32>,
    /// `distances.get(i, j)` is the geodesic between `vertices[i]` and `vertices[j]`.
    pub distances: DistanceMatrix,
}

impl DistanceMatrix {
    /// Number of rows (and columns).
    pub fn size(&self) -> usize {
        self.size
    }

    /// The distance from `i` to `j`.
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.data[i * self.size + j]
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.size..(i + 1) * self.size]
    }

    /// All entries, row-major.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// The row-major entries, without copying.
    pub fn into_vec(self) -> Vec<f32> {
        self.data
    }

    /// Number of entries that are infinite (unreachable pairs).
    pub fn unreachable_count(&self) -> usize {
        self.data.iter().filter(|d| d.is_infinite()).count()
    }
}

impl GeodesicGraph {
    /// Builds the graph of `mesh` with Euclidean link lengths.
    pub fn new(mesh: &Mesh, connectivity: Connectivity) -> Self {
        let links = links(mesh.topology(), connectivity);
        let lengths = link_lengths(mesh.positions(), &links);
        let (graph, link_ids) = Csr::from_links(mesh.vertex_count(), &links, &lengths);
        Self {
            graph,
            links: links.into(),
            link_ids: link_ids.into(),
        }
    }

    /// The same graph over other positions of its vertices (another pose of the mesh's
    /// topology): the links and the adjacency are shared, only the lengths are new, so a new
    /// pose costs one pass over the links instead of a new graph.
    ///
    /// ```
    /// use iep_geom::{Connectivity, GeodesicGraph, primitives};
    /// let grid = primitives::grid(4, 4, 1.0);
    /// let graph = GeodesicGraph::new(&grid, Connectivity::Edges);
    /// let doubled: Vec<_> = grid.positions().iter().map(|&p| 2.0 * p).collect();
    /// let bigger = graph.with_positions(&doubled).unwrap();
    /// assert_eq!(bigger.single_source(0).unwrap()[4], 8.0);
    /// assert!(graph.with_positions(&doubled[1..]).is_err());
    /// ```
    pub fn with_positions(&self, positions: &[Vec3]) -> Result<Self> {
        if positions.len() != self.vertex_count() {
            return Err(GeomError::TopologyMismatch(format!(
                "{} positions given for a graph of {} vertices",
                positions.len(),
                self.vertex_count()
            )));
        }
        check_finite(positions).map_err(|problem| GeomError::InvalidMesh {
            origin: "positions".to_string(),
            problem,
        })?;
        let lengths = link_lengths(positions, &self.links);
        let weights = self
            .link_ids
            .iter()
            .map(|&id| lengths[id as usize])
            .collect();
        Ok(Self {
            graph: self.graph.with_weights(weights),
            links: Arc::clone(&self.links),
            link_ids: Arc::clone(&self.link_ids),
        })
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.graph.vertex_count()
    }

    /// Number of links (columns of [`PathIncidence::matrix`]).
    pub fn link_count(&self) -> usize {
        self.links.len()
    }

    /// The linked vertex pairs, in link order (see [`links`]).
    pub fn links(&self) -> &[[u32; 2]] {
        &self.links
    }

    /// Distances from `source` to every vertex (`INFINITY` where unreachable).
    pub fn single_source(&self, source: u32) -> Result<Vec<f32>> {
        self.check_vertex(source)?;
        let mut dist = vec![f32::INFINITY; self.vertex_count()];
        Dijkstra::default().run(&self.graph, source, &mut dist, None, |_| true);
        Ok(dist)
    }

    /// The `k` vertices nearest `seed` by graph distance, nearest first (the seed itself
    /// first). Fails when fewer than `k` vertices are reachable.
    ///
    /// ```
    /// use iep_geom::{Connectivity, GeodesicGraph, primitives};
    /// let grid = primitives::grid(4, 4, 1.0);
    /// let graph = GeodesicGraph::new(&grid, Connectivity::Edges);
    /// let patch = graph.nearest(12, 5).unwrap(); // the centre and its 4 axis neighbours
    /// assert_eq!(patch[0], 12);
    /// let mut ring = patch[1..].to_vec();
    /// ring.sort();
    /// assert_eq!(ring, vec![7, 11, 13, 17]);
    /// ```
    pub fn nearest(&self, seed: u32, k: usize) -> Result<Vec<u32>> {
        self.check_vertex(seed)?;
        if k == 0 {
            return Err(GeomError::InvalidArgument(
                "a patch needs k ≥ 1 vertices".into(),
            ));
        }
        let mut dist = vec![f32::INFINITY; self.vertex_count()];
        let mut order = Vec::with_capacity(k);
        Dijkstra::default().run(&self.graph, seed, &mut dist, None, |v| {
            order.push(v);
            order.len() < k
        });
        if order.len() < k {
            return Err(GeomError::PatchTooLarge {
                seed,
                k,
                reachable: order.len(),
            });
        }
        Ok(order)
    }

    /// All-pairs distances inside the subgraph induced by `patch` (paths may not leave it),
    /// batches of sources in parallel. Entries follow `patch`'s order.
    pub fn patch_geodesics(&self, patch: &[u32]) -> Result<DistanceMatrix> {
        let local = self.induced(patch)?;
        Ok(sweep::all_pairs(&[&local.graph]).remove(0))
    }

    /// The regional geodesics of IEP-GAN: for each seed, its `k` nearest vertices and their
    /// all-pairs distances inside the patch. Every patch's batches of sources run in one
    /// parallel loop.
    pub fn regional(&self, seeds: &[u32], k: usize) -> Result<Vec<Patch>> {
        Ok(regional_batch(&[(self, seeds)], k)?.remove(0))
    }

    /// All-pairs distances over the whole mesh, batches of sources in parallel. Refuses with
    /// [`GeomError::MemoryBudget`] when the `V × V` `f32` matrix would exceed `budget_bytes`.
    pub fn all_pairs(&self, budget_bytes: u64) -> Result<DistanceMatrix> {
        let n = self.vertex_count() as u64;
        let needed_bytes = n * n * 4;
        if needed_bytes > budget_bytes {
            return Err(GeomError::MemoryBudget {
                what: format!("all-pairs geodesics of {n} vertices"),
                needed_bytes,
                budget_bytes,
            });
        }
        Ok(sweep::all_pairs(&[&self.graph]).remove(0))
    }

    fn check_vertex(&self, v: u32) -> Result<()> {
        if (v as usize) < self.vertex_count() {
            Ok(())
        } else {
            Err(GeomError::VertexOutOfRange {
                vertex: v as usize,
                vertex_count: self.vertex_count(),
            })
        }
    }

    /// The compact subgraph induced by `patch`, renumbered `0..patch.len()`.
    fn induced(&self, patch: &[u32]) -> Result<LocalGraph> {
        const ABSENT: u32 = u32::MAX;
        let mut local_of = vec![ABSENT; self.vertex_count()];
        for (i, &v) in patch.iter().enumerate() {
            self.check_vertex(v)?;
            if local_of[v as usize] != ABSENT {
                return Err(GeomError::InvalidArgument(format!(
                    "vertex {v} appears twice in the patch"
                )));
            }
            local_of[v as usize] = i as u32;
        }
        let mut offsets = Vec::with_capacity(patch.len() + 1);
        let mut targets = Vec::new();
        let mut weights = Vec::new();
        let mut link_ids = Vec::new();
        offsets.push(0u32);
        for &v in patch {
            for slot in self.graph.range(v) {
                let local = local_of[self.graph.targets[slot] as usize];
                if local != ABSENT {
                    targets.push(local);
                    weights.push(self.graph.weights[slot]);
                    link_ids.push(self.link_ids[slot]);
                }
            }
            offsets.push(targets.len() as u32);
        }
        Ok(LocalGraph {
            graph: Csr::new(offsets, targets, weights),
            link_ids,
        })
    }
}

/// The regional geodesics of several meshes at once (each a graph, typically one pose of a
/// shared topology from [`GeodesicGraph::with_positions`], and its seeds): `[b]` of the answer
/// holds mesh `b`'s patches, as [`GeodesicGraph::regional`] gives them. Every patch of every
/// mesh runs in one parallel loop.
///
/// ```
/// use iep_geom::{Connectivity, GeodesicGraph, primitives, regional_batch};
/// let sphere = primitives::icosphere(2);
/// let graph = GeodesicGraph::new(&sphere, Connectivity::Edges);
/// let bigger: Vec<_> = sphere.positions().iter().map(|&p| 3.0 * p).collect();
/// let other = graph.with_positions(&bigger).unwrap();
/// let patches = regional_batch(&[(&graph, &[0, 5]), (&other, &[0, 5])], 20).unwrap();
/// let (small, large) = (&patches[0][1].distances, &patches[1][1].distances);
/// assert!((large.get(0, 19) - 3.0 * small.get(0, 19)).abs() < 1e-5);
/// ```
pub fn regional_batch(meshes: &[(&GeodesicGraph, &[u32])], k: usize) -> Result<Vec<Vec<Patch>>> {
    let found = nearest_batch(meshes, k)?;
    let graphs: Vec<&Csr> = found
        .iter()
        .flatten()
        .map(|(_, local)| &local.graph)
        .collect();
    let mut matrices = sweep::all_pairs(&graphs).into_iter();
    Ok(found
        .into_iter()
        .map(|mesh| {
            mesh.into_iter()
                .map(|(vertices, _)| Patch {
                    vertices,
                    distances: matrices.next().unwrap(),
                })
                .collect()
        })
        .collect())
}

/// A patch's vertices and its induced graph.
type FoundPatch = (Vec<u32>, LocalGraph);

/// Each mesh's patches (the `k` vertices nearest each seed) and their induced graphs.
fn nearest_batch(meshes: &[(&GeodesicGraph, &[u32])], k: usize) -> Result<Vec<Vec<FoundPatch>>> {
    let nearest = |&(graph, seeds): &(&GeodesicGraph, &[u32])| {
        seeds
            .iter()
            .map(|&seed| {
                let vertices = graph.nearest(seed, k)?;
                let local = graph.induced(&vertices)?;
                Ok((vertices, local))
            })
            .collect::<Result<Vec<_>>>()
    };
    // Each `nearest` settles only k vertices: one mesh's few are cheaper run here than handed
    // to threads.
    if meshes.len() > 1 {
        meshes.par_iter().map(nearest).collect()
    } else {
        meshes.iter().map(nearest).collect()
    }
}

struct LocalGraph {
    graph: Csr,
    link_ids: Vec<u32>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;
    use glam::Vec3;

    /// Floyd–Warshall in f64 over `n` vertices and weighted links `(a, b, w)`.
    fn floyd_warshall(
        n: usize,
        links: impl IntoIterator<Item = (usize, usize, f64)>,
    ) -> Vec<Vec<f64>> {
        let mut d = vec![vec![f64::INFINITY; n]; n];
        for (i, row) in d.iter_mut().enumerate() {
            row[i] = 0.0;
        }
        for (a, b, w) in links {
            d[a][b] = w;
            d[b][a] = w;
        }
        for k in 0..n {
            let via_k = d[k].clone();
            for row in d.iter_mut() {
                let to_k = row[k];
                for (dij, dkj) in row.iter_mut().zip(&via_k) {
                    *dij = dij.min(to_k + dkj);
                }
            }
        }
        d
    }

    fn weighted_links(mesh: &Mesh, links: &[[u32; 2]]) -> Vec<(usize, usize, f64)> {
        let p = mesh.positions();
        links
            .iter()
            .map(|&[a, b]| {
                (
                    a as usize,
                    b as usize,
                    f64::from(p[a as usize].distance(p[b as usize])),
                )
            })
            .collect()
    }

    fn bumpy_sphere() -> Mesh {
        let sphere = primitives::icosphere(2);
        let p = sphere
            .positions()
            .iter()
            .enumerate()
            .map(|(i, &p)| p * (1.0 + 0.15 * ((i * 7919) % 13) as f32 / 13.0))
            .collect();
        sphere.with_positions(p).unwrap()
    }

    #[test]
    fn hand_computed_square_with_a_diagonal() {
        // 0 —1— 1, 0 —1— 3, 1 —1— 2, 3 —1— 2, diagonal 0–2 of length √2.
        let mesh = Mesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
        let d = graph.single_source(1).unwrap();
        assert_eq!(d[..3], [1.0, 0.0, 1.0]);
        assert_eq!(d[3], 2.0);
        let d0 = graph.single_source(0).unwrap();
        assert!((d0[2] - 2f32.sqrt()).abs() < 1e-7);
        // With opposite links, 1–3 are joined directly (length √2).
        let opposite = GeodesicGraph::new(&mesh, Connectivity::EdgesAndOpposite);
        assert!((opposite.single_source(1).unwrap()[3] - 2f32.sqrt()).abs() < 1e-7);
    }

    #[test]
    fn all_pairs_agrees_with_floyd_warshall_in_both_modes() {
        let mesh = bumpy_sphere();
        for connectivity in [Connectivity::Edges, Connectivity::EdgesAndOpposite] {
            let all = links(mesh.topology(), connectivity);
            let expected = floyd_warshall(mesh.vertex_count(), weighted_links(&mesh, &all));
            let graph = GeodesicGraph::new(&mesh, connectivity);
            let got = graph.all_pairs(DEFAULT_ALL_PAIRS_BUDGET).unwrap();
            for (i, row) in expected.iter().enumerate() {
                for (j, &e) in row.iter().enumerate() {
                    let g = f64::from(got.get(i, j));
                    assert!(
                        (g - e).abs() <= 1e-5 * e.max(1.0),
                        "{connectivity:?} {i}->{j}: {g} vs {e}"
                    );
                }
            }
        }
    }

    #[test]
    fn patch_geodesics_agree_with_floyd_warshall_on_the_induced_subgraph() {
        let mesh = bumpy_sphere();
        let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
        let patch = graph.nearest(5, 40).unwrap();
        let got = graph.patch_geodesics(&patch).unwrap();

        // The induced subgraph: the mesh edges with both ends in the patch, renumbered.
        let index: std::collections::HashMap<u32, usize> =
            patch.iter().enumerate().map(|(i, &v)| (v, i)).collect();
        let inside = weighted_links(&mesh, mesh.topology().edges())
            .into_iter()
            .filter_map(|(a, b, w)| Some((*index.get(&(a as u32))?, *index.get(&(b as u32))?, w)));
        let n = patch.len();
        let d = floyd_warshall(n, inside);
        for (i, row) in d.iter().enumerate() {
            for (j, &expected) in row.iter().enumerate() {
                assert!((f64::from(got.get(i, j)) - expected).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn regional_gives_one_patch_per_seed_in_order_of_distance() {
        let mesh = bumpy_sphere();
        let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
        let patches = graph.regional(&[0, 10, 100], 30).unwrap();
        assert_eq!(patches.len(), 3);
        for (patch, seed) in patches.iter().zip([0, 10, 100]) {
            assert_eq!(patch.vertices[0], seed);
            assert_eq!(patch.vertices.len(), 30);
            let from_seed = patch.distances.row(0);
            assert!(from_seed.windows(2).all(|w| w[0] <= w[1]));
            assert_eq!(
                patch.distances,
                graph.patch_geodesics(&patch.vertices).unwrap()
            );
        }
    }

    /// A matrix large enough for the huge-page hint (26 MB) holds the same rows as Dijkstra.
    #[test]
    fn a_large_all_pairs_matrix_agrees_with_single_sources() {
        let graph = GeodesicGraph::new(&primitives::icosphere(4), Connectivity::Edges);
        let all = graph.all_pairs(1 << 30).unwrap();
        assert_eq!(all.size(), 2562);
        for source in [0, 1000, 2561] {
            let row = graph.single_source(source).unwrap();
            assert_eq!(all.row(source as usize), &row[..], "row {source}");
        }
    }

    #[test]
    fn disconnected_meshes_give_infinity_and_patch_too_large() {
        // Two separate triangles.
        let mesh = primitives::two_triangles();
        let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
        let d = graph.single_source(0).unwrap();
        assert!(d[3..].iter().all(|x| x.is_infinite()));
        assert!(d.iter().all(|x| !x.is_nan()));
        assert_eq!(graph.all_pairs(1 << 20).unwrap().unreachable_count(), 18);
        assert!(matches!(
            graph.nearest(0, 4),
            Err(GeomError::PatchTooLarge { reachable: 3, .. })
        ));
    }

    #[test]
    fn budget_and_range_errors() {
        let graph = GeodesicGraph::new(&primitives::icosphere(2), Connectivity::Edges);
        let err = graph.all_pairs(1000).unwrap_err();
        assert!(
            matches!(err, GeomError::MemoryBudget { needed_bytes, .. } if needed_bytes == 162 * 162 * 4)
        );
        assert!(matches!(
            graph.single_source(162),
            Err(GeomError::VertexOutOfRange { .. })
        ));
        assert!(graph.patch_geodesics(&[1, 2, 1]).is_err());
        assert!(graph.nearest(0, 0).is_err());
    }

    #[test]
    fn path_incidence_times_lengths_gives_the_patch_distances() {
        let mesh = bumpy_sphere();
        for connectivity in [Connectivity::Edges, Connectivity::EdgesAndOpposite] {
            let graph = GeodesicGraph::new(&mesh, connectivity);
            let patch = graph.nearest(3, 50).unwrap();
            let distances = graph.patch_geodesics(&patch).unwrap();
            let paths = graph.path_incidence(&patch).unwrap();
            assert_eq!(
                paths.matrix.cols(),
                links(mesh.topology(), connectivity).len()
            );
            let lengths = link_lengths(mesh.positions(), &links(mesh.topology(), connectivity));
            for (row, &[i, j]) in paths.matrix.outer_iterator().zip(&paths.pairs) {
                let sum: f32 = row.iter().map(|(c, w)| w * lengths[c]).sum();
                let expected = distances.get(i as usize, j as usize);
                assert!(
                    (sum - expected).abs() < 1e-4,
                    "{i}-{j}: {sum} vs {expected}"
                );
            }
        }
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        fn jittered_sphere(offsets: &[f32]) -> Mesh {
            let sphere = primitives::icosphere(1);
            let p = sphere
                .positions()
                .iter()
                .zip(offsets.iter().cycle())
                .map(|(&p, &o)| p * (1.0 + o))
                .collect();
            sphere.with_positions(p).unwrap()
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(32))]

            #[test]
            fn symmetric_and_triangle_inequality(
                offsets in proptest::collection::vec(-0.4f32..0.4, 42),
                opposite in any::<bool>(),
            ) {
                let mesh = jittered_sphere(&offsets);
                let connectivity = if opposite { Connectivity::EdgesAndOpposite } else { Connectivity::Edges };
                let d = GeodesicGraph::new(&mesh, connectivity).all_pairs(1 << 20).unwrap();
                let n = d.size();
                for i in 0..n {
                    prop_assert_eq!(d.get(i, i), 0.0);
                    for j in 0..n {
                        let (a, b) = (d.get(i, j), d.get(j, i));
                        prop_assert!((a - b).abs() <= 1e-5 * a.max(1.0));
                        for k in (0..n).step_by(5) {
                            prop_assert!(d.get(i, j) <= d.get(i, k) + d.get(k, j) + 1e-5);
                        }
                    }
                }
            }
        }
    }
}
