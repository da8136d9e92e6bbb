//! Shared by the viewer's tests: the fixture model, pixel checks and mesh distances.
#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};

use iep_geom::Mesh;
use image::RgbaImage;

pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// The bundled model (assets/model.pt, trained and exported by python-train; assets/README.md
/// says how).
pub fn model() -> PathBuf {
    asset("model.pt")
}

pub fn asset(name: &str) -> PathBuf {
    Path::new(ROOT).join("assets").join(name)
}

/// How much of a region is mesh rather than background, and how much the mesh's shading varies.
#[derive(Debug)]
pub struct Coverage {
    /// Fraction of pixels that are not background.
    pub foreground: f64,
    /// Standard deviation of the foreground's luminance (0–255).
    pub shading_std: f64,
}

fn near(a: [u8; 3], b: [u8; 3], tolerance: u8) -> bool {
    a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= tolerance)
}

/// Coverage of the columns `x0..x1` of `image`, background `[r, g, b]` (±3 levels).
pub fn coverage(image: &RgbaImage, x0: u32, x1: u32, background: [u8; 3]) -> Coverage {
    let mut lum = Vec::new();
    let mut total = 0usize;
    for y in 0..image.height() {
        for x in x0..x1 {
            let p = image.get_pixel(x, y).0;
            total += 1;
            if !near([p[0], p[1], p[2]], background, 3) {
                lum.push(
                    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]),
                );
            }
        }
    }
    let mean = lum.iter().sum::<f64>() / lum.len().max(1) as f64;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len().max(1) as f64;
    Coverage {
        foreground: lum.len() as f64 / total.max(1) as f64,
        shading_std: var.sqrt(),
    }
}

/// Asserts that a region holds a lit mesh: enough foreground, and shading that varies.
pub fn assert_lit_mesh(c: &Coverage, what: &str) {
    assert!(c.foreground > 0.03, "{what}: almost no mesh ({c:?})");
    assert!(c.foreground < 0.9, "{what}: no background left ({c:?})");
    assert!(c.shading_std > 8.0, "{what}: flat, unlit colour ({c:?})");
}

/// The fraction of pixels that differ by more than 8 levels in some channel.
pub fn changed_fraction(a: &RgbaImage, b: &RgbaImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let changed = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 8))
        .count();
    changed as f64 / (a.width() * a.height()) as f64
}

/// The views of a window capture: the box where the views' background colour appears (the
/// three views side by side, titles excluded).
pub fn views_box(image: &RgbaImage) -> RgbaImage {
    let background = iep_viewer::render::BACKGROUND;
    let is_background = |x: u32, y: u32| near_rgb(image, x, y, background);
    let (mut x0, mut x1, mut y0, mut y1) = (u32::MAX, 0, u32::MAX, 0);
    for y in 0..image.height() {
        for x in 0..image.width() {
            if is_background(x, y) {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x + 1), y0.min(y), y1.max(y + 1));
            }
        }
    }
    assert!(
        x1 > x0 && x1 - x0 > image.width() / 2,
        "views span {x0}..{x1} of {}",
        image.width()
    );
    assert!(
        y1 - y0 > image.height() / 2,
        "views span rows {y0}..{y1} of {}",
        image.height()
    );
    image::imageops::crop_imm(image, x0, y0, x1 - x0, y1 - y0).to_image()
}

/// One of the three views of [`views_box`]'s crop (0: a, 1: b, 2: the result).
pub fn view(views: &RgbaImage, index: u32) -> RgbaImage {
    let third = views.width() / 3;
    image::imageops::crop_imm(views, index * third, 0, third, views.height()).to_image()
}

fn near_rgb(image: &RgbaImage, x: u32, y: u32, colour: [u8; 3]) -> bool {
    let p = image.get_pixel(x, y).0;
    near([p[0], p[1], p[2]], colour, 3)
}

/// The largest vertex distance between two meshes of one topology.
pub fn furthest(a: &Mesh, b: &Mesh) -> f32 {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

/// Asserts that two results of the default path (fitted and registered) for the same inputs
/// agree as iep-infer's tests hold them to: the fit carries a float's rounding on
/// (MODEL_CONTRACT.md), and the registration's closest-point matches are discontinuous, so a
/// vertex whose nearest face flips moves by up to a centimetre or so while the body stays
/// put: within a millimetre on average and 3 cm at every vertex.
pub fn assert_registered_alike(a: &Mesh, b: &Mesh, what: &str) {
    let mean = a
        .positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
        .sum::<f32>()
        / a.vertex_count() as f32;
    let max = furthest(a, b);
    assert!(
        mean < 1e-3 && max < 3e-2,
        "{mean} m on average, {max} m at most from {what}"
    );
}
