"""Motions across topologies through ``iep retarget``: held-out synthetic bodies, the motion's
frames on one topology (2,500 or 6,890 vertices) and the shape source on the other, so that
the model must run; the ground truth is the shape source's subject through the same motion.

Subjects are drawn with a seed no training set uses (``--seed``); the sequences default to
two whose key poses include held-out pose families (``kicks``: kick front; ``running_on_spot``:
run). Rows, each over every frame of every motion: "shape unchanged", the geometric transfer
with correspondence on the same bodies (the motion on the shape source's topology), and
``iep retarget`` (the release build) by default (the frame posed most like the shape source
through the whole path, the others through the correspondence it gives) and with
``--per-frame`` (each frame through the whole path). Columns: mean vertex distance to the
ground truth after bounding-box centring (cm, and × "shape unchanged" on the same frames),
mean relative edge-length error, jitter (the mean size of the result's second difference over
frames, × the ground truth's), and the whole process's seconds: for the first frame alone (a
motion of one frame) and for each further frame (the difference to the whole motion, over its
further frames), on ``--threads`` threads.

Each motion starts at its second key pose (``--start``, by default a quarter of the frames in:
a kick, a stride, not the shape source's stance). Its first frame is also put on the shape
source as a pair, through ``iep_train.transfer`` and through its own correspondence
(``iep_train.retarget`` of the frame twice: the second through the first's map), so that the
two can be set side by side (the single-pair rows).

    .venv/bin/python python-train/benchmarks/motions.py [--pairs 3] [--frames 24]
        [--sequences kicks,running_on_spot] [--threads 1] [--no-per-frame] [--start K]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--sequences", default="kicks,running_on_spot")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=12345, help="the subjects' seed")
    parser.add_argument("--no-per-frame", action="store_true", help="leave out --per-frame")
    parser.add_argument(
        "--start", type=int, help="the frame each motion starts at (default: its second key pose)"
    )
    parser.add_argument("--iep", type=Path, default=REPO / "target" / "release" / "iep")
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    os.environ["RAYON_NUM_THREADS"] = os.environ["OMP_NUM_THREADS"] = str(args.threads)
    import iep_geom
    import numpy as np

    import iep_train
    from iep_train.data import bodies, poses
    from iep_train.data.synth import KINDS

    if not args.iep.is_file():
        raise SystemExit(f"{args.iep}: build it first (cargo build --release -p iep-infer)")
    subjects = bodies.sample_subjects(2 * args.pairs, args.seed)
    standing = poses.named_poses()["standing"]
    fine, coarse = bodies.topology("6890"), bodies.topology("2500")
    place = KINDS["body"].place

    def on(topology: object, full: np.ndarray) -> np.ndarray:
        """Bodies of the full topology on ``topology``, placed as every synthetic set is."""
        return place(topology.map(full), topology).astype(np.float32)

    def centred(v: np.ndarray) -> np.ndarray:
        return v - (v.max(-2, keepdims=True) + v.min(-2, keepdims=True)) / 2

    def retarget(frames: np.ndarray, faces: np.ndarray, shape: Path, *flags: str) -> tuple:
        """``iep retarget`` of ``frames`` onto ``shape``: the results and the seconds."""
        with tempfile.TemporaryDirectory() as tmp:
            motion, out = Path(tmp) / "motion", Path(tmp) / "out"
            motion.mkdir()
            for k, v in enumerate(frames):
                iep_geom.save_mesh(motion / f"{k:04}.obj", v, faces)
            start = time.perf_counter()
            subprocess.run(
                [
                    str(args.iep),
                    "retarget",
                    "--motion",
                    str(motion),
                    "--shape",
                    str(shape),
                    "--out",
                    str(out),
                    "--device",
                    "cpu",
                    *flags,
                ],
                check=True,
                capture_output=True,
            )
            seconds = time.perf_counter() - start
            results = np.stack(
                [iep_geom.load_mesh(out / f"{k:04}.obj")[0] for k in range(len(frames))]
            )
        return results, seconds

    rows: dict[str, dict[str, list]] = {}

    def distance(results: np.ndarray, truth: np.ndarray) -> float:
        return float(np.linalg.norm(centred(results) - centred(truth), axis=-1).mean())

    def add(name: str, results: np.ndarray, truth: np.ndarray, pair: dict, **times: float) -> None:
        """A row's figures for one motion (or its first frame): ``pair`` has the shape source
        and its faces, for "shape unchanged" on the same frames."""
        row = rows.setdefault(name, {"d": [], "u": [], "e": [], "j": [], "first": [], "next": []})
        row["d"].append(distance(results, truth))
        row["u"].append(distance(np.broadcast_to(pair["shape"], truth.shape), truth))
        row["e"].append(
            np.mean(
                [
                    iep_geom.edge_length_error(r, t, pair["faces"])
                    for r, t in zip(results, truth, strict=True)
                ]
            )
        )
        if len(results) >= 3:
            second = np.linalg.norm(np.diff(results, 2, axis=0), axis=-1).mean()
            row["j"].append(second / np.linalg.norm(np.diff(truth, 2, axis=0), axis=-1).mean())
        for key, value in times.items():
            row[key].append(value)

    for pose_topology, shape_topology in ((coarse, fine), (fine, coarse)):
        rows.clear()
        for sequence in args.sequences.split(","):
            keys = poses.sequence(sequence, args.frames)
            start = args.frames // 4 if args.start is None else args.start
            keys = keys[start:] + keys[:start]
            for k in range(args.pairs):
                a, b = subjects[2 * k], subjects[2 * k + 1]
                motion = on(pose_topology, bodies.pose_bodies(a, keys))
                same = on(shape_topology, bodies.pose_bodies(a, keys))
                truth = on(shape_topology, bodies.pose_bodies(b, keys))
                shape = on(shape_topology, bodies.pose_bodies(b, [standing]))[0]
                faces = shape_topology.faces
                pair = {"shape": shape, "faces": faces}
                add("shape unchanged", np.broadcast_to(shape, truth.shape), truth, pair)
                geometric = np.stack(
                    [iep_geom.correspondence_transfer(s, shape, faces) for s in same]
                )
                add("geometric, with correspondence", geometric, truth, pair)
                with tempfile.TemporaryDirectory() as tmp:
                    shape_path = Path(tmp) / "shape.obj"
                    iep_geom.save_mesh(shape_path, shape, faces)
                    results, whole = retarget(motion, pose_topology.faces, shape_path)
                    _, first = retarget(motion[:1], pose_topology.faces, shape_path)
                    further = (whole - first) / (len(motion) - 1)
                    add(
                        "iep retarget (the default)",
                        results,
                        truth,
                        pair,
                        first=first,
                        next=further,
                    )
                    # The first frame alone, as a pair, and through its own correspondence.
                    single = (motion[0], pose_topology.faces)
                    alone, _ = iep_train.transfer(single, (shape, faces))
                    add("the first frame as a pair: the whole path", alone[None], truth[:1], pair)
                    (_, mapped), _ = iep_train.retarget([single, single], (shape, faces))
                    add("the first frame as a pair: its own map", mapped[None], truth[:1], pair)
                    if not args.no_per_frame:
                        flags = ("--per-frame",)
                        results, whole = retarget(motion, pose_topology.faces, shape_path, *flags)
                        further = (whole - first) / (len(motion) - 1)
                        add(
                            "iep retarget --per-frame",
                            results,
                            truth,
                            pair,
                            first=first,
                            next=further,
                        )
        print(
            f"\nmotions on {pose_topology.name}, shape sources on {shape_topology.name} "
            f"({args.pairs} pairs × {args.sequences}, {args.frames} frames, "
            f"{args.threads} thread(s))"
        )
        print(
            "| answer | vertex error | edge-length error | jitter | first frame | a further frame |"
        )
        print("|---|---|---|---|---|---|")
        for name, row in rows.items():
            d, u = np.mean(row["d"]), np.mean(row["u"])
            jitter = f"{np.mean(row['j']):.2f}×" if row["j"] else "–"
            first = f"{np.mean(row['first']):.2f} s" if row["first"] else "–"
            further = f"{1000 * np.mean(row['next']):.0f} ms" if row["next"] else "–"
            print(
                f"| {name} | {100 * d:.2f} cm ({d / u:.2f}×) | {100 * np.mean(row['e']):.2f} % "
                f"| {jitter} | {first} | {further} |"
            )


if __name__ == "__main__":
    main()
