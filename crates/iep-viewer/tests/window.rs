//! A real window under Xvfb (Mesa's software Vulkan): the viewer starts, shows the three views
//! with the result (the bundled model's, or the geometric method's with no model at all),
//! captures its own window and closes.

mod common;

use std::path::Path;
use std::process::Command;

use common::{assert_lit_mesh, asset, coverage, model, views_box};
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

#[test]
fn a_short_soak_leaves_no_request_unanswered() {
    let out = tempfile::tempdir().unwrap();
    let run = run_window(
        out.path(),
        &["--no-model".as_ref(), "--soak".as_ref(), "5".as_ref()],
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    let report = stdout
        .lines()
        .find(|l| l.starts_with("soak: "))
        .unwrap_or_else(|| panic!("no soak report in {stdout:?}"));
    let count = |what: &str| -> u64 {
        let before = report.split(what).next().unwrap();
        before.rsplit(", ").next().unwrap().trim().parse().unwrap()
    };
    assert!(count(" requests") > 10, "{report}");
    assert_eq!(count(" unanswered"), 0, "{report}");
}

/// Runs the window under Xvfb with `args` on the bundled a and b, its runtime folder in `out`;
/// returns its output (the run succeeded).
fn run_window(out: &Path, args: &[&std::ffi::OsStr]) -> std::process::Output {
    let runtime = out.join("xdg");
    std::fs::create_dir(&runtime).unwrap();
    std::fs::set_permissions(
        &runtime,
        std::os::unix::fs::PermissionsExt::from_mode(0o700),
    )
    .unwrap();
    let run = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1600x900x24"])
        .arg(env!("CARGO_BIN_EXE_iep-viewer"))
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
    run
}

/// Runs the window with `args` on the bundled a and b and checks its three views.
fn three_lit_views(args: &[&std::ffi::OsStr]) {
    let out = tempfile::tempdir().unwrap();
    let png = out.path().join("window.png");
    let mut all = vec!["--window-screenshot".as_ref(), png.as_os_str()];
    all.extend_from_slice(args);
    run_window(out.path(), &all);
    let image = image::open(&png).unwrap().to_rgba8();
    let views = views_box(&image);
    let third = views.width() / 3;
    for i in 0..3 {
        let c = coverage(&views, i * third, (i + 1) * third, BACKGROUND);
        assert_lit_mesh(&c, &format!("window view {i}"));
    }
}
