//! Wavefront OBJ: positions (`v`) and faces (`f`), everything else ignored.
//!
//! A small reader of our own rather than `tobj`: tobj renumbers vertices in order of first use
//! and drops unreferenced ones, which would break vertex correspondence across meshes, and its
//! errors carry no line number.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;

use glam::Vec3;

use super::{open, origin, write_atomically};
use crate::error::{GeomError, Result};
use crate::mesh::Mesh;

/// Reads an OBJ file: `v x y z` lines in order (extra components such as `w` or colours are
/// ignored) and `f` lines with 1-based or negative (relative) indices in any of the forms `i`,
/// `i/t`, `i//n`, `i/t/n`. Polygons of more than three corners are split as fans. Normals,
/// texture coordinates, groups, materials, points and lines are ignored.
///
/// Errors name the file and the line: an unparsable number, a face with fewer than three
/// corners, an index of 0 or one past the vertex list.
pub fn read_obj(path: &Path) -> Result<Mesh> {
    let reader = BufReader::new(open(path)?);
    let mut positions = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    // The line of each face, so that an out-of-range index found at the end can be located.
    let mut face_lines: Vec<usize> = Vec::new();
    let mut corners: Vec<i64> = Vec::new();

    for (number, line) in reader.lines().enumerate() {
        let line_no = number + 1;
        let parse_error = |message: String| GeomError::Parse {
            path: path.to_path_buf(),
            line: line_no,
            message,
        };
        let line = line.map_err(|e| parse_error(format!("cannot read the line: {e}")))?;
        let content = line.split('#').next().unwrap_or("");
        let mut tokens = content.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let mut xyz = [0f32; 3];
                for (axis, value) in xyz.iter_mut().enumerate() {
                    let token = tokens.next().ok_or_else(|| {
                        parse_error(format!("a vertex needs three coordinates, found {axis}"))
                    })?;
                    *value = token.parse().map_err(|_| {
                        parse_error(format!("cannot parse {token:?} as a coordinate"))
                    })?;
                }
                positions.push(Vec3::from_array(xyz));
            }
            Some("f") => {
                corners.clear();
                for token in tokens {
                    let index_text = token.split('/').next().unwrap_or("");
                    let index: i64 = index_text.parse().map_err(|_| {
                        parse_error(format!("cannot parse {token:?} as a face corner"))
                    })?;
                    let resolved = match index {
                        0 => return Err(parse_error("face index 0 (OBJ counts from 1)".into())),
                        i if i > 0 => i - 1,
                        i => positions.len() as i64 + i,
                    };
                    if resolved < 0 || resolved > i64::from(u32::MAX) {
                        return Err(parse_error(format!(
                            "face index {index} does not name a vertex ({} defined so far)",
                            positions.len()
                        )));
                    }
                    corners.push(resolved);
                }
                if corners.len() < 3 {
                    return Err(parse_error(format!(
                        "a face needs at least three corners, found {}",
                        corners.len()
                    )));
                }
                for i in 1..corners.len() - 1 {
                    faces.push([corners[0], corners[i], corners[i + 1]].map(|c| c as u32));
                    face_lines.push(line_no);
                }
            }
            _ => {}
        }
    }

    if let Some((face, bad)) = faces.iter().enumerate().find_map(|(f, corners)| {
        corners
            .iter()
            .find(|&&c| c as usize >= positions.len())
            .map(|&c| (f, c))
    }) {
        return Err(GeomError::Parse {
            path: path.to_path_buf(),
            line: face_lines[face],
            message: format!(
                "face refers to vertex {} but the file has {} vertices",
                bad as u64 + 1,
                positions.len()
            ),
        });
    }
    Mesh::from_parts(positions, faces, &origin(path))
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

    fn read_text(text: &str) -> Result<Mesh> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.obj");
        std::fs::write(&path, text).unwrap();
        read_obj(&path)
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

    #[test]
    fn out_of_range_index_names_the_line() {
        let (line, message) = parse_error_line(
            read_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n\nf 1 2 9\n").unwrap_err(),
        );
        assert_eq!(line, 6);
        assert!(
            message.contains("vertex 9") && message.contains("3 vertices"),
            "{message}"
        );
        let (line, _) = parse_error_line(read_text("v 0 0 0\nf 0 1 1\n").unwrap_err());
        assert_eq!(line, 2);
        let (line, _) = parse_error_line(read_text("v 0 0 0\nf -1 -2 -3\n").unwrap_err());
        assert_eq!(line, 2);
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
