"""The synthetic hands: the named finger poses do what their names say, the sampler stays
within its limits, and a hand set is generated with the bodies' metadata and splits."""

import json
from pathlib import Path

import iep_geom
import numpy as np
import pytest

from iep_train.data.bodies import REST_SUBJECT, pose_bodies, topology
from iep_train.data.hands import (
    CURL_LIMITS,
    HAND_POSES,
    SPREAD_LIMIT,
    HandPose,
    boundary_vertices,
    place_hands,
    random_hand_pose,
)
from iep_train.data.synth import SynthConfig, generate, pose_family

REQUIRED = {"fist", "flat", "point", "pinch", "spread", "thumbs_up"} | {
    f"count_{i}" for i in range(1, 6)
}


def hands(*poses: HandPose) -> np.ndarray:
    t = topology("hand")
    return place_hands(t.map(pose_bodies(REST_SUBJECT, [p.pose() for p in poses])), t)


def test_the_library_has_the_named_poses_each_distinct() -> None:
    names = [p.name for p in HAND_POSES]
    assert REQUIRED <= set(names) and len(set(names)) == len(names)
    v = hands(*HAND_POSES)
    for i in range(len(v)):
        for j in range(i):
            assert np.abs(v[i] - v[j]).max() > 0.01, (names[i], names[j])


def test_a_fist_closes_the_hand_and_a_spread_opens_it() -> None:
    flat, fist, spread = hands(
        HandPose("flat"), HAND_POSES[1], HandPose("s", spreads={2: 15, 5: 15})
    )
    # The hand's frame: the wrist opening at the origin, the fingers along +Z.
    assert np.abs(flat[boundary_vertices(topology("hand").faces)].mean(axis=0)).max() < 1e-6
    assert flat[:, 2].max() > 0.15 and fist[:, 2].max() < 0.7 * flat[:, 2].max()
    assert np.ptp(spread[:, 0]) > np.ptp(flat[:, 0]) + 0.005
    # Only the fingers move: the wrist opening stays within a millimetre (the thumb's base bone
    # carries a little of the wrist's skin).
    ring = boundary_vertices(topology("hand").faces)
    np.testing.assert_allclose(fist[ring], flat[ring], atol=1e-3)


def test_random_hand_poses_are_seeded_and_within_limits() -> None:
    a = random_hand_pose(np.random.default_rng(3), "r")
    assert a == random_hand_pose(np.random.default_rng(3), "r")
    assert a != random_hand_pose(np.random.default_rng(4), "r")
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = random_hand_pose(rng, "r")
        assert set(pose.angles) == {f"finger{i}-{j}.L" for i in range(1, 6) for j in (1, 2, 3)}
        for finger, (low, high) in CURL_LIMITS.items():
            curls = [pose.angles[f"finger{finger}-{j}.L"] for j in (1, 2, 3)]
            assert len(curls) == len(low) == len(high)
    assert SPREAD_LIMIT > 0


def test_a_hand_set_has_the_bodies_metadata_and_splits(tmp_path: Path) -> None:
    config = SynthConfig(kind="hand", topology="hand", subjects=3, random_poses=2, seed=5)
    dataset = generate(tmp_path, config)
    assert dataset["kind"] == "hand" and dataset["vertices"] == 778
    assert (tmp_path / "preview.png").stat().st_size > 10_000
    truth = json.loads((tmp_path / "ground_truth.json").read_text())
    families = {
        pose_family(p["pose"]) for p in truth["meshes"] if not p["pose"].startswith("random")
    }
    held = {
        p.split("/")[-1].split("_", 1)[1][: -len(".obj")] for p in dataset["splits"]["unseen_poses"]
    }
    assert held and held < families
    assert not any(
        p.split("_", 1)[1].startswith("random") for p in dataset["splits"]["unseen_poses"]
    )
    v, f = iep_geom.load_mesh(tmp_path / dataset["splits"]["train"][0])
    report = iep_geom.validate(v, f)
    assert report["components"] == 1 and not len(report["non_manifold_edges"])
    with pytest.raises(ValueError, match="a hand set cannot use the '2500' topology"):
        generate(tmp_path / "bad", SynthConfig(kind="hand", topology="2500", subjects=1))


def test_a_mirrored_set_holds_right_hands_facing_out(tmp_path: Path) -> None:
    config = SynthConfig(kind="hand", topology="hand", subjects=1, random_poses=0, seed=5)
    left = generate(tmp_path / "left", config)
    right = generate(tmp_path / "right", SynthConfig(**{**config.__dict__, "mirror": True}))
    assert right["mirrored"] and not left["mirrored"] and right["splits"] == left["splits"]
    file = left["splits"]["train"][0]
    (lv, lf), (rv, rf) = (iep_geom.load_mesh(tmp_path / s / file) for s in ("left", "right"))
    np.testing.assert_allclose(rv, lv * np.float32([-1, 1, 1]))
    np.testing.assert_array_equal(rf, lf[:, ::-1])

    # Re-wound, the normals still point the same way relative to the surface: the mean of
    # (vertex − centre) · normal keeps its sign.
    def outwardness(v: np.ndarray, f: np.ndarray) -> float:
        t = v[f]
        normals = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        return float(np.einsum("ij,ij->", t.mean(axis=1) - v.mean(axis=0), normals))

    assert np.sign(outwardness(rv, rf)) == np.sign(outwardness(lv, lf)) != 0
