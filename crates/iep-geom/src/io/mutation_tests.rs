//! Both readers on real files mutated at random (bytes flipped, the file cut short, lines
//! duplicated or dropped): every case is a mesh whose faces all name its vertices, or a typed
//! error that names the file; never a panic.

use proptest::prelude::*;

use super::{PlyEncoding, load_mesh, write_obj, write_ply};
use crate::primitives;

/// The seed files: a sphere as OBJ, ASCII PLY and binary PLY, and the bundled benchmark body's
/// first 20 kB of lines (a real OBJ from our generator, cut to keep cases fast).
fn seeds() -> Vec<(&'static str, Vec<u8>)> {
    let dir = tempfile::tempdir().unwrap();
    let mesh = primitives::icosphere(1);
    let obj = dir.path().join("s.obj");
    let ascii = dir.path().join("a.ply");
    let binary = dir.path().join("b.ply");
    write_obj(&obj, &mesh).unwrap();
    write_ply(&ascii, &mesh, PlyEncoding::Ascii).unwrap();
    write_ply(&binary, &mesh, PlyEncoding::BinaryLittleEndian).unwrap();
    let body = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/a.obj")).unwrap();
    let cut = body.len().min(20_000);
    let lines_end = body[..cut].iter().rposition(|&b| b == b'\n').unwrap_or(cut);
    vec![
        ("obj", std::fs::read(&obj).unwrap()),
        ("ply", std::fs::read(&ascii).unwrap()),
        ("ply", std::fs::read(&binary).unwrap()),
        ("obj", body[..lines_end].to_vec()),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip { at: usize, mask: u8 },
    Truncate { at: usize },
    DuplicateLine { line: usize },
    DropLine { line: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1u8..=255).prop_map(|(at, mask)| Mutation::Flip { at, mask }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        any::<usize>().prop_map(|line| Mutation::DuplicateLine { line }),
        any::<usize>().prop_map(|line| Mutation::DropLine { line }),
    ]
}

fn apply(bytes: &[u8], mutation: &Mutation) -> Vec<u8> {
    let mut lines: Vec<&[u8]> = bytes.split_inclusive(|&b| b == b'\n').collect();
    match *mutation {
        Mutation::Flip { at, mask } => {
            let mut out = bytes.to_vec();
            let i = at % out.len();
            out[i] ^= mask;
            out
        }
        Mutation::Truncate { at } => bytes[..at % bytes.len()].to_vec(),
        Mutation::DuplicateLine { line } => {
            let i = line % lines.len();
            lines.insert(i, lines[i]);
            lines.concat()
        }
        Mutation::DropLine { line } => {
            lines.remove(line % lines.len());
            lines.concat()
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn a_mutated_file_is_a_valid_mesh_or_a_typed_error(
        seed in 0usize..4,
        mutations in proptest::collection::vec(mutation(), 1..4),
    ) {
        let seeds = seeds();
        let (extension, original) = &seeds[seed];
        let bytes = mutations.iter().fold(original.clone(), |b, m| if b.is_empty() { b } else { apply(&b, m) });
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(format!("m.{extension}"));
        std::fs::write(&path, &bytes).unwrap();
        match load_mesh(&path) {
            Ok(mesh) => {
                let n = mesh.vertex_count() as u32;
                prop_assert!(mesh.faces().iter().flatten().all(|&i| i < n));
                prop_assert!(mesh.positions().iter().all(|p| p.is_finite()));
                let _ = mesh.validate();
            }
            Err(error) => prop_assert!(error.to_string().contains("m."), "{error}"),
        }
    }
}
