"""Evaluation on a dataset's test splits, in any layout the loaders read.

    python -m iep_train.evaluate model.pt --data DATA --reference supervised=sup.pt --out DIR
    python -m iep_train.evaluate --data DATA --out DIR        # the geometric rows alone
    python -m iep_train.evaluate model.pt --data FAUST --holdout-subjects 8 9 --out DIR
    python -m iep_train.evaluate model.pt --data SET6890 --pose-data SET2500 --out DIR
    python -m iep_train.evaluate [model.pt] --strangers --out DIR   # meshes made elsewhere

The protocol is the layout's (:mod:`iep_train.data.layouts`: a synthetic set's own splits;
FAUST's subjects × poses; DFAUST's subjects × sequences at LIMP's frames; a labelled OBJ
folder), and the report names it. For each test split (``unseen_subjects``: held-out subjects
in seen poses; ``unseen_poses``; ``unseen_both``) it draws pairs (pose source: subject s¹ in
pose p; shape source: subject s² ≠ s¹ in pose q ≠ p) whose ground truth, s² in pose p, is in
the split, and measures for each row the disentanglement error (mean vertex L2 to the ground
truth after bounding-box centring, in the mesh units), PMD (×10⁻⁴), the mean relative edge-
length error to the ground truth (identity: the intrinsic shape) and the geodesic distortion of
the result against the shape source (``iep_geom``). Rows: the two trivial answers ("shape
unchanged" and "pose source copied", centred on the shape source), the geometric transfer
through vertex correspondence (``iep_geom.correspondence_transfer``, no model), the model and
any ``--reference`` models (a supervised reference is labelled so by its own metadata), each
raw and refined (its result carried back onto the shape source's own edges by the
correspondence transfer, as ``iep`` and the viewer do by default), and with ``--shuffled-half``
also from a pose source given as a random half of its vertices in a random order (no
correspondence left to lean on). Writes ``report.json`` and ``report.png`` (pose source | shape
source | results | ground truth). Ground truth is read here, and only here.

The cross-topology protocol (``--pose-data``): the models' pose sources come from a second
dataset of the same subjects and poses on another topology (e.g. the same synthetic set made on
2,500 vertices, the shape sources on 6,890), looked up by subject and pose, so that no vertex
correspondence exists; the three baselines keep the pose sources on the shape source's
topology, so "geometric" is what the same bodies give with correspondence. Each model is then
measured raw, refined and registered (:func:`register`: fitted onto the pose source's surface,
as ``iep`` does by default where it uses the model).

``--strangers`` runs the protocol on meshes no one here made instead (characters posed by
their own skeletons, scans of other body models: :mod:`iep_train.strangers`).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import iep_geom
import numpy as np
from scipy.spatial import cKDTree
from tqdm import tqdm

from iep_train import strangers
from iep_train.answers import BASELINES, UNCHANGED, Transfer, load_model, model_rows
from iep_train.atomic import write_text
from iep_train.data import bounding_box_centre
from iep_train.data.layouts import (
    FORMATS,
    DataSpec,
    add_data_arguments,
    data_spec,
    open_split,
    protocol,
)
from iep_train.data.loaders import MeshDataset
from iep_train.data.preview import render_grid

#: The test splits every layout's protocol has.
SPLITS = ("unseen_subjects", "unseen_poses", "unseen_both")


def pairs(dataset: MeshDataset, count: int, rng: np.random.Generator) -> np.ndarray:
    """Up to ``count`` (pose source, shape source, ground truth) index triples of a labelled
    split, drawn without repetition."""
    index = {
        (s, p): i for i, (s, p) in enumerate(zip(dataset.subjects, dataset.poses, strict=True))
    }
    triples = [
        (i, j, index[(dataset.subjects[j], dataset.poses[i])])
        for i in range(len(dataset))
        for j in range(len(dataset))
        if dataset.subjects[i] != dataset.subjects[j]
        and dataset.poses[i] != dataset.poses[j]
        and (dataset.subjects[j], dataset.poses[i]) in index
    ]
    if not triples:
        return np.zeros((0, 3), dtype=np.int64)
    chosen = rng.choice(len(triples), size=min(count, len(triples)), replace=False)
    return np.array([triples[k] for k in np.sort(chosen)], dtype=np.int64)


def cross_topology_poses(
    dataset: MeshDataset, others: MeshDataset, triples: np.ndarray, where: str
) -> Callable[[int], np.ndarray]:
    """``pose_of(i)``: the mesh of ``others`` with the subject and pose of ``dataset``'s mesh
    ``i``, for every pose source of the triples (``ValueError`` naming the first one that
    ``others`` lacks; ``where`` names ``others``)."""
    index = {(s, p): n for n, (s, p) in enumerate(zip(others.subjects, others.poses, strict=True))}
    found = {}
    for i in np.unique(triples[:, 0]):
        key = (dataset.subjects[i], dataset.poses[i])
        if key not in index:
            raise ValueError(f"{where}: no mesh of subject {key[0]} in pose {key[1]}")
        found[int(i)] = index[key]
    return lambda i: others.vertices(found[int(i)])


def surface_distance(
    result: np.ndarray, pose: tuple[np.ndarray, np.ndarray], shape: tuple[np.ndarray, np.ndarray]
) -> float:
    """The figure where no ground truth exists (bodies that share nothing): the mean of the
    nearest-vertex distances from the result to the pose source's vertices and back, the pose
    source scaled to the shape source's surface area and both centred on their bounding
    boxes, in the shape source's units. Bodies of other builds are never at zero: compare it
    with the shape source's own ("b unchanged")."""

    scale = np.sqrt(iep_geom.surface_area(*shape) / iep_geom.surface_area(*pose))
    a = (pose[0] - bounding_box_centre(pose[0])) * scale
    r = result - bounding_box_centre(result)
    return float((cKDTree(a).query(r)[0].mean() + cKDTree(r).query(a)[0].mean()) / 2)


def measure(
    transfer: Transfer,
    dataset: MeshDataset,
    triples: np.ndarray,
    pose_of: Callable[[int], np.ndarray] | None = None,
) -> tuple[dict[str, float], list[np.ndarray]]:
    """Mean metrics of one model over the triples, and its results; ``pose_of(i)`` gives the
    pose source of mesh ``i`` (default: the mesh itself)."""
    errors, pmds, edges, distortions, results = [], [], [], [], []
    faces = dataset.faces
    pose_of = pose_of or dataset.vertices
    for i, j, k in triples:
        shape, truth = dataset.vertices(j), dataset.vertices(k)
        out = np.ascontiguousarray(transfer(pose_of(i), shape, faces), dtype=np.float32)
        results.append(out)
        errors.append(iep_geom.disentanglement_error(out, truth))
        pmds.append(iep_geom.pmd(out, truth) * 1e4)
        edges.append(iep_geom.edge_length_error(out, truth, faces))
        distortions.append(iep_geom.geodesic_distortion(out, shape, faces))
    return {
        "disentanglement_error": float(np.mean(errors)),
        "pmd_1e4": float(np.mean(pmds)),
        "edge_length_error": float(np.mean(edges)),
        "geodesic_distortion": float(np.mean(distortions)),
        "pairs": len(triples),
    }, results


def evaluate(
    models: dict[str, tuple[Transfer, dict]],
    data: DataSpec,
    out: Path,
    pair_count: int = 64,
    seed: int = 0,
    picture_pairs: int = 4,
    half: bool = False,
    pose_data: DataSpec | None = None,
) -> dict:
    """Measures the baselines (both trivial answers and the geometric transfer) and every model
    on every test split; writes ``report.json`` and ``report.png`` into ``out``. Returns the
    report. Each model is measured raw and refined (and from a shuffled half of the pose
    source where ``half``); with ``pose_data``, from its meshes as pose sources and registered
    too (the cross-topology protocol)."""
    out.mkdir(parents=True, exist_ok=True)
    data = data.resolved()
    pose_data = pose_data.resolved() if pose_data else None
    pose_faces = open_split(pose_data, SPLITS[0]).faces if pose_data else None
    baselines, models_rows = BASELINES, model_rows(models, half, seed, pose_faces)
    rows = baselines | models_rows
    report: dict = {
        "data": str(data.path),
        "protocol": protocol(data),
        "pose_data": str(pose_data.path) if pose_data else None,
        "pairs_per_split": pair_count,
        "seed": seed,
        "models": {},
    }
    for name, (_, metadata) in rows.items():
        training = metadata.get("training", {})
        report["models"][name] = {
            "supervised": bool(training.get("supervised", False)),
            "baseline": bool(metadata.get("baseline", False)),
            "trained_vertex_count": training.get("vertex_count"),
            "splits": {},
        }
    picture: list[tuple[np.ndarray, np.ndarray, str]] = []
    rng = np.random.default_rng(seed)
    for split in tqdm(SPLITS, desc="evaluate"):
        dataset = open_split(data, split, labels=True)
        triples = pairs(dataset, pair_count, rng)
        if len(triples) == 0:
            continue
        pose_of, shown_faces = dataset.vertices, dataset.faces
        if pose_data:
            others = open_split(pose_data, split, labels=True)
            pose_of = cross_topology_poses(dataset, others, triples, f"{pose_data.path} ({split})")
            shown_faces = others.faces
        results = {}
        for name, (transfer, _) in rows.items():
            given = pose_of if name in models_rows else None
            figures, results[name] = measure(transfer, dataset, triples, given)
            report["models"][name]["splits"][split] = figures
        if split == SPLITS[0]:
            # Pairs spread over the (sorted) triples, so that the pose sources differ.
            shown = np.unique(np.linspace(0, len(triples) - 1, picture_pairs).astype(int))
            for p in shown:
                i, j, k = triples[p]
                picture += [
                    (pose_of(i), shown_faces, "pose source"),
                    (dataset.vertices(j), dataset.faces, "shape source"),
                    *((results[n][p], dataset.faces, n) for n in rows if n != UNCHANGED),
                    (dataset.vertices(k), dataset.faces, "ground truth"),
                ]
    write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
    if picture:
        render_grid(picture, out / "report.png", columns=len(rows) + 2)
    return report


def table(report: dict) -> str:
    """The report as a plain-text table."""
    labels = {
        name: name + (" (supervised)" if model["supervised"] else "")
        for name, model in report["models"].items()
    }
    width = max(len("model"), *map(len, labels.values())) + 2
    lines = [
        f"{'model':<{width}}{'split':<18}{'dis. error':>12}{'PMD ×1e-4':>12}"
        f"{'edge err.':>12}{'geo. dist.':>12}"
    ]
    for name, model in report["models"].items():
        for split, f in model["splits"].items():
            lines.append(
                f"{labels[name]:<{width}}{split:<18}{f['disentanglement_error']:>12.4f}"
                f"{f['pmd_1e4']:>12.2f}{f['edge_length_error']:>12.4f}"
                f"{f['geodesic_distortion']:>12.4f}"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m iep_train.evaluate",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "model",
        type=Path,
        nargs="?",
        help="an exported model (.pt); without one, only the baselines and the geometric row",
    )
    add_data_arguments(
        parser, "the test data: a synthetic set, a FAUST, DFAUST or labelled OBJ folder"
    )
    parser.add_argument(
        "--reference",
        action="append",
        default=[],
        metavar="NAME=MODEL",
        help="another exported model to compare (repeatable), e.g. supervised=sup.pt",
    )
    parser.add_argument(
        "--pose-data",
        type=Path,
        help="the cross-topology protocol: the models' pose sources from this dataset (the same "
        "subjects and poses as --data on another topology, found by subject and pose)",
    )
    parser.add_argument("--pose-format", choices=("auto", *FORMATS), default="auto")
    parser.add_argument("--name", default="ours", help="the model's row name")
    parser.add_argument("--pairs", type=int, default=64, help="pairs per split")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--shuffled-half",
        action="store_true",
        help="also measure each model from a random half of the pose source's vertices",
    )
    parser.add_argument(
        "--strangers",
        action="store_true",
        help="instead of --data: the protocol on meshes no one here made (characters and scans "
        "of the shared data folder, iep_train.strangers), through iep's default path",
    )
    parser.add_argument(
        "--limit", type=int, help="with --strangers: at most this many pairs of each kind"
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for report.json/.png")
    args = parser.parse_args(argv)
    if args.strangers:
        try:
            report = strangers.evaluate(args.out, args.model, args.limit, args.seed)
        except (ValueError, OSError) as e:
            raise SystemExit(f"error: {e}") from e
        print(strangers.table(report))
        print(f"{args.out / 'report.json'}, {args.out / 'report.png'}")
        return
    if args.data is None:
        parser.error("--data is required (or --strangers)")
    try:
        spec = data_spec(args)
        models = {args.name: load_model(args.model)} if args.model else {}
        for item in args.reference:
            name, sep, path = item.partition("=")
            if not sep or not name or not path:
                parser.error(f"--reference {item!r}: expected NAME=MODEL")
            models[name] = load_model(Path(path))
        pose_spec = (
            DataSpec(args.pose_data, args.pose_format, spec.holdout_subjects, spec.holdout_poses)
            if args.pose_data
            else None
        )
        report = evaluate(
            models,
            spec,
            args.out,
            args.pairs,
            args.seed,
            half=args.shuffled_half,
            pose_data=pose_spec,
        )
    except (ValueError, OSError) as e:
        raise SystemExit(f"error: {e}") from e
    print(f"protocol: {report['protocol']}")
    if report["pose_data"]:
        print(f"cross-topology: the models' pose sources from {report['pose_data']}")
    print(table(report))
    print(f"{args.out / 'report.json'}, {args.out / 'report.png'}")


if __name__ == "__main__":
    main()
