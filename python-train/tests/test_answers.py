"""The answers' steps after the network (:mod:`iep_train.answers`)."""

from __future__ import annotations

import iep_geom
import numpy as np
from conftest import REPO

from iep_train.answers import register


def test_a_firmer_registration_weight_pulls_a_result_nearer_the_pose_source() -> None:
    """b in a's pose (the geometric answer) swayed by a few centimetres, a smooth offset that
    ARAP barely resists, registered back onto the answer's surface with the weights given:
    each brings it nearer, the firmer one more."""
    a, _ = iep_geom.load_mesh(REPO / "assets" / "a.obj")
    b, faces = iep_geom.load_mesh(REPO / "assets" / "b.obj")
    answer = iep_geom.correspondence_transfer(a, b, faces)
    sway = np.zeros_like(answer)
    sway[:, 0] = 0.04 * np.sin(3 * answer[:, 2])
    start = (answer + sway).astype(np.float32)
    before = iep_geom.disentanglement_error(start, answer)
    error = {
        w: iep_geom.disentanglement_error(register(start, answer, faces, b, faces, [w]), answer)
        for w in (3e-4, 1e-2)
    }
    assert error[1e-2] < 0.9 * error[3e-4] and error[3e-4] < before, (before, error)
