"""The pose library: named, anatomically plausible poses of anny's rig, and a seeded sampler
of random poses within joint limits.

A pose gives, per bone, three angles in degrees, applied as extrinsic Euler "yxz" rotations
in anny's ``local-ref`` frame (world-aligned at rest: Z up, the body faces −Y, ``.L`` bones on
+X; the rest pose is an A-pose):

- ``abduct`` about Y: for a left limb, negative moves it outwards and up (raising the left arm
  sideways is −Y); for the spine, side bend;
- ``flex`` about X: negative brings a hip or shoulder forward; positive bends a knee, and bends
  the spine forwards; negative bends an elbow;
- ``twist`` about Z: axial rotation.

Poses are written for the left side (and the centre); :func:`mirror` gives the right side's
angles as ``(−abduct, flex, −twist)``, the reflection x → −x.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

Angles = tuple[float, float, float]  # (abduct about Y, flex about X, twist about Z), degrees

#: Bones a pose may move, with the sampler's limits per angle (degrees).
JOINT_LIMITS: dict[str, tuple[Angles, Angles]] = {
    # bone: ((abduct min, flex min, twist min), (abduct max, flex max, twist max))
    "upperleg01": ((-45.0, -100.0, -20.0), (10.0, 30.0, 20.0)),
    "lowerleg01": ((0.0, 0.0, 0.0), (0.0, 120.0, 0.0)),
    "foot": ((-10.0, -30.0, 0.0), (10.0, 30.0, 0.0)),
    "clavicle": ((-15.0, -10.0, 0.0), (5.0, 10.0, 0.0)),
    "upperarm01": ((-120.0, -110.0, -40.0), (20.0, 40.0, 40.0)),
    "lowerarm01": ((0.0, -130.0, -30.0), (0.0, 0.0, 30.0)),
    "spine03": ((-15.0, -10.0, -25.0), (15.0, 30.0, 25.0)),
    "spine05": ((-10.0, -10.0, -20.0), (10.0, 20.0, 20.0)),
    "neck01": ((-20.0, -20.0, -40.0), (20.0, 30.0, 40.0)),
}

SIDED = {"upperleg01", "lowerleg01", "foot", "clavicle", "upperarm01", "lowerarm01"}


@dataclass(frozen=True)
class Pose:
    """A named pose: angles per bone name (``.L``/``.R`` for sided bones)."""

    name: str
    angles: Mapping[str, Angles] = field(default_factory=dict)

    def parameters(self, bone_labels: list[str]) -> np.ndarray:
        """anny's ``(104, 4, 4)`` bone transforms for this pose (rotations only)."""
        transforms = np.tile(np.eye(4), (len(bone_labels), 1, 1))
        index = {label: i for i, label in enumerate(bone_labels)}
        for bone, (abduct, flex, twist) in self.angles.items():
            if bone not in index:
                raise ValueError(f"pose {self.name!r} moves {bone!r}, which the rig lacks")
            rotation = Rotation.from_euler("yxz", [abduct, flex, twist], degrees=True)
            transforms[index[bone], :3, :3] = rotation.as_matrix()
        return transforms


def mirror(angles: Angles) -> Angles:
    """A left bone's angles on the right bone (reflection x → −x)."""
    abduct, flex, twist = angles
    return (-abduct, flex, -twist)


def _pose(
    name: str,
    left: Mapping[str, Angles] | None = None,
    right: Mapping[str, Angles] | None = None,
    centre: Mapping[str, Angles] | None = None,
    symmetric: Mapping[str, Angles] | None = None,
) -> Pose:
    """A pose from left-side angles, right-side angles (written as if for the left, mirrored
    here), angles shared by both sides, and centre bones."""
    angles: dict[str, Angles] = dict(centre or {})
    for bone, a in {**(symmetric or {}), **(left or {})}.items():
        angles[f"{bone}.L"] = a
    for bone, a in {**(symmetric or {}), **(right or {})}.items():
        angles[f"{bone}.R"] = mirror(a)
    return Pose(name, angles)


def _sides(
    name: str,
    left: Mapping[str, Angles] | None = None,
    right: Mapping[str, Angles] | None = None,
    centre: Mapping[str, Angles] | None = None,
    symmetric: Mapping[str, Angles] | None = None,
) -> list[Pose]:
    """A one-sided pose (``left`` leads) and its mirror image (the right side leads, centre
    bones mirrored), named ``name_left`` and ``name_right``."""
    mirrored_centre = {bone: mirror(a) for bone, a in (centre or {}).items()}
    return [
        _pose(f"{name}_left", left=left, right=right, centre=centre, symmetric=symmetric),
        _pose(f"{name}_right", left=right, right=left, centre=mirrored_centre, symmetric=symmetric),
    ]


ARMS_DOWN = {"upperarm01": (35.0, 0.0, 0.0)}
T_ARMS = {"upperarm01": (-45.0, 0.0, 0.0)}

#: The named poses, in a fixed order.
POSES: list[Pose] = [
    Pose("a_pose"),
    _pose("t_pose", symmetric=T_ARMS),
    _pose("standing", symmetric=ARMS_DOWN),
    _pose("arms_up", symmetric={"upperarm01": (-125.0, 0.0, 0.0)}),
    _pose("arms_forward", symmetric={"upperarm01": (10.0, -85.0, 0.0)}),
    # An A-pose forearm turns in towards the body about Y, not X.
    _pose(
        "hands_on_hips",
        symmetric={"upperarm01": (-10.0, 15.0, 0.0), "lowerarm01": (95.0, 0.0, 0.0)},
    ),
    _pose(
        "arms_crossed",
        symmetric={"upperarm01": (30.0, -15.0, 0.0), "lowerarm01": (100.0, -25.0, 0.0)},
    ),
    *_sides(
        "walk",
        left={
            "upperleg01": (0.0, -25.0, 0.0),
            "lowerleg01": (0.0, 10.0, 0.0),
            "upperarm01": (35.0, 20.0, 0.0),
        },
        right={
            "upperleg01": (0.0, 15.0, 0.0),
            "lowerleg01": (0.0, 20.0, 0.0),
            "upperarm01": (35.0, -25.0, 0.0),
            "lowerarm01": (0.0, -20.0, 0.0),
        },
    ),
    *_sides(
        "walk_passing",
        left={
            "upperleg01": (0.0, -5.0, 0.0),
            "lowerleg01": (0.0, 5.0, 0.0),
            "upperarm01": (35.0, 5.0, 0.0),
        },
        right={
            "upperleg01": (0.0, -20.0, 0.0),
            "lowerleg01": (0.0, 55.0, 0.0),
            "upperarm01": (35.0, -5.0, 0.0),
        },
    ),
    *_sides(
        "run",
        left={
            "upperleg01": (0.0, -55.0, 0.0),
            "lowerleg01": (0.0, 60.0, 0.0),
            "upperarm01": (30.0, 40.0, 0.0),
            "lowerarm01": (0.0, -90.0, 0.0),
        },
        right={
            "upperleg01": (0.0, 25.0, 0.0),
            "lowerleg01": (0.0, 80.0, 0.0),
            "upperarm01": (30.0, -45.0, 0.0),
            "lowerarm01": (0.0, -90.0, 0.0),
        },
        centre={"spine03": (0.0, 10.0, 0.0)},
    ),
    _pose(
        "squat",
        symmetric={
            "upperleg01": (-15.0, -95.0, 0.0),
            "lowerleg01": (0.0, 110.0, 0.0),
            "foot": (0.0, -25.0, 0.0),
            "upperarm01": (10.0, -80.0, 0.0),
        },
        centre={"spine03": (0.0, 20.0, 0.0)},
    ),
    *_sides(
        "lunge",
        left={"upperleg01": (0.0, -80.0, 0.0), "lowerleg01": (0.0, 85.0, 0.0)},
        right={"upperleg01": (0.0, 25.0, 0.0), "lowerleg01": (0.0, 60.0, 0.0)},
        centre={},
    ),
    *_sides(
        "kick_front",
        left={
            "upperleg01": (0.0, -85.0, 0.0),
            "lowerleg01": (0.0, 10.0, 0.0),
            "upperarm01": (20.0, 0.0, 0.0),
        },
        right={"upperarm01": (20.0, 0.0, 0.0)},
        centre={"spine03": (0.0, -10.0, 0.0)},
    ),
    *_sides(
        "kick_side",
        left={"upperleg01": (-45.0, 0.0, 0.0)},
        right={"upperarm01": (-30.0, 0.0, 0.0)},
        centre={"spine03": (12.0, 0.0, 0.0)},
    ),
    *_sides("raise_arm", left={"upperarm01": (-120.0, 0.0, 0.0)}, right=ARMS_DOWN),
    *_sides(
        "wave",
        left={"upperarm01": (-45.0, 0.0, 0.0), "lowerarm01": (-80.0, 0.0, 0.0)},
        right=ARMS_DOWN,
    ),
    _pose(
        "bend_forward",
        symmetric={"upperarm01": (10.0, -40.0, 0.0)},
        centre={
            "spine03": (0.0, 30.0, 0.0),
            "spine05": (0.0, 20.0, 0.0),
            "neck01": (0.0, 15.0, 0.0),
        },
    ),
    *_sides(
        "side_bend",
        symmetric={"upperarm01": (25.0, 0.0, 0.0)},
        centre={"spine03": (-15.0, 0.0, 0.0), "spine05": (-10.0, 0.0, 0.0)},
    ),
    *_sides(
        "twist",
        symmetric={"upperarm01": (5.0, -30.0, 0.0), "lowerarm01": (0.0, -60.0, 0.0)},
        centre={
            "spine03": (0.0, 0.0, 25.0),
            "spine05": (0.0, 0.0, 20.0),
            "neck01": (0.0, 0.0, 20.0),
        },
    ),
    _pose(
        "sitting",
        symmetric={
            "upperleg01": (-5.0, -90.0, 0.0),
            "lowerleg01": (0.0, 90.0, 0.0),
            "upperarm01": (25.0, -30.0, 0.0),
            "lowerarm01": (0.0, -45.0, 0.0),
        },
    ),
    _pose(
        "crouch",
        symmetric={
            "upperleg01": (-25.0, -100.0, 0.0),
            "lowerleg01": (0.0, 120.0, 0.0),
            "foot": (0.0, -25.0, 0.0),
            "upperarm01": (20.0, -60.0, 0.0),
            "lowerarm01": (0.0, -30.0, 0.0),
        },
        centre={"spine03": (0.0, 30.0, 0.0), "spine05": (0.0, 15.0, 0.0)},
    ),
    *_sides(
        "reach_up",
        left={"upperarm01": (-110.0, -60.0, 0.0)},
        right=ARMS_DOWN,
        centre={"spine03": (-8.0, -5.0, 0.0), "neck01": (0.0, -20.0, 0.0)},
    ),
    *_sides(
        "reach_forward",
        left={"upperarm01": (0.0, -90.0, 0.0)},
        right=ARMS_DOWN,
        centre={"spine03": (0.0, 15.0, -15.0)},
    ),
    _pose(
        "jumping_jack",
        symmetric={"upperleg01": (-25.0, 0.0, 0.0), "upperarm01": (-110.0, 0.0, 0.0)},
    ),
    _pose(
        "boxing_guard",
        symmetric={
            "upperleg01": (-8.0, -15.0, 0.0),
            "lowerleg01": (0.0, 20.0, 0.0),
            "upperarm01": (25.0, -45.0, 0.0),
            "lowerarm01": (0.0, -120.0, 0.0),
        },
        centre={"spine03": (0.0, 10.0, 0.0)},
    ),
    *_sides(
        "stork",
        left={"upperleg01": (0.0, -60.0, 0.0), "lowerleg01": (0.0, 100.0, 0.0)},
        symmetric=T_ARMS,
    ),
]


def named_poses() -> dict[str, Pose]:
    """The library by name."""
    return {pose.name: pose for pose in POSES}


def random_pose(rng: np.random.Generator, name: str) -> Pose:
    """A pose with every angle drawn uniformly within :data:`JOINT_LIMITS`, each side of the
    body drawn independently."""
    angles: dict[str, Angles] = {}
    for bone, (low, high) in JOINT_LIMITS.items():
        if bone in SIDED:
            angles[f"{bone}.L"] = tuple(rng.uniform(low, high))
            angles[f"{bone}.R"] = mirror(tuple(rng.uniform(low, high)))
        else:
            angles[bone] = tuple(rng.uniform(low, high))
    return Pose(name, angles)


def interpolate(a: Pose, b: Pose, t: float, name: str) -> Pose:
    """The pose ``t`` of the way from ``a`` to ``b``: every bone's angles linearly (a bone one
    pose leaves out is at rest there)."""
    bones = sorted(set(a.angles) | set(b.angles))
    rest = (0.0, 0.0, 0.0)
    return Pose(
        name,
        {
            bone: tuple(
                (1 - t) * x + t * y
                for x, y in zip(a.angles.get(bone, rest), b.angles.get(bone, rest), strict=True)
            )
            for bone in bones
        },
    )


#: Motion sequences as key poses of the library, DFAUST-like: each is played from its first
#: key pose through the others and back to the first.
SEQUENCES: dict[str, tuple[str, ...]] = {
    "running_on_spot": ("standing", "run_left", "standing", "run_right"),
    "jumping_jacks": ("standing", "jumping_jack"),
    "kicks": ("standing", "kick_front_left", "standing", "kick_side_right"),
    "knees": ("standing", "squat", "crouch"),
    "punching": ("boxing_guard", "reach_forward_left", "boxing_guard", "reach_forward_right"),
}


def sequence(name: str, frames: int) -> list[Pose]:
    """``frames`` poses evenly spaced over the loop of :data:`SEQUENCES` ``[name]``'s key poses,
    named ``{name}/{frame}``; frame 0 is the first key pose."""
    if name not in SEQUENCES:
        raise ValueError(f"no sequence {name!r} (sequences: {', '.join(SEQUENCES)})")
    by_name = named_poses()
    keys = [by_name[k] for k in SEQUENCES[name]]
    out = []
    for frame in range(frames):
        position = frame * len(keys) / frames
        k = int(position)
        a, b = keys[k], keys[(k + 1) % len(keys)]
        out.append(interpolate(a, b, position - k, f"{name}/{frame}"))
    return out
