"""End to end: the README's main job, the viewer with no arguments (the bundled
sample meshes, which share faces, so the geometric transfer; the bundled model loaded beside
it), opens its window under Xvfb, shows the result, captures the window and closes; without a
display it says what to do; headless, `--screenshot` renders the same scene."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from executables import executable
from PIL import Image

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def env(tmp_path: Path) -> dict[str, str]:
    runtime = tmp_path / "xdg"
    runtime.mkdir(mode=0o700)
    return {**os.environ, "XDG_RUNTIME_DIR": str(runtime)}


def run_viewer(
    args: list[str], env: dict[str, str], under: tuple[str, ...] = ()
) -> subprocess.CompletedProcess:
    """Runs the main job's command with `args`, optionally under another command (xvfb-run)."""
    command = [*under, executable("iep-viewer"), *args]
    return subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)


def foreground(image: np.ndarray) -> np.ndarray:
    """Pixels that differ from the views' background (30, 32, 38) by more than 3 levels."""
    return (np.abs(image[..., :3].astype(int) - [30, 32, 38]) > 3).any(axis=-1)


def test_the_main_job_opens_the_window_with_the_result(tmp_path: Path, env: dict[str, str]) -> None:
    png = tmp_path / "window.png"
    xvfb = ("xvfb-run", "-a", "-s", "-screen 0 1600x900x24")
    run = run_viewer(["--window-screenshot", str(png)], env, under=xvfb)
    assert run.returncode == 0, run.stderr[-3000:]
    image = np.asarray(Image.open(png).convert("RGB"))
    assert image.shape[0] > 400 and image.shape[1] > 800
    # The result view (right third of the window) holds a mesh.
    right = foreground(image[:, 2 * image.shape[1] // 3 :])
    assert 0.03 < right.mean() < 0.9


def test_the_main_job_without_a_display_says_what_to_do(env: dict[str, str]) -> None:
    env = {k: v for k, v in env.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    run = run_viewer([], env)
    assert run.returncode != 0
    assert "no display" in run.stderr and "--screenshot" in run.stderr


def test_the_headless_screenshot_shows_the_same_scene(tmp_path: Path, env: dict[str, str]) -> None:
    png = tmp_path / "views.png"
    run = run_viewer(["--screenshot", str(png), "--view-size", "200x300"], env)
    assert run.returncode == 0, run.stderr[-3000:]
    image = np.asarray(Image.open(png).convert("RGB"))
    assert image.shape == (300, 600, 3)
    for i in range(3):
        covered = foreground(image[:, 200 * i : 200 * (i + 1)]).mean()
        assert 0.03 < covered < 0.9, (i, covered)


def test_the_viewer_opens_two_hands_with_the_hands_model(tmp_path: Path, env: dict) -> None:
    """The bundled hand pair with the bundled hands model (learned method, refined): a counts
    three, b is flat, and the result view, like the geometric transfer's, has the fingers of
    a's pose: less hand in the top third of the view (two raised fingers, not four) than b."""
    hands = REPO / "assets" / "hands"
    tops = {}
    for method in ("model", "geometric"):
        png = tmp_path / f"{method}.png"
        args = [str(hands / "a.obj"), str(hands / "b.obj"), "--model", str(hands / "model.pt")]
        # The frame detector reads human bodies; hands are given theirs (docs/USAGE.md).
        args += ["--up", "+z", "--front", "-y"]
        args += ["--method", method, "--screenshot", str(png), "--view-size", "200x300"]
        run = run_viewer(args, env)
        assert run.returncode == 0, run.stderr[-3000:]
        image = np.asarray(Image.open(png).convert("RGB"))
        views = [foreground(image[:, 200 * i : 200 * (i + 1)]) for i in range(3)]
        assert all(0.03 < v.mean() < 0.9 for v in views), method
        tops[method] = [v[:100].mean() for v in views]  # pose source, shape source, result
    b, model, geometric = tops["model"][1], tops["model"][2], tops["geometric"][2]
    assert abs(model - geometric) < 0.5 * abs(b - geometric), tops
