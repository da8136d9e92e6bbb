"""The intrinsic loss of IEP-GAN as the trainer meets it, now and before, in one run.

A batch of 4 pairs of the bundled 6,890-vertex bodies (``assets/a.obj``, ``b.obj`` and
``body_6890.obj``, one topology; each "output" is another body, as G's swap is early in
training), the top 4 ranked 300-vertex patches of each: the targets (ranking, patches, their
geodesics), the loss and its backward, on ``--threads`` threads (one by default, as the
trainer's documented runs use). *Trees* is ``iep_train.losses`` today (shortest-path trees in
iep_geom, one autograd function); *incidence* is the implementation before it (each pair's
shortest path as a row of a pair × edge matrix from ``path_incidence``, summed by
``torch.sparse.mm``). Medians of ``--repeats`` runs, taking turns, and the ratios.

    .venv/bin/python python-train/benchmarks/intrinsic_loss.py [--repeats 10] [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ASSETS = Path(__file__).resolve().parents[2] / "assets"


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    # Both thread pools read these when they start, so they are set before either does.
    os.environ["RAYON_NUM_THREADS"] = os.environ["OMP_NUM_THREADS"] = str(args.threads)
    import iep_geom
    import numpy as np
    import scipy.sparse as sp
    import torch

    from iep_train import losses

    torch.set_num_threads(args.threads)
    meshes = [iep_geom.load_mesh(ASSETS / name) for name in ["a.obj", "b.obj", "body_6890.obj"]]
    f = meshes[0][1]
    v = [m[0] for m in meshes]
    shapes = np.stack([v[1], v[0], v[2], v[1]])
    outputs = np.stack([v[0], v[1], v[0], v[2]])
    graph = iep_geom.GeodesicGraph(v[0], f)
    edges = torch.from_numpy(iep_geom.edges(f))

    def trees() -> float:
        x = torch.from_numpy(outputs).requires_grad_(True)
        targets = losses.geodesic_targets(graph, outputs, shapes)
        loss = losses.intrinsic_loss(x, targets)
        loss.backward()
        return float(loss)

    def incidence() -> float:
        x = torch.from_numpy(outputs).requires_grad_(True)
        total = x.new_zeros(())
        for out, shape, xb in zip(outputs, shapes, x, strict=True):
            g = iep_geom.GeodesicGraph(shape, f)
            top = iep_geom.top_n(g.distortion_ranking_pair(out, shape), iep_geom.DEFAULT_SEEDS)
            matrix = sp.vstack([g.path_incidence(g.patch(int(s))) for s in top], "csr").tocoo()
            incidence = torch.sparse_coo_tensor(
                torch.from_numpy(np.vstack([matrix.row, matrix.col]).astype(np.int64)),
                torch.from_numpy(matrix.data),
                matrix.shape,
                is_coalesced=True,
            )

            def paths(p: torch.Tensor, m: torch.Tensor = incidence) -> torch.Tensor:
                lengths = (p[edges[:, 0]] - p[edges[:, 1]]).norm(dim=-1)
                return torch.sparse.mm(m, lengths.unsqueeze(1)).squeeze(1)

            geodesics = paths(torch.from_numpy(shape))
            total = total + (paths(xb) - geodesics).abs().mean() / geodesics.mean()
        loss = total / len(outputs)
        loss.backward()
        return float(loss)

    values = (trees(), incidence())
    if abs(values[0] - values[1]) > 1e-5 * values[1]:
        sys.exit(f"the two losses differ: {values[0]} against {values[1]}")
    samples: dict[str, list[float]] = {"trees": [], "incidence": []}
    for _ in range(args.repeats):
        for name, work in [("trees", trees), ("incidence", incidence)]:
            start = time.perf_counter()
            work()
            samples[name].append(1000 * (time.perf_counter() - start))
    ours, theirs = (statistics.median(samples[k]) for k in ["trees", "incidence"])
    print(f"\nintrinsic loss {values[0]:.4f}, batch of 4 × 6,890 vertices, 4 × 300 patches each, ")
    print(f"targets + loss + backward, {args.threads} thread(s), median of {args.repeats}:\n")
    print("| implementation | ms a batch | ratio |\n|---|---|---|")
    print(f"| trees (now) | {ours:.1f} | 1 |")
    print(f"| incidence (before) | {theirs:.1f} | {theirs / ours:.1f}× slower |")


if __name__ == "__main__":
    main()
