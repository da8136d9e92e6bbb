//! Writing files so that nothing the user had is lost: every writer of the workspace goes
//! through [`write_atomically`].

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::io::io_error;

/// The name prefix of [`write_atomically`]'s temporary files: one that remains was left by a
/// writer killed mid-write (SIGKILL, power loss) and holds nothing anyone needs
/// ([`remove_partial_files`]).
pub const PARTIAL_PREFIX: &str = ".iep-partial-";

/// Writes through `body` into a temporary file beside `path` (named [`PARTIAL_PREFIX`]…),
/// then renames it over `path`, so that an existing file is never left half-written: a failed
/// write keeps it as it was. The result gets the permissions of the file it replaces, or 0644
/// for a new one. Errors name `path`.
///
/// ```
/// use std::io::Write;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("note.txt");
/// iep_geom::fs::write_atomically(&path, |out| out.write_all(b"hello")).unwrap();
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
    let mut temp = tempfile::Builder::new()
        .prefix(PARTIAL_PREFIX)
        .tempfile_in(&dir)
        .map_err(io_error(path))?;
    {
        let mut out = BufWriter::new(temp.as_file_mut());
        body(&mut out).map_err(io_error(path))?;
        out.flush().map_err(io_error(path))?;
    }
    keep_permissions(path, temp.as_file())?;
    temp.as_file().sync_all().map_err(io_error(path))?;
    temp.persist(path).map_err(|e| io_error(path)(e.error))?;
    Ok(())
}

/// Removes the temporary files a killed [`write_atomically`] left in `dir` (its own files
/// only, by [`PARTIAL_PREFIX`]); returns how many. A missing folder has none.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// std::fs::write(dir.path().join(".iep-partial-x1"), b"half").unwrap();
/// std::fs::write(dir.path().join("kept.obj"), b"whole").unwrap();
/// assert_eq!(iep_geom::fs::remove_partial_files(dir.path()).unwrap(), 1);
/// assert!(dir.path().join("kept.obj").exists());
/// ```
pub fn remove_partial_files(dir: &Path) -> Result<usize> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(io_error(dir)(e)),
    };
    let mut removed = 0;
    for entry in entries {
        let path = entry.map_err(io_error(dir))?.path();
        let partial = path
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with(PARTIAL_PREFIX));
        if partial && path.is_file() {
            std::fs::remove_file(&path).map_err(io_error(&path))?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// A temporary file is private (0600 on Unix); the result gets the permissions of the file it
/// replaces, or the usual 0644 for a new one.
#[cfg(unix)]
fn keep_permissions(path: &Path, temp: &File) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let permissions = match std::fs::metadata(path) {
        Ok(existing) => existing.permissions(),
        Err(_) => std::fs::Permissions::from_mode(0o644),
    };
    temp.set_permissions(permissions).map_err(io_error(path))
}

/// Elsewhere the temporary file's permissions are the platform's defaults already.
#[cfg(not(unix))]
fn keep_permissions(_path: &Path, _temp: &File) -> Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::save_mesh;

    #[test]
    #[cfg(unix)]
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
