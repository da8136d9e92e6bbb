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
pub mod controls;
pub mod error;
pub mod headless;
pub mod inference;
pub mod offscreen;
pub mod render;
pub mod role;
pub mod scene;
pub mod views;
pub mod worker;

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

/// Writes `frames` as an animated GIF that loops forever, `fps` frames a second, atomically
/// (see [`iep_geom::fs::write_atomically`]); GIF counts time in hundredths of a second. It keeps 256 colours a frame: enough for shaded
/// meshes on a plain background.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("blink.gif");
/// let frames = [image::Rgba([255, 0, 0, 255]), image::Rgba([0, 0, 255, 255])]
///     .map(|c| image::RgbaImage::from_pixel(8, 8, c));
/// iep_viewer::save_gif(&path, &frames, 2.0).unwrap();
/// assert_eq!(&std::fs::read(&path).unwrap()[..6], b"GIF89a");
/// ```
pub fn save_gif(path: &Path, frames: &[image::RgbaImage], fps: f32) -> iep_geom::Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    if !(fps.is_finite() && fps > 0.0) {
        return Err(iep_geom::GeomError::InvalidArgument(format!(
            "{}: frames a second must be positive, not {fps}",
            path.display()
        )));
    }
    let delay =
        image::Delay::from_saturating_duration(std::time::Duration::from_secs_f32(1.0 / fps));
    iep_geom::fs::write_atomically(path, |out| {
        // Speed 10 of 1–30: a good palette at a few milliseconds a frame.
        let mut encoder = GifEncoder::new_with_speed(out, 10);
        encoder
            .set_repeat(Repeat::Infinite)
            .map_err(std::io::Error::other)?;
        encoder
            .encode_frames(
                frames
                    .iter()
                    .map(|f| image::Frame::from_parts(f.clone(), 0, 0, delay)),
            )
            .map_err(std::io::Error::other)
    })
}
