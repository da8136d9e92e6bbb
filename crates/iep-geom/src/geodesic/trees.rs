//! Shortest-path trees inside patches: every pair's path on one mesh, measured on others.
//!
//! The intrinsic loss of IEP-GAN compares, for every pair of a patch, the length of the shape
//! source's shortest path with the length of the same path on the network's output. Summing
//! each pair's path link by link (the [`super::PathIncidence`] matrix) costs the summed path
//! lengths: millions of entries for a batch of 300-vertex patches. The paths from one source
//! form a tree, so its lengths on any mesh accumulate down the tree in one pass over the patch,
//! and their gradient with respect to the link lengths accumulates back up it: time linear in
//! the patch per source.
//!
//! The trees come from the same sweeps as [`GeodesicGraph::patch_geodesics`]: each vertex
//! hangs from a neighbour whose label plus the link equals its own (an exact `f32` equality,
//! since the labels were made by that very sum). Where shortest paths are unique that
//! neighbour is the one Dijkstra records; at a tie it may be another of the same distance.

use rayon::prelude::*;

use build::{BatchTrees, PatchTrees, Slices, local_links};

use super::dijkstra::Csr;
use super::sweep;
use super::{GeodesicGraph, LocalGraph};
use crate::error::{GeomError, Result};

mod build;

/// The shortest-path tree of every vertex of every patch of some meshes, inside each patch.
///
/// Pairs `(i, j)`, `i < j` (patch-local indices, row-major over `i`, as `np.triu_indices(k,
/// 1)` orders them), are numbered patch after patch, mesh after mesh. Links are numbered in the
/// same way, patch after patch: a link of two overlapping patches appears once in each, so
/// that every patch owns its own slice of [`PathTrees::links`].
///
/// ```
/// use iep_geom::{Connectivity, GeodesicGraph, primitives};
/// let grid = primitives::grid(3, 1, 1.0); // vertices 0–3 on the bottom row
/// let graph = GeodesicGraph::new(&grid, Connectivity::Edges);
/// let trees = graph.path_trees(&[vec![0, 1, 2, 3]]).unwrap();
/// assert_eq!(trees.pair_count(), 6);
/// // On the mesh itself: the geodesics, pairs (0,1) (0,2) (0,3) (1,2) (1,3) (2,3).
/// assert_eq!(trees.targets(), &[1.0, 2.0, 3.0, 1.0, 2.0, 1.0]);
/// // On a mesh whose links are all twice as long, every path is twice as long.
/// let doubled = vec![2.0; trees.links().len()];
/// assert_eq!(trees.path_lengths(&doubled).unwrap(), [2.0, 4.0, 6.0, 2.0, 4.0, 2.0]);
/// // d(Σ path lengths) / d(link length): how many of the six paths run along each link.
/// let gradient = trees.backward(&[1.0; 6]).unwrap();
/// let uses = |a, b| {
///     let link = trees.links().iter().position(|&l| l == [a, b]).unwrap();
///     gradient[link]
/// };
/// assert_eq!((uses(0, 1), uses(1, 2), uses(2, 3)), (3.0, 4.0, 3.0));
/// ```
#[derive(Debug, Clone)]
pub struct PathTrees {
    patches: Vec<PatchTrees>,
    /// Every patch's links as vertex pairs, into the meshes' vertices concatenated.
    links: Vec<[u32; 2]>,
    /// Each path's length on its own mesh, and their sum for each mesh.
    targets: Vec<f32>,
    target_sums: Vec<f64>,
    /// Where each mesh's pairs start, and the total at the end.
    mesh_pairs: Vec<usize>,
}

/// The most vertices, and links, a patch of [`PathTrees`] may have.
pub const MAX_PATCH: usize = 1 << 16;

impl GeodesicGraph {
    /// The shortest-path trees inside each of `patches` (lists of vertices, as from
    /// [`GeodesicGraph::nearest`]); see [`PathTrees`].
    pub fn path_trees(&self, patches: &[Vec<u32>]) -> Result<PathTrees> {
        PathTrees::new(&[(self, patches)])
    }
}

impl PathTrees {
    /// The trees of the patches of several meshes (each a graph and its patches): every
    /// patch's distances in one parallel loop, then every source's tree in another. Link
    /// endpoints index the meshes' vertices concatenated: mesh `b`'s vertex `v` is `v` plus
    /// the vertex counts of the meshes before it (as flattening a `[B, N, 3]` batch numbers
    /// them).
    pub fn new(meshes: &[(&GeodesicGraph, &[Vec<u32>])]) -> Result<Self> {
        let induced = meshes
            .iter()
            .map(|&(graph, patches)| patches.iter().map(|patch| graph.induced(patch)).collect())
            .collect::<Result<Vec<_>>>()?;
        Self::from_induced(meshes.iter().map(|&(graph, _)| graph), induced)
    }

    /// The trees of the regional patches of several meshes (each a graph and its seeds):
    /// each seed's `k` nearest vertices, as [`regional_batch`](super::regional_batch) takes
    /// them.
    pub fn regional(meshes: &[(&GeodesicGraph, &[u32])], k: usize) -> Result<Self> {
        let found = super::nearest_batch(meshes, k)?;
        let induced = found
            .into_iter()
            .map(|patches| patches.into_iter().map(|(_, local)| local).collect())
            .collect();
        Self::from_induced(meshes.iter().map(|&(graph, _)| graph), induced)
    }

    fn from_induced<'g>(
        graphs: impl Iterator<Item = &'g GeodesicGraph>,
        induced: Vec<Vec<LocalGraph>>,
    ) -> Result<Self> {
        let mut locals = Vec::new();
        let mut mesh_pairs = vec![0];
        let mut links = Vec::new();
        let mut vertex_offset = 0u32;
        for (graph, patches) in graphs.zip(induced) {
            let mut pairs = *mesh_pairs.last().unwrap();
            for local in patches {
                let (patch_links, slot_links) = local_links(&local.link_ids);
                let size = local.graph.vertex_count();
                if size > MAX_PATCH || patch_links.len() > MAX_PATCH {
                    return Err(GeomError::InvalidArgument(format!(
                        "path trees take patches of at most {MAX_PATCH} vertices and links; \
                         one has {size} vertices and {} links",
                        patch_links.len()
                    )));
                }
                let first_link = links.len();
                links.extend(patch_links.iter().map(|&id| {
                    let [a, b] = graph.links()[id as usize];
                    [a + vertex_offset, b + vertex_offset]
                }));
                locals.push((local.graph, slot_links, first_link, pairs));
                pairs += size * size.saturating_sub(1) / 2;
            }
            mesh_pairs.push(pairs);
            vertex_offset += graph.vertex_count() as u32;
        }
        let graphs: Vec<&Csr> = locals.iter().map(|(graph, ..)| graph).collect();
        let mut batches: Vec<Vec<BatchTrees>> = graphs
            .iter()
            .map(|g| vec![BatchTrees::default(); sweep::batch_count(g.vertex_count())])
            .collect();
        let outputs: Vec<&mut BatchTrees> = batches.iter_mut().flatten().collect();
        sweep::each_batch(&graphs, true, outputs, |batch, out| {
            let (graph, slot_links, ..) = &locals[batch.graph];
            *out = BatchTrees::new(graph, slot_links, batch);
        });
        let mut targets = Vec::with_capacity(*mesh_pairs.last().unwrap());
        let patches = locals
            .iter()
            .zip(batches)
            .enumerate()
            .map(|(p, ((graph, _, first_link, first_pair), batches))| {
                for batch in &batches {
                    targets.extend_from_slice(&batch.targets);
                }
                let next_link = locals.get(p + 1).map_or(links.len(), |l| l.2);
                PatchTrees {
                    size: graph.vertex_count(),
                    at: Slices {
                        first_link: *first_link,
                        link_count: next_link - first_link,
                        first_pair: *first_pair,
                    },
                    batches,
                }
            })
            .collect();
        let target_sums = mesh_pairs
            .windows(2)
            .map(|w| targets[w[0]..w[1]].iter().map(|&t| f64::from(t)).sum())
            .collect();
        Ok(Self {
            patches,
            links,
            targets,
            target_sums,
            mesh_pairs,
        })
    }

    /// Number of pairs over all patches.
    pub fn pair_count(&self) -> usize {
        *self.mesh_pairs.last().unwrap()
    }

    /// Where each mesh's pairs start, with the pair count at the end (one more entry than
    /// meshes).
    pub fn mesh_pair_offsets(&self) -> &[usize] {
        &self.mesh_pairs
    }

    /// Every patch's links as vertex pairs (into the meshes' vertices concatenated), patch
    /// after patch: the order of the lengths [`PathTrees::path_lengths`] takes.
    pub fn links(&self) -> &[[u32; 2]] {
        &self.links
    }

    /// Each pair's path length on its own mesh: its geodesic inside the patch (0 for a pair
    /// with no path inside the patch).
    pub fn targets(&self) -> &[f32] {
        &self.targets
    }

    /// Each pair's path length when the links have `link_lengths` (one per
    /// [`PathTrees::links`] entry); patches in parallel.
    pub fn path_lengths(&self, link_lengths: &[f32]) -> Result<Vec<f32>> {
        self.check_len(link_lengths.len(), self.links.len(), "link lengths")?;
        let mut out = vec![0f32; self.pair_count()];
        let slices = split(&mut out, self.patches.iter().map(PatchTrees::pair_count));
        self.patches
            .par_iter()
            .zip(slices)
            .for_each(|(patch, out)| patch.lengths(patch.links_of(link_lengths), out));
        Ok(out)
    }

    /// The gradient of `Σ grad[r] · path_length[r]` with respect to each link's length (one
    /// per [`PathTrees::links`] entry): the chain rule's step back through
    /// [`PathTrees::path_lengths`], which is linear in the link lengths.
    pub fn backward(&self, grad: &[f32]) -> Result<Vec<f32>> {
        self.check_len(grad.len(), self.pair_count(), "pair gradients")?;
        let mut out = vec![0f32; self.links.len()];
        let slices = split(&mut out, self.patches.iter().map(|p| p.at.link_count));
        self.patches
            .par_iter()
            .zip(slices)
            .for_each(|(patch, out)| {
                patch.backward(&grad[patch.at.first_pair..][..patch.pair_count()], out);
            });
        Ok(out)
    }

    /// Each mesh's mean |path − target| over its pairs, relative to its mean target, from
    /// [`PathTrees::path_lengths`]'s answer: the intrinsic loss of IEP-GAN, 0 for an isometry
    /// of each mesh.
    ///
    /// ```
    /// use iep_geom::{Connectivity, GeodesicGraph, primitives};
    /// let grid = primitives::grid(3, 1, 1.0);
    /// let graph = GeodesicGraph::new(&grid, Connectivity::Edges);
    /// let trees = graph.path_trees(&[vec![0, 1, 2, 3]]).unwrap();
    /// let stretched = trees.path_lengths(&vec![1.5; trees.links().len()]).unwrap();
    /// assert_eq!(trees.relative_error(&stretched).unwrap(), [0.5]);
    /// assert_eq!(trees.relative_error(trees.targets()).unwrap(), [0.0]);
    /// ```
    pub fn relative_error(&self, paths: &[f32]) -> Result<Vec<f32>> {
        self.check_len(paths.len(), self.pair_count(), "path lengths")?;
        Ok(self
            .meshes()
            .zip(&self.target_sums)
            .map(|(pairs, &scale)| {
                let error: f64 = paths[pairs.clone()]
                    .iter()
                    .zip(&self.targets[pairs.clone()])
                    .map(|(&p, &t)| f64::from((p - t).abs()))
                    .sum();
                if scale > 0.0 {
                    (error / scale) as f32
                } else {
                    0.0
                }
            })
            .collect())
    }

    /// The gradient of `Σ_b grad[b] · relative_error[b]` with respect to each link's length,
    /// given the `paths` the error was measured on (where a path equals its target, the
    /// error's slope is taken as 0).
    pub fn relative_error_backward(&self, paths: &[f32], grad: &[f32]) -> Result<Vec<f32>> {
        self.check_len(paths.len(), self.pair_count(), "path lengths")?;
        self.check_len(grad.len(), self.mesh_pairs.len() - 1, "mesh gradients")?;
        let mut pair_grad = vec![0f32; self.pair_count()];
        for ((pairs, &g), &scale) in self.meshes().zip(grad).zip(&self.target_sums) {
            let slope = if scale > 0.0 {
                (f64::from(g) / scale) as f32
            } else {
                0.0
            };
            for ((out, &p), &t) in pair_grad[pairs.clone()]
                .iter_mut()
                .zip(&paths[pairs.clone()])
                .zip(&self.targets[pairs])
            {
                let sign = f32::from(u8::from(p > t)) - f32::from(u8::from(p < t));
                *out = sign * slope;
            }
        }
        self.backward(&pair_grad)
    }

    /// Each mesh's range of pairs.
    fn meshes(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        self.mesh_pairs.windows(2).map(|w| w[0]..w[1])
    }

    fn check_len(&self, got: usize, expected: usize, what: &str) -> Result<()> {
        if got == expected {
            Ok(())
        } else {
            Err(GeomError::InvalidArgument(format!(
                "{got} {what} given where the path trees need {expected}"
            )))
        }
    }
}

/// `data` cut into consecutive slices of `sizes`.
fn split(data: &mut [f32], sizes: impl Iterator<Item = usize>) -> Vec<&mut [f32]> {
    let mut rest = data;
    let mut slices = Vec::new();
    for size in sizes {
        let (head, tail) = rest.split_at_mut(size);
        slices.push(head);
        rest = tail;
    }
    slices
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesic::Connectivity;
    use crate::mesh::{Mesh, link_lengths};
    use crate::primitives;
    use glam::Vec3;

    /// An icosphere with every vertex pushed in or out a little: shortest paths are unique.
    fn bumpy(subdivisions: u32, seed: u32) -> Mesh {
        let sphere = primitives::icosphere(subdivisions);
        let p = sphere
            .positions()
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let h = (i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8;
                p * (1.0 + 0.2 * (h as f32 / (1 << 24) as f32 - 0.5))
            })
            .collect();
        sphere.with_positions(p).unwrap()
    }

    fn patches(graph: &GeodesicGraph, seeds: &[u32], k: usize) -> Vec<Vec<u32>> {
        seeds
            .iter()
            .map(|&s| graph.nearest(s, k).unwrap())
            .collect()
    }

    /// The same pair × link incidence the trees replace, in the trees' link order.
    fn incidence_lengths(
        graph: &GeodesicGraph,
        patches: &[Vec<u32>],
        positions: &[Vec3],
    ) -> Vec<f32> {
        let lengths = link_lengths(positions, graph.links());
        patches
            .iter()
            .flat_map(|patch| {
                let paths = graph.path_incidence(patch).unwrap();
                paths
                    .matrix
                    .outer_iterator()
                    .map(|row| row.iter().map(|(c, w)| w * lengths[c]).sum::<f32>())
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    #[test]
    fn trees_measure_the_incidence_paths_on_another_pose() {
        let shape = bumpy(3, 1);
        let other = bumpy(3, 99);
        for connectivity in [Connectivity::Edges, Connectivity::EdgesAndOpposite] {
            let graph = GeodesicGraph::new(&shape, connectivity);
            let patches = patches(&graph, &[0, 17, 300], 60);
            let trees = graph.path_trees(&patches).unwrap();
            // On the shape itself: the patch geodesics.
            let mut expected_targets = Vec::new();
            for patch in &patches {
                let d = graph.patch_geodesics(patch).unwrap();
                for i in 0..patch.len() {
                    expected_targets.extend_from_slice(&d.row(i)[i + 1..]);
                }
            }
            for (got, want) in trees.targets().iter().zip(&expected_targets) {
                assert!((got - want).abs() <= 1e-6 * want, "{got} vs {want}");
            }
            // On another pose: the incidence matrix's sums over the same paths.
            let lengths: Vec<f32> = trees
                .links()
                .iter()
                .map(|&[a, b]| {
                    other.positions()[a as usize].distance(other.positions()[b as usize])
                })
                .collect();
            let got = trees.path_lengths(&lengths).unwrap();
            let want = incidence_lengths(&graph, &patches, other.positions());
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= 1e-5 * w.max(1.0), "{g} vs {w}");
            }
        }
    }

    #[test]
    fn backward_matches_finite_differences() {
        let shape = bumpy(2, 5);
        let graph = GeodesicGraph::new(&shape, Connectivity::Edges);
        let trees = graph.path_trees(&patches(&graph, &[0, 40], 30)).unwrap();
        let lengths: Vec<f32> = (0..trees.links().len())
            .map(|i| 0.5 + (i % 7) as f32 * 0.1)
            .collect();
        let weights: Vec<f32> = (0..trees.pair_count())
            .map(|r| ((r * 37) % 11) as f32 - 5.0)
            .collect();
        let objective = |l: &[f32]| -> f64 {
            let paths = trees.path_lengths(l).unwrap();
            paths
                .iter()
                .zip(&weights)
                .map(|(&p, &w)| f64::from(p) * f64::from(w))
                .sum()
        };
        let gradient = trees.backward(&weights).unwrap();
        assert_matches_central_differences(objective, &lengths, &gradient, 1e-2, 1e-2);
    }

    /// Every 7th entry of `gradient` against `objective`'s central difference at `x` (step
    /// `h`), within `tolerance` absolute plus relative.
    fn assert_matches_central_differences(
        objective: impl Fn(&[f32]) -> f64,
        x: &[f32],
        gradient: &[f32],
        h: f32,
        tolerance: f64,
    ) {
        for i in (0..x.len()).step_by(7) {
            let (mut up, mut down) = (x.to_vec(), x.to_vec());
            up[i] += h;
            down[i] -= h;
            let numeric = (objective(&up) - objective(&down)) / (2.0 * f64::from(h));
            let analytic = f64::from(gradient[i]);
            assert!(
                (numeric - analytic).abs() < tolerance * (1.0 + numeric.abs()),
                "entry {i}: {numeric} by differences, {analytic} by the trees"
            );
        }
    }

    #[test]
    fn the_relative_error_gradient_matches_finite_differences() {
        let shape = bumpy(2, 5);
        let graph = GeodesicGraph::new(&shape, Connectivity::Edges);
        let other = graph.with_positions(bumpy(2, 8).positions()).unwrap();
        let seeds = [0, 40];
        let trees = PathTrees::regional(&[(&graph, &seeds[..]), (&other, &seeds[..])], 30).unwrap();
        let lengths: Vec<f32> = (0..trees.links().len())
            .map(|i| 0.2 + (i % 5) as f32 * 0.03)
            .collect();
        let weights = [0.7f32, -1.3];
        let objective = |l: &[f32]| -> f64 {
            let error = trees
                .relative_error(&trees.path_lengths(l).unwrap())
                .unwrap();
            error
                .iter()
                .zip(&weights)
                .map(|(&e, &w)| f64::from(e * w))
                .sum()
        };
        let paths = trees.path_lengths(&lengths).unwrap();
        let gradient = trees.relative_error_backward(&paths, &weights).unwrap();
        assert_matches_central_differences(objective, &lengths, &gradient, 1e-3, 1e-2);
        assert!(trees.relative_error_backward(&paths, &[1.0]).is_err());
    }

    #[test]
    fn several_meshes_number_vertices_one_after_another() {
        let a = bumpy(2, 1);
        let b = a.with_positions(bumpy(2, 2).positions().to_vec()).unwrap();
        let graph = GeodesicGraph::new(&a, Connectivity::Edges);
        let graph_b = graph.with_positions(b.positions()).unwrap();
        let (pa, pb) = (patches(&graph, &[3], 20), patches(&graph_b, &[3, 9], 20));
        let both = PathTrees::new(&[(&graph, &pa), (&graph_b, &pb)]).unwrap();
        let alone = graph_b.path_trees(&pb).unwrap();
        assert_eq!(both.mesh_pair_offsets(), &[0, 190, 570]);
        assert_eq!(&both.targets()[190..], alone.targets());
        let n = a.vertex_count() as u32;
        let first_of_b = both.links().len() - alone.links().len();
        for (l, m) in both.links()[first_of_b..].iter().zip(alone.links()) {
            assert_eq!(*l, [m[0] + n, m[1] + n]);
        }
        assert!(both.links()[..first_of_b].iter().all(|l| l[1] < n));
    }

    #[test]
    fn a_zero_length_link_still_gives_every_vertex_its_geodesic() {
        // Vertex 1 moved onto vertex 0: seen from the right, vertex 0 is reached only through
        // the zero-length link from vertex 1 (the scan finds no parent; the search does).
        let grid = primitives::grid(4, 4, 1.0);
        let mut p = grid.positions().to_vec();
        p[1] = p[0];
        let mesh = grid.with_positions(p).unwrap();
        let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
        let all: Vec<u32> = (0..mesh.vertex_count() as u32).collect();
        let trees = graph.path_trees(std::slice::from_ref(&all)).unwrap();
        let d = graph.patch_geodesics(&all).unwrap();
        let expected: Vec<f32> = (0..all.len())
            .flat_map(|i| d.row(i)[i + 1..].to_vec())
            .collect();
        assert_eq!(trees.targets(), &expected[..]);
    }

    #[test]
    fn a_pair_with_no_path_inside_its_patch_is_zero_on_both_sides() {
        // Two separate triangles in one "patch".
        let mesh = primitives::two_triangles();
        let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
        let trees = graph.path_trees(&[vec![0, 1, 3]]).unwrap();
        let lengths = vec![5.0; trees.links().len()];
        // Pairs (0,1), (0,3), (1,3): only the first is linked.
        assert_eq!(trees.path_lengths(&lengths).unwrap(), [5.0, 0.0, 0.0]);
        assert_eq!(trees.targets()[1..], [0.0, 0.0]);
        assert!(trees.path_lengths(&[1.0; 7]).is_err());
        assert!(trees.backward(&[1.0; 2]).is_err());
    }
}
