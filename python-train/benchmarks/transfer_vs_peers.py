"""The pose transfer through vertex correspondence, through iep_geom and its peers, in one run.

On the bundled 6,890-vertex bodies (the pose of ``assets/a.obj`` onto the body of
``assets/b.obj``), one thread for everyone (set before numpy, scipy and iep_geom load; change
``OMP_NUM_THREADS`` / ``RAYON_NUM_THREADS`` to measure more):

- iep_geom: ``correspondence_transfer`` (the shape source's factorisation included) and the
  same steps through ``Arap`` with the factorisation reused. The binding keeps the topology
  of the face array it saw last (edges, adjacency, the factorisation's elimination order), so
  "included" is measured twice: with one face array, as a training loop or an evaluation calls
  it, and cold, with two face arrays of the same triangles (corners rotated) taking turns, so
  that every call builds its connectivity and ordering again;
- numpy/scipy: the same steps written with vectorised numpy (cotangent weights, one-ring
  covariances, batched SVD, right-hand side) and ``scipy.sparse.linalg.factorized``;
- libigl's ARAP (``arap_precomputation`` + one ``arap_solve`` iteration; it has no soft
  constraint everywhere, so 64 hard pins at the pose source's vertices) beside iep_geom's
  ``Arap`` with the same pins.

Medians of repeated calls taking turns, in milliseconds, and each peer's time over
iep_geom's. The numpy result is checked against iep_geom's first.

    .venv/bin/python python-train/benchmarks/transfer_vs_peers.py [--repeats 15]
"""

from __future__ import annotations

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ.setdefault(variable, "1")

import argparse  # noqa: E402
from pathlib import Path  # noqa: E402

import iep_geom  # noqa: E402
import igl  # noqa: E402
import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from geodesic_vs_peers import median_ms  # noqa: E402
from scipy.sparse.linalg import factorized  # noqa: E402

ASSETS = Path(__file__).resolve().parents[2] / "assets"
POSITION_WEIGHT = 1e-5
PINS = 64


class NumpyTransfer:
    """The transfer's steps in numpy/scipy, for one shape source (factored in ``__init__``)."""

    def __init__(self, shape: np.ndarray, faces: np.ndarray) -> None:
        s = shape.astype(np.float64)
        n = len(s)
        corner = [faces[:, 0], faces[:, 1], faces[:, 2]]
        rows, cols, weights = [], [], []
        for apex in range(3):
            a, b, c = corner[apex], corner[(apex + 1) % 3], corner[(apex + 2) % 3]
            u, v = s[b] - s[a], s[c] - s[a]
            cot = (u * v).sum(axis=1) / np.linalg.norm(np.cross(u, v), axis=1)
            rows += [b, c]
            cols += [c, b]
            weights += [cot / 2, cot / 2]
        w = sp.csr_matrix(
            (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), (n, n)
        )
        w.data = np.maximum(w.data, 0.0)  # summed per edge by the conversion, then clamped
        w.eliminate_zeros()
        diagonal = np.asarray(w.sum(axis=1)).ravel()
        self.epsilon = POSITION_WEIGHT * diagonal.mean()
        self.solve = factorized((sp.diags(diagonal + self.epsilon) - w).tocsc())
        coo = w.tocoo()
        self.i, self.j, self.w = coo.row, coo.col, coo.data
        # Sums over each vertex's one-ring: (n × directed edges) @ per-edge values.
        self.scatter = sp.csr_matrix(
            (np.ones(len(self.i)), (self.i, np.arange(len(self.i)))), (n, len(self.i))
        )
        self.spokes = s[self.i] - s[self.j]

    def transfer(self, pose: np.ndarray) -> np.ndarray:
        p = pose.astype(np.float64)
        dp = p[self.i] - p[self.j]
        outer = self.w[:, None, None] * dp[:, :, None] * self.spokes[:, None, :]
        covariance = (self.scatter @ outer.reshape(-1, 9)).reshape(-1, 3, 3)
        u, _, vt = np.linalg.svd(covariance)
        flip = np.linalg.det(u @ vt) < 0
        u[flip, :, 2] *= -1  # numpy sorts singular values in descending order
        r = u @ vt
        turned = np.einsum("eab,eb->ea", r[self.i] + r[self.j], self.spokes)
        b = self.scatter @ (self.w[:, None] / 2 * turned) + self.epsilon * p
        return np.column_stack([self.solve(b[:, d]) for d in range(3)]).astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    pose, faces = iep_geom.load_mesh(ASSETS / "a.obj")
    shape, _ = iep_geom.load_mesh(ASSETS / "b.obj")
    n = len(shape)

    ours = iep_geom.correspondence_transfer(pose, shape, faces)
    theirs = NumpyTransfer(shape, faces).transfer(pose)
    gap = np.abs(ours - theirs).max()
    print(f"numpy/scipy against iep_geom: max vertex difference {gap:.2e} m")
    assert gap < 1e-4, gap

    arap = iep_geom.Arap(shape, faces, soft=np.arange(n), soft_weights=POSITION_WEIGHT)
    prefactored = NumpyTransfer(shape, faces)
    pins = np.linspace(0, n - 1, PINS).astype(np.int64)
    pinned = iep_geom.Arap(shape, faces, hard=pins)
    s64, p64 = shape.astype(np.float64), pose.astype(np.float64)

    def igl_data() -> igl.ARAPData:
        data = igl.ARAPData()
        data.energy = igl.ARAP_ENERGY_TYPE_SPOKES
        data.max_iter = 1
        igl.arap_precomputation(s64, faces, 3, pins.astype(np.int32), data)
        return data

    data = igl_data()
    # The same triangles with their corners rotated: another face array, the same system.
    faces_turns = [faces, np.ascontiguousarray(faces[:, [1, 2, 0]])]

    def cold() -> np.ndarray:
        faces_turns.reverse()
        return iep_geom.correspondence_transfer(pose, shape, faces_turns[0])

    rows = [
        (
            "transfer, factorisation reused",
            lambda: arap.deform(pose, pose, 1),
            lambda: prefactored.transfer(pose),
        ),
        (
            "transfer, factorisation included",
            lambda: iep_geom.correspondence_transfer(pose, shape, faces),
            lambda: NumpyTransfer(shape, faces).transfer(pose),
        ),
        (
            "transfer, factorisation and connectivity included (cold)",
            cold,
            lambda: NumpyTransfer(shape, faces).transfer(pose),
        ),
        (
            f"ARAP, {PINS} hard pins, one iteration, reused (libigl)",
            lambda: pinned.deform(pose, pose, 1),
            lambda: igl.arap_solve(p64[pins], data, p64),
        ),
        (
            f"ARAP, {PINS} hard pins, one iteration, included (libigl)",
            lambda: iep_geom.Arap(shape, faces, hard=pins).deform(pose, pose, 1),
            lambda: igl.arap_solve(p64[pins], igl_data(), p64),
        ),
    ]
    print(f"\n{n:,} vertices, one thread, medians of {args.repeats} calls taking turns")
    print("| work | iep_geom | peer | peer / iep_geom |\n|---|---|---|---|")
    for name, mine, peer in rows:
        a, b = median_ms(mine, peer, repeats=args.repeats)
        peer_name = "libigl" if "libigl" in name else "numpy/scipy"
        label = name.replace(" (libigl)", "")
        print(f"| {label} | {a:.1f} ms | {b:.1f} ms ({peer_name}) | {b / a:.1f}× |")


if __name__ == "__main__":
    main()
