//! Building the path trees: each sweep batch's trees while its labels are hot (parents from
//! the converged labels, ordered parents-first by distance buckets or a breadth-first search,
//! pruned to the steps the batch's pairs use), and each patch's batches.

use crate::geodesic::dijkstra::{Csr, NO_PARENT};
use crate::geodesic::sweep;

/// One patch's trees.
#[derive(Debug, Clone)]
pub(super) struct PatchTrees {
    pub(super) size: usize,
    /// This patch's slice of the links and of the pairs.
    pub(super) at: Slices,
    /// The trees of each sweep batch of sources, as that batch made them.
    pub(super) batches: Vec<BatchTrees>,
}

/// The trees of one batch of consecutive sources, and their pairs' lengths on the patch.
#[derive(Debug, Clone, Default)]
pub(super) struct BatchTrees {
    /// `steps[offsets[i]..offsets[i + 1]]` is the batch's `i`-th source's tree, parents
    /// before children.
    pub(super) offsets: Vec<u32>,
    pub(super) steps: Vec<Step>,
    /// Each source's pairs `(source, j > source)`: their distances on the patch.
    pub(super) targets: Vec<f32>,
}

/// Where a patch's links and pairs sit among all patches'.
#[derive(Debug, Clone, Copy)]
pub(super) struct Slices {
    pub(super) first_link: usize,
    pub(super) link_count: usize,
    pub(super) first_pair: usize,
}

/// A vertex of a tree, the vertex it hangs from and the link between them (patch-local:
/// [`MAX_PATCH`] bounds both, so that a step is six bytes).
#[derive(Debug, Clone, Copy)]
pub(super) struct Step {
    pub(super) vertex: u16,
    pub(super) parent: u16,
    pub(super) link: u16,
}

impl BatchTrees {
    /// The trees of a batch of sources from their converged sweep.
    pub(super) fn new(graph: &Csr, slot_links: &[u32], batch: &sweep::Converged<'_>) -> Self {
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
    pub(super) fn pair_count(&self) -> usize {
        self.size * self.size.saturating_sub(1) / 2
    }

    pub(super) fn links_of<'a>(&self, all: &'a [f32]) -> &'a [f32] {
        &all[self.at.first_link..][..self.at.link_count]
    }

    pub(super) fn tree(&self, source: usize) -> &[Step] {
        let batch = &self.batches[source / sweep::LANES];
        let i = source % sweep::LANES;
        &batch.steps[batch.offsets[i] as usize..batch.offsets[i + 1] as usize]
    }

    /// Path lengths down each source's tree; `out` holds this patch's pairs.
    pub(super) fn lengths(&self, link_lengths: &[f32], out: &mut [f32]) {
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
    pub(super) fn backward(&self, grad: &[f32], out: &mut [f32]) {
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
pub(super) struct TreeScratch {
    /// Each vertex's parent, or [`NO_PARENT`], and the patch-local link to it.
    pub(super) parent: Vec<u32>,
    pub(super) link: Vec<u32>,
    /// `1 / bucket width`, or 0 where the patch has a zero-length link.
    pub(super) buckets_per_length: f32,
    pub(super) bucket_starts: Vec<u32>,
    /// The reached vertices, the source first, parents before children.
    pub(super) order: Vec<u32>,
    /// Whether a vertex lies on the path to a vertex after the source (in patch order).
    pub(super) needed: Vec<bool>,
}

impl TreeScratch {
    pub(super) fn new(graph: &Csr) -> Self {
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
    pub(super) fn parents(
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
    pub(super) fn order_by_distance(&mut self, source: usize, dist: &[f32]) -> bool {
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
    pub(super) fn keep_paths_beyond(&mut self, source: usize) {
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
    pub(super) fn parents_breadth_first(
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
pub(super) fn local_links(slot_ids: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut ids = slot_ids.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let slots = slot_ids
        .iter()
        .map(|id| ids.binary_search(id).unwrap() as u32)
        .collect();
    (ids, slots)
}
