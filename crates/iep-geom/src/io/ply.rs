//! Stanford PLY through `ply-rs-bw`: ASCII and binary, the `vertex` element's `x y z` and the
//! `face` element's `vertex_indices` (or `vertex_index`) lists.

use std::io::BufReader;
use std::path::Path;

use glam::Vec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{
    Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyDef, PropertyType,
    ScalarType,
};
use ply_rs_bw::writer::Writer;

use super::{Parts, fan, open, origin};
use crate::error::{GeomError, Result};
use crate::fs::write_atomically;
use crate::mesh::Mesh;

/// The payload encoding of a written PLY file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Text, one element a line.
    Ascii,
    /// Binary little-endian (what FAUST ships).
    BinaryLittleEndian,
}

/// Reads a PLY mesh (ASCII, binary little- or big-endian). Polygons are split as fans.
///
/// Errors name the file, and the line for ASCII files and headers; faces are named by index.
pub fn read_ply(path: &Path) -> Result<Mesh> {
    let Parts { positions, faces } = read_ply_parts(path)?;
    let faces = faces.ok_or_else(|| GeomError::Format {
        path: path.to_path_buf(),
        message: format!(
            "a point set ({} vertices, no `face` element), where a mesh is needed",
            positions.len()
        ),
    })?;
    Mesh::from_parts(positions, faces, &origin(path))
}

/// The vertices of a PLY file and its triangles where it has a `face` element (none: a point
/// set), every face corner checked.
pub(super) fn read_ply_parts(path: &Path) -> Result<Parts> {
    let mut reader = BufReader::new(open(path)?);
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut reader)
        .map_err(|e| parse_error(path, &e))?;
    let format_error = |message: String| GeomError::Format {
        path: path.to_path_buf(),
        message,
    };

    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| format_error("no `vertex` element".into()))?;
    let mut positions = Vec::with_capacity(vertices.len());
    for (v, element) in vertices.iter().enumerate() {
        let mut xyz = [0f32; 3];
        for (value, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
            *value = element
                .get(name)
                .and_then(scalar)
                .ok_or_else(|| format_error(format!("vertex {v} has no numeric `{name}`")))?
                as f32;
        }
        positions.push(Vec3::from_array(xyz));
    }

    let Some(faces_in) = ply.payload.get("face") else {
        return Ok(Parts {
            positions,
            faces: None,
        });
    };
    let mut faces = Vec::with_capacity(faces_in.len());
    for (f, element) in faces_in.iter().enumerate() {
        let corners = element
            .get("vertex_indices")
            .or_else(|| element.get("vertex_index"))
            .and_then(index_list)
            .ok_or_else(|| {
                format_error(format!("face {f} has no integer `vertex_indices` list"))
            })?;
        if corners.len() < 3 {
            return Err(format_error(format!(
                "face {f} has {} corners; a face needs at least three",
                corners.len()
            )));
        }
        fan(&mut faces, f, &corners, positions.len()).map_err(|problem| {
            GeomError::InvalidMesh {
                origin: origin(path),
                problem,
            }
        })?;
    }
    Ok(Parts {
        positions,
        faces: Some(faces),
    })
}

/// The parser's error as ours. A line of the header or of ASCII data is quoted from the file
/// (the parser's own text for it carries its internal state); binary data, which has no
/// lines, gets the parser's message.
fn parse_error(path: &Path, error: &ply_rs_bw::parser::ParseError) -> GeomError {
    /// Longer lines are cut to this many characters.
    const SHOWN: usize = 60;
    let lines: Vec<String> = std::fs::read(path)
        .unwrap_or_default()
        .split(|&b| b == b'\n')
        .map(|l| String::from_utf8_lossy(l).trim().to_string())
        .collect();
    let header_lines = lines.iter().position(|l| l == "end_header").map(|k| k + 1);
    let binary = lines.iter().any(|l| l.starts_with("format binary"));
    let binary_data = |line| binary && header_lines.is_some_and(|end| line > end);
    let Some(line) = error.line().filter(|&line| !binary_data(line)) else {
        return GeomError::Format {
            path: path.to_path_buf(),
            message: format!("cannot read the PLY data: {error}"),
        };
    };
    let message = match line.checked_sub(1).and_then(|k| lines.get(k)) {
        None => "the file ends before this line".to_string(),
        Some(text) => {
            let quoted = if text.chars().count() > SHOWN {
                format!("\"{}…\"", text.chars().take(SHOWN).collect::<String>())
            } else {
                format!("{text:?}")
            };
            match header_lines {
                _ if line == 1 => format!("a PLY file starts with the line `ply`, not {quoted}"),
                Some(end) if line > end => format!("cannot read {quoted} as the header declares"),
                _ => format!("{quoted} is not a PLY header line"),
            }
        }
    };
    GeomError::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// Writes a mesh as PLY (`float` x, y, z; `uchar`-counted `int` index lists), atomically.
pub fn write_ply(path: &Path, mesh: &Mesh, encoding: PlyEncoding) -> Result<()> {
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = match encoding {
        PlyEncoding::Ascii => Encoding::Ascii,
        PlyEncoding::BinaryLittleEndian => Encoding::BinaryLittleEndian,
    };
    ply.header.comments.push("written by iep-geom".into());
    let mut vertex = ElementDef::new("vertex".into());
    for axis in ["x", "y", "z"] {
        vertex.properties.add(PropertyDef::new(
            axis.into(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    ply.header.elements.add(vertex);
    let mut face = ElementDef::new("face".into());
    face.properties.add(PropertyDef::new(
        "vertex_indices".into(),
        PropertyType::List(ScalarType::UChar, ScalarType::Int),
    ));
    ply.header.elements.add(face);

    let vertices = mesh
        .positions()
        .iter()
        .map(|p| {
            let mut e = DefaultElement::new();
            e.insert("x".into(), Property::Float(p.x));
            e.insert("y".into(), Property::Float(p.y));
            e.insert("z".into(), Property::Float(p.z));
            e
        })
        .collect();
    let faces = mesh
        .faces()
        .iter()
        .map(|f| {
            let mut e = DefaultElement::new();
            e.insert(
                "vertex_indices".into(),
                Property::ListInt(f.iter().map(|&i| i as i32).collect()),
            );
            e
        })
        .collect();
    ply.payload.insert("vertex".into(), vertices);
    ply.payload.insert("face".into(), faces);

    write_atomically(path, |out| {
        Writer::new().write_ply(out, &mut ply).map(|_| ())
    })
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => f64::from(v),
        Property::UChar(v) => f64::from(v),
        Property::Short(v) => f64::from(v),
        Property::UShort(v) => f64::from(v),
        Property::Int(v) => f64::from(v),
        Property::UInt(v) => f64::from(v),
        Property::Float(v) => f64::from(v),
        Property::Double(v) => v,
        _ => return None,
    })
}

fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::MeshProblem;

    const HEADER: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n\
        property float y\nproperty float z\nelement face 1\n\
        property list uchar int vertex_indices\nend_header\n";

    /// The four-vertex header's binary little-endian file with these points and one face,
    /// bytes laid out by hand rather than by the writer under test.
    fn binary_ply(points: [[f32; 3]; 4], face: [i32; 3]) -> Vec<u8> {
        let mut bytes = HEADER.replace("ascii", "binary_little_endian").into_bytes();
        for c in points.iter().flatten() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
        bytes.push(3);
        for i in face {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
        bytes
    }

    fn read_bytes(bytes: &[u8]) -> Result<Mesh> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.ply");
        std::fs::write(&path, bytes).unwrap();
        read_ply(&path)
    }

    #[test]
    fn ascii_quad_is_read_as_two_triangles() {
        let text = format!("{HEADER}0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
        let mesh = read_bytes(text.as_bytes()).unwrap();
        assert_eq!(mesh.positions()[2], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(mesh.faces(), &[[0, 1, 2], [0, 2, 3]]);
    }

    /// FAUST's layout: binary little-endian, float xyz, `uchar int` lists.
    #[test]
    fn binary_little_endian_as_faust_ships() {
        let points = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 0.0, 3.0],
        ];
        let bytes = binary_ply(points, [0, 2, 3]);
        let mesh = read_bytes(&bytes).unwrap();
        assert_eq!(mesh.positions()[3], Vec3::new(0.0, 0.0, 3.0));
        assert_eq!(mesh.faces(), &[[0, 2, 3]]);
    }

    #[test]
    fn truncated_binary_payload_is_an_error_naming_the_element() {
        let mut bytes = HEADER.replace("ascii", "binary_little_endian").into_bytes();
        bytes.extend_from_slice(&[0u8; 10]);
        let err = read_bytes(&bytes).unwrap_err().to_string();
        assert!(
            err.contains("m.ply") && err.contains("end of file"),
            "{err}"
        );
        assert!(err.contains("'vertex'"), "{err}");
    }

    #[test]
    fn bad_ascii_value_names_and_quotes_the_line() {
        let text = format!("{HEADER}0 0 0\n1 zero 0\n1 1 0\n0 1 0\n3 0 1 2\n");
        match read_bytes(text.as_bytes()).unwrap_err() {
            GeomError::Parse { line, message, .. } => {
                assert_eq!(line, 11);
                assert_eq!(message, r#"cannot read "1 zero 0" as the header declares"#);
            }
            other => panic!("expected a parse error, got {other}"),
        }
        let error = read_bytes(b"plx\nformat ascii 1.0\nend_header\n").unwrap_err();
        assert!(
            error
                .to_string()
                .ends_with(r#"line 1: a PLY file starts with the line `ply`, not "plx""#),
            "{error}"
        );
    }

    #[test]
    fn bad_header_is_an_error() {
        assert!(read_bytes(b"ply\nformat nonsense 1.0\nend_header\n").is_err());
        assert!(read_bytes(b"not a ply file\n").is_err());
    }

    #[test]
    fn out_of_range_face_is_named() {
        let text = format!("{HEADER}0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 4\n");
        let err = read_bytes(text.as_bytes()).unwrap_err();
        assert!(matches!(
            err,
            GeomError::InvalidMesh {
                problem: MeshProblem::FaceIndexOutOfRange {
                    face: 0,
                    index: 4,
                    ..
                },
                ..
            }
        ));
    }

    #[test]
    fn a_two_corner_face_cannot_be_triangulated() {
        let text = format!("{HEADER}0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 1\n");
        let err = read_bytes(text.as_bytes()).unwrap_err().to_string();
        assert!(err.contains("face 0 has 2 corners"), "{err}");
    }

    #[test]
    fn infinite_coordinate_is_named() {
        // ASCII `inf` is already a parse error (line named); binary carries a real infinity.
        let points = [
            [0.0, 0.0, 0.0],
            [1.0, f32::INFINITY, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let bytes = binary_ply(points, [0, 1, 2]);
        let err = read_bytes(&bytes).unwrap_err();
        assert!(
            matches!(
                err,
                GeomError::InvalidMesh {
                    problem: MeshProblem::NonFiniteCoordinate { vertex: 1, .. },
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn missing_vertex_element_is_a_format_error() {
        let text = "ply\nformat ascii 1.0\nelement face 0\n\
            property list uchar int vertex_indices\nend_header\n";
        let err = read_bytes(text.as_bytes()).unwrap_err();
        assert!(err.to_string().contains("no `vertex` element"), "{err}");
    }

    /// Big-endian, `uint8 int32` and `ushort uint` index lists, `double` coordinates with
    /// normals and colours beside them, and `vertex_index` for the list's name.
    #[test]
    fn big_endian_other_list_types_and_extra_properties() {
        for (count, index, width) in [
            ("uint8", "int32", 4),
            ("ushort", "uint", 4),
            ("uchar", "short", 2),
        ] {
            let header = format!(
                "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\n\
                 property double y\nproperty double z\nproperty float nx\nproperty uchar red\n\
                 element face 1\nproperty list {count} {index} vertex_index\nend_header\n"
            );
            let mut bytes = header.into_bytes();
            for p in [[0.0f64, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]] {
                p.iter()
                    .for_each(|c| bytes.extend_from_slice(&c.to_be_bytes()));
                bytes.extend_from_slice(&0.5f32.to_be_bytes());
                bytes.push(200);
            }
            match count {
                "ushort" => bytes.extend_from_slice(&3u16.to_be_bytes()),
                _ => bytes.push(3),
            }
            for i in [2u32, 1, 0] {
                bytes.extend_from_slice(&i.to_be_bytes()[4 - width..]);
            }
            let mesh = read_bytes(&bytes).unwrap_or_else(|e| panic!("{count} {index}: {e}"));
            assert_eq!(mesh.positions()[2], Vec3::new(0.0, 2.0, 0.0));
            assert_eq!(mesh.faces(), &[[2, 1, 0]]);
        }
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nproperty uchar red\nproperty uchar green\nelement face 1\n\
            property list int int vertex_indices\nend_header\n0 0 0 1 2\n1 0 0 3 4\n0 1 0 5 6\n3 0 1 2\n";
        assert_eq!(read_bytes(text.as_bytes()).unwrap().faces(), &[[0, 1, 2]]);
    }

    #[test]
    fn a_point_set_is_refused_where_a_mesh_is_needed() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
            property float z\nend_header\n0 0 0\n1 0 0\n";
        let err = read_bytes(text.as_bytes()).unwrap_err().to_string();
        assert!(
            err.contains("a point set (2 vertices, no `face` element)") && err.contains("m.ply"),
            "{err}"
        );
    }

    #[test]
    fn both_encodings_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = crate::primitives::icosphere(2);
        for encoding in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian] {
            let path = dir.path().join(format!("{encoding:?}.ply"));
            write_ply(&path, &mesh, encoding).unwrap();
            let back = read_ply(&path).unwrap();
            assert_eq!(back.positions(), mesh.positions());
            assert_eq!(back.faces(), mesh.faces());
        }
    }
}
