//! Connectivity of a triangle mesh, apart from its geometry.
//!
//! A [`Topology`] is built once from the face list and shared (through `Arc`) by every mesh of
//! that topology: a posed body and its Laplacian smoothings all point at the same one.

use std::sync::OnceLock;

use crate::error::MeshProblem;

/// Both directions of every link `[a, b]` over `n` vertices as CSR rows: row `v` holds the
/// other ends of the links at `v`, and `links` the index of each entry's link. Rows come out
/// in link order, so links sorted by `(a, b)` give every row sorted: row `v` receives its
/// smaller neighbours (links `(x, v)`, `x` ascending) before its larger ones (links `(v, y)`).
/// The one CSR builder of the crate (the topology's adjacency and the geodesic graphs).
pub(crate) struct SymmetricRows {
    /// Row starts, `n + 1` entries.
    pub(crate) offsets: Vec<u32>,
    /// The other end of each entry's link.
    pub(crate) targets: Vec<u32>,
    /// The index of each entry's link.
    pub(crate) links: Vec<u32>,
}

/// See [`SymmetricRows`].
pub(crate) fn symmetric_rows(n: usize, links: &[[u32; 2]]) -> SymmetricRows {
    let mut offsets = vec![0u32; n + 1];
    for &[a, b] in links {
        offsets[a as usize + 1] += 1;
        offsets[b as usize + 1] += 1;
    }
    for v in 0..n {
        offsets[v + 1] += offsets[v];
    }
    let mut fill: Vec<u32> = offsets[..n].to_vec();
    let total = offsets[n] as usize;
    let (mut targets, mut ids) = (vec![0u32; total], vec![0u32; total]);
    for (id, &[a, b]) in links.iter().enumerate() {
        for (from, to) in [(a, b), (b, a)] {
            let slot = fill[from as usize] as usize;
            targets[slot] = to;
            ids[slot] = id as u32;
            fill[from as usize] += 1;
        }
    }
    SymmetricRows {
        offsets,
        targets,
        links: ids,
    }
}

/// Faces, unique edges and the vertex adjacency (CSR) of a triangle mesh.
///
/// Edges are stored once each as `[a, b]` with `a < b`, sorted lexicographically; that order is
/// the column order of [`crate::PathIncidence`] and of [`crate::Mesh::edge_lengths`].
///
/// ```
/// use iep_geom::Topology;
/// // Two triangles sharing the edge 1–2.
/// let t = Topology::new(vec![[0, 1, 2], [2, 1, 3]], 4).unwrap();
/// assert_eq!(t.edges(), &[[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]);
/// assert_eq!(t.neighbors(1), &[0, 2, 3]);
/// ```
#[derive(Debug)]
pub struct Topology {
    vertex_count: usize,
    faces: Vec<[u32; 3]>,
    edges: Vec<[u32; 2]>,
    /// CSR row starts into `neighbors`, `vertex_count + 1` entries.
    offsets: Vec<u32>,
    /// Neighbours of each vertex, ascending within a row.
    neighbors: Vec<u32>,
    /// For each entry of `neighbors`, the index of that edge in `edges`.
    neighbor_edges: Vec<u32>,
    opposite_pairs: OnceLock<Vec<[u32; 2]>>,
    elimination_order: OnceLock<Vec<u32>>,
}

impl Topology {
    /// Builds the topology of `faces` over `vertex_count` vertices.
    ///
    /// Fails with the first face that refers to a missing vertex, or when there are no faces.
    /// Degenerate faces are kept (see [`crate::Mesh::validate`]); their repeated corner adds no
    /// self-loop edge.
    pub fn new(faces: Vec<[u32; 3]>, vertex_count: usize) -> Result<Self, MeshProblem> {
        if faces.is_empty() {
            return Err(MeshProblem::NoFaces);
        }
        for (face, corners) in faces.iter().enumerate() {
            if let Some(&index) = corners.iter().find(|&&i| i as usize >= vertex_count) {
                return Err(MeshProblem::FaceIndexOutOfRange {
                    face,
                    index: i64::from(index),
                    vertex_count,
                });
            }
        }
        let edges = unique_edges(&faces, vertex_count);
        // Edges sorted by (a, b) fill every row already sorted (see `symmetric_rows`).
        let SymmetricRows {
            offsets,
            targets: neighbors,
            links: neighbor_edges,
        } = symmetric_rows(vertex_count, &edges);
        debug_assert!((0..vertex_count).all(|v| {
            let row = &neighbors[offsets[v] as usize..offsets[v + 1] as usize];
            row.windows(2).all(|w| w[0] < w[1])
        }));
        Ok(Self {
            vertex_count,
            faces,
            edges,
            offsets,
            neighbors,
            neighbor_edges,
            opposite_pairs: OnceLock::new(),
            elimination_order: OnceLock::new(),
        })
    }

    /// Number of vertices (referenced or not).
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// The triangles, as given.
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Unique edges `[a, b]`, `a < b`, sorted.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// The one-ring of `v`: its neighbours, ascending.
    pub fn neighbors(&self, v: usize) -> &[u32] {
        &self.neighbors[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    /// The index in [`Self::edges`] of the edge between `a` and `b`, if there is one.
    ///
    /// ```
    /// let t = iep_geom::Topology::new(vec![[0, 1, 2], [2, 1, 3]], 4).unwrap();
    /// assert_eq!(t.edge_index(2, 1), Some(2)); // edges: [0,1] [0,2] [1,2] [1,3] [2,3]
    /// assert_eq!(t.edge_index(0, 3), None);
    /// ```
    pub fn edge_index(&self, a: u32, b: u32) -> Option<usize> {
        let slot = self.neighbors(a as usize).binary_search(&b).ok()?;
        Some(self.neighbor_edges(a as usize)[slot] as usize)
    }

    /// For each neighbour in [`Self::neighbors`]`(v)`, the index of the connecting edge.
    pub fn neighbor_edges(&self, v: usize) -> &[u32] {
        &self.neighbor_edges[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    /// The CSR row starts of the adjacency (`vertex_count + 1` entries).
    pub fn adjacency_offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// The pairs of vertices opposite each interior edge (the two apexes of the triangles that
    /// share it), `[c, d]` with `c < d`, sorted, leaving out pairs that are already edges.
    /// Computed once and cached; used by [`crate::Connectivity::EdgesAndOpposite`].
    ///
    /// ```
    /// use iep_geom::Topology;
    /// let t = Topology::new(vec![[0, 1, 2], [2, 1, 3]], 4).unwrap();
    /// assert_eq!(t.opposite_pairs(), &[[0, 3]]);
    /// ```
    pub fn opposite_pairs(&self) -> &[[u32; 2]] {
        self.opposite_pairs.get_or_init(|| {
            // (edge, apex) for every corner of every non-degenerate face.
            let mut apexes: Vec<([u32; 2], u32)> = self
                .faces
                .iter()
                .filter(|[a, b, c]| a != b && b != c && c != a)
                .flat_map(|&[a, b, c]| [([a, b], c), ([b, c], a), ([c, a], b)])
                .map(|([a, b], apex)| ([a.min(b), a.max(b)], apex))
                .collect();
            apexes.sort_unstable();
            let mut pairs: Vec<[u32; 2]> = apexes
                .windows(2)
                .filter(|w| w[0].0 == w[1].0 && w[0].1 != w[1].1)
                .map(|w| [w[0].1.min(w[1].1), w[0].1.max(w[1].1)])
                .filter(|&[c, d]| self.neighbors(c as usize).binary_search(&d).is_err())
                .collect();
            pairs.sort_unstable();
            pairs.dedup();
            pairs
        })
    }

    /// The vertices in a fill-reducing elimination order: the approximate minimum degree
    /// ordering (faer's AMD) of the edge graph. A sparse Cholesky factor of any matrix with the
    /// mesh's edge pattern (a Laplacian, the ARAP system) numbered in this order fills in
    /// little. It depends on the connectivity alone, so it is computed once, on first use, and
    /// shared by every mesh of this topology (about half of the ARAP system's factorisation
    /// time on a 6,890-vertex body).
    ///
    /// ```
    /// let t = iep_geom::Topology::new(vec![[0, 1, 2], [2, 1, 3]], 4).unwrap();
    /// let mut order = t.elimination_order().to_vec();
    /// order.sort_unstable();
    /// assert_eq!(order, vec![0, 1, 2, 3]); // a permutation of the vertices
    /// ```
    pub fn elimination_order(&self) -> &[u32] {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::sparse::SymbolicSparseColMatRef;
        use faer::sparse::linalg::amd;
        self.elimination_order.get_or_init(|| {
            let n = self.vertex_count;
            // The adjacency's rows are sorted and symmetric: they are its compressed columns.
            let pattern =
                SymbolicSparseColMatRef::new_checked(n, n, &self.offsets, None, &self.neighbors);
            let (mut order, mut inverse) = (vec![0u32; n], vec![0u32; n]);
            let mut scratch = MemBuffer::new(amd::order_scratch::<u32>(n, self.neighbors.len()));
            amd::order(
                &mut order,
                &mut inverse,
                pattern,
                amd::Control::default(),
                MemStack::new(&mut scratch),
            )
            .expect("a mesh's vertex and edge counts fit AMD's u32 indices");
            order
        })
    }

    /// Number of connected components of the edge graph, counting isolated vertices.
    pub fn component_count(&self) -> usize {
        self.component_labels()
            .iter()
            .max()
            .map_or(0, |&last| last as usize + 1)
    }

    /// The connected component of every vertex of the edge graph, numbered `0, 1, …` in the
    /// order of each component's smallest vertex (an isolated vertex is a component).
    ///
    /// ```
    /// use glam::Vec3;
    /// let two = iep_geom::Mesh::new(
    ///     vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE, -Vec3::X],
    ///     vec![[0, 1, 2], [3, 4, 5]],
    /// ).unwrap();
    /// assert_eq!(two.topology().component_labels(), vec![0, 0, 0, 1, 1, 1]);
    /// ```
    pub fn component_labels(&self) -> Vec<u32> {
        let mut label = vec![u32::MAX; self.vertex_count];
        let mut stack = Vec::new();
        let mut components = 0;
        for start in 0..self.vertex_count {
            if label[start] != u32::MAX {
                continue;
            }
            label[start] = components;
            stack.push(start);
            while let Some(v) = stack.pop() {
                for &n in self.neighbors(v) {
                    if label[n as usize] == u32::MAX {
                        label[n as usize] = components;
                        stack.push(n as usize);
                    }
                }
            }
            components += 1;
        }
        label
    }
}

/// The unique edges `[a, b]`, `a < b`, in lexicographic order, in O(faces): each face edge is
/// bucketed under its smaller end (a counting sort), then each small bucket is sorted and
/// deduplicated in place.
fn unique_edges(faces: &[[u32; 3]], vertex_count: usize) -> Vec<[u32; 2]> {
    let half_edges = || {
        faces
            .iter()
            .flat_map(|&[a, b, c]| [[a, b], [b, c], [c, a]])
            .filter(|[a, b]| a != b)
            .map(|[a, b]| (a.min(b), a.max(b)))
    };
    let mut start = vec![0usize; vertex_count + 1];
    for (lo, _) in half_edges() {
        start[lo as usize + 1] += 1;
    }
    for v in 0..vertex_count {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut larger = vec![0u32; start[vertex_count]];
    for (lo, hi) in half_edges() {
        larger[fill[lo as usize]] = hi;
        fill[lo as usize] += 1;
    }
    let mut edges = Vec::with_capacity(larger.len() / 2 + 1);
    for lo in 0..vertex_count {
        let bucket = &mut larger[start[lo]..start[lo + 1]];
        bucket.sort_unstable();
        let mut previous = None;
        for &hi in bucket.iter() {
            if previous != Some(hi) {
                edges.push([lo as u32, hi]);
                previous = Some(hi);
            }
        }
    }
    edges
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_has_six_edges_and_three_neighbours_each() {
        let t = Topology::new(vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], 4).unwrap();
        assert_eq!(t.edges().len(), 6);
        for v in 0..4 {
            assert_eq!(t.neighbors(v).len(), 3);
            for (&n, &e) in t.neighbors(v).iter().zip(t.neighbor_edges(v)) {
                let [a, b] = t.edges()[e as usize];
                assert!((a == v as u32 && b == n) || (b == v as u32 && a == n));
            }
        }
        // Every edge of a tetrahedron is an edge already: no opposite pairs.
        assert!(t.opposite_pairs().is_empty());
        assert_eq!(t.component_count(), 1);
    }

    #[test]
    fn out_of_range_face_is_named() {
        let err = Topology::new(vec![[0, 1, 2], [0, 2, 7]], 3).unwrap_err();
        assert_eq!(
            err,
            MeshProblem::FaceIndexOutOfRange {
                face: 1,
                index: 7,
                vertex_count: 3
            }
        );
    }

    #[test]
    fn no_faces_is_an_error() {
        assert_eq!(Topology::new(vec![], 3).unwrap_err(), MeshProblem::NoFaces);
    }

    #[test]
    fn isolated_vertices_are_components() {
        let t = Topology::new(vec![[0, 1, 2]], 5).unwrap();
        assert_eq!(t.component_count(), 3);
        assert!(t.neighbors(4).is_empty());
    }

    /// The nonzeros of the Cholesky factor of a matrix with `t`'s edge pattern (and a
    /// diagonal), its vertices eliminated in `order`.
    fn factor_nonzeros(t: &Topology, order: &[u32]) -> usize {
        use faer::sparse::SymbolicSparseColMat;
        use faer::sparse::linalg::SupernodalThreshold;
        use faer::sparse::linalg::cholesky::*;
        let mut rank = vec![0usize; order.len()];
        for (k, &v) in order.iter().enumerate() {
            rank[v as usize] = k;
        }
        let (mut starts, mut rows) = (vec![0], Vec::new());
        for &v in order {
            let mut above: Vec<usize> = t
                .neighbors(v as usize)
                .iter()
                .map(|&u| rank[u as usize])
                .filter(|&r| r < rank[v as usize])
                .collect();
            above.sort_unstable();
            rows.extend(above);
            rows.push(rank[v as usize]);
            starts.push(rows.len());
        }
        let n = order.len();
        let pattern = SymbolicSparseColMat::new_checked(n, n, starts, None, rows);
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        factorize_symbolic_cholesky(
            pattern.as_ref(),
            faer::Side::Upper,
            SymmetricOrdering::Identity,
            params,
        )
        .unwrap()
        .len_val()
    }

    #[test]
    fn the_elimination_order_fills_in_far_less_than_the_vertex_order_of_a_grid() {
        let grid = crate::primitives::grid(40, 40, 1.0);
        let t = grid.topology();
        let natural: Vec<u32> = (0..t.vertex_count() as u32).collect();
        let order = t.elimination_order();
        let mut sorted = order.to_vec();
        sorted.sort_unstable();
        assert_eq!(sorted, natural);
        // Row by row, a 41 × 41 grid's factor holds about 41 entries a column.
        let (by_rows, by_order) = (factor_nonzeros(t, &natural), factor_nonzeros(t, order));
        assert!(by_order * 2 < by_rows, "{by_order} against {by_rows}");
        // Cached: the same slice again.
        assert!(std::ptr::eq(order, t.elimination_order()));
    }
}
