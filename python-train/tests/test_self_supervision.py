"""The ARAP self-supervision's re-posing: it finds the head, hands and feet, swings them
rigidly, holds the core and keeps the body's edges."""

import iep_geom
import numpy as np
import pytest

from iep_train.data.bodies import Subject, pose_bodies, topology
from iep_train.data.poses import named_poses
from iep_train.self_supervision import Extremities, find_extremities, swing


@pytest.fixture(scope="module")
def body() -> tuple[np.ndarray, np.ndarray, Extremities]:
    """A subject in the T-pose on the 2,500 topology (z up, left on +x), centred."""
    t = topology("2500")
    v = t.map(pose_bodies(Subject(0.3, 0.7, 0.5, 0.5, 0.5, 0.5), [named_poses()["t_pose"]]))[0]
    v = v - (v.max(axis=0) + v.min(axis=0)) / 2
    return v, t.faces, find_extremities(v, t.faces)


def test_the_extremities_are_the_head_hands_and_feet(body) -> None:
    v, _, ex = body
    tips = sorted((v[r].mean(axis=0) for r in ex.regions), key=lambda c: c[2])
    feet, hands, head = tips[:2], tips[2:4], tips[4]
    assert all(c[2] < v[:, 2].min() + 0.3 for c in feet)  # at the bottom
    assert head[2] > v[:, 2].max() - 0.3 and abs(head[0]) < 0.05  # on top, in the middle
    assert sorted(np.sign(c[0]) for c in hands) == [-1, 1]  # one on each side ...
    assert all(abs(c[0]) > 0.5 for c in hands)  # ... at the ends of the arms
    regions = [set(r) for r in ex.regions] + [set(ex.core)]
    assert sum(map(len, regions)) == len(set().union(*regions))  # disjoint
    assert ex.centre in ex.core


def test_overlapping_regions_are_made_disjoint_so_a_swing_works(body) -> None:
    """Regions wide enough to overlap (each reaching most of the way to the centre) would
    list a vertex twice among ARAP's handles, which it refuses."""
    v, f, _ = body
    wide = find_extremities(v, f, region_fraction=0.6, core_fraction=0.3)
    handles = np.concatenate([wide.core, *wide.regions])
    assert len(handles) == len(np.unique(handles))
    assert all(len(r) > 0 for r in wide.regions)
    swung = swing(v, f, wide, np.random.default_rng(0))
    assert np.isfinite(swung).all()


def test_a_swing_turns_the_extremities_rigidly_and_keeps_the_edges(body) -> None:
    v, f, ex = body
    swung = swing(v, f, ex, np.random.default_rng(3))
    again = swing(v, f, ex, np.random.default_rng(3))
    np.testing.assert_array_equal(swung, again)  # seeded
    assert not np.allclose(swung, swing(v, f, ex, np.random.default_rng(4)))
    # Up to the re-centring, the core stays and each region moves as a rigid body.
    shift = (swung[ex.core] - v[ex.core]).mean(axis=0)
    np.testing.assert_allclose(swung[ex.core] - shift, v[ex.core], atol=1e-4)
    for region in ex.regions:
        d_before = np.linalg.norm(v[region][:, None] - v[region][None], axis=-1)
        d_after = np.linalg.norm(swung[region][:, None] - swung[region][None], axis=-1)
        np.testing.assert_allclose(d_after, d_before, atol=1e-4)
    moved = np.linalg.norm(swung - shift - v, axis=1)
    assert moved[np.concatenate(ex.regions)].mean() > 0.1  # a real change of pose ...
    assert iep_geom.edge_length_error(swung, v, f) < 0.05  # ... of the same body
