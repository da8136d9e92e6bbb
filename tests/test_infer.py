"""End to end: python-train exports a model, Rust's `iep` runs it, and both agree.

The model is a freshly initialised network written by python-train's own export code
(crates/iep-infer/tests/make_fixtures.py); the expected outputs come from torch.jit.load in
Python; `iep` (iep-infer through tch) must give the same within 1e-5, for pose and shape
sources of different vertex counts, and keep the shape source's faces."""

import json
import os
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import iep_geom
import numpy as np
import pytest
import torch
from executables import executable
from iep_train.model import CPU

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("models")
    script = REPO / "crates" / "iep-infer" / "tests" / "make_fixtures.py"
    subprocess.run([sys.executable, str(script), str(out)], check=True, capture_output=True)
    return out


def iep(*args: str) -> subprocess.CompletedProcess:
    command = [executable("iep"), *args]
    return subprocess.run(command, cwd=REPO, check=False, capture_output=True, text=True)


def python_transfer(model_path: Path, pose: np.ndarray, shape: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        model = torch.jit.load(str(model_path))
    with torch.no_grad():
        out = model(torch.from_numpy(pose)[None], torch.from_numpy(shape)[None])
    return out[0].numpy()


@pytest.fixture(scope="module")
def small_shape(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A shape source of another vertex count: a body on the 2,500-vertex topology."""
    from iep_train.data.bodies import Subject, pose_bodies, topology
    from iep_train.data.poses import named_poses

    t = topology("2500")
    v = t.map(pose_bodies(Subject(0.3, 0.7, 0.5, 0.6, 0.5, 0.5), [named_poses()["t_pose"]]))[0]
    path = tmp_path_factory.mktemp("shape") / "small.obj"
    iep_geom.save_mesh(path, v.astype(np.float32), t.faces)
    return path


def test_iep_transfer_agrees_with_python(fixtures: Path, small_shape: Path, tmp_path: Path) -> None:
    model = fixtures / "model.pt"
    pose_path = REPO / "assets" / "a.obj"
    for shape_path in [small_shape, REPO / "assets" / "b.obj"]:
        out = tmp_path / f"out_{shape_path.stem}.obj"
        run = iep(
            "transfer",
            "--method",
            "model",
            "--no-refine",
            "--model",
            str(model),
            "--device",
            "cpu",
            "--pose",
            str(pose_path),
            "--shape",
            str(shape_path),
            "--out",
            str(out),
        )
        assert run.returncode == 0, run.stderr
        pose, _ = iep_geom.load_mesh(pose_path)
        shape, shape_faces = iep_geom.load_mesh(shape_path)
        got, got_faces = iep_geom.load_mesh(out)
        np.testing.assert_array_equal(got_faces, shape_faces)
        np.testing.assert_allclose(got, python_transfer(model, pose, shape), rtol=0, atol=1e-5)


def write_points(path: Path, points: np.ndarray) -> Path:
    """An ASCII PLY of points without faces (a scan)."""
    header = (
        f"ply\nformat ascii 1.0\nelement vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n"
    )
    path.write_text(header + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in points.tolist()))
    return path


def test_a_point_set_is_a_pose_source_for_the_model(
    fixtures: Path, small_shape: Path, tmp_path: Path
) -> None:
    """A PLY without faces (a scan's points) is read as points where a pose source may be
    points: the model's result is the one for the mesh of those points; the geometric method
    refuses it, saying why."""
    model = fixtures / "model.pt"
    pose, _ = iep_geom.load_mesh(REPO / "assets" / "a.obj")
    points = write_points(tmp_path / "scan.ply", pose)
    out = tmp_path / "from_points.obj"
    args = ["transfer", "--method", "model", "--no-refine", "--model", str(model)]
    run = iep(*args, "--device", "cpu", "--pose", str(points), "--shape", str(small_shape),
              "--out", str(out))  # fmt: skip
    assert run.returncode == 0, run.stderr
    shape, faces = iep_geom.load_mesh(small_shape)
    got, got_faces = iep_geom.load_mesh(out)
    np.testing.assert_array_equal(got_faces, faces)
    np.testing.assert_allclose(got, python_transfer(model, pose, shape), rtol=0, atol=1e-5)

    run = iep("transfer", "--method", "geometric", "--pose", str(points), "--shape",
              str(small_shape), "--out", str(tmp_path / "x.obj"))  # fmt: skip
    assert run.returncode != 0
    assert "scan.ply" in run.stderr and "point set" in run.stderr, run.stderr


def test_iep_refines_the_models_result_by_default(
    fixtures: Path, small_shape: Path, tmp_path: Path
) -> None:
    """Without --no-refine the model's result is refined: the correspondence transfer of the
    raw result onto the shape source with the refinement's options, for shapes of either
    topology (with --no-fit and --no-register; by default the pose code is fitted first and
    the refined result is then registered onto the pose source and refined again, which keeps
    the shape source's edges too)."""
    model = fixtures / "model.pt"
    pose_path = REPO / "assets" / "a.obj"
    pose, _ = iep_geom.load_mesh(pose_path)
    for shape_path in [small_shape, REPO / "assets" / "b.obj"]:
        out = tmp_path / f"refined_{shape_path.stem}.obj"
        args = ["transfer", "--method", "model", "--model", str(model), "--device", "cpu"]
        files = ["--pose", str(pose_path), "--shape", str(shape_path)]
        run = iep(*args, "--no-fit", "--no-register", *files, "--out", str(out))
        assert run.returncode == 0, run.stderr
        registered_out = tmp_path / f"registered_{shape_path.stem}.obj"
        run = iep(*args, *files, "--out", str(registered_out))
        assert run.returncode == 0, run.stderr
        shape, faces = iep_geom.load_mesh(shape_path)
        raw = python_transfer(model, pose, shape)
        expected = iep_geom.correspondence_transfer(
            raw,
            shape,
            faces,
            iterations=iep_geom.REFINE_ITERATIONS,
            position_weight=iep_geom.REFINE_POSITION_WEIGHT,
            link_parts=iep_geom.REFINE_LINK_PARTS,
        )
        got, _ = iep_geom.load_mesh(out)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-4)
        # Refining restores the shape source's edges, registered or not.
        edge = iep_geom.edge_length_error
        assert edge(got, shape, faces) < edge(raw, shape, faces)
        registered, _ = iep_geom.load_mesh(registered_out)
        assert np.abs(registered - got).max() > 1e-3
        assert edge(registered, shape, faces) < edge(raw, shape, faces)


def test_iep_transfer_over_a_folder_interpolate_and_swap(
    fixtures: Path, small_shape: Path, tmp_path: Path
) -> None:
    model = str(fixtures / "model.pt")
    poses = tmp_path / "poses"
    poses.mkdir()
    for name in ["a", "b"]:
        (poses / f"{name}.obj").write_bytes((REPO / "assets" / f"{name}.obj").read_bytes())
    run = iep(
        "transfer",
        "--model",
        model,
        "--no-refine",
        "--pose",
        str(poses),
        "--shape",
        str(small_shape),
        "--out",
        str(tmp_path / "many"),
    )
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in (tmp_path / "many").iterdir()) == ["a.obj", "b.obj"]

    run = iep(
        "transfer",
        "--model",
        model,
        "--no-fit",
        "--no-register",
        "--pose",
        str(poses / "a.obj"),
        "--shape",
        str(small_shape),
        "--out",
        str(tmp_path / "refined.obj"),
    )
    assert run.returncode == 0, run.stderr
    refined, _ = iep_geom.load_mesh(tmp_path / "refined.obj")
    raw, _ = iep_geom.load_mesh(tmp_path / "many" / "a.obj")

    # interpolate refines as transfer does (its first step is a's code; an in-between code has
    # no pose source to register onto), or keeps the raw network with --no-refine.
    for flags, expected in [([], refined), (["--no-refine"], raw)]:
        walk = tmp_path / ("walk" + "".join(flags))
        run = iep(
            "interpolate",
            "--model",
            model,
            *flags,
            "--from",
            str(poses / "a.obj"),
            "--to",
            str(poses / "b.obj"),
            "--shape",
            str(small_shape),
            "--steps",
            "4",
            "--out",
            str(walk),
        )
        assert run.returncode == 0, run.stderr
        steps = sorted(walk.iterdir())
        assert len(steps) == 4
        first, _ = iep_geom.load_mesh(steps[0])
        np.testing.assert_allclose(first, expected, atol=1e-5)

    # swap with the model and no refinement is the network itself ...
    run = iep(
        "swap",
        "--model",
        model,
        "--method",
        "model",
        "--no-refine",
        str(poses / "a.obj"),
        str(poses / "b.obj"),
        "--out",
        str(tmp_path / "swap"),
    )
    assert run.returncode == 0, run.stderr
    a_as_b, faces = iep_geom.load_mesh(tmp_path / "swap" / "a_in_pose_of_b.obj")
    np.testing.assert_array_equal(faces, iep_geom.load_mesh(poses / "a.obj")[1])
    expected = python_transfer(
        fixtures / "model.pt",
        iep_geom.load_mesh(poses / "b.obj")[0],
        iep_geom.load_mesh(poses / "a.obj")[0],
    )
    np.testing.assert_allclose(a_as_b, expected, atol=1e-5)

    # ... and by default it follows transfer's policy: a and b share faces, so both swaps are
    # the geometric transfer.
    run = iep("swap", str(poses / "a.obj"), str(poses / "b.obj"), "--out", str(tmp_path / "auto"))
    assert run.returncode == 0, run.stderr
    for body, pose in [("a", "b"), ("b", "a")]:
        got, _ = iep_geom.load_mesh(tmp_path / "auto" / f"{body}_in_pose_of_{pose}.obj")
        s, f = iep_geom.load_mesh(poses / f"{body}.obj")
        p, _ = iep_geom.load_mesh(poses / f"{pose}.obj")
        np.testing.assert_allclose(got, iep_geom.correspondence_transfer(p, s, f), atol=1e-4)


def test_iep_transfers_geometrically_without_a_model(small_shape: Path, tmp_path: Path) -> None:
    """Meshes that share faces need no model: `--method geometric` (and `auto`, the default)
    give the binding's correspondence transfer, even with a --model that does not exist."""
    a, b = REPO / "assets" / "a.obj", REPO / "assets" / "b.obj"
    pose, faces = iep_geom.load_mesh(a)
    shape, _ = iep_geom.load_mesh(b)
    expected = iep_geom.correspondence_transfer(pose, shape, faces)
    missing = str(tmp_path / "no_model.pt")
    for method in ["geometric", "auto"]:
        out = tmp_path / f"{method}.obj"
        args = ["transfer", "--method", method, "--model", missing, "--pose", str(a)]
        run = iep(*args, "--shape", str(b), "--out", str(out))
        assert run.returncode == 0, run.stderr
        got, got_faces = iep_geom.load_mesh(out)
        np.testing.assert_array_equal(got_faces, faces)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)

    # A pose source of another topology: geometric refuses it, auto needs the model for it.
    poses = tmp_path / "poses"
    poses.mkdir()
    for path in [a, small_shape]:
        (poses / path.name).write_bytes(path.read_bytes())
    run = iep("transfer", "--method", "geometric", "--pose", str(poses / small_shape.name),
              "--shape", str(b), "--out", str(tmp_path / "x.obj"))  # fmt: skip
    assert run.returncode != 0
    assert small_shape.name in run.stderr and "faces" in run.stderr, run.stderr
    run = iep("transfer", "--model", missing, "--pose", str(poses), "--shape", str(b),
              "--out", str(tmp_path / "many"))  # fmt: skip
    assert run.returncode != 0
    assert "needs the model" in run.stderr and "no_model.pt" in run.stderr, run.stderr


def test_iep_retarget_puts_a_motion_on_a_body_frame_by_frame(tmp_path: Path) -> None:
    """`iep retarget` over a folder and over a DFAUST entry: one result a frame with the shape
    source's faces, each the correspondence transfer of its frame; a first frame that is the
    shape source itself returns it; the glTF file opens in trimesh with the first result; a
    broken frame is named; --skip-existing finishes an interrupted run."""
    import h5py
    from iep_train.data.synth import write_motion

    b = REPO / "assets" / "b.obj"
    shape, faces = iep_geom.load_mesh(b)
    motion = tmp_path / "motion"
    frames = write_motion(motion, "kicks", 4)
    frames[0].write_bytes(b.read_bytes())  # frame 0: the shape source in its own pose
    poses = [iep_geom.load_mesh(f)[0] for f in frames]

    out, glb = tmp_path / "out", tmp_path / "motion.glb"
    run = iep("retarget", "--motion", str(motion), "--shape", str(b), "--out", str(out),
              "--glb", str(glb), "--fps", "12")  # fmt: skip
    assert run.returncode == 0, run.stderr
    results = sorted(out.glob("*.obj"))
    assert [r.name for r in results] == [f.name for f in frames]
    for path, pose in zip(results, poses, strict=True):
        got, got_faces = iep_geom.load_mesh(path)
        np.testing.assert_array_equal(got_faces, faces)
        expected = iep_geom.correspondence_transfer(pose, shape, faces)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)
    np.testing.assert_allclose(iep_geom.load_mesh(results[0])[0], shape, rtol=0, atol=1e-4)
    import trimesh

    scene = trimesh.load(glb)
    (mesh,) = scene.geometry.values()
    np.testing.assert_allclose(mesh.vertices, iep_geom.load_mesh(results[0])[0], atol=1e-5)
    assert len(mesh.faces) == len(faces)

    # The same motion as a DFAUST entry (written by h5py, read by iep-geom).
    h5 = tmp_path / "registrations_f.hdf5"
    with h5py.File(h5, "w") as f:
        f["faces"] = faces.astype(np.int64)
        f["50000_kicks"] = np.stack(poses).transpose(1, 2, 0).astype(np.float32)
    run = iep("retarget", "--motion", f"{h5}:50000_kicks", "--shape", str(b), "--out",
              str(tmp_path / "from_h5"))  # fmt: skip
    assert run.returncode == 0, run.stderr
    for k, path in enumerate(results):
        from_h5, _ = iep_geom.load_mesh(tmp_path / "from_h5" / f"{k:04}.obj")
        np.testing.assert_allclose(from_h5, iep_geom.load_mesh(path)[0], rtol=0, atol=1e-5)

    # An interrupted run: one frame missing; --skip-existing makes only that one.
    results[2].unlink()
    run = iep("retarget", "--motion", str(motion), "--shape", str(b), "--out", str(out),
              "--skip-existing")  # fmt: skip
    assert (
        run.returncode == 0 and "3 results existed already and were kept, 1 made" in run.stderr
    ), run.stderr
    assert results[2].exists()

    # A broken frame in the middle is named.
    frames[2].write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    run = iep("retarget", "--motion", str(motion), "--shape", str(b), "--out", str(out))
    assert run.returncode != 0
    assert "frame 2 (002)" in run.stderr and "002.obj" in run.stderr, run.stderr


def test_iep_info_json_is_the_models_metadata(fixtures: Path) -> None:
    run = iep("info", str(fixtures / "model.pt"), "--json")
    assert run.returncode == 0, run.stderr
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        expected = json.loads(torch.jit.load(str(fixtures / "model.pt")).metadata())
    got = json.loads(run.stdout)
    assert got["pose_dim"] == expected["pose_dim"] and got["training"] == expected["training"]
    np.testing.assert_allclose(got["pose_pca"]["std"], expected["pose_pca"]["std"], rtol=1e-6)


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("truncated.pt", "not a TorchScript model"),
        ("no_contract.pt", "no working `metadata` method"),
        ("format99.pt", "model format 99, but this iep-infer reads format 2"),
        (
            "bad_output.pt",
            f"expected shape [1, {CPU.pose_dim}] float32, found [1, {CPU.pose_dim + 1}]",
        ),
    ],
)
def test_iep_explains_a_model_that_breaks_the_contract(
    fixtures: Path, name: str, message: str
) -> None:
    run = iep("info", str(fixtures / name))
    assert run.returncode != 0
    assert message in run.stderr and name in run.stderr


def test_iep_explains_bad_meshes_and_outputs(fixtures: Path, tmp_path: Path) -> None:
    model = str(fixtures / "model.pt")
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 x 0\n")
    run = iep(
        "transfer",
        "--model",
        model,
        "--pose",
        str(bad),
        "--shape",
        str(REPO / "assets" / "b.obj"),
        "--out",
        str(tmp_path / "c.obj"),
    )
    assert run.returncode != 0 and "pose source" in run.stderr and "line 2" in run.stderr
    pair = ["--pose", str(REPO / "assets" / "a.obj"), "--shape", str(REPO / "assets" / "b.obj")]
    run = iep("transfer", *pair, "--up", "+x", "--front", "-x", "--out", str(tmp_path / "d.obj"))
    assert run.returncode != 0 and "--up and --front" in run.stderr, run.stderr
    assert "perpendicular" in run.stderr and not (tmp_path / "d.obj").exists()
    run = iep("transfer", *pair, "--up", "up", "--out", str(tmp_path / "d.obj"))
    assert run.returncode != 0 and "not an axis" in run.stderr, run.stderr
    blocked = tmp_path / "file"
    blocked.write_text("a file where a folder should be")
    run = iep(
        "transfer",
        "--model",
        model,
        "--pose",
        str(REPO / "assets" / "a.obj"),
        "--shape",
        str(REPO / "assets" / "b.obj"),
        "--out",
        str(blocked / "c.obj"),
    )
    assert run.returncode != 0 and str(blocked) in run.stderr


def test_two_pose_sources_of_one_name_are_refused_before_any_work(tmp_path: Path) -> None:
    poses = tmp_path / "poses"
    poses.mkdir()
    (poses / "x.obj").write_bytes((REPO / "assets" / "a.obj").read_bytes())
    vertices, faces = iep_geom.load_mesh(REPO / "assets" / "a.obj")
    iep_geom.save_mesh(poses / "x.ply", vertices, faces)
    out = tmp_path / "out"
    shape = str(REPO / "assets" / "b.obj")
    run = iep("transfer", "--pose", str(poses), "--shape", shape, "--out", str(out))
    assert run.returncode != 0
    assert "x.obj and" in run.stderr and "x.ply would both be written to" in run.stderr
    assert not out.exists() or not any(out.iterdir())


def test_a_copied_executable_finds_the_bundled_model_beside_it(
    fixtures: Path, tmp_path: Path
) -> None:
    """The bundled model is looked for at run time: in assets/ beside the executable (an
    install), not at the path of the checkout it was built in."""
    built = executable("iep")
    install = tmp_path / "install"
    (install / "assets").mkdir(parents=True)
    exe = install / "iep"
    exe.write_bytes(Path(built).read_bytes())
    exe.chmod(0o755)
    pose, shape = str(REPO / "assets" / "a.obj"), str(REPO / "assets" / "b.obj")
    args = ["transfer", "--method", "model", "--pose", pose, "--shape", shape]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()

    # An install brings its libtorch along; this one borrows the checkout's (its rpath is
    # relative to the build folder).
    env = {**os.environ, "LD_LIBRARY_PATH": str(REPO / ".libtorch" / "lib")}

    def run(out: str) -> subprocess.CompletedProcess:
        command = [str(exe), *args, "--out", str(tmp_path / out)]
        return subprocess.run(command, cwd=elsewhere, capture_output=True, text=True, env=env)

    missing = run("none.obj")
    assert missing.returncode != 0
    assert "no bundled model.pt: looked in" in missing.stderr
    assert str(install / "assets" / "model.pt") in missing.stderr
    (install / "assets" / "model.pt").write_bytes((fixtures / "model.pt").read_bytes())
    found = run("found.obj")
    assert found.returncode == 0, found.stderr
    expected = iep(
        *args,
        "--model",
        str(fixtures / "model.pt"),
        "--out",
        str(tmp_path / "named.obj"),
    )
    assert expected.returncode == 0, expected.stderr
    np.testing.assert_array_equal(
        iep_geom.load_mesh(tmp_path / "found.obj")[0], iep_geom.load_mesh(tmp_path / "named.obj")[0]
    )


def test_a_folder_transfer_killed_at_random_moments_resumes_with_skip_existing(
    tmp_path: Path,
) -> None:
    """SIGKILL at random moments: every result present is whole, a rerun with --skip-existing
    finishes the rest (and clears what the killed writer left), and the end is what one
    uninterrupted run writes."""
    import random
    import signal
    import time

    binary = executable("iep")
    poses = tmp_path / "poses"
    poses.mkdir()
    for i in range(20):
        name = "a" if i % 2 == 0 else "b"
        (poses / f"p{i:03d}.obj").write_bytes((REPO / "assets" / f"{name}.obj").read_bytes())

    def command(out: Path, *extra: str) -> list[str]:
        shape = str(REPO / "assets" / "b.obj")
        where = ("--pose", str(poses), "--shape", shape, "--out", str(out))
        return [binary, "transfer", "--method", "geometric", *where, *extra]

    reference = tmp_path / "reference"
    start = time.monotonic()
    subprocess.run(command(reference), check=True, capture_output=True)
    whole = time.monotonic() - start
    out, rng, counts = tmp_path / "out", random.Random(7), []
    for _ in range(4):
        process = subprocess.Popen(command(out, "--skip-existing"), stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, 0.9) * whole)
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        for result in out.glob("*.obj"):  # whatever is there is whole
            assert result.read_bytes() == (reference / result.name).read_bytes(), result.name
        counts.append(len(list(out.glob("*.obj"))))
    assert any(0 < c < 20 for c in counts), counts  # some kill did land mid-run
    run = subprocess.run(command(out, "--skip-existing"), capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in reference.iterdir())
    for result in reference.iterdir():
        assert (out / result.name).read_bytes() == result.read_bytes()


def test_broken_model_files_are_typed_errors_never_crashes(fixtures: Path, tmp_path: Path) -> None:
    """`iep info` on broken model files (the model cut in half, with 121 bytes flipped, a
    TorchScript module without the contract, a state dict, an empty file, a folder): each
    exits 1 with the file named; none dies of a signal (an abort or a segfault of libtorch
    would). Every 64th truncation and 16 flip counts are iep-infer's own test of Model::load
    (crates/iep-infer/tests/model.rs), in one process: here, that the command line reports
    them."""
    import random

    model = (fixtures / "model.pt").read_bytes()
    cases = {name: tmp_path / f"{name}.pt" for name in ("half", "flipped", "empty")}
    cases["half"].write_bytes(model[: len(model) // 2])
    rng, flipped = random.Random(0), bytearray(model)
    for _ in range(121):
        flipped[rng.randrange(len(flipped))] ^= 0xFF
    cases["flipped"].write_bytes(bytes(flipped))
    cases["empty"].write_bytes(b"")
    cases["other"] = fixtures / "no_contract.pt"
    cases["state"] = fixtures / "state_dict.pt"
    cases["folder"] = tmp_path / "folder.pt"
    cases["folder"].mkdir()
    binary = executable("iep")

    def info(path: Path) -> subprocess.CompletedProcess:
        return subprocess.run([binary, "info", str(path)], capture_output=True, text=True)

    # Each run loads libtorch: one a core at a time.
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        runs = dict(zip(cases, pool.map(info, cases.values()), strict=True))
    for what, path in cases.items():
        run = runs[what]
        assert run.returncode == 1, f"{what}: exit {run.returncode}\n{run.stderr[-2000:]}"
        assert str(path) in run.stderr and "panicked" not in run.stderr, (what, run.stderr[-2000:])


def test_python_transfer_is_the_pipeline_iep_transfer_runs(
    fixtures: Path, small_shape: Path, tmp_path: Path
) -> None:
    """``iep_train.transfer`` makes what ``iep transfer`` makes with the same options: the
    geometric transfer where the faces are shared, the model refined or raw, fitted or not,
    where not, a point set through the model, meshes in another frame (detected or given), and
    the same refusal of the geometric method on other faces."""
    import iep_train

    model = str(fixtures / "model.pt")
    a, b = REPO / "assets" / "a.obj", REPO / "assets" / "b.obj"
    points = write_points(tmp_path / "points.ply", iep_geom.load_mesh(a)[0][::3])
    # Both meshes in SMPL's frame (y up, facing +z): detected, and given.
    smpl = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=np.float32)
    a_smpl, shape_smpl = tmp_path / "a_smpl.obj", tmp_path / "shape_smpl.obj"
    for mesh, turned in ((a, a_smpl), (small_shape, shape_smpl)):
        v, f = iep_geom.load_mesh(mesh)
        iep_geom.save_mesh(turned, v @ smpl.T, f)
    given = ["--up", "+y", "--front", "+z"]
    # The fixture model is untrained: its pose-code fit (a few dozen Adam steps) carries a
    # float's rounding to centimetres, so these cases leave it out; the bundled model's fit is
    # compared below.
    fixture = ["--model", model, "--no-fit"]
    unfitted = {"model": model, "fit": False}
    cases = [
        (a, b, [], {}),
        (a, small_shape, fixture, unfitted),
        (a, small_shape, ["--model", model, "--no-refine"], {"model": model, "refine": False}),
        (a, small_shape, [*fixture, "--no-register"], {**unfitted, "register": False}),
        (points, small_shape, fixture, unfitted),
        (a, b, [*fixture, "--method", "model"], {**unfitted, "method": "model"}),
        (a_smpl, shape_smpl, fixture, unfitted),
        (a_smpl, shape_smpl, [*fixture, *given], {**unfitted, "up": "+y", "front": "+z"}),
        # The bundled model, fitted and registered: the fit carries a float's rounding on (a
        # tenth of a millimetre), and the registration's closest-point matches are
        # discontinuous, so a vertex whose nearest face flips moves by up to a centimetre or
        # so while the body stays put: a millimetre on average, 3 cm at most.
        (a, b, ["--method", "model"], {"method": "model"}),
    ]
    for k, (pose, shape, flags, options) in enumerate(cases):
        out = tmp_path / f"cli_{k}.obj"
        run = iep("transfer", "--pose", str(pose), "--shape", str(shape), "--out", str(out), *flags)
        assert run.returncode == 0, run.stderr
        cli, cli_faces = iep_geom.load_mesh(out)
        got, faces = iep_train.transfer(pose, shape, **options)
        np.testing.assert_array_equal(faces, cli_faces)
        if k < len(cases) - 1:
            np.testing.assert_allclose(got, cli, rtol=0, atol=2e-5, err_msg=f"case {k}: {flags}")
        else:
            apart = np.linalg.norm(got - cli, axis=1)
            assert apart.mean() < 1e-3 and apart.max() < 3e-2, (apart.mean(), apart.max())
    # The last case's fit moves the result by far more than that on average.
    unfitted_b, _ = iep_train.transfer(a, b, method="model", fit=False)
    assert np.linalg.norm(unfitted_b - cli, axis=1).mean() > 5e-3
    # Arrays are taken as files are.
    v, f = iep_geom.load_mesh(a)
    got, _ = iep_train.transfer((v, f), iep_geom.load_mesh(b))
    np.testing.assert_allclose(got, iep_train.transfer(a, b)[0], rtol=0, atol=0)

    run = iep(
        "transfer",
        "--method",
        "geometric",
        "--pose",
        str(a),
        "--shape",
        str(small_shape),
        "--out",
        str(tmp_path / "refused.obj"),
    )
    assert run.returncode != 0
    with pytest.raises(ValueError, match="the geometric method needs a pose source") as refused:
        iep_train.transfer(a, small_shape, method="geometric")
    assert str(refused.value) in run.stderr


def test_python_retarget_is_what_iep_retarget_puts_on_a_body_of_other_faces(
    small_shape: Path, tmp_path: Path
) -> None:
    """``iep_train.retarget`` and ``iep retarget`` put a motion on a shape source of other faces
    the same way (the anchor through the whole path, the others through its correspondence):
    within a millimetre on average and 3 cm at most, as for a registered pair (above); and
    ``per_frame`` is the whole path on each frame."""
    import iep_train
    from iep_train.data.synth import write_motion

    motion = tmp_path / "motion"
    frames = write_motion(motion, "kicks", 4)
    out = tmp_path / "out"
    run = iep("retarget", "--motion", str(motion), "--shape", str(small_shape), "--out", str(out))
    assert run.returncode == 0, run.stderr
    got, faces = iep_train.retarget(frames, small_shape)
    assert len(got) == len(frames)
    for k, v in enumerate(got):
        cli, cli_faces = iep_geom.load_mesh(out / f"{k:03}.obj")
        np.testing.assert_array_equal(faces, cli_faces)
        apart = np.linalg.norm(v - cli, axis=1)
        assert apart.mean() < 1e-3 and apart.max() < 3e-2, (k, apart.mean(), apart.max())
    whole, _ = iep_train.retarget(frames[:2], small_shape, per_frame=True)
    np.testing.assert_allclose(whole[1], iep_train.transfer(frames[1], small_shape)[0], atol=0)
