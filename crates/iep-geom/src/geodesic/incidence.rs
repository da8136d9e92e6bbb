//! Every patch pair's shortest path as a sparse pair × link incidence matrix: the reference
//! the path trees ([`super::PathTrees`]) are tested and benchmarked against.

use rayon::prelude::*;
use sprs::CsMat;

use super::GeodesicGraph;
use super::dijkstra::{Dijkstra, NO_PARENT};
use crate::error::Result;

/// Shortest paths inside a patch as a sparse incidence matrix.
///
/// Row `r` is the pair `pairs[r] = [i, j]` (`i < j`, indices into the patch), and has a 1 in
/// the column of every link on the shortest path between them, so that
/// `matrix · link_lengths` gives every pair's path length on any mesh of this topology.
#[derive(Debug, Clone)]
pub struct PathIncidence {
    /// `[i, j]` patch-local pairs, `i < j`, row-major over `i`.
    pub pairs: Vec<[u32; 2]>,
    /// `pairs.len() × link_count` CSR with values 1.
    pub matrix: CsMat<f32>,
}

impl GeodesicGraph {
    /// The shortest paths between every pair of `patch` (inside its induced subgraph) as a
    /// pair × link incidence matrix. Pairs with no path inside the patch get an empty row.
    ///
    /// ```
    /// use iep_geom::{Connectivity, GeodesicGraph, primitives};
    /// let grid = primitives::grid(3, 1, 1.0); // vertices 0–3 on the bottom row
    /// let graph = GeodesicGraph::new(&grid, Connectivity::Edges);
    /// let paths = graph.path_incidence(&[0, 1, 2, 3]).unwrap();
    /// assert_eq!(paths.pairs.len(), 6);
    /// // 0 → 3 runs along three edges of the row.
    /// let row = paths.pairs.iter().position(|&p| p == [0, 3]).unwrap();
    /// assert_eq!(paths.matrix.outer_view(row).unwrap().nnz(), 3);
    /// ```
    pub fn path_incidence(&self, patch: &[u32]) -> Result<PathIncidence> {
        let local = self.induced(patch)?;
        let k = patch.len();
        // Each source `i` yields the rows of its pairs `(i, j > i)`: their path lengths (in
        // links) and the sorted link columns, concatenated.
        let rows: Vec<SourceRows> = (0..k)
            .into_par_iter()
            .map_init(
                || (Dijkstra::default(), vec![0f32; k], vec![NO_PARENT; k]),
                |(dijkstra, dist, parent), i| {
                    dist.fill(f32::INFINITY);
                    parent.fill(NO_PARENT);
                    dijkstra.run(&local.graph, i as u32, dist, Some(parent), |_| true);
                    let mut rows = SourceRows::default();
                    for (j, d) in dist.iter().enumerate().skip(i + 1) {
                        let start = rows.columns.len();
                        if d.is_finite() {
                            let mut v = j;
                            while v != i {
                                let slot = parent[v] as usize;
                                rows.columns.push(local.link_ids[slot]);
                                v = local.graph.source_of(slot) as usize;
                            }
                            rows.columns[start..].sort_unstable();
                        }
                        rows.pairs.push([i as u32, j as u32]);
                        rows.lengths.push(rows.columns.len() - start);
                    }
                    rows
                },
            )
            .collect();
        let mut pairs = Vec::with_capacity(k * (k.saturating_sub(1)) / 2);
        let mut indptr = vec![0usize];
        let mut indices = Vec::new();
        for source in rows {
            pairs.extend(source.pairs);
            for len in source.lengths {
                indptr.push(indptr.last().unwrap() + len);
            }
            indices.extend(source.columns.into_iter().map(|c| c as usize));
        }
        let data = vec![1f32; indices.len()];
        let matrix = CsMat::new((pairs.len(), self.link_count()), indptr, indices, data);
        Ok(PathIncidence { pairs, matrix })
    }
}

/// The incidence rows of one source's pairs, before concatenation.
#[derive(Default)]
struct SourceRows {
    pairs: Vec<[u32; 2]>,
    lengths: Vec<usize>,
    columns: Vec<u32>,
}
