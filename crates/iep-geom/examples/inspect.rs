//! Prints what iep-geom sees in a mesh file: counts, validation, edge lengths, the top-ranked
//! vertices and their regional geodesic patches.
//!
//! ```text
//! cargo run --release -p iep-geom --example inspect -- assets/body_6890.obj
//! ```

use std::time::Instant;

use iep_geom::{
    Connectivity, DEFAULT_PATCH_SIZE, DEFAULT_SEEDS, GeodesicGraph, distortion_ranking, load_mesh,
    top_n,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: inspect MESH.obj|MESH.ply")?;
    let mesh = load_mesh(&path)?;
    let report = mesh.validate();
    let (lo, hi) = mesh.bounding_box();
    let lengths = mesh.edge_lengths();
    let mean = lengths.iter().sum::<f32>() / lengths.len() as f32;
    println!("{path}");
    println!(
        "  {} vertices, {} faces, {} edges",
        mesh.vertex_count(),
        mesh.face_count(),
        lengths.len()
    );
    println!("  bounding box {lo} .. {hi}");
    println!(
        "  closed manifold: {}; degenerate faces {}, unreferenced vertices {}, \
         non-manifold edges {}, boundary edges {}, components {}",
        report.is_clean_closed_manifold(),
        report.degenerate_faces.len(),
        report.unreferenced_vertices.len(),
        report.non_manifold_edges.len(),
        report.boundary_edges,
        report.components
    );
    println!("  mean edge length {mean:.5}");

    let start = Instant::now();
    let seeds = top_n(&distortion_ranking(&mesh), DEFAULT_SEEDS);
    let graph = GeodesicGraph::new(&mesh, Connectivity::Edges);
    let k = DEFAULT_PATCH_SIZE.min(mesh.vertex_count());
    let patches = graph.regional(&seeds, k)?;
    let elapsed = start.elapsed();
    for patch in &patches {
        let radius = patch.distances.row(0).iter().cloned().fold(0.0, f32::max);
        println!(
            "  seed {:>6}: patch of {k}, geodesic radius {radius:.4}",
            patch.vertices[0]
        );
    }
    println!("  regional adaptive geodesics (ranking + {DEFAULT_SEEDS} patches): {elapsed:.2?}");
    Ok(())
}
