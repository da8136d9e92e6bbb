"""The steps after the network across topologies (the pose-code fit and the test-time
registration): the pose source on the 2,500-vertex topology and the shape source on the
6,890-vertex one, and the reverse, so that the model must be used.

``--pairs`` pairs of held-out synthetic bodies (subjects drawn with a seed no training set
uses, ``--seed``, named poses at random); the ground truth is the shape source's subject in the pose
source's pose. Rows: "shape unchanged", the geometric transfer on the same bodies with
correspondence (both on 6,890 vertices), and ``iep_train.transfer`` with the bundled model,
refined, registered, fitted (``fit``), and fitted and registered (the default). Mean vertex
distance to the ground truth after bounding-box centring, mean relative edge-length error, and
seconds a pair on ``--threads`` threads (the registration's factorisation included).
Each ``--weights W1,W2,…`` adds a row: the fitted, refined result registered with those soft
weights (a schedule, ``iep_geom.Registration``'s ``weights``) and refined again, timed
without the fit (how the default weight was chosen: docs/EVALUATION.md).

    .venv/bin/python python-train/benchmarks/registration.py [--pairs 6] [--threads 1]
        [--seed 12345] [--weights 1e-3,3e-4 --weights 1e-2 …]
"""

from __future__ import annotations

import argparse
import os
import time


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=6)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=12345, help="the subjects' seed")
    parser.add_argument(
        "--weights",
        action="append",
        default=[],
        type=lambda text: [float(w) for w in text.split(",")],
        help="a row registered with these soft weights, comma-separated (repeatable)",
    )
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    os.environ["RAYON_NUM_THREADS"] = os.environ["OMP_NUM_THREADS"] = str(args.threads)
    import iep_geom
    import numpy as np
    import torch

    import iep_train
    from iep_train.answers import register
    from iep_train.data import bodies, poses

    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(5)
    subjects = bodies.sample_subjects(args.pairs, args.seed)
    named = poses.named_poses()
    names = sorted(named)
    fine, coarse = bodies.topology("6890"), bodies.topology("2500")
    bodies_of = []
    for k in range(args.pairs):
        p, q = (named[names[rng.integers(len(names))]] for _ in range(2))
        a = bodies.pose_bodies(subjects[k], [p])
        b = bodies.pose_bodies(subjects[(k + 1) % args.pairs], [q, p])
        bodies_of.append((a, b))

    def centred(v: np.ndarray) -> np.ndarray:
        return v - (v.max(0) + v.min(0)) / 2

    def row(name: str, answer, pairs: list[dict], faces: np.ndarray) -> None:  # noqa: ANN001
        distances, edges, seconds = [], [], []
        for pair in pairs:
            start = time.perf_counter()
            v = answer(pair)
            seconds.append(time.perf_counter() - start)
            distances.append(np.linalg.norm(centred(v) - centred(pair["truth"]), axis=1).mean())
            edges.append(iep_geom.edge_length_error(v, pair["truth"], faces))
        print(
            f"| {name} | {100 * np.mean(distances):.2f} cm | {100 * np.mean(edges):.2f} % "
            f"| {np.mean(seconds):.2f} s |"
        )

    answers = {
        "shape unchanged": lambda pair: pair["shape"][0],
        "geometric, with correspondence": lambda pair: iep_geom.correspondence_transfer(
            pair["pose_same"], *pair["shape"]
        ),
        "model, refined": lambda pair: iep_train.transfer(
            pair["pose"], pair["shape"], fit=False, register=False
        )[0],
        "model, refined and registered": lambda pair: iep_train.transfer(
            pair["pose"], pair["shape"], fit=False
        )[0],
        "model, fitted and refined": lambda pair: iep_train.transfer(
            pair["pose"], pair["shape"], register=False
        )[0],
        "model, fitted, refined and registered (the default)": lambda pair: iep_train.transfer(
            pair["pose"], pair["shape"]
        )[0],
    }

    for weights in args.weights:
        answers[f"model, fitted, refined, registered at {weights} (the fit's time left out)"] = (
            lambda pair, w=weights: register(pair["fitted"], *pair["pose"], *pair["shape"], w)
        )
    for pose_topology, shape_topology in ((coarse, fine), (fine, coarse)):
        f32 = np.float32
        pairs = [
            {
                "pose": (pose_topology.map(a)[0].astype(f32), pose_topology.faces),
                "pose_same": shape_topology.map(a)[0].astype(f32),
                "shape": (shape_topology.map(b)[0].astype(f32), shape_topology.faces),
                "truth": shape_topology.map(b)[1].astype(f32),
            }
            for a, b in bodies_of
        ]
        if args.weights:  # the fitted, refined results once, for every row of weights
            for pair in pairs:
                pair["fitted"] = iep_train.transfer(pair["pose"], pair["shape"], register=False)[0]
        print(f"\npose sources on {pose_topology.name}, shape sources on {shape_topology.name}")
        print("| answer | vertex error | edge-length error | time a pair |")
        print("|---|---|---|---|")
        for name, answer in answers.items():
            row(name, answer, pairs, shape_topology.faces)


if __name__ == "__main__":
    main()
