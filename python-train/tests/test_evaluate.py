"""Evaluation: pairs follow the protocol, the metrics are wired (an oracle scores zero, the
"shape unchanged" baseline scores what iep_geom says), reports are written, and bad models are
named."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import iep_geom
import numpy as np
import pytest
from conftest import REPO

from iep_train.answers import COPIED, GEOMETRIC, UNCHANGED, load_model, model_rows
from iep_train.data.bodies import SubjectRanges
from iep_train.data.layouts import DataSpec
from iep_train.data.loaders import SyntheticBodies
from iep_train.data.synth import SynthConfig, generate
from iep_train.evaluate import (
    SPLITS,
    cross_topology_poses,
    evaluate,
    pairs,
    surface_distance,
    table,
)

#: The adult subject ranges that the figures in ``MEASURED`` were measured on.
#: The pose families the adults set held out when the figures below were measured (each seed
#: drew its own then; sets hold out fixed families now).
ADULTS_HELD_OUT = ("bend_forward", "kick_side", "lunge", "standing", "wave")
ADULTS = SubjectRanges(
    age=(0.55, 0.85),
    muscle=(0.25, 0.75),
    weight=(0.25, 0.75),
    height=(0.35, 0.65),
    proportions=(0.3, 0.7),
)


#: Ten adults in the named poses on the small topology (the test set's configuration).
ADULTS_SET = SynthConfig(
    subjects=10,
    subject_ranges=ADULTS,
    random_poses=0,
    topology="2500",
    preview_count=4,
    held_out_families=ADULTS_HELD_OUT,
)


@pytest.fixture(scope="module")
def test_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Ten adults in the named poses on the small topology: two held-out subjects, so that
    every test split has pairs."""
    root = tmp_path_factory.mktemp("eval")
    generate(root, ADULTS_SET)
    return root


def ground_truths(poses: Path, shapes: Path) -> dict[tuple[bytes, bytes], np.ndarray]:
    """Every pair's ground truth in the set ``shapes``, keyed by the pose source's vertices
    in the set ``poses`` (the same subjects and poses, on its own topology) and the shape
    source's."""
    truth = {}
    for split in SPLITS:
        ds, others = (SyntheticBodies(root, split, labels=True) for root in (shapes, poses))
        index, other = (
            {(s, p): i for i, (s, p) in enumerate(zip(d.subjects, d.poses, strict=True))}
            for d in (ds, others)
        )
        for i in range(len(ds)):
            pose = others.vertices(other[(ds.subjects[i], ds.poses[i])]).tobytes()
            for j in range(len(ds)):
                k = index.get((ds.subjects[j], ds.poses[i]))
                if k is not None:
                    truth[(pose, ds.vertices(j).tobytes())] = ds.vertices(k)
    return truth


def test_pairs_follow_the_protocol(test_set: Path) -> None:
    for split in SPLITS:
        ds = SyntheticBodies(test_set, split, labels=True)
        triples = pairs(ds, 50, np.random.default_rng(0))
        assert len(triples) > 0 and len(set(map(tuple, triples))) == len(triples)
        for i, j, k in triples:
            assert ds.subjects[i] != ds.subjects[j] and ds.poses[i] != ds.poses[j]
            assert ds.subjects[k] == ds.subjects[j] and ds.poses[k] == ds.poses[i]


def test_an_oracle_scores_zero_and_the_baseline_what_iep_geom_says(
    test_set: Path, tmp_path: Path
) -> None:
    truth = ground_truths(test_set, test_set)

    def oracle(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        return truth[(pose.tobytes(), shape.tobytes())]

    report = evaluate({"oracle": (oracle, {})}, DataSpec(test_set), tmp_path, pair_count=8, seed=3)
    assert json.loads((tmp_path / "report.json").read_text()) == report
    assert (tmp_path / "report.png").stat().st_size > 1000
    for split in SPLITS:
        ours = report["models"]["oracle"]["splits"][split]
        assert ours["disentanglement_error"] == 0.0 and ours["pmd_1e4"] == 0.0
        assert ours["edge_length_error"] == 0.0
        base = report["models"][UNCHANGED]["splits"][split]
        assert base["geodesic_distortion"] == 0.0 and base["disentanglement_error"] > 0.01
    # The baseline's figure, recomputed from the same pairs.
    ds = SyntheticBodies(test_set, SPLITS[0], labels=True)
    triples = pairs(ds, 8, np.random.default_rng(3))
    expected = np.mean(
        [iep_geom.disentanglement_error(ds.vertices(j), ds.vertices(k)) for _, j, k in triples]
    )
    got = report["models"][UNCHANGED]["splits"][SPLITS[0]]["disentanglement_error"]
    assert got == pytest.approx(expected, rel=1e-9)
    assert "oracle" in table(report)
    # Refining the ground truth (already b's body in a's pose) moves it by the refinement's own
    # floor: the geometric transfer's error, about 2 cm (pose-dependent bulges are no rotation),
    # and the weak position pull's drift towards b's own pose, about 1 cm more.
    for split in SPLITS:
        again = report["models"]["oracle, refined"]["splits"][split]
        assert 0 < again["disentanglement_error"] < 0.035


def test_model_rows_are_raw_refined_and_from_a_shuffled_half(test_set: Path) -> None:
    seen: list[np.ndarray] = []

    def recording(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        seen.append(pose)
        return shape

    rows = model_rows({"m": (recording, {})}, half=True, seed=0)
    assert list(rows) == [
        "m",
        "m, refined",
        "m, pose: shuffled half",
        "m, pose: shuffled half, refined",
    ]
    ds = SyntheticBodies(test_set, SPLITS[0], labels=False)
    pose, shape, faces = ds.vertices(0), ds.vertices(1), ds.faces
    half, _ = rows["m, pose: shuffled half"]
    assert half(pose, shape, faces) is shape
    given = seen[-1]
    assert len(given) == len(pose) // 2
    assert {tuple(v) for v in given} <= {tuple(v) for v in pose}
    assert not np.array_equal(given, pose[: len(given)])
    refined_half, _ = rows["m, pose: shuffled half, refined"]
    np.testing.assert_allclose(refined_half(pose, shape, faces), shape, atol=1e-5)


def test_a_file_that_is_no_model_is_named(test_set: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.pt"
    bad.write_text("not a model")
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "iep_train.evaluate",
            str(bad),
            "--data",
            str(test_set),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode != 0
    assert "bad.pt: not an exported iep model" in run.stderr


#: The figures measured independently of this project, in numpy, on the adults set's (the
#: first default set's) 2,500-vertex test splits with 48 pairs per split (drawn otherwise
#: than `pairs` draws them): mean vertex error in metres after bounding-box centring. The
#: geometric transfer must reproduce its own within 2 mm; the trivial answers depend more on
#: which pairs are drawn (over all pairs of the splits they are 0.333 / 0.317 / 0.317 and
#: 0.0216 / 0.0525 / 0.0218).
MEASURED = {
    UNCHANGED: (0.314, 0.311, 0.330),
    COPIED: (0.0224, 0.0591, 0.0218),
    GEOMETRIC: (0.0214, 0.0231, 0.0219),
}


def test_the_geometric_transfer_reproduces_the_measured_figures(
    test_set: Path, tmp_path: Path
) -> None:
    report = evaluate({}, DataSpec(test_set), tmp_path, pair_count=48, seed=0, picture_pairs=1)
    rows = report["models"]
    for name, figures in MEASURED.items():
        tolerance = (lambda x: 0.002) if name == GEOMETRIC else (lambda x: 0.1 * x)
        for split, expected in zip(SPLITS, figures, strict=True):
            got = rows[name]["splits"][split]["disentanglement_error"]
            assert abs(got - expected) < tolerance(expected), f"{name}, {split}: {got:.4f} m"
    for split in SPLITS:
        geometric, copied = rows[GEOMETRIC]["splits"][split], rows[COPIED]["splits"][split]
        # It beats copying the pose source in identity and in geodesics.
        assert geometric["edge_length_error"] < 0.8 * copied["edge_length_error"]
        assert geometric["geodesic_distortion"] < copied["geodesic_distortion"]


@pytest.fixture(scope="module")
def wide_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Ten subjects of the default (wide) phenotype ranges, the bundled model's training
    distribution, in the named poses on the small topology."""
    root = tmp_path_factory.mktemp("wide")
    generate(root, SynthConfig(subjects=10, random_poses=0, topology="2500", preview_count=4))
    return root


def test_refining_the_bundled_models_results_restores_b_s_body_and_keeps_the_pose(
    wide_set: Path,
) -> None:
    """The bundled model's results carried onto the shape source's edges with iep_geom's
    refinement options: nearer the ground truth's edge lengths than the midpoint between
    "shape unchanged" and "pose source copied" (the intrinsic floor) and than 1.5× "shape
    unchanged" (the goal; the earlier options, 10 iterations at 1e-3, missed it), nearer than
    one solve with the transfer's default options, at a lower vertex error than that solve."""
    transfer, _ = load_model(REPO / "assets" / "model.pt")
    ds = SyntheticBodies(wide_set, "unseen_both", labels=True)
    f = ds.faces
    rows: dict[str, list[tuple[float, float]]] = {}
    for i, j, k in pairs(ds, 8, np.random.default_rng(0)):
        pose, shape, truth = ds.vertices(i), ds.vertices(j), ds.vertices(k)
        raw = np.ascontiguousarray(transfer(pose, shape, f))
        results = {
            UNCHANGED: shape,
            COPIED: pose,
            "one solve": iep_geom.correspondence_transfer(raw, shape, f),
            "refined": iep_geom.correspondence_transfer(
                raw,
                shape,
                f,
                iterations=iep_geom.REFINE_ITERATIONS,
                position_weight=iep_geom.REFINE_POSITION_WEIGHT,
            ),
        }
        for name, out in results.items():
            rows.setdefault(name, []).append(
                (
                    iep_geom.disentanglement_error(out, truth),
                    iep_geom.edge_length_error(out, truth, f),
                )
            )
    figures = {name: np.mean(values, axis=0) for name, values in rows.items()}
    midpoint = (figures[UNCHANGED][1] + figures[COPIED][1]) / 2
    assert figures["refined"][1] < midpoint, figures
    # And the goal: within 1.5× the edge-length error of b itself (its pose-free body).
    assert figures["refined"][1] < 1.5 * figures[UNCHANGED][1], figures
    assert figures["refined"][1] < 0.8 * figures["one solve"][1], figures
    assert figures["refined"][0] < figures["one solve"][0], figures
    assert figures["refined"][0] < 0.5 * figures[UNCHANGED][0], figures


@pytest.fixture(scope="module")
def fine_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The test set's bodies (its configuration and seed) on the 6,890-vertex topology."""
    root = tmp_path_factory.mktemp("eval6890")
    generate(root, replace(ADULTS_SET, topology="6890"))
    return root


def test_the_cross_topology_protocol_gives_models_the_other_topologys_pose_sources(
    test_set: Path, fine_set: Path, tmp_path: Path
) -> None:
    truth = ground_truths(fine_set, test_set)

    def oracle(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        assert len(pose) == 6890 and len(shape) == 2500
        return truth[(pose.tobytes(), shape.tobytes())]

    models = {"oracle": (oracle, {})}
    cross = evaluate(
        models,
        DataSpec(test_set),
        tmp_path / "x",
        pair_count=3,
        seed=3,
        pose_data=DataSpec(fine_set),
    )
    same = evaluate({}, DataSpec(test_set), tmp_path / "s", pair_count=3, seed=3)
    assert cross["pose_data"] == str(fine_set) and same["pose_data"] is None
    rows = cross["models"]
    assert list(rows) == [
        UNCHANGED,
        COPIED,
        GEOMETRIC,
        "oracle",
        "oracle, refined",
        "oracle, registered",
    ]
    for split in SPLITS:
        # The baselines keep the pose sources on the shape sources' topology (correspondence).
        for name in (UNCHANGED, COPIED, GEOMETRIC):
            assert rows[name]["splits"][split] == same["models"][name]["splits"][split]
        assert rows["oracle"]["splits"][split]["disentanglement_error"] == 0.0
        # Registered onto another subject's surface in the pose, b's body held by its edges.
        registered = rows["oracle, registered"]["splits"][split]["disentanglement_error"]
        unchanged = rows[UNCHANGED]["splits"][split]["disentanglement_error"]
        assert 0 < registered < 0.2 * unchanged
    assert (tmp_path / "x" / "report.png").stat().st_size > 1000


def test_a_pose_source_missing_from_the_pose_data_is_named(test_set: Path) -> None:
    poses = SyntheticBodies(test_set, "unseen_poses", labels=True)
    subjects = SyntheticBodies(test_set, "unseen_subjects", labels=True)
    triples = pairs(poses, 2, np.random.default_rng(0))
    s, p = poses.subjects[triples[0][0]], poses.poses[triples[0][0]]
    with pytest.raises(ValueError, match=f"other set: no mesh of subject {s} in pose {p}"):
        cross_topology_poses(poses, subjects, triples, "other set")


def test_the_bundled_model_across_topologies_from_the_command_line(
    test_set: Path, fine_set: Path, tmp_path: Path
) -> None:
    """Pose sources on 6,890 vertices, shape sources on 2,500, through `python -m
    iep_train.evaluate --pose-data`: the bundled model, refined, registered, and fitted and
    registered, within 0.35× "shape unchanged" (docs/EVALUATION.md has the figures on more
    pairs), the fit nearer than the registration alone; registration keeps b's edges better
    than refinement alone, within 1.5× b's own edge error."""
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "iep_train.evaluate",
            str(REPO / "assets" / "model.pt"),
            "--data",
            str(test_set),
            "--pose-data",
            str(fine_set),
            "--pairs",
            "2",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert "cross-topology" in run.stdout and "ours, registered" in run.stdout
    rows = json.loads((tmp_path / "report.json").read_text())["models"]

    def mean(name: str, figure: str) -> float:
        return float(np.mean([f[figure] for f in rows[name]["splits"].values()]))

    unchanged = mean(UNCHANGED, "disentanglement_error")
    for row in ("ours, refined", "ours, registered", "ours, fitted, registered"):
        assert mean(row, "disentanglement_error") < 0.35 * unchanged, row
    # The pose-code fit (the default path) lands nearer than the registration alone.
    fitted = mean("ours, fitted, registered", "disentanglement_error")
    assert fitted < mean("ours, registered", "disentanglement_error")
    edges = mean("ours, registered", "edge_length_error")
    assert edges < mean("ours, refined", "edge_length_error")
    assert edges < 1.5 * mean(UNCHANGED, "edge_length_error")


def test_the_surface_distance_ignores_size_and_place_and_sees_the_pose(test_set: Path) -> None:
    ds = SyntheticBodies(test_set, SPLITS[0], labels=True)
    v, f = ds.vertices(0), ds.faces
    assert surface_distance(v, (v, f), (v, f)) == 0.0
    # The pose source at another size and place: scaled back to the shape's area, centred.
    elsewhere = v * 10.0 + np.array([1.0, -2.0, 3.0], dtype=np.float32)
    assert surface_distance(v, (elsewhere, f), (v, f)) < 1e-5
    # Another pose is far, and the figure is in the shape source's units.
    other = ds.vertices(1)
    far = surface_distance(other, (v, f), (other, f))
    assert far > 0.01
    tenfold = surface_distance(other * 10, (v, f), (other * 10, f))
    assert tenfold == pytest.approx(10 * far, rel=1e-4)
