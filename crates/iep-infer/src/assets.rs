//! Finding the bundled files (the model, the sample meshes) at run time, not at compile time:
//! an executable copied elsewhere finds the `assets/` beside it.

use std::path::{Path, PathBuf};

use crate::error::{InferError, Result};

/// The bundled file `name` (`model.pt`, `a.obj`, …). It is looked for in `assets/` beside the
/// running executable and in each folder above it (so that an executable built in a checkout,
/// `target/release/iep`, finds the checkout's `assets/`), then in `assets/` of the working
/// folder. The error lists every place looked.
///
/// ```
/// let missing = iep_infer::bundled("no-such-file.xyz").unwrap_err().to_string();
/// assert!(missing.starts_with("there is no bundled no-such-file.xyz: looked in "));
/// assert!(missing.contains("assets/no-such-file.xyz"));
/// ```
pub fn bundled(name: &str) -> Result<PathBuf> {
    let beside_executable = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf));
    let candidates = beside_executable
        .iter()
        .flat_map(|dir| dir.ancestors())
        .map(|dir| dir.join("assets").join(name))
        .chain(std::iter::once(Path::new("assets").join(name)));
    let mut looked = Vec::new();
    for candidate in candidates {
        if candidate.is_file() {
            return Ok(candidate);
        }
        looked.push(candidate);
    }
    Err(InferError::MissingAsset {
        name: name.to_string(),
        looked,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_checkouts_assets_from_an_executable_inside_it() {
        // This test runs from target/…/deps/, inside a checkout (the target folder may be
        // another checkout's, so the contents are compared, not the paths).
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let found = bundled("a.obj").unwrap();
        assert!(found.ends_with("assets/a.obj"), "{}", found.display());
        assert_eq!(
            std::fs::read(found).unwrap(),
            std::fs::read(root.join("assets/a.obj")).unwrap()
        );
    }

    #[test]
    fn a_missing_file_lists_the_places_looked() {
        let Err(InferError::MissingAsset { name, looked }) = bundled("missing.pt") else {
            panic!("found a file that does not exist");
        };
        assert_eq!(name, "missing.pt");
        assert_eq!(looked.last(), Some(&Path::new("assets").join("missing.pt")));
        let exe = std::env::current_exe().unwrap();
        assert_eq!(
            looked[0],
            exe.parent().unwrap().join("assets").join("missing.pt")
        );
    }
}
