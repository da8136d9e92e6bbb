"""Every dataset layout end to end: the synthetic set written as FAUST, DFAUST and an OBJ
folder, each detected, split by its protocol, trained on and evaluated through the command
line; a non-human (a procedurally posed quadruped) through the OBJ path; bad layouts named."""

import json
from pathlib import Path

import h5py
import iep_geom
import numpy as np
import pytest
from conftest import config_file

from iep_train.data.__main__ import main as data_main
from iep_train.data.layout_writers import FAUST_POSES
from iep_train.data.layouts import (
    LABELS,
    DataSpec,
    detect_format,
    open_split,
    protocol,
    split_indices,
    training_set,
)
from iep_train.data.loaders import Faust
from iep_train.data.poses import SEQUENCES
from iep_train.evaluate import SPLITS, pairs
from iep_train.evaluate import main as evaluate_main
from iep_train.export import main as export_main
from iep_train.train import main as train_main

#: Per layout, the held-out subjects that leave two subjects in the test splits of the small
#: synthetic set (3 subjects, ids 0–2).
HOLDOUT = {
    "faust": ["--holdout-subjects", "1", "2"],
    "dfaust": ["--holdout-subjects", "50001", "50002"],
    "objs": ["--holdout-subjects", "1", "2"],
}


@pytest.fixture(scope="module")
def layouts(synth_set: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The small synthetic set in each layout, through ``python -m iep_train.data export``."""
    root = tmp_path_factory.mktemp("layouts")
    for layout in HOLDOUT:
        data_main(
            ["export", "--layout", layout, "--from", str(synth_set), "--out", str(root / layout)]
        )
    return {layout: root / layout for layout in HOLDOUT}


def mesh_of(synth_set: Path, subject: int, pose: str) -> np.ndarray:
    return iep_geom.load_mesh(synth_set / f"meshes/s{subject:03d}_{pose}.obj")[0]


def test_the_faust_layout_is_subject_i_div_10_in_pose_i_mod_10(layouts, synth_set) -> None:
    faust = layouts["faust"]
    assert detect_format(faust) == "faust"
    assert sorted(p.name for p in faust.iterdir()) == [f"tr_reg_{i:03d}.ply" for i in range(30)]
    for i in (0, 17, 29):
        v, _ = iep_geom.load_mesh(faust / f"tr_reg_{i:03d}.ply")
        np.testing.assert_array_equal(v, mesh_of(synth_set, i // 10, FAUST_POSES[i % 10]))


def test_the_dfaust_layout_holds_sequences_that_start_at_their_first_key_pose(
    layouts, synth_set
) -> None:
    dfaust = layouts["dfaust"]
    assert detect_format(dfaust) == "dfaust"
    truth = json.loads((synth_set / "ground_truth.json").read_text())
    keys: set[str] = set()
    for gender in ("m", "f"):
        path = dfaust / f"registrations_{gender}.hdf5"
        if not path.exists():
            continue
        with h5py.File(path, "r") as h5:
            keys |= {k for k in h5 if k != "faces"}
            for key in set(h5) - {"faces"}:
                subject = int(key.split("_")[0]) - 50000
                wanted = "f" if truth["subjects"][subject]["gender"] >= 0.5 else "m"
                assert gender == wanted, key
                assert h5[key].shape == (2500, 3, 12) and h5[key].dtype == np.float32
            if "50000_jumping_jacks" in h5:
                first = np.asarray(h5["50000_jumping_jacks"][:, :, 0])
                np.testing.assert_allclose(first, mesh_of(synth_set, 0, "standing"), atol=1e-5)
                middle = np.asarray(h5["50000_jumping_jacks"][:, :, 6])  # the key pose
                np.testing.assert_allclose(middle, mesh_of(synth_set, 0, "jumping_jack"), atol=1e-5)
    assert keys == {f"{50000 + s}_{name}" for s in range(3) for name in SEQUENCES}


def test_the_obj_layout_carries_its_labels(layouts, synth_set) -> None:
    objs = layouts["objs"]
    assert detect_format(objs) == "objs"
    labels = json.loads((objs / LABELS).read_text())["meshes"]
    assert len(labels) == len(list(objs.glob("*.obj"))) == 3 * 41
    entry = next(m for m in labels if m["subject"] == 2 and m["pose"] == "squat")
    v, _ = iep_geom.load_mesh(objs / entry["file"])
    np.testing.assert_array_equal(v, mesh_of(synth_set, 2, "squat"))


@pytest.mark.parametrize("layout", sorted(HOLDOUT))
def test_every_layout_trains_exports_and_evaluates_from_the_command_line(
    layout: str, layouts, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    data, holdout = layouts[layout], HOLDOUT[layout]
    run, model, report_dir = tmp_path / "run", tmp_path / "model.pt", tmp_path / "report"
    train_main(
        [
            *("--config", config_file(tmp_path), "--data", str(data), "--out", str(run)),
            *("--stages", "20", "0", "0", "--teacher", *holdout),
        ]
    )
    saved = json.loads((run / "config.json").read_text())
    assert saved["data_format"] == layout and saved["holdout_subjects"] == holdout[1:]
    export_main([str(run), "-o", str(model)])
    evaluate_main(
        [str(model), "--data", str(data), "--pairs", "4", "--out", str(report_dir), *holdout]
    )
    out = capsys.readouterr().out
    assert (
        f"protocol: {layout} {data}" in out and "held out: subjects " + " ".join(holdout[1:]) in out
    )
    report = json.loads((report_dir / "report.json").read_text())
    assert report["protocol"].startswith(layout)
    rows = report["models"]
    for row in ("shape unchanged", "pose source copied", "geometric", "ours", "ours, refined"):
        assert row in rows and rows[row]["splits"], row
        assert row in out
    for split, figures in rows["geometric"]["splits"].items():
        unchanged = rows["shape unchanged"]["splits"][split]["disentanglement_error"]
        assert figures["disentanglement_error"] < 0.5 * unchanged, split
    # The training split left every held-out subject out.
    spec = DataSpec(data, layout, tuple(holdout[1:]))
    trained = training_set(spec.resolved(), labels=True)
    assert not {str(s) for s in trained.subjects} & set(holdout[1:])


def cube_faust(root: Path, indices: range) -> None:
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float32)
    f = np.array(
        [
            *([0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1]),
            *([2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]),
        ]
    )
    for i in indices:
        iep_geom.save_mesh(root / f"tr_reg_{i:03d}.ply", v + i, f)


def test_faust_protocol_holds_out_the_last_subjects_and_poses(tmp_path: Path) -> None:
    cube_faust(tmp_path, range(100))
    spec = DataSpec(tmp_path).resolved()
    faust = Faust(tmp_path)
    splits = split_indices(spec, faust)
    assert {k: len(v) for k, v in splits.items()} == {
        "train": 64,
        "unseen_subjects": 16,
        "unseen_poses": 16,
        "unseen_both": 4,
    }
    assert "held out: subjects 8 9, pose families 8 9" in protocol(spec)
    both = open_split(spec, "unseen_both", labels=True)
    assert sorted(both.names) == [
        "tr_reg_088.ply",
        "tr_reg_089.ply",
        "tr_reg_098.ply",
        "tr_reg_099.ply",
    ]
    test = open_split(spec, "unseen_poses", labels=True)
    triples = pairs(test, 100, np.random.default_rng(0))
    assert len(triples) > 0
    for i, j, k in triples:
        s, p = test.subjects[j], int(test.poses[i])
        assert test.names[k] == f"tr_reg_{10 * s + p:03d}.ply"
    chosen = DataSpec(tmp_path, "faust", ("0",), ("3", "4")).resolved()
    train = open_split(chosen, "train", labels=True)
    assert len(train) == 9 * 8 and 0 not in train.subjects
    assert not {"3", "4"} & set(train.poses)


def test_dfaust_protocol_pairs_only_frames_both_subjects_have(tmp_path: Path) -> None:
    v, f = iep_geom.load_mesh(Path(__file__).resolve().parents[2] / "assets" / "a.obj")
    rng = np.random.default_rng(0)
    with h5py.File(tmp_path / "registrations_m.hdf5", "w") as h5:
        h5["faces"] = f
        # Subject 50001 has a shorter "hops": its LIMP frames are other frame numbers.
        for key, frames in {
            "50000_hops": 16,
            "50001_hops": 8,
            "50002_hops": 16,
            "50000_jacks": 8,
        }.items():
            h5[key] = (v[:, :, None] + rng.normal(0, 0.01, (len(v), 3, frames))).astype(np.float32)
    spec = DataSpec(tmp_path, holdout_subjects=("50000", "50001", "50002"), holdout_poses=("hops",))
    test = open_split(spec.resolved(), "unseen_both", labels=True)
    triples = pairs(test, 1000, np.random.default_rng(0))
    assert len(triples) > 0
    for i, j, k in triples:
        assert test.poses[k] == test.poses[i] and test.subjects[k] == test.subjects[j]
        assert 50001 not in (test.subjects[i], test.subjects[j])  # no frame in common


def test_bad_layouts_are_named(tmp_path: Path, synth_set: Path) -> None:
    with pytest.raises(ValueError, match="no dataset found"):
        detect_format(tmp_path)
    cube_faust(tmp_path, range(2))
    (tmp_path / "extra.obj").write_text("")
    with pytest.raises(
        ValueError, match=r"ambiguous layout \(faust: tr_reg_000\.ply.*objs: extra\.obj"
    ):
        detect_format(tmp_path)
    with pytest.raises(ValueError, match="no subject '7' to hold out"):
        open_split(DataSpec(tmp_path, "faust", ("7",)), "train")
    with pytest.raises(ValueError, match=r"fixed by its dataset\.json"):
        DataSpec(synth_set, "synthetic", ("1",)).resolved()
    with h5py.File(tmp_path / "registrations_f.hdf5", "w") as h5:
        h5["50000_jacks"] = np.zeros((8, 3, 2), np.float32)
    with pytest.raises(ValueError, match=r"registrations_f\.hdf5: no 'faces' dataset"):
        open_split(DataSpec(tmp_path, "dfaust"), "train")
    with pytest.raises(ValueError, match="every mesh is held out"):
        open_split(DataSpec(tmp_path, "faust", ("0",)), "train")


def test_an_obj_folder_of_several_topologies_is_refused_up_front(tmp_path: Path) -> None:
    v, f = quadruped(Quadruped(1.0, 1.0, 1.0), {})
    iep_geom.save_mesh(tmp_path / "a.obj", v, f)
    iep_geom.save_mesh(tmp_path / "b.obj", v, f)
    iep_geom.save_mesh(tmp_path / "c.obj", *sphere(8, 16))
    with pytest.raises(
        ValueError, match=r"c\.obj: mixed topologies.*found 2: 1802 vertices.*2 meshes"
    ):
        open_split(DataSpec(tmp_path), "train")
    (tmp_path / "c.obj").unlink()
    assert len(open_split(DataSpec(tmp_path), "train")) == 2  # no labels: the whole folder
    with pytest.raises(ValueError, match=r"without labels\.json has no subjects"):
        open_split(DataSpec(tmp_path, "objs"), "unseen_both", labels=True)


# --- a non-human: a procedurally posed quadruped ---------------------------------------------


class Quadruped:
    """A four-legged body: its length, its girth and its legs' length."""

    def __init__(self, length: float, girth: float, legs: float) -> None:
        self.length, self.girth, self.legs = length, girth, legs


#: Legs' anchors on the body (front/back, left/right) and the head's.
LEGS = {"fl": (0.6, 0.5), "fr": (0.6, -0.5), "bl": (-0.6, 0.5), "br": (-0.6, -0.5)}
#: Named poses: per leg, its swing about the body's side axis in degrees (+: forwards); the
#: head's pitch.
QUADRUPED_POSES = {
    "stand": {},
    "walk_left": {"fl": 30, "br": 30, "fr": -25, "bl": -25},
    "walk_right": {"fr": 30, "bl": 30, "fl": -25, "br": -25},
    "gallop": {"fl": 45, "fr": 40, "bl": -45, "br": -40, "head": -20},
    "sit": {"bl": 70, "br": 70, "head": 25},
    "graze": {"head": -60, "fl": 10, "fr": 10},
}


def sphere(rings: int, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """A unit UV sphere, ``rings`` latitudes between the poles, faces outwards."""
    theta = np.linspace(0, np.pi, rings + 2)[1:-1]
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    d = np.concatenate([[[0, 0, 1]], d, [[0, 0, -1]]])
    faces = []
    ring = lambda r, s: 1 + r * segments + s % segments  # noqa: E731
    for s in range(segments):
        faces.append([0, ring(0, s), ring(0, s + 1)])
        faces.append([len(d) - 1, ring(rings - 1, s + 1), ring(rings - 1, s)])
        for r in range(rings - 1):
            a, b, c, e = ring(r, s), ring(r, s + 1), ring(r + 1, s), ring(r + 1, s + 1)
            faces += [[a, c, e], [a, e, b]]
    return d, np.array(faces, dtype=np.int64)


def quadruped(body: Quadruped, pose: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere moulded into ``body`` (an ellipsoid, four legs and a head drawn out of it)
    and posed: each part turned about its root by its angle in ``pose``, the body held, ARAP
    between. A closed, manifold mesh whose vertices keep their meaning across bodies and
    poses."""
    d, faces = sphere(30, 60)
    radii = np.array([body.length, 0.45 * body.girth, 0.4 * body.girth])
    rest = d * radii
    parts = []  # (membership of each vertex, how far the part is drawn out, pose key)
    for leg, (x, y) in LEGS.items():
        anchor = np.array([x, y, -1.0]) / np.linalg.norm([x, y, -1.0])
        parts.append((np.exp(-(1 - d @ anchor) / 0.05), (0.0, 0.0, -body.legs), leg))
    head = np.array([1.0, 0.0, 0.3]) / np.linalg.norm([1.0, 0.0, 0.3])
    parts.append((np.exp(-(1 - d @ head) / 0.05), 0.6 * head, "head"))
    for weight, offset, _ in parts:
        rest = rest + weight[:, None] * np.asarray(offset)
    targets, held = rest.copy(), np.ones(len(d), bool)
    for weight, _, name in parts:
        part, root = weight > 0.5, (weight > 0.05) & (weight < 0.1)
        held &= weight < 0.05
        joint = rest[root].mean(axis=0)
        turn = np.radians(pose.get(name, 0.0))
        c, s_ = np.cos(turn), np.sin(turn)
        x, z = rest[part, 0] - joint[0], rest[part, 2] - joint[2]
        targets[part, 0], targets[part, 2] = joint[0] + c * x + s_ * z, joint[2] - s_ * x + c * z
        held |= part
    posed = iep_geom.Arap(rest, faces, hard=np.flatnonzero(held)).deform(rest, targets, 20)
    return posed.astype(np.float32), faces


def test_a_quadruped_trains_and_evaluates_through_the_obj_path(tmp_path: Path, capsys) -> None:
    data = tmp_path / "animals"
    data.mkdir()
    bodies = [Quadruped(1.0, 1.0, 0.8), Quadruped(1.3, 0.8, 1.0), Quadruped(0.9, 1.2, 0.6)]
    bodies.append(Quadruped(1.15, 1.0, 1.2))
    labels = []
    for s, body in enumerate(bodies):
        for name, pose in QUADRUPED_POSES.items():
            v, f = quadruped(body, pose)
            assert iep_geom.validate(v, f)["closed_manifold"]
            iep_geom.save_mesh(data / f"animal{s}_{name}.obj", v, f)
            labels.append({"file": f"animal{s}_{name}.obj", "subject": s, "pose": name})
    (data / LABELS).write_text(json.dumps({"meshes": labels}))
    holdout = ["--holdout-subjects", "2", "3", "--holdout-poses", "walk", "graze"]
    run, model = tmp_path / "run", tmp_path / "model.pt"
    train_main(
        [
            *("--config", config_file(tmp_path), "--data", str(data), "--out", str(run)),
            *("--stages", "20", "0", "0", "--teacher", *holdout),
        ]
    )
    export_main([str(run), "-o", str(model)])
    evaluate_main(
        [str(model), "--data", str(data), "--pairs", "6", "--out", str(tmp_path / "r"), *holdout]
    )
    out = capsys.readouterr().out
    assert (
        "subjects and poses from labels.json; held out: subjects 2 3, pose families walk graze"
        in out
    )
    report = json.loads((tmp_path / "r" / "report.json").read_text())["models"]
    figures = {
        row: [report[row]["splits"][split]["disentanglement_error"] for split in SPLITS]
        for row in ("shape unchanged", "geometric", "ours, refined")
    }
    assert min(figures["shape unchanged"]) > 0.05  # the poses differ
    for geometric, unchanged in zip(figures["geometric"], figures["shape unchanged"], strict=True):
        assert geometric < 0.75 * unchanged  # the correspondence transfer works on it too
    assert all(np.isfinite(figures["ours, refined"]))
