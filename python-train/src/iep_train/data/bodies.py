"""Parametric bodies from the ``anny`` model: subjects (phenotypes), posing, and the fixed
decimated topologies every generated body is mapped onto.

anny builds its topology once (about 40 s, 0.8 GB) into a cache; the cache lives in the
project's ``.cache/`` (``ANNY_CACHE_DIR``, ``WARP_CACHE_PATH``), never the home folder.
``python -m iep_train.data cache`` builds it ahead of other work.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from iep_train.atomic import atomic_path
from iep_train.data.poses import Pose

if TYPE_CHECKING:
    import torch

REPO = Path(__file__).resolve().parents[4]
CACHE = Path(os.environ.get("IEP_CACHE_DIR", REPO / ".cache"))
TOPOLOGY_DIR = Path(__file__).resolve().parent / "topologies"

#: The bones of anny's left hand: the wrist (the palm), the metacarpals and the fingers (1 the
#: thumb … 5 the little finger, three bones each).
HAND_BONES = (
    "wrist.L",
    *(f"metacarpal{i}.L" for i in range(1, 5)),
    *(f"finger{i}-{j}.L" for i in range(1, 6) for j in (1, 2, 3)),
)


@dataclass(frozen=True)
class Region:
    """What a fixed topology covers: ``vertices`` decimated vertices on the whole body, or on
    the part that ``bones`` carry at least half the skinning weight of."""

    vertices: int
    bones: tuple[str, ...] | None = None


#: The fixed topologies: SMPL's vertex count, one sized for CPU training, and the left hand
#: with MANO's vertex count.
TOPOLOGIES = {"6890": Region(6890), "2500": Region(2500), "hand": Region(778, HAND_BONES)}


@dataclass(frozen=True)
class Subject:
    """anny phenotype values, each in [0, 1]."""

    gender: float
    age: float
    muscle: float
    weight: float
    height: float
    proportions: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class SubjectRanges:
    """Ranges the subject sampler draws from. Age 1/3 is a child, 1/2 an adolescent, 2/3 a
    young adult, 1 old; heights of 0.3–0.8 gave 1.52–2.12 m. The defaults cover most of each
    range: adolescents to the old, thin to heavy, slight to muscular."""

    gender: tuple[float, float] = (0.0, 1.0)
    age: tuple[float, float] = (0.5, 1.0)
    muscle: tuple[float, float] = (0.05, 0.95)
    weight: tuple[float, float] = (0.05, 0.95)
    height: tuple[float, float] = (0.2, 0.8)
    proportions: tuple[float, float] = (0.1, 0.9)


def sample_subjects(count: int, seed: int, ranges: SubjectRanges | None = None) -> list[Subject]:
    """``count`` subjects drawn uniformly within ``ranges`` (:class:`SubjectRanges` by default),
    seeded."""
    ranges = ranges or SubjectRanges()
    rng = np.random.default_rng(seed)
    fields = asdict(ranges)
    return [
        Subject(**{k: float(rng.uniform(lo, hi)) for k, (lo, hi) in fields.items()})
        for _ in range(count)
    ]


@cache
def anny_model():  # noqa: ANN201 (anny's type)
    """The anny model on the one-surface topology, built or loaded from the project cache."""
    os.environ.setdefault("ANNY_CACHE_DIR", str(CACHE / "anny"))
    os.environ.setdefault("WARP_CACHE_PATH", str(CACHE / "warp"))
    import anny
    import anny.models.full_model

    # anny 0.6.2 reads its 1,136 blend shapes a text line and a tensor at a time: about 200 of
    # the 235 s its cache takes on one core. The same files read by numpy give the same tensors
    # (32 s in all); anny's own reader is put back once the model is built.
    own = anny.models.full_model.load_blend_shape
    anny.models.full_model.load_blend_shape = load_blend_shape
    try:
        return anny.Anny(
            rig="anny", topology="anny-noeyes-notongue", pose_parameterization="local-ref"
        )
    finally:
        anny.models.full_model.load_blend_shape = own


def load_blend_shape(
    path: str | Path,
    vertices_count: int,
    world_transformation: object,
    dtype: torch.dtype,
) -> torch.Tensor:
    """anny's ``load_blend_shape``: a gzipped text file of ``index dx dy dz`` lines (decimetres,
    later lines winning) as a ``[vertices_count, 3]`` tensor of offsets, moved into anny's
    world by ``world_transformation``."""
    import gzip

    import torch

    with gzip.open(path, "rt") as text:
        rows = np.loadtxt(text, dtype=np.float64, ndmin=2)
    offsets = torch.zeros((vertices_count, 3), dtype=dtype)
    if len(rows):
        index = rows[:, 0].astype(np.int64)
        if rows.shape[1] != 4 or (index != rows[:, 0]).any():
            raise ValueError(f"{path}: expected lines of an integer index and three offsets")
        if index.min() < 0 or index.max() >= vertices_count:
            raise ValueError(f"{path}: a vertex index outside 0..{vertices_count - 1}")
        # The last line of each index, as anny's loop leaves it.
        _, last = np.unique(index[::-1], return_index=True)
        keep = len(index) - 1 - last
        offsets[torch.from_numpy(index[keep])] = torch.from_numpy(rows[keep, 1:]).to(dtype)
    return world_transformation.apply(offsets)


@cache
def reference_faces() -> np.ndarray:
    """The full-resolution anny faces (13,348 vertices, 26,692 triangles), computed once and
    read-only (every :meth:`Topology.map` indexes them)."""
    faces = anny_model().faces.detach().numpy().astype(np.int64)
    faces.flags.writeable = False
    return faces


def run_anny(subject: Subject, poses: list[Pose]) -> dict:
    """anny's outputs for one subject in each pose (``vertices``, ``rest_bone_heads``,
    ``rest_bone_poses``, …), as float64 numpy arrays."""
    import torch

    model = anny_model()
    params = torch.from_numpy(np.stack([p.parameters(model.bone_labels) for p in poses])).to(
        torch.float64
    )
    phenotype = {
        k: torch.full((len(poses),), v, dtype=torch.float64) for k, v in subject.as_dict().items()
    }
    with torch.no_grad():
        out = model(pose_parameters=params.to(model.dtype), phenotype_kwargs=phenotype)
    return {k: v.detach().double().numpy() for k, v in out.items()}


def pose_bodies(subject: Subject, poses: list[Pose]) -> np.ndarray:
    """Full-resolution vertices ``(len(poses), 13348, 3)`` of one subject in each pose, in
    metres, as float64."""
    return run_anny(subject, poses)["vertices"]


@dataclass(frozen=True)
class Topology:
    """A fixed decimated topology: its faces, and for each of its vertices the reference
    triangle and barycentric weights that place it on any anny body."""

    name: str
    faces: np.ndarray  # int64 [m, 3]
    triangles: np.ndarray  # int64 [n], into reference_faces()
    weights: np.ndarray  # float64 [n, 3]

    def map(self, full_vertices: np.ndarray) -> np.ndarray:
        """Vertices ``(..., n, 3)`` on this topology from full-resolution ``(..., 13348, 3)``."""
        corners = full_vertices[..., reference_faces()[self.triangles], :]  # (..., n, 3, 3)
        return np.einsum("...ncd,nc->...nd", corners, self.weights)


def topology(name: str) -> Topology:
    """A fixed topology from its committed mapping file (see :func:`build_topology`)."""
    path = TOPOLOGY_DIR / f"anny_{name}.npz"
    if not path.exists():
        known = ", ".join(TOPOLOGIES)
        raise FileNotFoundError(f"{path}: no such topology (known: {known})")
    with np.load(path) as data:
        return Topology(
            name,
            data["faces"].astype(np.int64),
            data["triangles"].astype(np.int64),
            data["weights"].astype(np.float64),
        )


#: The body the fixed topologies (and the benchmark mesh) are decimated from.
REST_SUBJECT = Subject(0.5, 2 / 3, 0.5, 0.5, 0.5, 0.5)


def rest_body() -> np.ndarray:
    """:data:`REST_SUBJECT` in the rest A-pose, full resolution."""
    return pose_bodies(REST_SUBJECT, [Pose("rest")])[0]


def decimate(vertices: np.ndarray, faces: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray]:
    """Decimates to exactly ``target`` vertices with fast-simplification (``agg=3``, which
    stays manifold at these sizes), searching the face target that gives that count."""
    import fast_simplification

    faces = np.array(faces)  # a writeable copy: fast-simplification refuses read-only arrays
    face_target = 2 * (target - 2)  # a closed genus-0 surface has F = 2 (V − 2)
    for _ in range(40):
        v, f = fast_simplification.simplify(vertices, faces, target_count=face_target, agg=3)
        if len(v) == target:
            return v, f.astype(np.int64)
        face_target += 2 * (target - len(v))
    raise RuntimeError(f"could not decimate to exactly {target} vertices (last: {len(v)})")


def region_faces(bones: tuple[str, ...] | None) -> np.ndarray:
    """Indices into :func:`reference_faces` of the faces whose three vertices carry at least
    half their skinning weight on ``bones`` (every face for ``None``), the largest connected
    piece of them."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    faces = reference_faces()
    if bones is None:
        return np.arange(len(faces))
    model = anny_model()
    ids = [model.bone_labels.index(b) for b in bones]
    weights = model.vertex_bone_weights.double().numpy()
    on_bones = (weights * np.isin(model.vertex_bone_indices.numpy(), ids)).sum(axis=1) >= 0.5
    chosen = np.flatnonzero(on_bones[faces].all(axis=1))
    # Faces sharing a vertex are connected.
    n = len(on_bones)
    corner = sp.csr_matrix(
        (np.ones(3 * len(chosen)), (np.repeat(np.arange(len(chosen)), 3), faces[chosen].ravel())),
        shape=(len(chosen), n),
    )
    _, piece = connected_components(corner @ corner.T, directed=False)
    return chosen[piece == np.bincount(piece).argmax()]


def build_topology(name: str) -> Topology:
    """Decimate the rest body (or its region, see :class:`Region`) to exactly
    ``TOPOLOGIES[name].vertices`` vertices and map each decimated vertex to its closest point
    on the reference surface (triangle and barycentric weights). Deterministic."""
    import trimesh

    region = TOPOLOGIES[name]
    rest, kept = rest_body(), region_faces(region.bones)
    faces = reference_faces()[kept]
    used = np.unique(faces)
    local = np.full(len(rest), -1)
    local[used] = np.arange(len(used))
    v, f = decimate(rest[used], local[faces], region.vertices)
    reference = trimesh.Trimesh(rest, faces, process=False)
    closest, _, triangles = trimesh.proximity.closest_point(reference, v)
    weights = trimesh.triangles.points_to_barycentric(rest[faces[triangles]], closest)
    return Topology(name, f, kept[triangles].astype(np.int64), weights)


def save_topology(t: Topology) -> Path:
    """Write a topology's mapping file (atomically) where :func:`topology` reads it."""
    TOPOLOGY_DIR.mkdir(parents=True, exist_ok=True)
    path = TOPOLOGY_DIR / f"anny_{t.name}.npz"
    with atomic_path(path) as tmp:
        np.savez_compressed(
            tmp,
            faces=t.faces.astype(np.int32),
            triangles=t.triangles.astype(np.int32),
            weights=t.weights.astype(np.float32),
        )
    return path
