//! Wavefront OBJ: positions (`v`) and faces (`f`), everything else ignored.
//!
//! A small reader of our own rather than `tobj`: tobj renumbers vertices in order of first use
//! and drops unreferenced ones, which would break vertex correspondence across meshes, and its
//! errors carry no line number.

use std::borrow::Cow;
use std::io::Write;
use std::path::Path;

use glam::Vec3;

use super::{Parts, fan, io_error, origin};
use crate::error::{GeomError, Result};
use crate::fs::write_atomically;
use crate::mesh::Mesh;

/// Reads an OBJ file: `v x y z` lines in order (extra components such as `w` or colours are
/// ignored) and `f` lines with 1-based or negative (relative) indices in any of the forms `i`,
/// `i/t`, `i//n`, `i/t/n`. Polygons of more than three corners are split as fans. Normals,
/// texture coordinates, groups, materials, points and lines are ignored.
///
/// Lines are read as bytes: only `v` and `f` lines must be text, so a non-UTF-8 byte in a
/// comment, group or material name (a Latin-1 `usemtl` from Windows, say) is no error. A file
/// that starts with a UTF-16 byte order mark (either endianness) is decoded first; a UTF-8
/// one is skipped. Numbers take every form Rust's `f32` parser does (`1e-3`, `1E+2`, `.5`,
/// `-0`); `inf` and `nan` parse, and the mesh then refuses them as non-finite.
///
/// Errors name the file and the line: an unparsable number or a face with fewer than three
/// corners is a [`GeomError::Parse`]; a corner that names no vertex (index 0, one past the
/// vertex list, a relative index before the first vertex) is, as in every reader, a
/// [`GeomError::InvalidMesh`] with [`crate::MeshProblem::FaceIndexOutOfRange`] (the face
/// counted in `f` lines, the vertex from 0), its origin the file and line.
pub fn read_obj(path: &Path) -> Result<Mesh> {
    let parts = read_obj_parts(path)?;
    Mesh::from_parts(
        parts.positions,
        parts.faces.unwrap_or_default(),
        &origin(path),
    )
}

/// The vertices and triangles of an OBJ file, every face corner checked, no face required.
pub(super) fn read_obj_parts(path: &Path) -> Result<Parts> {
    let bytes = std::fs::read(path).map_err(io_error(path))?;
    let text = decode(path, &bytes)?;
    let mut positions = Vec::new();
    let mut polygons: Vec<Polygon> = Vec::new();
    let mut corners: Vec<i64> = Vec::new();

    for (number, line) in text.split(|&b| b == b'\n').enumerate() {
        let line_no = number + 1;
        let parse_error = |message: String| GeomError::Parse {
            path: path.to_path_buf(),
            line: line_no,
            message,
        };
        let content = line.split(|&b| b == b'#').next().unwrap_or_default();
        let mut tokens = content
            .split(u8::is_ascii_whitespace)
            .filter(|t| !t.is_empty());
        let keyword = tokens.next();
        if !matches!(keyword, Some(b"v" | b"f")) {
            continue;
        }
        let mut words = Vec::new();
        for token in tokens {
            words.push(std::str::from_utf8(token).map_err(|_| {
                parse_error(format!(
                    "{:?} is not text (a byte that is not UTF-8)",
                    String::from_utf8_lossy(token)
                ))
            })?);
        }
        if keyword == Some(b"v") {
            let mut xyz = [0f32; 3];
            for (axis, value) in xyz.iter_mut().enumerate() {
                let token = words.get(axis).ok_or_else(|| {
                    parse_error(format!("a vertex needs three coordinates, found {axis}"))
                })?;
                *value = token
                    .parse()
                    .map_err(|_| parse_error(format!("cannot parse {token:?} as a coordinate")))?;
            }
            positions.push(Vec3::from_array(xyz));
            continue;
        }
        corners.clear();
        for token in words {
            let index_text = token.split('/').next().unwrap_or("");
            let index: i64 = index_text
                .parse()
                .map_err(|_| parse_error(format!("cannot parse {token:?} as a face corner")))?;
            // 1-based, or relative to the vertices defined so far when negative; 0 names no
            // vertex (it is the 0-based −1).
            corners.push(match index {
                i if i > 0 => i - 1,
                i if i < 0 => positions.len() as i64 + i,
                _ => -1,
            });
        }
        if corners.len() < 3 {
            return Err(parse_error(format!(
                "a face needs at least three corners, found {}",
                corners.len()
            )));
        }
        polygons.push(Polygon {
            line: line_no,
            corners: corners.clone(),
        });
    }

    // Checked once every vertex is known: a face may name a vertex defined after it.
    let mut faces = Vec::with_capacity(polygons.len());
    for (face, polygon) in polygons.iter().enumerate() {
        fan(&mut faces, face, &polygon.corners, positions.len()).map_err(|problem| {
            GeomError::InvalidMesh {
                origin: format!("{}, line {}", origin(path), polygon.line),
                problem,
            }
        })?;
    }
    Ok(Parts {
        positions,
        faces: Some(faces),
    })
}

/// The file's bytes as UTF-8-compatible text: UTF-16 (with its byte order mark) decoded, a
/// UTF-8 byte order mark skipped, anything else as it is.
fn decode<'a>(path: &Path, bytes: &'a [u8]) -> Result<Cow<'a, [u8]>> {
    let utf16 = |rest: &[u8], word: fn([u8; 2]) -> u16, name: &str| {
        let units = rest.chunks(2).map(|c| match *c {
            [a, b] => word([a, b]),
            _ => 0xD800, // an odd last byte: an unpaired surrogate, refused below
        });
        char::decode_utf16(units)
            .collect::<std::result::Result<String, _>>()
            .map(|text| Cow::Owned(text.into_bytes()))
            .map_err(|e| GeomError::Format {
                path: path.to_path_buf(),
                message: format!(
                    "invalid {name} text (it starts with a {name} byte order mark): {e}"
                ),
            })
    };
    match bytes {
        [0xFF, 0xFE, rest @ ..] => utf16(rest, u16::from_le_bytes, "UTF-16LE"),
        [0xFE, 0xFF, rest @ ..] => utf16(rest, u16::from_be_bytes, "UTF-16BE"),
        [0xEF, 0xBB, 0xBF, rest @ ..] => Ok(Cow::Borrowed(rest)),
        _ => Ok(Cow::Borrowed(bytes)),
    }
}

/// An `f` line: where it is, and its corners as 0-based indices (not yet checked).
struct Polygon {
    line: usize,
    corners: Vec<i64>,
}

/// Writes positions and faces as OBJ (1-based indices, shortest round-trip decimals),
/// atomically.
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<()> {
    write_atomically(path, |out| {
        writeln!(
            out,
            "# iep-geom: {} vertices, {} faces",
            mesh.vertex_count(),
            mesh.face_count()
        )?;
        for p in mesh.positions() {
            writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for [a, b, c] in mesh.faces() {
            writeln!(out, "f {} {} {}", a + 1, b + 1, c + 1)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::MeshProblem;

    /// `bytes` written to `m.obj` in a fresh folder, read back.
    fn read_bytes(bytes: &[u8]) -> Result<Mesh> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.obj");
        std::fs::write(&path, bytes).unwrap();
        read_obj(&path)
    }

    fn read_text(text: &str) -> Result<Mesh> {
        read_bytes(text.as_bytes())
    }

    fn parse_error_line(err: GeomError) -> (usize, String) {
        match err {
            GeomError::Parse { line, message, .. } => (line, message),
            other => panic!("expected a parse error, got {other}"),
        }
    }

    #[test]
    fn keeps_vertex_order_and_unreferenced_vertices() {
        let mesh = read_text(
            "# comment\nv 0 0 0\nv 9 9 9\nv 1 0 0 1.0\nvn 0 0 1\nv 0 1 0 0.5 0.5 0.5\n\
             vt 0 0\ng body\nusemtl skin\nf 4/1/1 1//1 3\n",
        )
        .unwrap();
        assert_eq!(mesh.vertex_count(), 4);
        assert_eq!(mesh.positions()[1], Vec3::splat(9.0));
        assert_eq!(mesh.faces(), &[[3, 0, 2]]);
        assert_eq!(mesh.validate().unreferenced_vertices, vec![1]);
    }

    #[test]
    fn quads_become_fans_and_negative_indices_are_relative() {
        let mesh = read_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n").unwrap();
        assert_eq!(mesh.faces(), &[[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn bad_coordinate_names_the_line() {
        let (line, message) = parse_error_line(read_text("v 0 0 0\nv 1 x 0\n").unwrap_err());
        assert_eq!(line, 2);
        assert!(message.contains("\"x\""), "{message}");
    }

    #[test]
    fn short_vertex_names_the_line() {
        let (line, _) = parse_error_line(read_text("v 0 0\n").unwrap_err());
        assert_eq!(line, 1);
    }

    #[test]
    fn two_corner_face_cannot_be_triangulated() {
        let (line, message) = parse_error_line(read_text("v 0 0 0\nv 1 0 0\nf 1 2\n").unwrap_err());
        assert_eq!(line, 3);
        assert!(message.contains("three corners"), "{message}");
    }

    /// The origin and the problem of an out-of-range corner.
    fn out_of_range(err: GeomError) -> (String, MeshProblem) {
        match err {
            GeomError::InvalidMesh { origin, problem } => (origin, problem),
            other => panic!("expected an invalid-mesh error, got {other:?}"),
        }
    }

    #[test]
    fn out_of_range_index_names_the_line_and_face() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n\nf 1 2 9\n";
        let (origin, problem) = out_of_range(read_text(text).unwrap_err());
        assert!(origin.ends_with("m.obj, line 6"), "{origin}");
        let expected = |face, index, vertex_count| MeshProblem::FaceIndexOutOfRange {
            face,
            index,
            vertex_count,
        };
        assert_eq!(problem, expected(1, 8, 3));
        // Index 0 (OBJ counts from 1) and a relative index before the first vertex.
        let (origin, problem) = out_of_range(read_text("v 0 0 0\nf 0 1 1\n").unwrap_err());
        assert!(origin.ends_with("line 2") && problem == expected(0, -1, 1));
        let (_, problem) = out_of_range(read_text("v 0 0 0\nf -1 -2 -3\n").unwrap_err());
        assert_eq!(problem, expected(0, -1, 1));
        // A face may name a vertex that comes after it.
        assert!(read_text("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").is_ok());
    }

    #[test]
    fn nan_vertex_and_no_faces_are_mesh_errors() {
        let err = read_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
        assert!(matches!(
            err,
            GeomError::InvalidMesh {
                problem: MeshProblem::NonFiniteCoordinate { vertex: 1, .. },
                ..
            }
        ));
        assert!(err.to_string().contains("m.obj"), "{err}");
        let err = read_text("v 0 0 0\n").unwrap_err();
        assert!(matches!(
            err,
            GeomError::InvalidMesh {
                problem: MeshProblem::NoFaces,
                ..
            }
        ));
    }

    const TRIANGLE: &str = "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n";

    #[test]
    fn non_utf8_bytes_outside_v_and_f_lines_are_no_error() {
        // A Latin-1 "é" (0xE9) in a material name and a comment, as Windows tools write them.
        let mut bytes = b"# caf\xe9\r\nmtllib m\xe9.mtl\r\nusemtl peau_\xe9\r\n".to_vec();
        bytes.extend_from_slice(TRIANGLE.as_bytes());
        let mesh = read_bytes(&bytes).unwrap();
        assert_eq!((mesh.vertex_count(), mesh.faces()), (3, &[[0, 1, 2]][..]));
        // Inside a v line it is an error naming the line.
        let (line, message) = parse_error_line(read_bytes(b"v 0 0 0\nv 1 \xe9 0\n").unwrap_err());
        assert_eq!(line, 2);
        assert!(message.contains("not UTF-8"), "{message}");
    }

    #[test]
    fn utf16_files_with_a_byte_order_mark_are_decoded() {
        let expected = read_text(TRIANGLE).unwrap();
        let units: Vec<u16> = TRIANGLE.encode_utf16().collect();
        let little: Vec<u8> = [0xFF, 0xFE]
            .into_iter()
            .chain(units.iter().flat_map(|u| u.to_le_bytes()))
            .collect();
        let big: Vec<u8> = [0xFE, 0xFF]
            .into_iter()
            .chain(units.iter().flat_map(|u| u.to_be_bytes()))
            .collect();
        for bytes in [little.clone(), big] {
            let mesh = read_bytes(&bytes).unwrap();
            assert_eq!(mesh.positions(), expected.positions());
            assert_eq!(mesh.faces(), expected.faces());
        }
        let utf8_bom: Vec<u8> = [0xEF, 0xBB, 0xBF]
            .iter()
            .chain(TRIANGLE.as_bytes())
            .copied()
            .collect();
        assert_eq!(read_bytes(&utf8_bom).unwrap().faces(), expected.faces());
        // Cut mid-character: an error that says UTF-16, not "invalid UTF-8 on line 1".
        let err = read_bytes(&little[..little.len() - 1])
            .unwrap_err()
            .to_string();
        assert!(err.contains("UTF-16LE") && err.contains("m.obj"), "{err}");
    }

    #[test]
    fn every_number_form_parses_and_non_finite_ones_are_refused() {
        let mesh = read_text("v 1e-3 1E+2 .5\nv -0 +2 3.\nv 0 1 -1.5e0\nf 1 2 3\n").unwrap();
        assert_eq!(mesh.positions()[0], Vec3::new(1e-3, 100.0, 0.5));
        assert_eq!(mesh.positions()[1], Vec3::new(-0.0, 2.0, 3.0));
        for bad in ["inf", "-inf", "NaN", "1e39"] {
            let err = read_text(&format!("v 0 0 0\nv 1 {bad} 0\nv 0 1 0\nf 1 2 3\n")).unwrap_err();
            assert!(
                matches!(
                    err,
                    GeomError::InvalidMesh {
                        problem: MeshProblem::NonFiniteCoordinate { vertex: 1, .. },
                        ..
                    }
                ),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sphere.obj");
        let mesh = crate::primitives::icosphere(2);
        write_obj(&path, &mesh).unwrap();
        let back = read_obj(&path).unwrap();
        assert_eq!(back.positions(), mesh.positions());
        assert_eq!(back.faces(), mesh.faces());
    }
}
