#![no_main]
//! `Mesh::new` and `validate` on arbitrary positions and faces: the first byte says how many
//! vertices, then 12 bytes a vertex (three `f32`), then 12 bytes a face (three `u32`, reduced
//! to a little past the vertex count so that both valid and out-of-range corners occur).

use glam::Vec3;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&count, rest)) = data.split_first() else {
        return;
    };
    let count = usize::from(count);
    if rest.len() < 12 * count {
        return;
    }
    let (head, tail) = rest.split_at(12 * count);
    let word = |b: &[u8]| [b[0], b[1], b[2], b[3]];
    let positions = head
        .chunks_exact(12)
        .map(|c| {
            Vec3::new(
                f32::from_le_bytes(word(c)),
                f32::from_le_bytes(word(&c[4..])),
                f32::from_le_bytes(word(&c[8..])),
            )
        })
        .collect();
    let faces = tail
        .chunks_exact(12)
        .map(|c| [0, 4, 8].map(|k| u32::from_le_bytes(word(&c[k..])) % (count as u32 + 2)))
        .collect();
    if let Ok(mesh) = iep_geom::Mesh::new(positions, faces) {
        let report = mesh.validate();
        assert!(
            report
                .degenerate_faces
                .iter()
                .all(|&f| f < mesh.face_count())
        );
        let _ = mesh.topology();
    }
});
