"""End to end: the `inspect` example over the bundled body runs, and what the Rust command
line prints agrees with what the Python binding computes."""

import re
import subprocess
from pathlib import Path

import iep_geom
from executables import executable

REPO = Path(__file__).resolve().parents[1]
BODY = REPO / "assets" / "body_6890.obj"


def inspect(mesh: str) -> subprocess.CompletedProcess:
    """Runs the inspect example on `mesh`."""
    command = [executable("inspect"), mesh]
    return subprocess.run(command, cwd=REPO, check=False, capture_output=True, text=True)


def test_inspect_reports_the_body_as_the_binding_sees_it() -> None:
    run = inspect(str(BODY))
    assert run.returncode == 0, run.stderr
    out = run.stdout
    v, f = iep_geom.load_mesh(BODY)
    assert f"{len(v)} vertices, {len(f)} faces" in out
    assert "closed manifold: true" in out
    seeds = [int(s) for s in re.findall(r"seed\s+(\d+): patch of 300", out)]
    assert seeds == iep_geom.top_n(iep_geom.distortion_ranking(v, f), 4).tolist()


def test_inspect_names_a_missing_file() -> None:
    run = inspect("missing.ply")
    assert run.returncode != 0
    assert "missing.ply" in run.stderr
