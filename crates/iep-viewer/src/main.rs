//! `iep-viewer a.obj b.obj`: pose source, shape source and transferred mesh side by side.
//!
//! Not built yet (issue 7): for now it reads both meshes through iep-geom, reports what it
//! finds in them, says that the window does not exist yet, and exits with status 2.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

const DEFAULT_MESH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/body_6890.obj");

fn main() -> Result<ExitCode> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let meshes = match args.as_slice() {
        [] => vec![PathBuf::from(DEFAULT_MESH); 2],
        [pose, shape] => vec![pose.clone(), shape.clone()],
        _ => anyhow::bail!("usage: iep-viewer [POSE_SOURCE SHAPE_SOURCE] (OBJ or PLY)"),
    };
    for (role, path) in ["pose source", "shape source"].iter().zip(&meshes) {
        let mesh = iep_geom::load_mesh(path).with_context(|| format!("reading the {role}"))?;
        let report = mesh.validate();
        println!(
            "{role}: {} — {} vertices, {} faces, closed manifold: {}",
            path.display(),
            mesh.vertex_count(),
            mesh.face_count(),
            report.is_clean_closed_manifold()
        );
    }
    eprintln!("iep-viewer: the viewer window is not built yet (issue 7)");
    Ok(ExitCode::from(2))
}
