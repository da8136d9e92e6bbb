//! A real window under Xvfb (Mesa's software Vulkan): the viewer starts, shows the three views
//! with the result (the bundled model's, or the geometric method's with no model at all),
//! captures its own window and closes.

mod common;

use std::process::Command;

use common::{assert_lit_mesh, asset, coverage, model};
use iep_viewer::render::BACKGROUND;

#[test]
fn the_window_shows_three_lit_views_with_the_model() {
    three_lit_views(&[
        "--method".as_ref(),
        "model".as_ref(),
        "--model".as_ref(),
        model().as_os_str(),
    ]);
}

#[test]
fn the_window_shows_the_geometric_result_without_a_model() {
    three_lit_views(&["--no-model".as_ref()]);
}

/// Runs the window with `args` on the bundled a and b and checks its three views.
fn three_lit_views(args: &[&std::ffi::OsStr]) {
    let out = tempfile::tempdir().unwrap();
    let png = out.path().join("window.png");
    let runtime = out.path().join("xdg");
    std::fs::create_dir(&runtime).unwrap();
    std::fs::set_permissions(
        &runtime,
        std::os::unix::fs::PermissionsExt::from_mode(0o700),
    )
    .unwrap();
    let run = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1600x900x24"])
        .arg(env!("CARGO_BIN_EXE_iep-viewer"))
        .arg("--window-screenshot")
        .arg(&png)
        .args(args)
        .args([asset("a.obj"), asset("b.obj")])
        .env("XDG_RUNTIME_DIR", &runtime)
        .output()
        .expect("xvfb-run (Debian package xvfb; scripts/setup.sh installs it)");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let image = image::open(&png).unwrap().to_rgba8();
    // The views: the box where the views' background colour appears.
    let is_background = |x: u32, y: u32| {
        let p = image.get_pixel(x, y).0;
        p[..3]
            .iter()
            .zip(BACKGROUND)
            .all(|(a, b)| a.abs_diff(b) <= 3)
    };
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
    let views = image::imageops::crop_imm(&image, x0, y0, x1 - x0, y1 - y0).to_image();
    let third = views.width() / 3;
    for i in 0..3 {
        let c = coverage(&views, i * third, (i + 1) * third, BACKGROUND);
        assert_lit_mesh(&c, &format!("window view {i}"));
    }
}
