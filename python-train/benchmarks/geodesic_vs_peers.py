"""Geodesic cost of IEP-GAN (the paper's Table 1) through iep_geom and through scipy, in one run.

Both sides do the same work on the same prebuilt edge graph of the bundled 6,890-vertex body:
one source; one 300 × 300 patch matrix (the 300 nearest vertices, then all pairs inside
them); the regional adaptive step (distortion ranking, top 4 seeds, 4 patches); global all
pairs. Graph set-up is left out there (iep_geom.GeodesicGraph and the scipy csgraph are built
once per mesh). One more row, the regional step for a batch of four poses of the topology at
once, includes it: each pose's edge lengths are a new graph on both sides
(``patch_geodesics_batch`` shares the topology's links, scipy builds each pose's csgraph).
Each is timed twice: hot (each side back to back) and taking turns (each call right after one
of the other side's, caches and threads cold). Medians of repeated runs, and the ratios. A
second table gives each
connectivity's mean relative error against exact polyhedral geodesics (potpourri3d's
edge-flip solver) on pairs inside the top-ranked patches and on random pairs over the body.

    .venv/bin/python python-train/benchmarks/geodesic_vs_peers.py [--repeats 15] [--json out]
        [--keep-freed-memory]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import iep_geom
import numpy as np
import potpourri3d as pp3d
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from tqdm import tqdm

BODY = Path(__file__).resolve().parents[2] / "assets" / "body_6890.obj"
SEEDS, K = 4, 300


def median_ms(*works: Callable[[], object], repeats: int) -> list[float]:
    """Median wall time of each of ``works`` in milliseconds, after one warm-up call each.

    The works take turns, one call each per round, so that all of them run under the same
    conditions (caches, allocator state, the other core's load).
    """
    times: list[list[float]] = [[] for _ in works]
    for work in works:
        work()
    for _ in range(repeats):
        for work, samples in zip(works, times, strict=True):
            start = time.perf_counter()
            work()
            samples.append(time.perf_counter() - start)
    return [1000 * statistics.median(samples) for samples in times]


class ScipyPeer:
    """The same geodesic work with scipy.sparse.csgraph.dijkstra and numpy."""

    def __init__(self, v: np.ndarray, f: np.ndarray) -> None:
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        self.edges = np.unique(np.sort(e, axis=1), axis=0)
        w = np.linalg.norm(v[self.edges[:, 0]].astype(np.float64) - v[self.edges[:, 1]], axis=1)
        n = len(v)
        self.v = v
        self.graph = sp.csr_matrix(
            (
                np.concatenate([w, w]),
                (
                    np.r_[self.edges[:, 0], self.edges[:, 1]],
                    np.r_[self.edges[:, 1], self.edges[:, 0]],
                ),
            ),
            shape=(n, n),
        )

    def single_source(self, s: int) -> np.ndarray:
        return dijkstra(self.graph, indices=s)

    def patch(self, seed: int) -> np.ndarray:
        d = dijkstra(self.graph, indices=seed)
        vertices = np.argsort(d, kind="stable")[:K]
        return dijkstra(self.graph[vertices][:, vertices])

    def ranking(self) -> np.ndarray:
        sq = np.sum((self.v[self.edges[:, 0]] - self.v[self.edges[:, 1]]) ** 2, axis=1)
        n = len(self.v)
        return np.bincount(self.edges[:, 0], sq, n) + np.bincount(self.edges[:, 1], sq, n)

    def regional_adaptive(self) -> list[np.ndarray]:
        seeds = np.argsort(-self.ranking(), kind="stable")[:SEEDS]
        return [self.patch(int(s)) for s in seeds]

    def all_pairs(self) -> np.ndarray:
        return dijkstra(self.graph)


def cost_table(v: np.ndarray, f: np.ndarray, repeats: int) -> list[dict]:
    peer = ScipyPeer(v, f)
    graph = iep_geom.GeodesicGraph(v, f)

    def regional_adaptive() -> object:
        seeds = iep_geom.top_n(graph.distortion_ranking(), SEEDS)
        return graph.patch_geodesics(seeds, K)

    # A batch of four poses of the topology (here one pose four times), as training meets it.
    poses = np.stack([v] * 4)

    def regional_batch() -> object:
        seeds = np.stack([iep_geom.top_n(graph.distortion_ranking(p), SEEDS) for p in poses])
        return graph.patch_geodesics_batch(poses, seeds, K)

    def regional_batch_scipy() -> object:
        return [ScipyPeer(p, f).regional_adaptive() for p in poses]

    rows = [
        ("one source", lambda: graph.dijkstra(0), lambda: peer.single_source(0), repeats),
        (
            "one 300×300 patch",
            lambda: graph.patch_geodesics(np.array([0]), K),
            lambda: peer.patch(0),
            repeats,
        ),
        (
            "regional adaptive (ranking + 4 × 300)",
            regional_adaptive,
            peer.regional_adaptive,
            repeats,
        ),
        (
            "regional adaptive, 4 poses (graph set-up included)",
            regional_batch,
            regional_batch_scipy,
            repeats,
        ),
        ("global all-pairs", graph.all_pairs, peer.all_pairs, 3),
    ]
    table = []
    for name, ours, theirs, n in tqdm(rows, desc="timing", unit="row"):
        # Hot: each side called back to back, as a loop over many meshes runs it.
        (ours_hot,) = median_ms(ours, repeats=n)
        (theirs_hot,) = median_ms(theirs, repeats=n)
        # Taking turns: each call follows one of the other side's, caches and threads cold,
        # as between the training loop's torch steps.
        ours_turns, theirs_turns = median_ms(ours, theirs, repeats=n)
        table.append(
            {
                "work": name,
                "iep_geom_ms": ours_hot,
                "scipy_ms": theirs_hot,
                "speed-up": theirs_hot / ours_hot,
                "iep_geom_ms (turns)": ours_turns,
                "scipy_ms (turns)": theirs_turns,
                "speed-up (turns)": theirs_turns / ours_turns,
            }
        )
    return table


def accuracy_table(v: np.ndarray, f: np.ndarray, repeats: int) -> list[dict]:
    """Mean relative error of each connectivity against exact geodesics, with its cost."""
    rng = np.random.default_rng(0)
    exact_solver = pp3d.EdgeFlipGeodesicSolver(v.astype(np.float64), f)
    seeds = iep_geom.top_n(iep_geom.distortion_ranking(v, f), SEEDS)
    edge_graph = iep_geom.GeodesicGraph(v, f, "edges")
    pairs = [(int(s), int(t)) for s in seeds for t in rng.choice(edge_graph.patch(s, K)[1:], 40)]
    pairs += [tuple(int(x) for x in rng.choice(len(v), 2, replace=False)) for _ in range(100)]
    exact = np.array(
        [
            np.linalg.norm(
                np.diff(exact_solver.find_geodesic_path(v_start=s, v_end=t), axis=0), axis=1
            ).sum()
            for s, t in tqdm(pairs, desc="exact geodesics", unit="pair")
        ]
    )
    inside = np.arange(len(pairs)) < SEEDS * 40
    table = []
    for mode in ["edges", "edges+opposite"]:
        graph = iep_geom.GeodesicGraph(v, f, mode)
        graph_d = np.array([graph.dijkstra(s)[t] for s, t in pairs])
        error = (graph_d - exact) / exact
        (cost,) = median_ms(lambda g=graph: g.patch_geodesics(seeds, K), repeats=repeats)
        table.append(
            {
                "connectivity": mode,
                "error_in_top_patches": float(error[inside].mean()),
                "error_random_pairs": float(error[~inside].mean()),
                "four_patches_ms": cost,
            }
        )
    return table


def markdown(rows: list[dict]) -> str:
    keys = list(rows[0])
    fmt = lambda x: f"{x:.3g}" if isinstance(x, float) else str(x)  # noqa: E731
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--json", type=Path, help="also write both tables here")
    parser.add_argument(
        "--keep-freed-memory",
        action="store_true",
        help="keep freed memory in the process first, as the iep binary and the viewer do "
        "(iep_geom.keep_freed_memory: for both sides)",
    )
    args = parser.parse_args()
    if args.keep_freed_memory:
        iep_geom.keep_freed_memory()
    v, f = iep_geom.load_mesh(BODY)
    cost = cost_table(v, f, args.repeats)
    accuracy = accuracy_table(v, f, args.repeats)
    print(f"\n{BODY.name}: {len(v)} vertices, {len(f)} faces\n")
    print(markdown(cost))
    print()
    print(markdown(accuracy))
    if args.json:
        args.json.write_text(json.dumps({"cost": cost, "accuracy": accuracy}, indent=2))


if __name__ == "__main__":
    main()
