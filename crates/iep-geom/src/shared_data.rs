//! The shared data folder for tests: meshes made elsewhere, which the repository never carries,
//! read from `../shared/data` beside the checkout or from `$IEP_SHARED_DATA`.

use std::path::PathBuf;

/// The shared data folder's `relative` file, or none (and a line saying so) where it is absent.
pub(crate) fn shared_file(relative: &str) -> Option<PathBuf> {
    let root = std::env::var_os("IEP_SHARED_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
        PathBuf::from,
    );
    let path = root.join(relative);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!(
            "skipped: {} is absent (meshes made elsewhere are not in the repository)",
            path.display()
        );
        None
    }
}
