"""The ARAP self-supervision: a training mesh x re-posed without any label, so that
``G(E(x), swung(x)) = x`` asks G to move a body that is not in x's pose into it (plain
reconstruction, ``G(E(x), x) = x``, is solved by copying the shape source).

:func:`swing` turns each extremity (head, hands, feet: geodesic farthest points from the
body's centre) rigidly about the centre by a random rotation, holds a core around the centre
still, and lets ARAP (``iep_geom.Arap``) deform everything in between. The extremities are found
once (:func:`find_extremities`), on one mesh of the training topology: geodesic distances
barely change with pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import iep_geom
import numpy as np
from scipy.spatial.transform import Rotation

from iep_train.data import bounding_box_centre


@dataclass(frozen=True)
class Extremities:
    """Vertex indices: the body's centre vertex, the core held still around it, and one region
    per extremity that swings rigidly."""

    centre: int
    core: np.ndarray
    regions: tuple[np.ndarray, ...]


def find_extremities(
    v: np.ndarray,
    f: np.ndarray,
    count: int = 5,
    region_fraction: float = 0.35,
    core_fraction: float = 0.15,
) -> Extremities:
    """The vertex nearest the bounding-box centre; ``count`` tips by geodesic farthest-point
    sampling from it; each tip's region (the vertices within ``region_fraction`` of the tip's
    geodesic distance to the centre) and the core (within ``core_fraction`` of the largest
    distance from the centre). Core and regions are disjoint (a vertex two of them would
    claim stays in the first: the core, then the regions in tip order), since each is a
    handle of one ARAP solve."""
    graph = iep_geom.GeodesicGraph(v, f)
    centre = int(np.argmin(np.linalg.norm(v - bounding_box_centre(v), axis=1)))
    from_centre = graph.dijkstra(centre)
    core = np.flatnonzero(from_centre < core_fraction * from_centre.max())
    taken = np.zeros(len(v), dtype=bool)
    taken[core] = True
    nearest, regions = from_centre.copy(), []
    for _ in range(count):
        tip = int(np.argmax(nearest))
        from_tip = graph.dijkstra(tip)
        region = (from_tip < region_fraction * from_centre[tip]) & ~taken
        regions.append(np.flatnonzero(region))
        taken |= region
        nearest = np.minimum(nearest, from_tip)
    return Extremities(centre, core, tuple(regions))


def swing(
    x: np.ndarray,
    f: np.ndarray,
    extremities: Extremities,
    rng: np.random.Generator,
    max_angle: float = 30.0,
    iterations: int = 3,
) -> np.ndarray:
    """``x`` with each extremity region turned about the centre vertex by a rotation of a
    random axis and an angle uniform in ±``max_angle`` degrees, the core held, the rest
    deformed by ``iterations`` ARAP local–global steps; centred on its bounding box."""
    pivot = x[extremities.centre]
    targets = x.astype(np.float64, copy=True)
    for region in extremities.regions:
        axis = rng.normal(size=3)
        angle = np.radians(rng.uniform(-max_angle, max_angle))
        turn = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()
        targets[region] = (x[region] - pivot) @ turn.T + pivot
    hard = np.concatenate([extremities.core, *extremities.regions])
    swung = iep_geom.Arap(x, f, hard=hard).deform(x, targets, iterations)
    return swung - bounding_box_centre(swung)
