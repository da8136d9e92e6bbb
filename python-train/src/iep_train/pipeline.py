"""Pose transfer from Python, by the pipeline the ``iep`` command line and the viewer run:
the method chosen by iep-geom's one policy (``iep_geom.route``: the geometric transfer
through vertex correspondence where pose and shape source share faces, the model
otherwise), the model's pose code fitted to the pose source and its result refined onto the
shape source and registered onto the pose source by default, the bundled model when none is
named. ``iep_train.transfer`` is :func:`transfer`.

    import iep_train
    v, f = iep_train.transfer("a.obj", "b.obj")                         # auto
    v, f = iep_train.transfer(points, (shape_v, shape_f), model="model.pt")
    frames, f = iep_train.retarget([a0, a1, a2], "b.obj")               # a motion

:func:`retarget` puts a motion on a body as ``iep retarget`` does: its first frame by
:func:`transfer`, the others through the correspondence that frame's result gives, at the
geometric transfer's speed (``iep_geom.MappedTransfer``).
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path

import iep_geom
import numpy as np

from iep_train.answers import load_model
from iep_train.answers import refine as refine_onto
from iep_train.answers import register as register_onto
from iep_train.data import bounding_box_centre

#: A mesh: float32 vertices [n, 3] and int64 faces [m, 3].
Mesh = tuple[np.ndarray, np.ndarray]
#: A pose source: a mesh or point-set file, a (vertices, faces) pair, or points alone.
PoseSource = str | PathLike | np.ndarray | tuple[np.ndarray, np.ndarray]
#: A shape source: a mesh file or a (vertices, faces) pair.
ShapeSource = str | PathLike | tuple[np.ndarray, np.ndarray]

#: The checkout this package lives in (``python-train/src/iep_train/``).
CHECKOUT = Path(__file__).resolve().parents[3]


def bundled_model() -> Path:
    """The bundled model: ``assets/model.pt`` of the checkout this package lives in, else of
    the working folder; the error lists both places."""
    looked = [CHECKOUT / "assets" / "model.pt", Path("assets") / "model.pt"]
    for path in looked:
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"there is no bundled model.pt: looked in {', '.join(map(str, looked))}"
    )


def _mesh(vertices: np.ndarray, faces: np.ndarray) -> Mesh:
    return (
        np.ascontiguousarray(vertices, dtype=np.float32),
        np.ascontiguousarray(faces, dtype=np.int64),
    )


def read_pose(pose: PoseSource) -> Mesh | np.ndarray:
    """A pose source as a mesh, or as points where it has no faces (a file without faces,
    or points alone)."""
    if isinstance(pose, np.ndarray):
        return np.ascontiguousarray(pose, dtype=np.float32)
    if isinstance(pose, tuple):
        return _mesh(*pose)
    try:
        return _mesh(*iep_geom.load_mesh(pose))
    except ValueError as not_a_mesh:
        try:
            return np.ascontiguousarray(iep_geom.load_points(pose), dtype=np.float32)
        except ValueError:
            raise not_a_mesh from None


def read_shape(shape: ShapeSource) -> Mesh:
    """A shape source's vertices and faces."""
    return _mesh(*(shape if isinstance(shape, tuple) else iep_geom.load_mesh(shape)))


def transfer(
    pose: PoseSource,
    shape: ShapeSource,
    *,
    method: str = "auto",
    model: str | PathLike | None = None,
    refine: bool = True,
    fit: bool = True,
    register: bool = True,
    up: str | None = None,
    front: str | None = None,
) -> Mesh:
    """The shape source in the pose of the pose source, with the shape source's faces, as
    ``iep transfer`` makes it with the same options (``--method``, ``--model``,
    ``--no-refine``, ``--no-fit``, ``--no-register``, ``--up``, ``--front``): ``method`` is
    ``"geometric"``, ``"model"`` or ``"auto"``; ``model`` (default: the bundled one) is loaded
    only where the route needs it; the pose code is fitted to the pose source's surface
    (``fit``: the model's ``fit_pose``; never for a raw result); the model's result is refined
    onto the shape source, then
    registered onto the pose source's surface and refined again (``register``; never for a raw
    result); ``up`` and ``front`` ("+x" … "-z") are the meshes' axes where known, detected
    where not, and each input is scaled into the model's units by a power of ten
    (``iep_geom.unit_factor``). ValueError for the geometric method on meshes that do not
    share faces."""
    source = read_pose(pose)
    p, fp = source if isinstance(source, tuple) else (source, None)
    s, fs = read_shape(shape)
    if iep_geom.route(method, p, fp, s, fs) == "geometric":
        return iep_geom.correspondence_transfer(p, s, fs), fs
    raw, metadata = load_model(Path(model) if model is not None else bundled_model())
    # The model reads both in its frame and units; the result is put back into the shape
    # source's.
    reference = metadata["normalisation"]["scale"]
    pose_placement = _Placement(p, fp, up, front, reference)
    shape_placement = _Placement(s, fs, up, front, reference)
    pose_placed, shape_placed = pose_placement.to_model(p), shape_placement.to_model(s)
    if fit and refine:
        placed = raw.fit(pose_placed, fp, shape_placed, fs)
    else:
        placed = raw(pose_placed, shape_placed, fs)
    result = shape_placement.from_model(placed)
    if not refine:
        return result, fs
    result = refine_onto(result, s, fs)
    if register:
        # Fitted where the model reads them, as iep does (so that the fit turns with them).
        fitted = register_onto(shape_placement.to_model(result), pose_placed, fp, shape_placed, fs)
        result = shape_placement.from_model(fitted)
    return result, fs


#: The position weight of a motion's mapped frames (iep-infer's ``MAPPED_POSITION_WEIGHT``).
MAPPED_POSITION_WEIGHT = 1e-3


def retarget(
    frames: Sequence[ShapeSource],
    shape: ShapeSource,
    *,
    method: str = "auto",
    model: str | PathLike | None = None,
    per_frame: bool = False,
    up: str | None = None,
    front: str | None = None,
) -> tuple[list[np.ndarray], np.ndarray]:
    """A motion's ``frames`` (meshes of one topology: files or (vertices, faces) pairs) on the
    shape source, as ``iep retarget`` puts them (``--method``, ``--model``, ``--per-frame``,
    ``--up``, ``--front``): where the model runs, the frame posed most like the shape source
    (``iep_geom.nearest_pose``, the anchor) by :func:`transfer`, and every other frame's
    deformation from it carried through its result's correspondence
    (``iep_geom.MappedTransfer``, every frame placed as the anchor was); each frame by
    :func:`transfer` where the faces are shared or with ``per_frame``. Returns each frame's
    vertices and the shape source's faces."""
    options = {"method": method, "model": model, "up": up, "front": front}
    meshes = [read_shape(frame) for frame in frames]
    if not meshes:
        raise ValueError("a motion needs a frame at least")
    (a, fa), (s, fs) = meshes[0], read_shape(shape)
    if any(f.shape != fa.shape or not np.array_equal(f, fa) for _, f in meshes):
        raise ValueError("every frame of a motion must have the first frame's faces")
    if per_frame or iep_geom.route(method, a, fa, s, fs) == "geometric":
        return [transfer(frame, (s, fs), **options)[0] for frame in meshes], fs
    anchor = iep_geom.nearest_pose([v for v, _ in meshes], fa, s, fs, up, front)
    anchored, _ = transfer(meshes[anchor], (s, fs), **options)
    _, metadata = load_model(Path(model) if model is not None else bundled_model())
    reference = metadata["normalisation"]["scale"]
    rest = meshes[anchor][0]
    pose_placement = _Placement(rest, fa, up, front, reference)
    shape_placement = _Placement(s, fs, up, front, reference)
    placed = pose_placement.to_model(rest)
    shape_placed = shape_placement.to_model(s)
    scale = np.float32(iep_geom.area_scale(placed, fa, iep_geom.surface_area(shape_placed, fs)))
    centre = bounding_box_centre(placed)[0]
    at = bounding_box_centre(shape_placement.to_model(anchored))[0]

    def matched(v: np.ndarray) -> np.ndarray:
        """A frame placed where the anchor's surface was matched."""
        return shape_placement.from_model((pose_placement.to_model(v) - centre) * scale + at)

    mapped = iep_geom.MappedTransfer(matched(rest), fa, s, fs, anchored, MAPPED_POSITION_WEIGHT)
    results = [
        anchored if k == anchor else mapped.transfer(matched(v)) for k, (v, _) in enumerate(meshes)
    ]
    return results, fs


class _Placement:
    """How a mesh (faces ``f``) or point set (``f`` None) is put where a model reads it: turned
    into the canonical frame (``iep_geom.frame_rotation``), then scaled into the model's units
    (``iep_geom.unit_factor`` of its normalisation scale ``reference``), as ``iep`` does."""

    def __init__(
        self,
        v: np.ndarray,
        f: np.ndarray | None,
        up: str | None,
        front: str | None,
        reference: float,
    ) -> None:
        self.rotation = iep_geom.frame_rotation(v, f, up, front)
        turned = (v @ self.rotation.T).astype(np.float32)
        self.factor = np.float32(iep_geom.unit_factor(turned, reference))

    def to_model(self, v: np.ndarray) -> np.ndarray:
        return ((v @ self.rotation.T).astype(np.float32) * self.factor).astype(np.float32)

    def from_model(self, v: np.ndarray) -> np.ndarray:
        return ((v / self.factor) @ self.rotation).astype(np.float32)
