//! Dense all-pairs distances by label-correcting sweeps, [`LANES`] sources at a time.
//!
//! Each vertex holds one label per source of the batch. Passes in onion order (by distance
//! from vertex 0, which for a patch is its seed) and back again set every label to the
//! minimum over the vertex's neighbours of their label plus the link (Gauss–Seidel on
//! Bellman's equations); when a full pass lowers nothing, every label is the exact
//! shortest-path distance. Only vertices with a neighbour whose label fell are looked at.
//!
//! This has no queue and no data-dependent branch in the inner loop, which runs over the
//! [`LANES`] sources at once and vectorises. On the bundled body it computes a 300-vertex
//! patch about 7× faster than one Dijkstra per source, and global all-pairs about 5× faster
//! (docs/BENCHMARKS.md). Shortest paths on a mesh are nearly straight, so a batch converges in
//! 5–8 double passes. The relaxing pass and the parent pass are compiled for AVX-512 and AVX2
//! beside the baseline and picked at run time (the `multiversion` crate). With AVX-512, 64
//! lanes measured fastest, in one run of the three builds taking turns: the regional step 1.5
//! ms against 1.9 at 32 and 2.2 at 16, all pairs 152 ms against 164, and 128 no faster (with
//! SSE2 alone, 32 had beaten 16 and 64). A pass over the converged labels finds each vertex's
//! parent for the path trees.

use multiversion::multiversion;
use rayon::prelude::*;

use super::DistanceMatrix;
use super::dijkstra::{Csr, Dijkstra, NO_PARENT};

/// Sources per batch.
pub(super) const LANES: usize = 64;

/// The converged sweep of one batch: the distances (and, if asked for, the parents) of up to
/// [`LANES`] consecutive sources of one graph.
pub(super) struct Converged<'a> {
    sweep: &'a SweepGraph,
    /// Which graph, and its first source.
    pub(super) graph: usize,
    pub(super) first: usize,
    labels: Vec<[f32; LANES]>,
    parents: Vec<[u32; LANES]>,
}

impl Converged<'_> {
    /// Number of sources in the batch.
    pub(super) fn count(&self) -> usize {
        LANES.min(self.sweep.position.len() - self.first)
    }

    /// Source `first + lane`'s distance to every vertex (`INFINITY` where unreachable).
    pub(super) fn distances_into(&self, lane: usize, out: &mut [f32]) {
        for (out, &p) in out.iter_mut().zip(&self.sweep.position) {
            *out = self.labels[p as usize][lane];
        }
    }

    /// Source `first + lane`'s parent entries: for every vertex the CSR entry (of the
    /// original graph) of its link to its parent in a shortest-path tree; [`NO_PARENT`] for
    /// the source, an unreached vertex, or one reached only through a zero-length link from a
    /// later vertex. The parent is a neighbour whose label plus the link equals the vertex's
    /// own. Only for [`each_batch`] with parents.
    pub(super) fn parents_into(&self, lane: usize, out: &mut [u32]) {
        for (out, &p) in out.iter_mut().zip(&self.sweep.position) {
            *out = self.parents[p as usize][lane];
        }
        out[self.first + lane] = NO_PARENT;
    }
}

/// Number of batches of a graph of `n` vertices.
pub(super) fn batch_count(n: usize) -> usize {
    n.div_ceil(LANES)
}

/// Sweeps every batch of every graph in one flat parallel loop (one wake-up of the thread
/// pool, however many graphs) and hands each converged batch to `each` with its own output,
/// `outputs` holding one per batch, graph after graph ([`batch_count`] each).
pub(super) fn each_batch<T: Send>(
    graphs: &[&Csr],
    with_parents: bool,
    outputs: Vec<T>,
    each: impl Fn(&Converged<'_>, T) + Sync,
) {
    let sweeps: Vec<SweepGraph> = graphs.iter().map(|g| SweepGraph::new(g)).collect();
    let jobs: Vec<(usize, usize)> = sweeps
        .iter()
        .enumerate()
        .flat_map(|(g, s)| (0..batch_count(s.position.len())).map(move |b| (g, b * LANES)))
        .collect();
    assert_eq!(jobs.len(), outputs.len(), "one output a batch");
    jobs.into_par_iter()
        .zip(outputs)
        .for_each(|((graph, first), output)| {
            let sweep = &sweeps[graph];
            let n = sweep.position.len();
            let sources: Vec<u32> = (first as u32..(first + LANES).min(n) as u32).collect();
            let labels = sweep.distances(&sources);
            let parents = if with_parents {
                parents(sweep, &labels)
            } else {
                Vec::new()
            };
            let batch = Converged {
                sweep,
                graph,
                first,
                labels,
                parents,
            };
            each(&batch, output);
        });
}

/// All-pairs distances of each graph (`INFINITY` where unreachable), row-major.
pub(super) fn all_pairs(graphs: &[&Csr]) -> Vec<DistanceMatrix> {
    let mut matrices: Vec<DistanceMatrix> = graphs
        .iter()
        .map(|g| {
            let n = g.vertex_count();
            // Zeroed, not filled: the zero pages come from the allocator untouched, and the
            // batches write every row (a fill first took 8 % of an all-pairs run).
            let data = vec![0.0; n * n];
            advise_huge_pages(&data);
            DistanceMatrix { size: n, data }
        })
        .collect();
    let rows: Vec<&mut [f32]> = matrices
        .iter_mut()
        .flat_map(|m| m.data.chunks_mut(LANES * m.size.max(1)))
        .collect();
    each_batch(graphs, false, rows, |batch, rows| {
        let n = rows.len() / batch.count();
        for (lane, row) in rows.chunks_mut(n).enumerate() {
            batch.distances_into(lane, row);
        }
    });
    matrices
}

/// Asks Linux to back a large matrix with 2 MB pages: a 6,890-vertex all-pairs matrix is 190 MB,
/// whose 46,000 first touches of 4 kB pages took a tenth of the run (254 ms against 284 with
/// the hint, `cargo bench -p iep-geom --bench geodesic_cost -- all_pairs`). Only a hint: where
/// transparent huge pages are off, nothing changes.
fn advise_huge_pages(data: &[f32]) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let bytes = size_of_val(data);
        if bytes < 1 << 22 {
            return; // a patch's matrix: too small for a huge page
        }
        let start = data.as_ptr() as usize;
        let first = start.next_multiple_of(PAGE);
        let length = (start + bytes - first) / PAGE * PAGE;
        // SAFETY: madvise only reads its arguments; the range is whole pages inside `data`'s
        // own allocation, and MADV_HUGEPAGE changes how they are backed, not their contents.
        unsafe { libc::madvise(first as *mut libc::c_void, length, libc::MADV_HUGEPAGE) };
    }
    #[cfg(not(target_os = "linux"))]
    let _ = data;
}

/// A graph renumbered in onion order for sweeping.
struct SweepGraph {
    /// `position[v]`: where vertex `v` sits in the sweep order.
    position: Vec<u32>,
    offsets: Vec<u32>,
    /// Neighbours, as positions.
    targets: Vec<u32>,
    weights: Vec<f32>,
    /// Each entry's index in the original graph's CSR.
    slots: Vec<u32>,
}

impl SweepGraph {
    fn new(graph: &Csr) -> Self {
        let n = graph.vertex_count();
        let mut dist = vec![f32::INFINITY; n];
        let mut order = Vec::with_capacity(n);
        Dijkstra::default().run(graph, 0, &mut dist, None, |v| {
            order.push(v);
            true
        });
        order.extend((0..n as u32).filter(|&v| dist[v as usize].is_infinite()));
        let mut position = vec![0u32; n];
        for (p, &v) in order.iter().enumerate() {
            position[v as usize] = p as u32;
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let mut targets = Vec::with_capacity(graph.targets.len());
        let mut weights = Vec::with_capacity(graph.targets.len());
        let mut slots = Vec::with_capacity(graph.targets.len());
        offsets.push(0);
        for &v in &order {
            for slot in graph.range(v) {
                targets.push(position[graph.targets[slot] as usize]);
                weights.push(graph.weights[slot]);
                slots.push(slot as u32);
            }
            offsets.push(targets.len() as u32);
        }
        Self {
            position,
            offsets,
            targets,
            weights,
            slots,
        }
    }

    fn range(&self, p: usize) -> std::ops::Range<usize> {
        self.offsets[p] as usize..self.offsets[p + 1] as usize
    }

    /// Labels (indexed by position) of up to [`LANES`] sources, one lane each.
    fn distances(&self, sources: &[u32]) -> Vec<[f32; LANES]> {
        let n = self.position.len();
        let mut labels = vec![[f32::INFINITY; LANES]; n];
        // A vertex needs a look only after one of its neighbours' labels fell.
        let mut dirty = vec![false; n];
        for (lane, &s) in sources.iter().enumerate() {
            let p = self.position[s as usize] as usize;
            labels[p][lane] = 0.0;
            for &q in &self.targets[self.range(p)] {
                dirty[q as usize] = true;
            }
        }
        loop {
            let forward = sweep(self, &mut labels, &mut dirty, 0..n);
            let backward = sweep(self, &mut labels, &mut dirty, (0..n).rev());
            if !forward && !backward {
                return labels;
            }
        }
    }
}

/// For each position and lane, the original CSR entry of a link to a neighbour whose
/// converged label plus the link equals the position's own (through a zero-length link,
/// only a neighbour earlier in the sweep order, so that no two hang from each other).
/// Compiled for the same targets as [`sweep`].
#[multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn parents(graph: &SweepGraph, labels: &[[f32; LANES]]) -> Vec<[u32; LANES]> {
    let mut parents = Vec::with_capacity(labels.len());
    for (p, &mine) in labels.iter().enumerate() {
        // Local arrays, so that the lanes vectorise.
        let mut best = [NO_PARENT; LANES];
        let range = graph.range(p);
        for ((&q, &w), &slot) in graph.targets[range.clone()]
            .iter()
            .zip(&graph.weights[range.clone()])
            .zip(&graph.slots[range])
        {
            if w == 0.0 && q as usize > p {
                continue;
            }
            let via = &labels[q as usize];
            for lane in 0..LANES {
                best[lane] = if via[lane] + w == mine[lane] {
                    slot
                } else {
                    best[lane]
                };
            }
        }
        // An unreached vertex's infinite label is "tight" with every unreached neighbour.
        for lane in 0..LANES {
            if mine[lane] == f32::INFINITY {
                best[lane] = NO_PARENT;
            }
        }
        parents.push(best);
    }
    parents
}

/// One Gauss–Seidel pass in `order` over the dirty vertices: each label becomes the
/// minimum over its neighbours of their label plus the link. Returns whether any fell.
/// Compiled three times and picked once at run time: the [`LANES`] labels of a vertex
/// are four AVX-512 or eight AVX2 registers, against sixteen SSE2 ones in the baseline.
#[multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn sweep(
    graph: &SweepGraph,
    labels: &mut [[f32; LANES]],
    dirty: &mut [bool],
    order: impl Iterator<Item = usize>,
) -> bool {
    let mut any = false;
    for p in order {
        if !std::mem::replace(&mut dirty[p], false) {
            continue;
        }
        let range = graph.range(p);
        let mut best = labels[p];
        for (&q, &w) in graph.targets[range.clone()]
            .iter()
            .zip(&graph.weights[range.clone()])
        {
            let via = labels[q as usize];
            for lane in 0..LANES {
                let candidate = via[lane] + w;
                // A select, not `f32::min`, so that it compiles to one `minps`.
                best[lane] = if candidate < best[lane] {
                    candidate
                } else {
                    best[lane]
                };
            }
        }
        let old = labels[p];
        let fell = (0..LANES).fold(false, |fell, lane| fell | (best[lane] < old[lane]));
        if fell {
            labels[p] = best;
            any = true;
            for &q in &graph.targets[range] {
                dirty[q as usize] = true;
            }
        }
    }
    any
}
