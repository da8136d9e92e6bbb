"""Synthetic hands: anny's left hand and wrist cut from the body, posed by its finger bones.

The ``hand`` topology (778 vertices, MANO's count; :data:`~iep_train.data.bodies.TOPOLOGIES`)
is the part of the rest body that anny's hand bones carry, decimated: an open surface that ends
at the wrist, as MANO's does. Every hand is mapped onto it like a body and then placed in the
hand's own frame (:func:`place_hands`): the wrist opening's centre at the origin, the fingers
along +Z, the back of the hand towards −Y, so the preview camera sees it.

Finger poses turn each finger bone about its own axes in the rest skeleton: ``curl`` about the
bone's x axis (positive closes the hand), ``spread`` about its z axis (positive away from the
middle finger). A :class:`HandPose` gives three curls (base, middle, tip joint) and a spread per
finger, numbered as anny's bones: 1 the thumb … 5 the little finger.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np
from scipy.spatial.transform import Rotation

from iep_train.data.bodies import REST_SUBJECT, Topology, run_anny
from iep_train.data.poses import Pose

FINGERS = (1, 2, 3, 4, 5)
Curls = tuple[float, float, float]

#: The random sampler's limits per finger: (curl minima, curl maxima) of its three joints.
CURL_LIMITS: dict[int, tuple[Curls, Curls]] = {
    1: ((-10.0, -10.0, -10.0), (40.0, 50.0, 60.0)),
    **{i: ((-10.0, 0.0, 0.0), (90.0, 100.0, 70.0)) for i in (2, 3, 4, 5)},
}
#: The sampler's spread limit, degrees either way.
SPREAD_LIMIT = 15.0


@dataclass(frozen=True)
class HandPose:
    """Per finger, the curls of its three joints and its spread (degrees); fingers left out
    are straight."""

    name: str
    curls: dict[int, Curls] = field(default_factory=dict)
    spreads: dict[int, float] = field(default_factory=dict)

    def pose(self) -> Pose:
        """The same pose as a body :class:`~iep_train.data.poses.Pose` (angles per bone)."""
        axes = bone_axes()
        angles = {}
        for finger in FINGERS:
            for joint, curl in enumerate(self.curls.get(finger, (0.0, 0.0, 0.0)), start=1):
                bone = f"finger{finger}-{joint}.L"
                x, z = axes[bone]
                spread = self.spreads.get(finger, 0.0) if joint == 1 else 0.0
                turn = Rotation.from_rotvec(np.radians(curl) * x) * Rotation.from_rotvec(
                    np.radians(spread) * z
                )
                angles[bone] = tuple(float(a) for a in turn.as_euler("yxz", degrees=True))
        return Pose(self.name, angles)


@cache
def _rest_skeleton() -> tuple[list[str], np.ndarray, np.ndarray]:
    """The rest subject's bone labels, bone frames ``[B, 3, 3]`` and heads ``[B, 3]``."""
    from iep_train.data.bodies import anny_model

    out = run_anny(REST_SUBJECT, [Pose("rest")])
    return anny_model().bone_labels, out["rest_bone_poses"][0, :, :3, :3], out["rest_bone_heads"][0]


@cache
def bone_axes() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each finger bone's curl and spread axes (world frame): its x axis, and its z axis
    turned so that a positive spread moves the finger away from the middle finger."""
    labels, frames, heads = _rest_skeleton()
    middle = heads[labels.index("finger3-1.L")]
    axes = {}
    for finger in FINGERS:
        for joint in (1, 2, 3):
            bone = f"finger{finger}-{joint}.L"
            x, z = frames[labels.index(bone)][:, 0], frames[labels.index(bone)][:, 2]
            # A positive turn about z moves the bone's tip towards −x.
            away = -np.sign(np.dot(x, heads[labels.index(bone)] - middle)) or 1.0
            axes[bone] = (x, away * z)
    return axes


def place_hands(vertices: np.ndarray, topology: Topology) -> np.ndarray:
    """Hands ``[..., n, 3]`` on the hand topology in the hand's frame: the centre of the wrist
    opening (the boundary vertices) at the origin, the wrist bone's axes as the coordinates
    (its z along X, its x along Y, its y, the fingers' direction, along Z)."""
    labels, frames, _ = _rest_skeleton()
    wrist = frames[labels.index("wrist.L")]
    to_hand = np.stack([wrist[:, 2], wrist[:, 0], wrist[:, 1]], axis=1)
    opening = vertices[..., boundary_vertices(topology.faces), :].mean(axis=-2, keepdims=True)
    return (vertices - opening) @ to_hand


def boundary_vertices(faces: np.ndarray) -> np.ndarray:
    """The vertices on edges that only one face has."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    return np.unique(unique[counts == 1])


STRAIGHT: Curls = (0.0, 0.0, 0.0)
#: Each finger's curls in a fist.
FIST: dict[int, Curls] = {1: (30.0, 40.0, 40.0), **{i: (85.0, 95.0, 65.0) for i in (2, 3, 4, 5)}}


def _closed_but(name: str, given: dict[int, Curls]) -> HandPose:
    """A pose with the fingers in ``given`` curled so, the others closed as in a fist."""
    return HandPose(name, {**{i: FIST[i] for i in FINGERS if i not in given}, **given})


#: The named hand poses, in a fixed order.
HAND_POSES: list[HandPose] = [
    HandPose("flat"),
    HandPose("fist", dict(FIST)),
    HandPose("spread", spreads={1: 15.0, 2: 15.0, 4: 15.0, 5: 20.0}),
    HandPose("relaxed", {1: (10.0, 10.0, 15.0), **{i: (20.0, 30.0, 20.0) for i in (2, 3, 4, 5)}}),
    HandPose("claw", {1: (10.0, 30.0, 40.0), **{i: (0.0, 80.0, 60.0) for i in (2, 3, 4, 5)}}),
    _closed_but("point", {2: STRAIGHT}),
    HandPose("pinch", {1: (35.0, 20.0, 20.0), 2: (45.0, 50.0, 30.0)}),
    _closed_but("thumbs_up", {1: (-10.0, -10.0, 0.0)}),
    _closed_but("count_1", {1: STRAIGHT}),  # counted from the thumb
    _closed_but("count_2", {1: STRAIGHT, 2: STRAIGHT}),
    _closed_but("count_3", {1: STRAIGHT, 2: STRAIGHT, 3: STRAIGHT}),
    _closed_but("count_4", {2: STRAIGHT, 3: STRAIGHT, 4: STRAIGHT, 5: STRAIGHT}),
    HandPose("count_5", {1: (-10.0, 0.0, 0.0)}, {1: 20.0}),
    _closed_but("horns", {2: STRAIGHT, 5: STRAIGHT}),
    HandPose("ok", {1: (35.0, 25.0, 25.0), 2: (50.0, 60.0, 40.0)}, {4: 8.0, 5: 12.0}),
    HandPose("grip", {1: (20.0, 20.0, 20.0), **{i: (50.0, 60.0, 40.0) for i in (2, 3, 4, 5)}}),
]


def named_hand_poses() -> list[Pose]:
    """:data:`HAND_POSES` as body poses."""
    return [p.pose() for p in HAND_POSES]


def random_hand_pose(rng: np.random.Generator, name: str) -> Pose:
    """A hand pose with every curl uniform within :data:`CURL_LIMITS` and every spread within
    ±:data:`SPREAD_LIMIT`."""
    curls = {i: tuple(float(a) for a in rng.uniform(*CURL_LIMITS[i])) for i in FINGERS}
    spreads = {i: float(rng.uniform(-SPREAD_LIMIT, SPREAD_LIMIT)) for i in FINGERS}
    return HandPose(name, curls, spreads).pose()
