//! The springs an [`super::Arap`] solve holds a shape with: the rest shape's edges, each with its
//! clamped cotangent weight, and, where the mesh is made of several parts (a robot's plates,
//! clothes over a body, a character's separate eyes and sword), links between the parts.
//!
//! Without links every part of a mesh is its own body for ARAP: its rotations and positions
//! follow only its own targets, so a refinement or a registration onto a model's result carries
//! each plate wherever the result put it, and the body comes back in pieces. A link is a spring
//! between two vertices of different parts that lie close at rest; the parts it joins then turn
//! and move as one.
//!
//! Links are asked for ([`super::Arap::with_linked_parts`]) where a solve carries a shape onto
//! a model's result or a surface (the refinement, the registration); the transfer through
//! vertex correspondence takes each part's motion from the pose source itself, where parts
//! that articulate (a robot's blocks turning at their joints) slide along each other, and
//! links between them would hold them back.
//!
//! **Which pairs.** Each vertex is linked to the nearest vertex of another part where that one
//! lies within the link radius of the vertex's part: twice the mean edge length, or 1.5 times
//! the part's own smallest gap to another part where that gap is larger (so that every part is
//! linked to its nearest neighbour, however far that is). A link weighs what a typical edge
//! does: the mean positive cotangent weight.

use rstar::RTree;
use rstar::primitives::GeomWithData;

use crate::laplacian::cotan_weights;
use crate::mesh::Mesh;
use crate::topology::{SymmetricRows, Topology, symmetric_rows};

/// How many of a vertex's nearest vertices are looked through for one of another part.
const SEARCH: usize = 64;

/// The rest shape's edge weights and, for a mesh of several parts, the links between them.
pub(super) struct Springs {
    /// Clamped cotangent weight of every edge, in [`Topology::edges`] order.
    weights: Vec<f64>,
    /// The links between parts (none for a mesh of one part), as rows, and their weight.
    links: Option<(SymmetricRows, f64)>,
    /// For every vertex, the part it belongs to once linked parts are merged.
    bodies: Vec<u32>,
}

impl Springs {
    /// The springs of `rest`, its parts linked where `link_parts` says so.
    pub(super) fn of(rest: &Mesh, link_parts: bool) -> Springs {
        let weights: Vec<f64> = cotan_weights(rest)
            .into_iter()
            .map(|w| w.max(0.0))
            .collect();
        let parts = rest.topology().component_labels();
        let links = if link_parts {
            part_links(rest, &parts)
        } else {
            Vec::new()
        };
        let bodies = merged(&parts, &links);
        let links = (!links.is_empty()).then(|| {
            let positive: Vec<f64> = weights.iter().copied().filter(|&w| w > 0.0).collect();
            let weight = positive.iter().sum::<f64>() / positive.len().max(1) as f64;
            (symmetric_rows(rest.vertex_count(), &links), weight)
        });
        Springs {
            weights,
            links,
            bodies,
        }
    }

    /// The springs at vertex `i`: each other end and the spring's weight.
    pub(super) fn ring<'a>(
        &'a self,
        topology: &'a Topology,
        i: usize,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        let edges = topology
            .neighbors(i)
            .iter()
            .zip(topology.neighbor_edges(i))
            .map(|(&j, &e)| (j as usize, self.weights[e as usize]));
        let links = self.links.iter().flat_map(move |(rows, weight)| {
            let row = rows.offsets[i] as usize..rows.offsets[i + 1] as usize;
            rows.targets[row]
                .iter()
                .map(move |&j| (j as usize, *weight))
        });
        edges.chain(links)
    }

    /// The number of links between parts.
    pub(super) fn link_count(&self) -> usize {
        self.links
            .as_ref()
            .map_or(0, |(rows, _)| rows.targets.len() / 2)
    }

    /// For every vertex, its body: its connected component with linked components merged.
    pub(super) fn bodies(&self) -> &[u32] {
        &self.bodies
    }
}

/// The links between the parts of `rest` (`parts`: each vertex's connected component), each
/// `[a, b]` with `a < b`, sorted, once.
fn part_links(rest: &Mesh, parts: &[u32]) -> Vec<[u32; 2]> {
    let part_count = parts.iter().max().map_or(0, |&p| p as usize + 1);
    if part_count < 2 {
        return Vec::new();
    }
    let p = rest.positions();
    let tree = RTree::bulk_load(
        p.iter()
            .enumerate()
            .map(|(i, v)| GeomWithData::new(v.to_array(), i as u32))
            .collect(),
    );
    // Each vertex's nearest vertex of another part among its SEARCH nearest, and how far.
    let nearest: Vec<Option<(u32, f32)>> = (0..p.len())
        .map(|i| {
            tree.nearest_neighbor_iter(p[i].to_array())
                .take(SEARCH)
                .find(|q| parts[q.data as usize] != parts[i])
                .map(|q| (q.data, p[i].distance(p[q.data as usize])))
        })
        .collect();
    let mut gap = vec![f32::INFINITY; part_count];
    for (i, found) in nearest.iter().enumerate() {
        if let Some((_, d)) = found {
            gap[parts[i] as usize] = gap[parts[i] as usize].min(*d);
        }
    }
    let mut nearest = nearest;
    // A part whose vertices found no other part nearby: its true nearest, found exhaustively.
    let unlinked: Vec<u32> = (0..part_count as u32)
        .filter(|&c| gap[c as usize].is_infinite())
        .collect();
    for part in unlinked {
        for i in (0..p.len()).filter(|&i| parts[i] == part) {
            let other = tree
                .nearest_neighbor_iter(p[i].to_array())
                .find(|q| parts[q.data as usize] != part)
                .map(|q| (q.data, p[i].distance(p[q.data as usize])));
            if let Some((_, d)) = other {
                gap[part as usize] = gap[part as usize].min(d);
            }
            nearest[i] = other;
        }
    }
    let edges = rest.edge_lengths();
    let mean_edge = edges.iter().sum::<f32>() / edges.len().max(1) as f32;
    let mut links: Vec<[u32; 2]> = nearest
        .iter()
        .enumerate()
        .filter_map(|(i, found)| {
            let (j, d) = (*found)?;
            let radius = (2.0 * mean_edge).max(1.5 * gap[parts[i] as usize]);
            (d <= radius).then(|| [(i as u32).min(j), (i as u32).max(j)])
        })
        .collect();
    links.sort_unstable();
    links.dedup();
    links
}

/// `parts` with the parts that `links` join given one label (the smallest of them).
fn merged(parts: &[u32], links: &[[u32; 2]]) -> Vec<u32> {
    let count = parts.iter().max().map_or(0, |&p| p as usize + 1);
    let mut parent: Vec<u32> = (0..count as u32).collect();
    for &[a, b] in links {
        let (ra, rb) = (
            root(&mut parent, parts[a as usize]),
            root(&mut parent, parts[b as usize]),
        );
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
    parts.iter().map(|&p| root(&mut parent, p)).collect()
}

/// The root of `x` in the union–find forest `parent` (halving the path on the way).
fn root(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}
