//! # iep-viewer
//!
//! Three linked views of pose transfer: the pose source (a), the shape source (b) and the
//! result (b in a's pose), with live sliders over the latent pose code, per-vertex colour maps
//! from iep-geom, and one renderer for the window, offscreen screenshots and the tests.
//!
//! - [`scene`]: the meshes, the latent-code controls and the colour maps (no GPU).
//! - [`inference`]: the model on a background thread that answers the newest request.
//! - [`camera`], [`render`], [`views`]: the orbit camera and our own wgpu passes, one colour
//!   and depth texture per view.
//! - [`offscreen`]: one frame without a window (`iep-viewer --screenshot`).
//! - [`app`]: the eframe window.
//!
//! ```
//! use iep_viewer::role::Role;
//! use iep_viewer::scene::{ColourMap, Loaded, Scene};
//! let sphere = std::sync::Arc::new(iep_geom::primitives::icosphere(2));
//! let loaded = Loaded { mesh: sphere, path: "sphere".into() };
//! let scene = Scene { pose: loaded.clone(), shape: loaded, result: None };
//! let ranking = scene.colouring(ColourMap::Ranking, Role::Shape);
//! assert_eq!(ranking.colours.len(), 162);
//! ```

pub mod app;
pub mod camera;
pub mod colormap;
pub mod headless;
pub mod inference;
pub mod offscreen;
pub mod render;
pub mod role;
pub mod scene;
pub mod views;

use std::path::Path;

/// Writes a PNG atomically (see [`iep_geom::fs::write_atomically`]): an existing file is never
/// left half-written.
pub fn save_png(path: &Path, image: &image::RgbaImage) -> iep_geom::Result<()> {
    iep_geom::fs::write_atomically(path, |out| {
        image
            .write_to(out, image::ImageFormat::Png)
            .map_err(std::io::Error::other)
    })
}
