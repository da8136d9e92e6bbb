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
//! The trees come from the same distances as [`GeodesicGraph::patch_geodesics`]: each vertex
//! hangs from the first neighbour, in breadth-first order from the source, whose label plus the
//! link equals its own (an exact `f32` equality, since the labels were made by that very sum).
//! Where shortest paths are unique that neighbour is the one Dijkstra records; at a tie it may
//! be another neighbour of the same distance.

use rayon::prelude::*;

use super::dijkstra::{Csr, NO_PARENT};
use super::sweep;
use super::{DistanceMatrix, GeodesicGraph, LocalGraph};
use crate::error::{GeomError, Result};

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
    /// Each path's length on its own mesh.
    targets: Vec<f32>,
    /// Where each mesh's pairs start, and the total at the end.
    mesh_pairs: Vec<usize>,
}

/// One patch's trees.
#[derive(Debug, Clone)]
struct PatchTrees {
    size: usize,
    /// This patch's slice of the links and of the pairs.
    at: Slices,
    /// `steps[step_offsets[s]..step_offsets[s + 1]]` is source `s`'s tree, breadth first.
    step_offsets: Vec<u32>,
    steps: Vec<Step>,
}

/// Where a patch's links and pairs sit among all patches'.
#[derive(Debug, Clone, Copy)]
struct Slices {
    first_link: usize,
    link_count: usize,
    first_pair: usize,
}

/// A vertex of a tree, the vertex it hangs from and the link between them (patch-local).
#[derive(Debug, Clone, Copy)]
struct Step {
    vertex: u32,
    parent: u32,
    link: u32,
}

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
                let first_link = links.len();
                links.extend(patch_links.iter().map(|&id| {
                    let [a, b] = graph.links()[id as usize];
                    [a + vertex_offset, b + vertex_offset]
                }));
                let size = local.graph.vertex_count();
                locals.push((local.graph, slot_links, first_link, pairs));
                pairs += size * size.saturating_sub(1) / 2;
            }
            mesh_pairs.push(pairs);
            vertex_offset += graph.vertex_count() as u32;
        }
        let graphs: Vec<&Csr> = locals.iter().map(|(graph, ..)| graph).collect();
        let distances = sweep::all_pairs_with_parents(&graphs);
        let patches: Vec<PatchTrees> = locals
            .par_iter()
            .zip(&distances)
            .enumerate()
            .map(
                |(p, ((graph, slot_links, first_link, first_pair), (d, parents)))| {
                    let next_link = locals.get(p + 1).map_or(links.len(), |l| l.2);
                    let (first_link, first_pair) = (*first_link, *first_pair);
                    let slices = Slices {
                        first_link,
                        link_count: next_link - first_link,
                        first_pair,
                    };
                    PatchTrees::new(graph, slot_links, d, parents, slices)
                },
            )
            .collect();
        // Each path's length on its own mesh: the patch graphs' own link lengths.
        let mut own_lengths = vec![0f32; links.len()];
        for (patch, (graph, slot_links, ..)) in patches.iter().zip(&locals) {
            let lengths = &mut own_lengths[patch.at.first_link..][..patch.at.link_count];
            for (&link, &w) in slot_links.iter().zip(&graph.weights) {
                lengths[link as usize] = w;
            }
        }
        let mut trees = Self {
            patches,
            links,
            targets: Vec::new(),
            mesh_pairs,
        };
        trees.targets = trees.path_lengths(&own_lengths)?;
        Ok(trees)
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

impl PatchTrees {
    /// The trees of a patch's graph from its all-pairs distances `d` and each source's
    /// parent entries (see [`sweep::all_pairs_with_parents`]).
    fn new(
        graph: &Csr,
        slot_links: &[u32],
        d: &DistanceMatrix,
        parents: &[u32],
        at: Slices,
    ) -> Self {
        let size = graph.vertex_count();
        let mut step_offsets = Vec::with_capacity(size + 1);
        let mut steps = Vec::with_capacity(size * size.saturating_sub(1));
        let mut scratch = TreeScratch::new(size);
        step_offsets.push(0);
        for (source, row) in parents.chunks(size.max(1)).take(size).enumerate() {
            if !scratch.parents(graph, source, d.row(source), row) {
                scratch.parents_breadth_first(graph, source, d.row(source));
            }
            scratch.push_steps(source, slot_links, &mut steps);
            step_offsets.push(steps.len() as u32);
        }
        Self {
            size,
            at,
            step_offsets,
            steps,
        }
    }

    fn pair_count(&self) -> usize {
        self.size * self.size.saturating_sub(1) / 2
    }

    fn links_of<'a>(&self, all: &'a [f32]) -> &'a [f32] {
        &all[self.at.first_link..][..self.at.link_count]
    }

    fn tree(&self, source: usize) -> &[Step] {
        &self.steps[self.step_offsets[source] as usize..self.step_offsets[source + 1] as usize]
    }

    /// Path lengths down each source's tree; `out` holds this patch's pairs.
    fn lengths(&self, link_lengths: &[f32], out: &mut [f32]) {
        let mut dist = vec![0f32; self.size];
        let mut rest = out;
        for source in 0..self.size {
            dist.fill(0.0);
            for step in self.tree(source) {
                dist[step.vertex as usize] =
                    dist[step.parent as usize] + link_lengths[step.link as usize];
            }
            let (row, tail) = rest.split_at_mut(self.size - source - 1);
            row.copy_from_slice(&dist[source + 1..]);
            rest = tail;
        }
    }

    /// Gradients up each source's tree into `out` (this patch's links).
    fn backward(&self, grad: &[f32], out: &mut [f32]) {
        let mut g = vec![0f32; self.size];
        let mut rest = grad;
        for source in 0..self.size {
            let (row, tail) = rest.split_at(self.size - source - 1);
            rest = tail;
            g[..=source].fill(0.0);
            g[source + 1..].copy_from_slice(row);
            for step in self.tree(source).iter().rev() {
                let below = g[step.vertex as usize];
                out[step.link as usize] += below;
                g[step.parent as usize] += below;
            }
        }
    }
}

/// One source's tree under construction: each vertex's parent entry, then an order in which
/// parents come before their children.
struct TreeScratch {
    /// A CSR entry of the link between the vertex and its parent, or [`NO_PARENT`].
    parent_slot: Vec<u32>,
    parent: Vec<u32>,
    /// Children of each vertex, counted then filled (CSR).
    child_offsets: Vec<u32>,
    children: Vec<u32>,
    order: Vec<u32>,
}

impl TreeScratch {
    fn new(size: usize) -> Self {
        Self {
            parent_slot: vec![NO_PARENT; size],
            parent: vec![NO_PARENT; size],
            child_offsets: vec![0; size + 2],
            children: vec![0; size],
            order: Vec::with_capacity(size),
        }
    }

    /// Takes each vertex's parent entry from the sweep's `row`; false where a reached vertex
    /// has none (reached only through a zero-length link from a later vertex), for
    /// [`TreeScratch::parents_breadth_first`] to settle.
    fn parents(&mut self, graph: &Csr, source: usize, dist: &[f32], row: &[u32]) -> bool {
        let mut complete = true;
        for (v, (&slot, &dv)) in row.iter().zip(dist).enumerate() {
            complete &= slot != NO_PARENT || v == source || dv.is_infinite();
            self.parent_slot[v] = slot;
            self.parent[v] = if slot == NO_PARENT {
                NO_PARENT
            } else {
                graph.targets[slot as usize]
            };
        }
        complete
    }

    /// The parents by a breadth-first search over tight links from `source`: exact with
    /// zero-length links too, but branchy and several times slower than the sweep's.
    fn parents_breadth_first(&mut self, graph: &Csr, source: usize, dist: &[f32]) {
        self.parent_slot.fill(NO_PARENT);
        self.parent.fill(NO_PARENT);
        self.order.clear();
        self.order.push(source as u32);
        let mut next = 0;
        while let Some(&u) = self.order.get(next) {
            next += 1;
            for slot in graph.range(u) {
                let v = graph.targets[slot];
                let tight = dist[u as usize] + graph.weights[slot] == dist[v as usize];
                if tight && v as usize != source && self.parent[v as usize] == NO_PARENT {
                    self.parent[v as usize] = u;
                    self.parent_slot[v as usize] = slot as u32;
                    self.order.push(v);
                }
            }
        }
    }

    /// Appends the tree's steps, parents before children, from the parents found.
    fn push_steps(&mut self, source: usize, slot_links: &[u32], steps: &mut Vec<Step>) {
        let size = self.parent.len();
        // Children grouped by parent (counting sort), then breadth first from the source.
        self.child_offsets.fill(0);
        for &p in &self.parent {
            if p != NO_PARENT {
                self.child_offsets[p as usize + 2] += 1;
            }
        }
        for v in 2..size + 2 {
            self.child_offsets[v] += self.child_offsets[v - 1];
        }
        for (v, &p) in self.parent.iter().enumerate() {
            if p != NO_PARENT {
                let at = &mut self.child_offsets[p as usize + 1];
                self.children[*at as usize] = v as u32;
                *at += 1;
            }
        }
        self.order.clear();
        self.order.push(source as u32);
        let mut next = 0;
        while let Some(&u) = self.order.get(next) {
            next += 1;
            let children = self.child_offsets[u as usize] as usize
                ..self.child_offsets[u as usize + 1] as usize;
            for &v in &self.children[children] {
                self.order.push(v);
                steps.push(Step {
                    vertex: v,
                    parent: u,
                    link: slot_links[self.parent_slot[v as usize] as usize],
                });
            }
        }
    }
}

/// A patch's links: the sorted global link ids its graph's entries use, and each entry's
/// index into them.
fn local_links(slot_ids: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut ids = slot_ids.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let slots = slot_ids
        .iter()
        .map(|id| ids.binary_search(id).unwrap() as u32)
        .collect();
    (ids, slots)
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
        let h = 1e-2;
        for link in (0..lengths.len()).step_by(13) {
            let (mut up, mut down) = (lengths.clone(), lengths.clone());
            up[link] += h;
            down[link] -= h;
            let numeric = (objective(&up) - objective(&down)) / (2.0 * f64::from(h));
            assert!(
                (numeric - f64::from(gradient[link])).abs() < 1e-2 * numeric.abs().max(1.0),
                "link {link}: {numeric} vs {}",
                gradient[link]
            );
        }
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
