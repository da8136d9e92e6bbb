"""Training: the schedule turns the losses on stage by stage, the ablations turn them off, a
short run lowers the reconstruction loss, --resume continues bit for bit, Ctrl-C leaves a
checkpoint, the unsupervised path never reads ground truth, two gloo processes stay in sync,
and the export of a run reloads equal to the eager EMA networks."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import warnings
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import iep_geom
import numpy as np
import pytest
import torch
from conftest import REPO, TINY, config_file

import iep_train.train as train_module
from iep_train import losses
from iep_train.config import Sampling, TrainConfig, read_config
from iep_train.data.batches import at
from iep_train.data.layouts import DataSpec
from iep_train.distributed import Distributed
from iep_train.export import export_run
from iep_train.model import CONFIGS, Encoder, Generator
from iep_train.train import Trainer, main


def data_out(data: Path, run: Path) -> list[str]:
    return ["--data", str(data), "--out", str(run)]


def checkpoint(run: Path) -> dict:
    return torch.load(run / "checkpoint.pt", weights_only=False)


def assert_states_equal(a: object, b: object, where: str = "") -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_states_equal(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_states_equal(x, y, f"{where}/{i}")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    else:
        assert a == b, where


def test_stages_switch_the_losses_on_and_ablations_off(synth_set: Path, tmp_path: Path) -> None:
    lazy = {"r1", "r1_lap"}

    def keys_by_stage(config: TrainConfig) -> list[set[str]]:
        trainer = Trainer(config, DataSpec(synth_set), tmp_path, Distributed())
        seen = []
        for _ in range(config.iterations):
            seen.append(set(trainer.step()))
            trainer.iteration += 1
        # R1 is lazy: every r1_every iterations, on D_Lap too from stage 2.
        r1 = [s & lazy for s in seen]
        due = [config.use_gan and i % config.r1_every == 0 for i in range(config.iterations)]
        assert [bool(keys) for keys in r1] == due, r1
        assert all(
            ("r1_lap" in k) == ("d_lap" in s) for k, s, d in zip(r1, seen, due, strict=True) if d
        )
        return [s - lazy for s in seen[::2]]

    base = {"d", "rec", "gan_rec"}
    stage2 = base | {"gan_transfer", "extrinsic", "d_lap"}
    assert keys_by_stage(TINY) == [base, stage2, stage2 | {"intrinsic"}]
    ablated = replace(TINY, use_dlap=False, use_geodesic=False)
    plain = base | {"gan_transfer"}
    assert keys_by_stage(ablated) == [base, plain, plain]
    # The teacher is on from the start; without the GAN no discriminator is trained.
    taught = replace(TINY, teacher=True, use_gan=False)
    first = {"rec", "teacher"}
    assert keys_by_stage(taught) == [first, first, first | {"intrinsic"}]
    selfsup = replace(TINY, self_supervision=True, use_gan=False, use_geodesic=False)
    assert keys_by_stage(selfsup) == [{"rec", "self_supervision"}] * 3
    assert TINY.stage(0) == 1 and TINY.stage(2) == 2 and TINY.stage(4) == 3


def test_random_seeds_ablation_changes_the_geodesic_patches(
    synth_set: Path, tmp_path: Path
) -> None:
    trainer = Trainer(TINY, DataSpec(synth_set), tmp_path, Distributed())
    pose, shape, _ = trainer.batches.draw()
    with torch.no_grad():
        swap = trainer.nets.generator(trainer.nets.encoder(pose), shape)
    adaptive = float(losses.intrinsic_loss(swap, trainer.geodesic_targets(swap, shape)))
    trainer.config = replace(TINY, adaptive_seeds=False)
    random = float(losses.intrinsic_loss(swap, trainer.geodesic_targets(swap, shape)))
    assert adaptive > 0 and random > 0 and adaptive != random


def test_the_teacher_targets_are_the_correspondence_transfer_and_codes_see_shuffled_subsets(
    synth_set: Path, tmp_path: Path
) -> None:
    trainer = Trainer(replace(TINY, teacher=True), DataSpec(synth_set), tmp_path, Distributed())
    pose, shape, _ = trainer.batches.draw()
    faces = trainer.batches.faces
    targets = trainer.teacher_targets(pose, shape)
    for a, b, t in zip(pose.numpy(), shape.numpy(), targets.numpy(), strict=True):
        expected = iep_geom.correspondence_transfer(a, b, faces)
        centre = (expected.min(axis=0) + expected.max(axis=0)) / 2
        np.testing.assert_allclose(t, expected - centre, atol=1e-6)
        # A target keeps b's edges better than the pose source does.
        edge = iep_geom.edge_length_error
        assert edge(t, b, faces) < edge(a, b, faces)
    subsets = [trainer.teacher_pose_sources(pose) for _ in range(4)]
    n = pose.shape[1]
    assert all(n // 2 <= s.shape[1] <= n for s in subsets)
    assert len({s.shape[1] for s in subsets}) > 1  # the size varies
    # Each subset's points are pose points, not in their original order.
    first = subsets[0][0]
    rows = {tuple(v) for v in pose[0].numpy().round(6)}
    assert all(tuple(v) in rows for v in first.numpy().round(6))
    assert not torch.equal(first, pose[0, : first.shape[0]])


def teacher_trainer(synth_set: Path, tmp_path: Path, **switches: object) -> Trainer:
    """A trainer of the teacher without the GAN and the geodesics (what resample, subsample
    and topologies need), with ``switches``, and 50-400 surface samples where it draws some."""
    config = replace(TINY, teacher=True, use_gan=False, use_geodesic=False, **switches)
    config = replace(config, resample_points=(50, 400))
    return Trainer(config, DataSpec(synth_set), tmp_path, Distributed())


def test_resampled_sources_lie_on_the_surface_and_carry_the_teacher_targets_exactly(
    synth_set: Path, tmp_path: Path
) -> None:
    trainer = teacher_trainer(synth_set, tmp_path, sampling=Sampling.RESAMPLE)
    pose, shape, _ = trainer.batches.draw()
    faces = trainer.batches.faces
    draws = [trainer.batches.surface_samples(50, 400) for _ in range(6)]
    assert all(50 <= len(c) <= 400 for c, _ in draws)
    assert len({len(c) for c, _ in draws}) > 1  # the count varies
    corners, weights = draws[0]
    # Each point is a convex combination of the corners of one face of the topology.
    assert {tuple(c) for c in corners.tolist()} <= {tuple(t) for t in faces.tolist()}
    assert (weights >= 0).all() and torch.allclose(weights.sum(dim=1), torch.ones(len(weights)))
    points = at(shape, draws[0])
    b = shape[0].numpy()
    expected = (b[corners.numpy()] * weights.numpy()[:, :, None]).sum(axis=1)
    np.testing.assert_allclose(points[0].numpy(), expected, atol=1e-6)
    # A per-vertex quantity carries over exactly: the samples of an affine map of b are the
    # same map of b's samples (so the teacher's targets stay exact at the samples).
    matrix = torch.tensor([[0.5, 0.1, 0.0], [0.0, 2.0, 0.3], [0.2, 0.0, 1.0]])
    offset = torch.tensor([0.1, -0.2, 0.3])
    torch.testing.assert_close(at(shape @ matrix.T + offset, draws[0]), points @ matrix.T + offset)
    # The density varies: the mean of 5,000 samples moves from draw to draw (by about 0.1
    # along the body here) where uniform draws' would move by about 0.005.
    dense = [trainer.batches.surface_samples(5000, 5000) for _ in range(8)]
    means = torch.stack([at(shape, d)[0].mean(dim=0) for d in dense])
    assert means.std(dim=0).max() > 0.03, means
    # What E sees is samples, not the vertices (test_the_label_free_targets_are_learnt trains
    # on them).
    seen = trainer.teacher_pose_sources(pose)
    assert seen.shape[1] != pose.shape[1] or not torch.equal(seen, pose)
    with pytest.raises(ValueError, match="resample needs the teacher"):
        replace(TINY, sampling=Sampling.RESAMPLE)


def test_subsampled_sources_are_subsets_of_the_vertices_and_the_losses_read_the_same_ones(
    synth_set: Path, tmp_path: Path
) -> None:
    trainer = teacher_trainer(synth_set, tmp_path, sampling=Sampling.SUBSAMPLE)
    pose, shape, _ = trainer.batches.draw()
    n = pose.shape[1]
    seen = [trainer.generator_points() for _ in range(6)]
    sizes = [s(shape).shape[1] for s in seen]
    assert all(n // 4 <= m <= n // 2 for m in sizes) and len(set(sizes)) > 1, sizes
    # One subset for the batch and for every mesh G sees in the iteration: the k-th point of
    # the shape sources, of the pose sources and of the teacher's targets is one vertex.
    targets = trainer.teacher_targets(pose, shape)
    keep = [torch.cdist(seen[0](shape)[i], shape[i]).argmin(dim=1) for i in range(len(shape))]
    for i, vertices in enumerate(keep):
        assert len(vertices.unique()) == len(vertices)  # distinct vertices
        torch.testing.assert_close(seen[0](pose)[i], pose[i, vertices])
        torch.testing.assert_close(seen[0](targets)[i], targets[i, vertices])
    assert not torch.equal(keep[0], keep[0].sort().values)  # in a random order
    # E reads its own quarter to half of the pose sources' vertices.
    codes_seen = [trainer.teacher_pose_sources(pose).shape[1] for _ in range(6)]
    assert all(n // 4 <= m <= n // 2 for m in codes_seen), codes_seen
    with pytest.raises(ValueError, match="subsample needs the teacher"):
        replace(TINY, sampling=Sampling.SUBSAMPLE)
    with pytest.raises(ValueError, match="subsample_fraction"):
        replace(trainer.config, subsample_fraction=(0.5, 0.25))


def test_topologies_show_g_the_surface_s_topologies_and_the_losses_read_the_same_points(
    synth_set: Path, tmp_path: Path
) -> None:
    trainer = teacher_trainer(synth_set, tmp_path, sampling=Sampling.TOPOLOGIES)
    pose, shape, _ = trainer.batches.draw()
    counts = {len(t) for t in trainer.batches.retopologies}
    assert len(counts) == 5 and pose.shape[1] in counts, counts
    seen = [trainer.generator_points() for _ in range(40)]
    sizes = {s(shape).shape[1] for s in seen}
    assert sizes <= counts and len(sizes) >= 3, sizes
    # One topology for the batch and every mesh G sees in the iteration: an affine map of the
    # shape sources is the same map of what G sees of them, so the teacher's targets, the
    # pose and shape sources are read at the same points.
    matrix = torch.tensor([[0.5, 0.1, 0.0], [0.0, 2.0, 0.3], [0.2, 0.0, 1.0]])
    offset = torch.tensor([0.1, -0.2, 0.3])
    torch.testing.assert_close(
        seen[0](shape @ matrix.T + offset), seen[0](shape) @ matrix.T + offset
    )
    # E reads surface samples (50-400 here) or half to all of one topology's vertices.
    codes_seen = [trainer.teacher_pose_sources(pose).shape[1] for _ in range(40)]
    sampled = [m for m in codes_seen if m <= 400]
    subsets = [m for m in codes_seen if m > 400]
    assert len(sampled) > 5 and len(subsets) > 5, codes_seen
    assert all(min(counts) // 2 <= m <= max(counts) for m in subsets), codes_seen
    with pytest.raises(ValueError, match="topologies needs the teacher"):
        replace(TINY, sampling=Sampling.TOPOLOGIES)


def test_what_g_sees_is_one_answer_and_old_run_folders_still_read(
    synth_set: Path, tmp_path: Path
) -> None:
    with pytest.raises(SystemExit):  # argparse refuses two answers
        main(["--data", str(synth_set), "--out", str(tmp_path / "r"), "--resample", "--subsample"])
    # A config.json written before ``sampling`` (one boolean an answer), as runs/bundle's.
    old = TINY.to_json()
    del old["sampling"]
    for name in ("resample", "subsample", "topologies"):
        old_form = old | {"resample": False, "subsample": False, "topologies": False, name: True}
        with pytest.raises(ValueError, match="needs the teacher"):
            TrainConfig.from_json(old_form)
        taught = old_form | {"teacher": True, "use_gan": False, "use_geodesic": False}
        assert TrainConfig.from_json(taught).sampling is Sampling(name)
    both = old | {"resample": True, "topologies": True}
    with pytest.raises(ValueError, match="pick one"):
        TrainConfig.from_json(both)
    assert TrainConfig.from_json(old | {"resample": False}).sampling is Sampling.VERTICES
    assert read_config(REPO / "runs" / "bundle")[0].sampling is Sampling.TOPOLOGIES


@pytest.mark.parametrize("switch", ["resample", "subsample", "topologies"])
def test_what_g_sees_is_chosen_on_the_command_line_and_saved_with_the_run(
    synth_set: Path, tmp_path: Path, switch: str
) -> None:
    run = tmp_path / "run"
    teacher = ["--teacher", "--no-gan", "--no-geodesic", f"--{switch}"]
    stages = ["--stages", "2", "0", "0"]
    main(
        [
            "--config",
            config_file(tmp_path),
            "--data",
            str(synth_set),
            "--out",
            str(run),
            *teacher,
            *stages,
        ]
    )
    saved = json.loads((run / "config.json").read_text())
    assert saved["sampling"] == switch and checkpoint(run)["iteration"] == 2
    assert TrainConfig.from_json(checkpoint(run)["config"]).sampling is Sampling(switch)


@pytest.mark.parametrize(
    ("term", "options"),
    [
        ("teacher", {}),
        ("teacher", {"sampling": Sampling.RESAMPLE, "use_geodesic": False}),
        ("teacher", {"sampling": Sampling.SUBSAMPLE, "use_geodesic": False}),
        ("teacher", {"sampling": Sampling.TOPOLOGIES, "use_geodesic": False}),
        ("self_supervision", {}),
    ],
    ids=[
        "teacher",
        "resampled_teacher",
        "subsampled_teacher",
        "retopologised_teacher",
        "self_supervision",
    ],
)
def test_the_label_free_targets_are_learnt(
    synth_set: Path, tmp_path: Path, term: str, options: dict
) -> None:
    config = replace(TINY, stages=(40, 0, 0), lr=1e-3, use_gan=False, **{term: True}, **options)
    trainer = Trainer(config, DataSpec(synth_set), tmp_path, Distributed())
    taught = []
    for _ in range(40):
        taught.append(trainer.step()[term])
        trainer.iteration += 1
    assert np.mean(taught[-5:]) < 0.5 * np.mean(taught[:5]), taught


def test_thirty_iterations_lower_the_reconstruction_loss(synth_set: Path, tmp_path: Path) -> None:
    config = replace(TINY, stages=(30, 0, 0), lr=1e-3)
    trainer = Trainer(config, DataSpec(synth_set), tmp_path, Distributed())
    rec = []
    for _ in range(30):
        rec.append(trainer.step()["rec"])
        trainer.iteration += 1
    assert np.mean(rec[-5:]) < 0.5 * np.mean(rec[:5]), rec


def test_resume_continues_exactly(synth_set: Path, tmp_path: Path) -> None:
    config = config_file(tmp_path)
    straight, split = tmp_path / "straight", tmp_path / "split"
    main(["--config", config, "--data", str(synth_set), "--out", str(straight)])
    main(["--config", config, "--data", str(synth_set), "--out", str(split), "--stop-at", "3"])
    assert checkpoint(split)["iteration"] == 3
    main(["--resume", str(split)])
    a, b = checkpoint(straight), checkpoint(split)
    assert a["iteration"] == b["iteration"] == 6
    assert_states_equal(a, b)
    saved = json.loads((split / "config.json").read_text())
    assert saved["data"] == str(synth_set) and saved["stages"] == [2, 2, 2]
    assert list((split / "tensorboard").glob("events.out.tfevents.*"))
    with pytest.raises(SystemExit, match="already holds a run"):
        main(["--config", config, "--data", str(synth_set), "--out", str(split)])


def train_until(
    args: list[str], iteration: int, sigint=signal.SIG_DFL
) -> tuple[subprocess.Popen, list[str], threading.Thread]:
    """Starts ``python -m iep_train.train ARGS`` (SIGINT set to ``sigint`` in the child) and
    returns once its progress bar shows ``iteration`` done (however long the machine takes),
    with the stderr read so far and the thread still reading it."""
    process = subprocess.Popen(
        [sys.executable, "-m", "iep_train.train", *args],
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, sigint),
    )
    err: list[str] = []
    reader = threading.Thread(target=lambda: err.extend(iter(lambda: process.stderr.read(1), "")))
    reader.start()
    deadline = time.monotonic() + 300
    done = re.compile(r"\| (\d+)/\d+")
    while time.monotonic() < deadline and process.poll() is None:
        counts = [int(m) for m in done.findall("".join(err))]
        if counts and max(counts) >= iteration:
            break
        time.sleep(0.05)
    return process, err, reader


@pytest.mark.parametrize("inherited", [signal.SIG_DFL, signal.SIG_IGN], ids=["default", "ignored"])
def test_ctrl_c_writes_a_checkpoint(synth_set: Path, tmp_path: Path, inherited) -> None:
    """Ctrl-C stops training with a checkpoint whatever SIGINT disposition the trainer
    inherits: ignored is what `cmd &` in a script and nohup give it."""
    run = tmp_path / "run"
    config = config_file(tmp_path, replace(TINY, stages=(100_000, 0, 0)))
    args = ["--config", config, *data_out(synth_set, run)]
    process, err, reader = train_until(args, 1, inherited)
    process.send_signal(signal.SIGINT)
    process.wait(timeout=120)
    reader.join(timeout=10)
    text = "".join(err)
    assert process.returncode == 130, text[-2000:]
    assert "interrupted" in text
    state = checkpoint(run)
    assert 0 < state["iteration"] < 100_000


def test_ctrl_c_inside_an_iteration_checkpoints_at_its_end(
    synth_set: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C after D's step and before G's (where an exception would leave D updated for an
    iteration that then runs again): the trainer finishes the iteration, checkpoints at its
    end, and resuming reaches the weights of an uninterrupted run bit for bit."""
    config = config_file(tmp_path, replace(TINY, stages=(4, 4, 4), checkpoint_every=1000))
    straight, stopped = tmp_path / "straight", tmp_path / "stopped"
    main(["--config", config, *data_out(synth_set, straight)])
    update = Trainer._generator_update
    updates = []

    def ctrl_c_before_the_sixth(self: Trainer, loss: torch.Tensor) -> None:
        updates.append(self.iteration)
        if len(updates) == 6:
            os.kill(os.getpid(), signal.SIGINT)
        update(self, loss)

    monkeypatch.setattr(Trainer, "_generator_update", ctrl_c_before_the_sixth)
    with pytest.raises(SystemExit) as stop:
        main(["--config", config, *data_out(synth_set, stopped)])
    monkeypatch.undo()
    assert stop.value.code == 130
    assert checkpoint(stopped)["iteration"] == updates[5] + 1 == 6
    main(["--resume", str(stopped)])
    assert_states_equal(checkpoint(straight), checkpoint(stopped))


@pytest.mark.parametrize("at", [8])
def test_training_killed_outright_resumes_to_the_same_weights(
    synth_set: Path, tmp_path: Path, at: int
) -> None:
    """SIGKILL (no handler runs) at iteration ``at`` or a little after: the last checkpoint
    loads, and resuming reaches the weights of an uninterrupted run of the same length."""
    config = config_file(tmp_path, replace(TINY, stages=(10, 10, 10), checkpoint_every=3))
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    main(["--config", config, *data_out(synth_set, straight)])
    process, _, reader = train_until(["--config", config, *data_out(synth_set, killed)], at)
    process.kill()
    process.wait(timeout=60)
    reader.join(timeout=10)
    assert process.returncode == -signal.SIGKILL  # killed before it finished
    left = checkpoint(killed)["iteration"]
    assert 0 < left < 30 and left % 3 == 0
    main(["--resume", str(killed)])
    assert_states_equal(checkpoint(straight), checkpoint(killed))


def test_unsupervised_training_never_reads_ground_truth(synth_set: Path, tmp_path: Path) -> None:
    blind = tmp_path / "blind"
    shutil.copytree(synth_set, blind)
    (blind / "ground_truth.json").unlink()
    config = config_file(tmp_path)
    main(["--config", config, "--data", str(blind), "--out", str(tmp_path / "run")])
    assert checkpoint(tmp_path / "run")["iteration"] == 6
    with pytest.raises(FileNotFoundError, match=r"ground_truth\.json"):
        main(
            ["--config", config, "--supervised", "--data", str(blind), "--out", str(tmp_path / "s")]
        )


def test_supervised_reference_learns_the_pairs(synth_set: Path, tmp_path: Path) -> None:
    config = replace(TINY, stages=(30, 0, 0), lr=1e-3, supervised=True)
    trainer = Trainer(config, DataSpec(synth_set), tmp_path, Distributed())
    pose, shape, truth = trainer.batches.draw()
    ds = trainer.batches
    for p, s, t in zip(pose, shape, truth, strict=True):
        i, j, k = (int(torch.where((ds.meshes == x).all(-1).all(-1))[0][0]) for x in (p, s, t))
        assert ds.subjects[k] == ds.subjects[j] and ds.poses[k] == ds.poses[i]
    losses = []
    for _ in range(30):
        losses.append(trainer.step()["supervised"])
        trainer.iteration += 1
    assert np.mean(losses[-5:]) < np.mean(losses[:5]), losses


def test_two_gloo_processes_train_in_sync(synth_set: Path, tmp_path: Path) -> None:
    run = tmp_path / "ddp"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "CUDA_VISIBLE_DEVICES": ""}
    result = subprocess.run(
        [
            *(sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2"),
            *("-m", "iep_train.train", "--config", config_file(tmp_path)),
            *data_out(synth_set, run),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    state = checkpoint(run)
    assert state["iteration"] == 6
    assert len(state["rng"]) == 2  # one RNG state per process: each drew its own batches
    assert state["rng"][0]["numpy"] != state["rng"][1]["numpy"]


def test_export_of_a_run_matches_the_eager_ema(synth_set: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    main(["--config", config_file(tmp_path), "--data", str(synth_set), "--out", str(run)])
    path = export_run(run, tmp_path / "model.pt", evaluation={"note": "figures"})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        model = torch.jit.load(str(path))
    meta = json.loads(model.metadata())
    assert meta["training"]["trained"] and meta["training"]["iterations"] == 6
    assert meta["evaluation"] == {"note": "figures"}
    assert len(meta["pose_pca"]["mean"]) == CONFIGS["cpu"].pose_dim

    state = checkpoint(run)
    e, g = Encoder(CONFIGS["cpu"]), Generator(CONFIGS["cpu"])
    prefix = "module."
    e.load_state_dict(
        {k[len(prefix) :]: v for k, v in state["ema_encoder"].items() if k.startswith(prefix)}
    )
    g.load_state_dict(
        {k[len(prefix) :]: v for k, v in state["ema_generator"].items() if k.startswith(prefix)}
    )
    e.eval(), g.eval()
    pose = torch.from_numpy(iep_geom.load_mesh(next((synth_set / "meshes").glob("*.obj")))[0])[None]
    shape = torch.from_numpy(iep_geom.load_mesh(REPO / "assets" / "b.obj")[0])[None]
    scale = state["scale"]

    def centre(v: torch.Tensor) -> torch.Tensor:
        return (v.amax(dim=1, keepdim=True) + v.amin(dim=1, keepdim=True)) / 2

    with torch.no_grad():
        z = e((pose - centre(pose)) / scale)
        eager = g(z, (shape - centre(shape)) / scale) * scale + centre(shape)
        scripted = model(pose, shape)
    assert pose.shape[1] != shape.shape[1]
    torch.testing.assert_close(scripted, eager, atol=1e-5, rtol=0)
    assert not torch.equal(scripted, shape)


def test_an_early_ema_follows_the_network_not_its_initialisation(synth_set, tmp_path) -> None:
    config = replace(TINY, stages=(20, 0, 0), lr=1e-3)
    trainer = Trainer(config, DataSpec(synth_set), tmp_path, Distributed())
    initial = [p.detach().clone() for p in trainer.nets.generator.parameters()]
    for _ in range(20):
        trainer.step()
        trainer.iteration += 1
    raw = list(trainer.nets.generator.parameters())
    ema = list(trainer.nets.ema_generator.module.parameters())

    def distance(a: list, b: list) -> float:
        return float(sum((x - y).detach().pow(2).sum() for x, y in zip(a, b, strict=True)))

    assert distance(ema, raw) < distance(ema, initial)


def test_profile_prints_the_parts_of_an_iteration(
    synth_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    main(
        ["--config", config_file(tmp_path), "--data", str(synth_set), "--profile", "2", "--teacher"]
    )
    table = capsys.readouterr().out
    rows = {line[:40].strip(): line[40:].split() for line in table.splitlines()[1:]}
    # The last stage of the tiny config has every term on: both discriminators, the teacher
    # and the geodesic loss.
    parts = ["D and D_Lap step", "teacher targets (iep_geom)", "intrinsic loss (geodesic targets)"]
    for part in [*parts, "G backward and update", "one iteration"]:
        assert part in rows, table
    shares = [int(v[1].rstrip("%")) for k, v in rows.items() if k != "one iteration"]
    assert 95 <= sum(shares) <= 105, table
    assert not list(tmp_path.glob("**/checkpoint.pt"))  # profiling writes no run


def test_a_time_budget_stops_the_run_with_a_checkpoint(synth_set: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    config = config_file(tmp_path, replace(TINY, stages=(100_000, 0, 0)))
    main(["--config", config, *data_out(synth_set, run), "--time-budget", "3"])
    stopped = checkpoint(run)["iteration"]
    assert 0 < stopped < 100_000
    main(["--resume", str(run), "--stop-at", str(stopped + 2)])
    assert checkpoint(run)["iteration"] == stopped + 2


def test_the_time_budget_is_looked_at_before_every_iteration(
    synth_set: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A clock that moves one second each time the loop reads it: with 2.5 seconds the run
    stops after two iterations (one of the paper networks on a CPU takes seconds, so a budget
    looked at every tenth iteration overran it tenfold)."""
    ticks = iter(range(1_000))
    monkeypatch.setattr(train_module, "time", SimpleNamespace(monotonic=lambda: next(ticks)))
    run = tmp_path / "run"
    config = config_file(tmp_path, replace(TINY, stages=(100, 0, 0)))
    main(["--config", config, *data_out(synth_set, run), "--time-budget", "2.5"])
    assert checkpoint(run)["iteration"] == 2
