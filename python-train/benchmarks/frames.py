"""Body frames: how often ``iep_geom.frame_rotation`` reads a body's frame right, what it
costs, and what it does for the model on meshes in another frame.

1. Detection: bodies of ``--subjects`` subjects in each of the 39 named poses and
   ``--random`` random poses (all joints), on the 6,890- and 2,500-vertex topologies, all in the
   canonical frame (z up, facing −y): the share read exactly as it (a wrong read is at least
   45° off), and the median time a mesh.
2. Transfer: the bundled pair (``assets/a.obj`` on ``assets/b.obj``), b's vertices shuffled so
   that the model must be used, refined, in our frame and turned into SMPL's (y up, facing
   +z); the mean vertex distance to the geometric answer (the same pair with correspondence)
   after centring, for the model with the meshes taken as they are (``up="+z",
   front="-y"``) and with their frames detected, beside "b unchanged".

    .venv/bin/python python-train/benchmarks/frames.py [--subjects 4] [--random 60]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import iep_geom
import numpy as np

ASSETS = Path(__file__).resolve().parents[2] / "assets"
#: Our frame to SMPL's: (x, y, z) → (x, z, −y).
TO_SMPL = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=np.float64)


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subjects", type=int, default=4)
    parser.add_argument("--random", type=int, default=60)
    return parser.parse_args()


def detection(subjects: int, random: int) -> None:
    from iep_train.data import bodies, poses

    rng = np.random.default_rng(0)
    named = list(poses.named_poses().values())
    all_poses = named + [poses.random_pose(rng, f"random_{i}") for i in range(random)]
    print("| topology | named poses read right | random poses read right | ms a mesh |")
    print("|---|---|---|---|")
    for name in ("6890", "2500"):
        topology = bodies.topology(name)
        right: list[bool] = []
        times: list[float] = []
        for subject in bodies.sample_subjects(subjects, 1):
            for v in topology.map(bodies.pose_bodies(subject, all_poses)):
                v32 = v.astype(np.float32)
                start = time.perf_counter()
                rotation = iep_geom.frame_rotation(v32, topology.faces)
                times.append(time.perf_counter() - start)
                right.append(bool(np.allclose(rotation, np.eye(3), atol=1e-9)))
        ok = np.array(right).reshape(subjects, len(all_poses))
        print(
            f"| {name} | {ok[:, : len(named)].mean():.1%} | {ok[:, len(named) :].mean():.1%} "
            f"| {1000 * statistics.median(times):.1f} |"
        )


def centred(v: np.ndarray) -> np.ndarray:
    return v - (v.max(0) + v.min(0)) / 2


def distance(v: np.ndarray, reference: np.ndarray) -> float:
    return float(np.linalg.norm(centred(v) - centred(reference), axis=1).mean())


def transfer() -> None:
    import iep_train

    a, fa = iep_geom.load_mesh(ASSETS / "a.obj")
    b, fb = iep_geom.load_mesh(ASSETS / "b.obj")
    answer, _ = iep_train.transfer((a, fa), (b, fb), method="geometric")
    order = np.random.default_rng(0).permutation(len(b))
    faces = np.argsort(order)[fb]
    print("\n| frame of both meshes | b unchanged | model, taken as they are | model, detected |")
    print("|---|---|---|---|")
    for frame, turn in (
        ("ours (z up, facing −y)", np.eye(3)),
        ("SMPL's (y up, facing +z)", TO_SMPL),
    ):
        pose = (a @ turn.T).astype(np.float32)
        shape = (b @ turn.T).astype(np.float32)[order]
        reference = (answer @ turn.T)[order]
        unchanged = distance(shape, reference)
        cells = [f"{100 * unchanged:.1f} cm"]
        for axes in ({"up": "+z", "front": "-y"}, {}):
            result, _ = iep_train.transfer((pose, fa), (shape, faces), **axes)
            d = distance(result, reference)
            cells.append(f"{100 * d:.1f} cm ({d / unchanged:.2f}×)")
        print(f"| {frame} | " + " | ".join(cells) + " |")


def main() -> None:
    args = parse_args()
    detection(args.subjects, args.random)
    transfer()


if __name__ == "__main__":
    main()
