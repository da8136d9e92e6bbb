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

use super::dijkstra::{Csr, NO_PARENT};
use super::sweep;
use super::{GeodesicGraph, LocalGraph};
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
    /// Each path's length on its own mesh, and their sum for each mesh.
    targets: Vec<f32>,
    target_sums: Vec<f64>,
    /// Where each mesh's pairs start, and the total at the end.
    mesh_pairs: Vec<usize>,
}

/// One patch's trees.
#[derive(Debug, Clone)]
struct PatchTrees {
    size: usize,
    /// This patch's slice of the links and of the pairs.
    at: Slices,
    /// The trees of each sweep batch of sources, as that batch made them.
    batches: Vec<BatchTrees>,
}

/// The trees of one batch of consecutive sources, and their pairs' lengths on the patch.
#[derive(Debug, Clone, Default)]
struct BatchTrees {
    /// `steps[offsets[i]..offsets[i + 1]]` is the batch's `i`-th source's tree, parents
    /// before children.
    offsets: Vec<u32>,
    steps: Vec<Step>,
    /// Each source's pairs `(source, j > source)`: their distances on the patch.
    targets: Vec<f32>,
}

/// Where a patch's links and pairs sit among all patches'.
#[derive(Debug, Clone, Copy)]
struct Slices {
    first_link: usize,
    link_count: usize,
    first_pair: usize,
}

/// A vertex of a tree, the vertex it hangs from and the link between them (patch-local:
/// [`MAX_PATCH`] bounds both, so that a step is six bytes).
#[derive(Debug, Clone, Copy)]
struct Step {
    vertex: u16,
    parent: u16,
    link: u16,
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

impl BatchTrees {
    /// The trees of a batch of sources from their converged sweep.
    fn new(graph: &Csr, slot_links: &[u32], batch: &sweep::Converged<'_>) -> Self {
        let size = graph.vertex_count();
        let mut out = Self {
            offsets: vec![0],
            steps: Vec::with_capacity(batch.count() * size.saturating_sub(1)),
            targets: Vec::new(),
        };
        let mut scratch = TreeScratch::new(graph);
        let mut dist = vec![0f32; size];
        let mut row = vec![NO_PARENT; size];
        for lane in 0..batch.count() {
            let source = batch.first + lane;
            batch.distances_into(lane, &mut dist);
            batch.parents_into(lane, &mut row);
            let ordered = scratch.parents(graph, slot_links, source, &dist, &row)
                && scratch.order_by_distance(source, &dist);
            if !ordered {
                scratch.parents_breadth_first(graph, slot_links, source, &dist);
            }
            scratch.keep_paths_beyond(source);
            out.steps.extend(
                scratch.order[1..]
                    .iter()
                    .filter(|&&v| scratch.needed[v as usize])
                    .map(|&v| Step {
                        vertex: v as u16,
                        parent: scratch.parent[v as usize] as u16,
                        link: scratch.link[v as usize] as u16,
                    }),
            );
            out.offsets.push(out.steps.len() as u32);
            // Each path's length on its own mesh is its distance: every label is its
            // parent's plus the link, the very sum the trees repeat; a pair with no path
            // inside the patch measures 0, as on any other mesh.
            out.targets.extend(
                dist[source + 1..]
                    .iter()
                    .map(|&d| if d.is_finite() { d } else { 0.0 }),
            );
        }
        out
    }
}

impl PatchTrees {
    fn pair_count(&self) -> usize {
        self.size * self.size.saturating_sub(1) / 2
    }

    fn links_of<'a>(&self, all: &'a [f32]) -> &'a [f32] {
        &all[self.at.first_link..][..self.at.link_count]
    }

    fn tree(&self, source: usize) -> &[Step] {
        let batch = &self.batches[source / sweep::LANES];
        let i = source % sweep::LANES;
        &batch.steps[batch.offsets[i] as usize..batch.offsets[i + 1] as usize]
    }

    /// Path lengths down each source's tree; `out` holds this patch's pairs.
    fn lengths(&self, link_lengths: &[f32], out: &mut [f32]) {
        let mut dist = vec![0f32; self.size];
        let mut rest = out;
        for source in 0..self.size {
            dist.fill(0.0);
            for step in self.tree(source) {
                dist[usize::from(step.vertex)] =
                    dist[usize::from(step.parent)] + link_lengths[usize::from(step.link)];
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
                let below = g[usize::from(step.vertex)];
                out[usize::from(step.link)] += below;
                g[usize::from(step.parent)] += below;
            }
        }
    }
}

/// One source's tree under construction: each vertex's parent and link, then an order in
/// which parents come before their children.
///
/// The order comes from a counting sort of the distances into buckets half as wide as the
/// patch's shortest link: a child is at least one link further than its parent, so at least
/// two buckets on, and within a bucket no vertex hangs from another. Where that fails (a
/// zero-length link, or far more buckets than vertices) a breadth-first search over tight
/// links gives parents and order at once.
struct TreeScratch {
    /// Each vertex's parent, or [`NO_PARENT`], and the patch-local link to it.
    parent: Vec<u32>,
    link: Vec<u32>,
    /// `1 / bucket width`, or 0 where the patch has a zero-length link.
    buckets_per_length: f32,
    bucket_starts: Vec<u32>,
    /// The reached vertices, the source first, parents before children.
    order: Vec<u32>,
    /// Whether a vertex lies on the path to a vertex after the source (in patch order).
    needed: Vec<bool>,
}

impl TreeScratch {
    fn new(graph: &Csr) -> Self {
        let size = graph.vertex_count();
        let shortest = graph.weights.iter().copied().fold(f32::INFINITY, f32::min);
        Self {
            parent: vec![NO_PARENT; size],
            link: vec![0; size],
            buckets_per_length: if shortest > 0.0 { 2.0 / shortest } else { 0.0 },
            bucket_starts: Vec::new(),
            order: Vec::with_capacity(size),
            needed: vec![false; size],
        }
    }

    /// Takes each vertex's parent from the sweep's `row` of parent entries; false where a
    /// reached vertex has none (reached only through a zero-length link from a later
    /// vertex), for [`TreeScratch::parents_breadth_first`] to settle.
    fn parents(
        &mut self,
        graph: &Csr,
        slot_links: &[u32],
        source: usize,
        dist: &[f32],
        row: &[u32],
    ) -> bool {
        let mut complete = true;
        for (v, (&slot, &dv)) in row.iter().zip(dist).enumerate() {
            if slot == NO_PARENT {
                complete &= v == source || dv.is_infinite();
                self.parent[v] = NO_PARENT;
            } else {
                self.parent[v] = graph.targets[slot as usize];
                self.link[v] = slot_links[slot as usize];
            }
        }
        complete
    }

    /// Orders the reached vertices by distance bucket (see [`TreeScratch`]); false where the
    /// buckets cannot be used.
    fn order_by_distance(&mut self, source: usize, dist: &[f32]) -> bool {
        let far = dist
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f32::max);
        let buckets = (far * self.buckets_per_length) as usize + 1;
        if self.buckets_per_length == 0.0 || buckets > 8 * dist.len() + 64 {
            return false;
        }
        let bucket = |d: f32| (d * self.buckets_per_length) as usize;
        self.bucket_starts.clear();
        self.bucket_starts.resize(buckets + 1, 0);
        for &d in dist.iter().filter(|d| d.is_finite()) {
            self.bucket_starts[bucket(d) + 1] += 1;
        }
        let mut total = 0;
        for start in &mut self.bucket_starts {
            total += *start;
            *start = total;
        }
        self.order.clear();
        self.order.resize(total as usize, 0);
        for (v, &d) in dist.iter().enumerate().filter(|(_, d)| d.is_finite()) {
            let at = &mut self.bucket_starts[bucket(d)];
            self.order[*at as usize] = v as u32;
            *at += 1;
        }
        debug_assert_eq!(self.order[0] as usize, source);
        true
    }

    /// Marks the vertices the pairs `(source, j > source)` need: each `j` and the vertices on
    /// its path. Only their steps are kept, which halves the trees on average.
    fn keep_paths_beyond(&mut self, source: usize) {
        for (v, needed) in self.needed.iter_mut().enumerate() {
            *needed = v > source;
        }
        for &v in self.order[1..].iter().rev() {
            let parent = self.parent[v as usize] as usize;
            self.needed[parent] |= self.needed[v as usize];
        }
    }

    /// Parents and order by a breadth-first search over tight links from `source`: exact
    /// with zero-length links too, but branchy and several times slower.
    fn parents_breadth_first(
        &mut self,
        graph: &Csr,
        slot_links: &[u32],
        source: usize,
        dist: &[f32],
    ) {
        self.parent.fill(NO_PARENT);
        self.order.clear();
        self.order.push(source as u32);
        let mut next = 0;
        while let Some(&u) = self.order.get(next) {
            next += 1;
            for slot in graph.range(u) {
                let v = graph.targets[slot] as usize;
                let tight = dist[u as usize] + graph.weights[slot] == dist[v];
                if tight && v != source && self.parent[v] == NO_PARENT {
                    self.parent[v] = u;
                    self.link[v] = slot_links[slot];
                    self.order.push(v as u32);
                }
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
