//! Reading and writing meshes: OBJ and PLY, chosen by the file's extension.
//!
//! Vertex order is kept exactly as in the file, unreferenced vertices included: across meshes
//! of one topology, vertex `i` is the correspondence. Writes are atomic (a temporary file in
//! the same folder, then a rename), so an interrupted write never leaves half a mesh.

mod obj;
mod ply;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub use obj::{read_obj, write_obj};
pub use ply::{PlyEncoding, read_ply, write_ply};

use crate::error::{GeomError, Result};
use crate::mesh::Mesh;

/// Reads an `.obj` or `.ply` mesh (extension case-insensitive).
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// # let path = dir.path().join("tri.obj");
/// std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
/// let mesh = iep_geom::load_mesh(&path).unwrap();
/// assert_eq!((mesh.vertex_count(), mesh.face_count()), (3, 1));
/// ```
pub fn load_mesh(path: impl AsRef<Path>) -> Result<Mesh> {
    let path = path.as_ref();
    match MeshFormat::of(path)? {
        MeshFormat::Obj => read_obj(path),
        MeshFormat::Ply => read_ply(path),
    }
}

/// Writes a mesh as `.obj` or `.ply` (binary little-endian) by the extension, atomically.
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let mesh = iep_geom::primitives::icosphere(1);
/// let path = dir.path().join("sphere.ply");
/// iep_geom::save_mesh(&path, &mesh).unwrap();
/// assert_eq!(iep_geom::load_mesh(&path).unwrap().positions(), mesh.positions());
/// ```
pub fn save_mesh(path: impl AsRef<Path>, mesh: &Mesh) -> Result<()> {
    let path = path.as_ref();
    match MeshFormat::of(path)? {
        MeshFormat::Obj => write_obj(path, mesh),
        MeshFormat::Ply => write_ply(path, mesh, PlyEncoding::BinaryLittleEndian),
    }
}

enum MeshFormat {
    Obj,
    Ply,
}

impl MeshFormat {
    fn of(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(Self::Obj),
            Some("ply") => Ok(Self::Ply),
            _ => Err(GeomError::Format {
                path: path.to_path_buf(),
                message: "unknown mesh format: the extension must be .obj or .ply".into(),
            }),
        }
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> GeomError + '_ {
    move |error| GeomError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn open(path: &Path) -> Result<File> {
    File::open(path).map_err(io_error(path))
}

/// Writes through `body` into a temporary file beside `path`, then renames it over `path`, so
/// that an existing file is never left half-written: a failed write keeps it as it was. The
/// result gets the permissions of the file it replaces, or 0644 for a new one. Errors name
/// `path`.
///
/// ```
/// use std::io::Write;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("note.txt");
/// iep_geom::io::write_atomically(&path, |out| out.write_all(b"hello")).unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"hello");
/// ```
pub fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut temp = tempfile::NamedTempFile::new_in(&dir).map_err(io_error(path))?;
    {
        let mut out = BufWriter::new(temp.as_file_mut());
        body(&mut out).map_err(io_error(path))?;
        out.flush().map_err(io_error(path))?;
    }
    // A temporary file is private (0600); the result gets the permissions of the file it
    // replaces, or the usual 0644 for a new one.
    let permissions = match std::fs::metadata(path) {
        Ok(existing) => existing.permissions(),
        Err(_) => std::os::unix::fs::PermissionsExt::from_mode(0o644),
    };
    temp.as_file()
        .set_permissions(permissions)
        .map_err(io_error(path))?;
    temp.as_file().sync_all().map_err(io_error(path))?;
    temp.persist(path).map_err(|e| io_error(path)(e.error))?;
    Ok(())
}

fn origin(path: &Path) -> String {
    path.display().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_extension_is_an_error_naming_the_file() {
        let err = load_mesh("body.stl").unwrap_err().to_string();
        assert!(
            err.contains("body.stl") && err.contains(".obj or .ply"),
            "{err}"
        );
    }

    #[test]
    fn missing_file_is_an_io_error_naming_the_file() {
        let err = load_mesh("/nonexistent/body.obj").unwrap_err();
        assert!(matches!(err, GeomError::Io { .. }));
        assert!(err.to_string().contains("/nonexistent/body.obj"));
    }

    #[test]
    fn write_into_missing_folder_fails_cleanly() {
        let mesh = crate::primitives::grid(1, 1, 1.0);
        let err = save_mesh("/nonexistent/dir/out.obj", &mesh).unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent/dir/out.obj"),
            "{err}"
        );
    }

    #[test]
    fn written_files_are_readable_and_keep_replaced_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let mesh = crate::primitives::grid(1, 1, 1.0);
        let path = dir.path().join("new.obj");
        save_mesh(&path, &mesh).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&path), 0o644);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        save_mesh(&path, &mesh).unwrap();
        assert_eq!(mode(&path), 0o640);
    }

    #[test]
    fn failed_write_keeps_the_previous_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("keep.obj");
        std::fs::write(&path, "previous").unwrap();
        let err = write_atomically(&path, |_| Err(std::io::Error::other("disk full")));
        assert!(err.is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "previous");
        // No temporary file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
