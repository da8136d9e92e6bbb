//! Dense all-pairs distances by label-correcting sweeps, [`LANES`] sources at a time.
//!
//! Each vertex holds one label per source of the batch. Passes in onion order (by distance
//! from vertex 0, which for a patch is its seed) and back again set every label to the
//! minimum over the vertex's neighbours of their label plus the link (Gauss–Seidel on
//! Bellman's equations); when a full pass lowers nothing, every label is the exact
//! shortest-path distance. Only vertices with a neighbour whose label fell are looked at.
//!
//! This has no queue and no data-dependent branch in the inner loop, which runs over the
//! sixteen sources at once and vectorises. On the bundled body it computes a 300-vertex
//! patch about 3.5× faster than one Dijkstra per source, and global all-pairs about 2.5×
//! faster (README). Shortest paths on a mesh are nearly straight, so a batch converges in
//! 4–7 passes.

use rayon::prelude::*;

use super::DistanceMatrix;
use super::dijkstra::{Csr, Dijkstra};

/// Sources per batch.
const LANES: usize = 16;

/// All-pairs distances of each graph (`INFINITY` where unreachable). Every batch of every
/// graph runs in one flat parallel loop: one wake-up of the thread pool, however many graphs.
pub(super) fn all_pairs(graphs: &[&Csr]) -> Vec<DistanceMatrix> {
    let sweeps: Vec<SweepGraph> = graphs.iter().map(|g| SweepGraph::new(g)).collect();
    let mut matrices: Vec<DistanceMatrix> = sweeps
        .iter()
        .map(|s| DistanceMatrix {
            size: s.position.len(),
            data: vec![f32::INFINITY; s.position.len() * s.position.len()],
        })
        .collect();
    let mut batches: Vec<(&SweepGraph, usize, &mut [f32])> = Vec::new();
    for (sweep, matrix) in sweeps.iter().zip(&mut matrices) {
        let n = matrix.size;
        if n == 0 {
            continue;
        }
        for (batch, rows) in matrix.data.chunks_mut(LANES * n).enumerate() {
            batches.push((sweep, batch * LANES, rows));
        }
    }
    batches.into_par_iter().for_each(|(sweep, first, rows)| {
        let n = sweep.position.len();
        let sources: Vec<u32> = (first as u32..(first + rows.len() / n) as u32).collect();
        let labels = sweep.distances(&sources);
        for (lane, row) in rows.chunks_mut(n).enumerate() {
            for (out, &p) in row.iter_mut().zip(&sweep.position) {
                *out = labels[p as usize][lane];
            }
        }
    });
    matrices
}

/// A graph renumbered in onion order for sweeping.
struct SweepGraph {
    /// `position[v]`: where vertex `v` sits in the sweep order.
    position: Vec<u32>,
    offsets: Vec<u32>,
    /// Neighbours, as positions.
    targets: Vec<u32>,
    weights: Vec<f32>,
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
        offsets.push(0);
        for &v in &order {
            for slot in graph.range(v) {
                targets.push(position[graph.targets[slot] as usize]);
                weights.push(graph.weights[slot]);
            }
            offsets.push(targets.len() as u32);
        }
        Self {
            position,
            offsets,
            targets,
            weights,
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
            let forward = self.sweep(&mut labels, &mut dirty, 0..n);
            let backward = self.sweep(&mut labels, &mut dirty, (0..n).rev());
            if !forward && !backward {
                return labels;
            }
        }
    }

    /// One Gauss–Seidel pass in `order` over the dirty vertices: each label becomes the
    /// minimum over its neighbours of their label plus the link. Returns whether any fell.
    fn sweep(
        &self,
        labels: &mut [[f32; LANES]],
        dirty: &mut [bool],
        order: impl Iterator<Item = usize>,
    ) -> bool {
        let mut any = false;
        for p in order {
            if !std::mem::replace(&mut dirty[p], false) {
                continue;
            }
            let range = self.range(p);
            let mut best = labels[p];
            for (&q, &w) in self.targets[range.clone()]
                .iter()
                .zip(&self.weights[range.clone()])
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
                for &q in &self.targets[range] {
                    dirty[q as usize] = true;
                }
            }
        }
        any
    }
}
