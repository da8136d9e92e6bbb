"""The answers an evaluation measures for a pair (pose source, shape source): the two trivial
ones ("shape unchanged", "pose source copied"), the geometric transfer through vertex
correspondence, an exported model's, and the steps ``iep`` takes around the network (the pose
code fitted to the pose source's surface, the result refined onto the shape source's edges,
and registered onto the pose source's surface). Each is
a :data:`Transfer`; :mod:`iep_train.evaluate` measures them, :mod:`iep_train.pipeline` runs
them."""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from pathlib import Path

import iep_geom
import numpy as np
import torch

from iep_train.data import bounding_box_centre

#: The row names of the two trivial answers and of the geometric transfer.
UNCHANGED = "shape unchanged"
COPIED = "pose source copied"
GEOMETRIC = "geometric"

#: ``transfer(pose, shape, faces) -> result``: a row of the evaluation.
Transfer = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def pose_copied(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The pose source itself, moved so that its bounding-box centre is the shape source's."""
    return pose - bounding_box_centre(pose) + bounding_box_centre(shape)


#: The rows every report starts with: both trivial answers and the geometric transfer.
BASELINES: dict[str, tuple[Transfer, dict]] = {
    UNCHANGED: (lambda pose, shape, faces: shape, {"baseline": True}),
    COPIED: (pose_copied, {"baseline": True}),
    GEOMETRIC: (
        lambda pose, shape, faces: iep_geom.correspondence_transfer(pose, shape, faces),
        {"baseline": True},
    ),
}


def refine(result: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A model's result refined onto the shape source: the correspondence transfer with the
    result as the pose source and the shape source as the shape (the result has the shape
    source's faces), with iep_geom's refinement options (as ``iep`` and the viewer)."""
    return iep_geom.correspondence_transfer(
        np.ascontiguousarray(result, dtype=np.float32),
        shape,
        faces,
        iterations=iep_geom.REFINE_ITERATIONS,
        position_weight=iep_geom.REFINE_POSITION_WEIGHT,
        link_parts=iep_geom.REFINE_LINK_PARTS,
    )


def refined(transfer: Transfer) -> Transfer:
    """``transfer`` with its result refined (:func:`refine`)."""

    def run(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        return refine(transfer(pose, shape, faces), shape, faces)

    return run


def without_correspondence(
    pose: tuple[np.ndarray, np.ndarray], shape: tuple[np.ndarray, np.ndarray], seed: int = 0
) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """For a pair that shares faces: the shape source with its vertices in a random order (so
    that no correspondence is left and the model must be used), and the geometric transfer's
    answer for the pair in that same order, the reference to measure a result against."""
    answer = iep_geom.correspondence_transfer(pose[0], *shape)
    order = np.random.default_rng(seed).permutation(len(shape[0]))
    shuffled = (np.ascontiguousarray(shape[0][order]), np.argsort(order)[shape[1]])
    return shuffled, answer[order]


def register(
    result: np.ndarray,
    pose: np.ndarray,
    pose_faces: np.ndarray | None,
    shape: np.ndarray,
    faces: np.ndarray,
    weights: list[float] | None = None,
) -> np.ndarray:
    """A refined result fitted onto the pose source's own surface (its faces, or its points
    where ``pose_faces`` is None) while keeping the shape source's body
    (``iep_geom.Registration``, with its soft ``weights`` where given, iep-geom's default
    where None), then refined again: the steps ``iep`` takes after the network."""
    fitted = iep_geom.Registration(shape, faces, weights=weights).fit(
        np.ascontiguousarray(result, dtype=np.float32), pose, pose_faces
    )
    return refine(fitted, shape, faces)


def fitted(model: ModelTransfer, pose_faces: np.ndarray | None) -> Transfer:
    """``model`` with its pose code fitted to pose sources whose faces are ``pose_faces``
    (points where None; :meth:`ModelTransfer.fit`)."""

    def run(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        return model.fit(pose, pose_faces, shape, faces)

    return run


def registered(transfer: Transfer, pose_faces: np.ndarray) -> Transfer:
    """``transfer`` refined and registered (:func:`register`) onto pose sources whose faces are
    ``pose_faces``."""

    def run(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        return register(
            refine(transfer(pose, shape, faces), shape, faces), pose, pose_faces, shape, faces
        )

    return run


def shuffled_half(transfer: Transfer, seed: int) -> Transfer:
    """``transfer`` given a random half of the pose source's vertices in a random order."""
    rng = np.random.default_rng(seed)

    def run(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        keep = rng.permutation(len(pose))[: len(pose) // 2]
        return transfer(np.ascontiguousarray(pose[keep]), shape, faces)

    return run


def model_rows(
    models: dict[str, tuple[Transfer, dict]],
    half: bool,
    seed: int,
    pose_faces: np.ndarray | None = None,
) -> dict[str, tuple[Transfer, dict]]:
    """Each model's rows: raw and refined, and the same from a shuffled half of the pose
    source where ``half``; where ``pose_faces`` are given (the cross-topology protocol),
    registered onto pose sources with those faces too, and for an exported model its pose
    code fitted (:func:`fitted`), refined, and fitted and registered (what ``iep`` does)."""
    rows: dict[str, tuple[Transfer, dict]] = {}
    for name, (transfer, metadata) in models.items():
        inputs = {"": transfer}
        if half:
            inputs[", pose: shuffled half"] = shuffled_half(transfer, seed)
        for suffix, given in inputs.items():
            rows[name + suffix] = (given, metadata)
            rows[f"{name}{suffix}, refined"] = (refined(given), metadata)
        if pose_faces is not None:
            rows[f"{name}, registered"] = (registered(transfer, pose_faces), metadata)
            if isinstance(transfer, ModelTransfer):
                fit = fitted(transfer, pose_faces)
                rows[f"{name}, fitted, refined"] = (refined(fit), metadata)
                rows[f"{name}, fitted, registered"] = (registered(fit, pose_faces), metadata)
    return rows


class ModelTransfer:
    """An exported model (the contract of :mod:`iep_train.export`) as a :data:`Transfer`: its
    raw result, with :meth:`fit` beside it."""

    def __init__(self, module: torch.jit.ScriptModule) -> None:
        self.module = module

    def __call__(self, pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = self.module(torch.from_numpy(pose[None]), torch.from_numpy(shape[None]))
        return out[0].numpy()

    def fit(
        self,
        pose: np.ndarray,
        pose_faces: np.ndarray | None,
        shape: np.ndarray,
        faces: np.ndarray,
    ) -> np.ndarray:
        """The shape source re-posed by the pose source's code fitted to its surface (the
        model's ``fit_pose``, the pose source matched at the shape source's area by
        ``iep_geom.area_scale``; ``pose_faces`` None for a point set), as ``iep`` does before
        refining."""
        p, s = torch.from_numpy(pose[None]), torch.from_numpy(shape[None])
        scale = iep_geom.area_scale(pose, pose_faces, iep_geom.surface_area(shape, faces))
        with torch.no_grad():
            code = self.module.encode_pose(p)
        code = self.module.fit_pose(code, s, p, scale)
        with torch.no_grad():
            return self.module.decode(code, s)[0].numpy()


def load_model(path: Path) -> tuple[ModelTransfer, dict]:
    """An exported model (the contract of :mod:`iep_train.export`) as a transfer function,
    and its metadata."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            model = torch.jit.load(str(path), map_location="cpu")
        metadata = json.loads(model.metadata())
    except (RuntimeError, ValueError, AttributeError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"{path}: not an exported iep model: {first}") from e
    return ModelTransfer(model), metadata
