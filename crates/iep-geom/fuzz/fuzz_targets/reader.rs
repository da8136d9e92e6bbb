//! What the reader targets share: the input written to a file in memory-backed storage, read
//! back by extension; a mesh must have faces that name its vertices, an error must name the
//! file. Anything else (a panic, an index out of range) is a finding.

use std::path::PathBuf;

pub fn read(data: &[u8], extension: &str) {
    let dir = std::env::temp_dir().join(format!("iep-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join(format!("input.{extension}"));
    std::fs::write(&path, data).unwrap();
    match iep_geom::load_mesh(&path) {
        Ok(mesh) => {
            let n = mesh.vertex_count() as u32;
            assert!(mesh.faces().iter().flatten().all(|&i| i < n));
            let _ = mesh.validate();
        }
        Err(error) => assert!(error.to_string().contains("input."), "{error}"),
    }
}
