//! The compact weighted graph and the one Dijkstra search over it.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;

use crate::topology::symmetric_rows;

/// "No parent": the source, or a vertex not reached.
pub(super) const NO_PARENT: u32 = u32::MAX;

/// A compact weighted adjacency: the rows of `targets` / `weights` between `offsets`. The
/// structure is shared (`Arc`) between graphs that differ only in their weights (other poses
/// of one topology).
#[derive(Debug, Clone)]
pub(super) struct Csr {
    pub(super) offsets: Arc<[u32]>,
    pub(super) targets: Arc<[u32]>,
    pub(super) weights: Vec<f32>,
}

impl Csr {
    /// A graph over `offsets` / `targets` / `weights`.
    pub(super) fn new(offsets: Vec<u32>, targets: Vec<u32>, weights: Vec<f32>) -> Self {
        Self {
            offsets: offsets.into(),
            targets: targets.into(),
            weights,
        }
    }

    /// This graph's structure with other weights, one per entry.
    pub(super) fn with_weights(&self, weights: Vec<f32>) -> Self {
        debug_assert_eq!(weights.len(), self.targets.len());
        Self {
            offsets: Arc::clone(&self.offsets),
            targets: Arc::clone(&self.targets),
            weights,
        }
    }

    /// Both directions of every link; returns the graph and each entry's link index.
    pub(super) fn from_links(n: usize, links: &[[u32; 2]], lengths: &[f32]) -> (Self, Vec<u32>) {
        let rows = symmetric_rows(n, links);
        let weights = rows.links.iter().map(|&id| lengths[id as usize]).collect();
        (Self::new(rows.offsets, rows.targets, weights), rows.links)
    }

    pub(super) fn vertex_count(&self) -> usize {
        self.offsets.len() - 1
    }

    /// The CSR entries of `v`'s row.
    pub(super) fn range(&self, v: u32) -> std::ops::Range<usize> {
        self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize
    }

    /// The vertex whose row holds entry `slot` (binary search over the offsets).
    pub(super) fn source_of(&self, slot: usize) -> u32 {
        (self.offsets.partition_point(|&o| o as usize <= slot) - 1) as u32
    }
}

/// Reusable Dijkstra state (its queue), one per thread.
///
/// The queue is a binary heap of `(distance bits << 32) | vertex` keys with lazy deletion:
/// non-negative `f32` distances order like their bit patterns, so one `u64` compare orders it.
/// Measured on the bundled body against an indexed 4-ary heap with decrease-key, the
/// `radix-heap` crate and a Dinitz bucket queue: the first two were slower, the buckets 15 %
/// faster on one source but not worth their code once all-pairs moved to [`super::sweep`].
#[derive(Default)]
pub(super) struct Dijkstra {
    heap: BinaryHeap<Reverse<u64>>,
}

impl Dijkstra {
    /// Settles vertices from `source` in distance order, writing distances into `dist` (all
    /// `INFINITY` on entry), and calls `on_settle(v)` as each becomes final; stops when it
    /// returns false. With `parent`, each reached vertex records the CSR slot of the entry it
    /// was reached through.
    pub(super) fn run(
        &mut self,
        graph: &Csr,
        source: u32,
        dist: &mut [f32],
        mut parent: Option<&mut [u32]>,
        mut on_settle: impl FnMut(u32) -> bool,
    ) {
        let key = |d: f32, v: u32| Reverse((u64::from(d.to_bits()) << 32) | u64::from(v));
        self.heap.clear();
        dist[source as usize] = 0.0;
        self.heap.push(key(0.0, source));
        while let Some(Reverse(top)) = self.heap.pop() {
            let v = top as u32;
            let d = f32::from_bits((top >> 32) as u32);
            if d > dist[v as usize] {
                continue; // a stale entry
            }
            if !on_settle(v) {
                break;
            }
            for slot in graph.range(v) {
                let u = graph.targets[slot];
                let candidate = d + graph.weights[slot];
                if candidate < dist[u as usize] {
                    dist[u as usize] = candidate;
                    if let Some(parent) = parent.as_deref_mut() {
                        parent[u as usize] = slot as u32;
                    }
                    self.heap.push(key(candidate, u));
                }
            }
        }
    }
}
