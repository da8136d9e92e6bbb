"""The training surface's other topologies: on a sphere, every new vertex lies on the surface,
the decimations keep the decimator's vertices, the remeshings are evenly spread (unlike random
samples), and the topology itself is its own vertices."""

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from iep_train.data.bodies import decimate
from iep_train.data.retopology import DECIMATED, REMESHED, retopologies


def spacing_spread(points: np.ndarray) -> float:
    """The coefficient of variation of each point's distance to its nearest neighbour."""
    distance, _ = cKDTree(points).query(points, k=2)
    return float(distance[:, 1].std() / distance[:, 1].mean())


def test_the_topologies_of_a_sphere_lie_on_it_and_remeshings_are_even() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=4)  # 2,562 vertices on the unit sphere
    v, f = sphere.vertices.astype(np.float32), sphere.faces.astype(np.int64)
    found = retopologies(v, f, seed=3)
    counts = [len(t) for t in found]
    assert counts == sorted([*DECIMATED, len(v), *REMESHED]), counts
    faces = {tuple(face) for face in f.tolist()}
    for t in found:
        assert {tuple(c) for c in t.corners.tolist()} <= faces | {(i, i, i) for i in range(len(v))}
        assert (t.weights >= 0).all()
        np.testing.assert_allclose(t.weights.sum(axis=1), 1, atol=1e-6)
        points = (v[t.corners] * t.weights[:, :, None]).sum(axis=1)
        # On the polyhedron: within its largest distance below the sphere (faces' centres).
        radius = np.linalg.norm(points, axis=1)
        assert radius.max() < 1 + 1e-5 and radius.min() > 0.99, (t.name, radius.min())
        assert len(np.unique(points.round(6), axis=0)) == len(points), t.name  # distinct
    own = found[counts.index(len(v))]
    np.testing.assert_array_equal((v[own.corners] * own.weights[:, :, None]).sum(axis=1), v)
    # A decimation's vertices are the decimator's, brought onto the surface (their distance
    # to it is small against the spacing of 1,000 points on the sphere, ~0.1).
    decimated, _ = decimate(v.astype(np.float64), f, DECIMATED[0])
    first = found[0]
    carried = (v[first.corners] * first.weights[:, :, None]).sum(axis=1)
    assert np.abs(carried - decimated).max() < 0.01
    # A remeshing's vertices are evenly spread; as many random surface samples are not.
    remeshed = found[-1]
    points = (v[remeshed.corners] * remeshed.weights[:, :, None]).sum(axis=1)
    random, _ = trimesh.sample.sample_surface(sphere, len(points), seed=0)
    assert spacing_spread(points) < 0.25 < 0.4 < spacing_spread(random)
    # Seeded.
    again = retopologies(v, f, seed=3)
    assert all(np.array_equal(a.weights, b.weights) for a, b in zip(found, again, strict=True))
