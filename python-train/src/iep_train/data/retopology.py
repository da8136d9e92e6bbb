"""Other topologies of one training surface, for G to meet shape sources on: decimations and
remeshings of the training topology at 1,000-10,000 vertices, each new vertex written as a face
of the training topology and barycentric weights in it. Every training mesh shares that
topology, so a per-vertex quantity of any of them (its vertices, a teacher's target) carries
over to the new vertices exactly (:func:`iep_train.data.batches.at`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from iep_train.data.bodies import decimate

#: Vertex counts of the decimations (kept where below the training topology's count).
DECIMATED = (1_000, 2_000)
#: Vertex counts of the remeshings: evenly spread surface points (Poisson-disk), what an
#: isotropic remesher's vertices are.
REMESHED = (5_000, 10_000)


@dataclass(frozen=True)
class Retopology:
    """One topology's vertices on the training surface: for each, the three corners of the
    training face it lies on ``int64[m, 3]`` and its barycentric weights there ``float32[m, 3]``
    (non-negative, summing to one)."""

    name: str
    corners: np.ndarray
    weights: np.ndarray

    def __len__(self) -> int:
        return len(self.corners)


def identity(vertex_count: int) -> Retopology:
    """The training topology itself: each vertex its own corner, with weight one."""
    corners = np.repeat(np.arange(vertex_count, dtype=np.int64)[:, None], 3, axis=1)
    weights = np.zeros((vertex_count, 3), np.float32)
    weights[:, 0] = 1
    return Retopology(f"the topology ({vertex_count:,})", corners, weights)


def on_surface(name: str, mesh: trimesh.Trimesh, points: np.ndarray) -> Retopology:
    """``points`` brought to their closest points on ``mesh`` and written there as faces and
    barycentric weights."""
    closest, _, face = mesh.nearest.on_surface(points)
    bary = trimesh.triangles.points_to_barycentric(mesh.triangles[face], closest)
    bary = np.clip(bary, 0, None)
    bary /= bary.sum(axis=1, keepdims=True)
    return Retopology(name, mesh.faces[face].astype(np.int64), bary.astype(np.float32))


def retopologies(vertices: np.ndarray, faces: np.ndarray, seed: int) -> list[Retopology]:
    """The training topology and its decimations (:data:`DECIMATED`, with fast-simplification,
    each decimated vertex brought back to the surface) and remeshings (:data:`REMESHED`,
    Poisson-disk points on the surface, seeded) of one mesh ``vertices [N, 3]``, ``faces
    [F, 3]`` of it, fewest vertices first."""
    mesh = trimesh.Trimesh(vertices.astype(np.float64), faces, process=False)
    found = [identity(len(vertices))]
    for count in DECIMATED:
        if count < len(vertices):
            decimated, _ = decimate(mesh.vertices, faces, count)
            found.append(on_surface(f"decimated to {count:,}", mesh, decimated))
    for count in REMESHED:
        points, _ = trimesh.sample.sample_surface_even(mesh, count, seed=seed + count)
        found.append(on_surface(f"remeshed at {len(points):,}", mesh, points))
    return sorted(found, key=len)
