"""The protocol on meshes no one here made (``python -m iep_train.evaluate --strangers``): its
cases carry true answers in the shape source's vertex order, the pose source reaches iep
without correspondence, a run writes its report and picture, and no multi-part character
comes back in pieces. The meshes are read from
the shared data folder, which the repository never carries: skipped, naming the path, where
it is absent."""

import json
from pathlib import Path

import iep_geom
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from iep_train import strangers
from iep_train.data.shared import shared_file
from iep_train.evaluate import main


@pytest.fixture(autouse=True)
def shared_meshes() -> None:
    try:
        shared_file("characters/kenney_platformer_character.glb")
        shared_file("scans/faust/tr_reg_020.obj")
    except FileNotFoundError as absent:
        pytest.skip(str(absent))


def test_a_character_case_is_the_character_posed_by_its_own_animation() -> None:
    cases = list(strangers.characters(limit=1))
    assert [c.group for c in cases] == ["characters"] * len(strangers.CHARACTERS)
    kenney = cases[0]
    rest, faces = iep_geom.GltfScene(
        shared_file("characters/kenney_platformer_character.glb")
    ).rest()
    np.testing.assert_array_equal(kenney.shape, rest)
    np.testing.assert_array_equal(kenney.faces, faces)
    # Posed away from rest, with the rest mesh's edges nearly kept (a rigid-part robot).
    size = np.linalg.norm(rest.max(axis=0) - rest.min(axis=0))
    assert iep_geom.disentanglement_error(kenney.answer, rest) > 0.03 * size
    assert iep_geom.edge_length_error(kenney.answer, rest, faces) < 0.05


def test_scan_cases_pair_other_subjects_with_an_answer_of_the_shape_sources() -> None:
    faust = next(strangers.scans(limit=1))
    assert faust.name.startswith("FAUST")
    # The answer is the shape source's subject: its edges are the shape source's, not the pose
    # source's (another subject).
    own = iep_geom.edge_length_error(faust.answer, faust.shape, faust.faces)
    other = iep_geom.edge_length_error(faust.pose, faust.shape, faust.faces)
    assert own < other


def test_the_pose_source_is_shuffled_and_turned_about_its_up_axis() -> None:
    v, f = iep_geom.load_mesh(shared_file("scans/faust/tr_reg_020.obj"))
    w, g = strangers.shuffled(v, f, seed=3)
    assert not np.array_equal(w, v)
    assert iep_geom.surface_area(w, g) == pytest.approx(iep_geom.surface_area(v, f), rel=1e-6)
    np.testing.assert_array_equal(np.sort(w, axis=0), np.sort(v, axis=0))
    turned = strangers.turned(v, "+y")
    # The same body, its heights kept and its horizontal directions turned by 30°.
    np.testing.assert_allclose(turned[:, 1], v[:, 1], atol=1e-6)
    a, b = (x[:, [0, 2]] - x[:, [0, 2]].mean(axis=0) for x in (v, turned))
    angle = Rotation.align_vectors(np.c_[b, 0 * b[:, :1]], np.c_[a, 0 * a[:, :1]])[0]
    assert np.degrees(angle.magnitude()) == pytest.approx(strangers.TURN_DEGREES, abs=0.1)


def test_the_error_ignores_a_rigid_motion_and_measures_the_rest() -> None:
    v, _ = iep_geom.load_mesh(shared_file("scans/faust/tr_reg_020.obj"))
    turn = Rotation.from_euler("xyz", [20, -70, 35], degrees=True).as_matrix()
    moved = (v @ turn.T + [0.3, -1.0, 2.0]).astype(np.float32)
    assert strangers.aligned_error(moved, v) < 1e-5
    # A uniform 1 cm shift of every vertex along its own direction from the centre is not rigid.
    out = v - v.mean(axis=0)
    grown = v + 0.01 * out / np.linalg.norm(out, axis=1, keepdims=True)
    assert strangers.aligned_error(grown, v) == pytest.approx(0.01, rel=0.2)


def test_a_part_moved_away_from_the_body_breaks_its_contacts() -> None:
    scene = iep_geom.GltfScene(shared_file("characters/kenney_platformer_character.glb"))
    rest, faces = scene.rest()
    assert strangers.broken_contacts(rest, rest, faces) == 0
    # The part of the last face (the antenna) lifted by a fifth of the robot's size: its
    # contacts are broken, and no other.
    n = len(rest)
    edges = np.concatenate([faces[:, :2], faces[:, 1:]])
    graph = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    size = np.linalg.norm(rest.max(axis=0) - rest.min(axis=0))
    lifted = rest.copy()
    antenna = labels == labels[faces[-1, 0]]
    lifted[antenna] += [0.0, 0.2 * size, 0.0]
    near = cKDTree(rest[~antenna]).query_ball_point(rest[antenna], strangers.CONTACT * size)
    touching = {labels[~antenna][j] for js in near for j in js}
    assert touching and strangers.broken_contacts(lifted, rest, faces) == len(touching)
    # Moving the whole body breaks nothing.
    assert strangers.broken_contacts(rest + 5.0, rest, faces) == 0


def test_a_run_reports_every_row_and_draws_every_pair(tmp_path: Path) -> None:
    main(["--strangers", "--limit", "1", "--out", str(tmp_path)])
    report = json.loads((tmp_path / "report.json").read_text())
    assert set(report["groups"]) == {"characters", "scans"}
    for case in report["cases"]:
        rows = case["rows"]
        assert list(rows) == list(strangers.ROWS)
        assert rows["shape unchanged"]["ratio"] == pytest.approx(1.0)
        # With the true correspondence the answer is near: the cases line up.
        assert rows["geometric, true correspondence"]["ratio"] < 0.25, case["name"]
        assert all(np.isfinite(r["error"]) and r["error"] >= 0 for r in rows.values())
        assert rows["shape unchanged"]["broken_contacts"] == 0
        # Multi-part characters (a mech of 52 plates, a figure of 66 pieces) stay in one
        # piece through the default path.
        assert rows["iep"]["broken_contacts"] == 0, case["name"]
    assert (tmp_path / "report.png").stat().st_size > 10_000
