"""Evaluation on a dataset's test splits, in any layout the loaders read.

    python -m iep_train.evaluate model.pt --data DATA --reference supervised=sup.pt --out DIR
    python -m iep_train.evaluate --data DATA --out DIR        # the geometric rows alone
    python -m iep_train.evaluate model.pt --data FAUST --holdout-subjects 8 9 --out DIR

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
"""

from __future__ import annotations

import argparse
import json
import warnings
from collections.abc import Callable
from pathlib import Path

import iep_geom
import numpy as np
import torch
from tqdm import tqdm

from iep_train.atomic import write_text
from iep_train.data import bounding_box_centre
from iep_train.data.layouts import DataSpec, add_data_arguments, data_spec, open_split, protocol
from iep_train.data.loaders import MeshDataset
from iep_train.data.preview import render_grid

#: The test splits every layout's protocol has.
SPLITS = ("unseen_subjects", "unseen_poses", "unseen_both")
#: The row names of the two trivial answers and of the geometric transfer.
UNCHANGED = "shape unchanged"
COPIED = "pose source copied"
GEOMETRIC = "geometric"

#: ``transfer(pose, shape, faces) -> result``: a row of the evaluation.
Transfer = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def pose_copied(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The pose source itself, moved so that its bounding-box centre is the shape source's."""
    return pose - bounding_box_centre(pose) + bounding_box_centre(shape)


#: The rows every report starts with: both trivial answers and the geometric transfer.
BASELINES: dict[str, tuple[Transfer, dict]] = {
    UNCHANGED: (lambda pose, shape, faces: shape, {"baseline": True}),
    COPIED: (pose_copied, {"baseline": True}),
    GEOMETRIC: (
        lambda pose, shape, faces: iep_geom.correspondence_transfer(pose, shape, faces),
        {"baseline": True},
    ),
}


def refine(result: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A model's result refined onto the shape source: the correspondence transfer with the
    result as the pose source and the shape source as the shape (the result has the shape
    source's faces), with iep_geom's refinement options (as ``iep`` and the viewer)."""
    return iep_geom.correspondence_transfer(
        np.ascontiguousarray(result, dtype=np.float32),
        shape,
        faces,
        iterations=iep_geom.REFINE_ITERATIONS,
        position_weight=iep_geom.REFINE_POSITION_WEIGHT,
    )


def refined(transfer: Transfer) -> Transfer:
    """``transfer`` with its result refined (:func:`refine`)."""

    def run(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        return refine(transfer(pose, shape, faces), shape, faces)

    return run


def without_correspondence(
    pose: tuple[np.ndarray, np.ndarray], shape: tuple[np.ndarray, np.ndarray], seed: int = 0
) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """For a pair that shares faces: the shape source with its vertices in a random order (so
    that no correspondence is left and the model must be used), and the geometric transfer's
    answer for the pair in that same order, the reference to measure a result against."""
    answer = iep_geom.correspondence_transfer(pose[0], *shape)
    order = np.random.default_rng(seed).permutation(len(shape[0]))
    shuffled = (np.ascontiguousarray(shape[0][order]), np.argsort(order)[shape[1]])
    return shuffled, answer[order]


def shuffled_half(transfer: Transfer, seed: int) -> Transfer:
    """``transfer`` given a random half of the pose source's vertices in a random order."""
    rng = np.random.default_rng(seed)

    def run(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        keep = rng.permutation(len(pose))[: len(pose) // 2]
        return transfer(np.ascontiguousarray(pose[keep]), shape, faces)

    return run


def model_rows(
    models: dict[str, tuple[Transfer, dict]], half: bool, seed: int
) -> dict[str, tuple[Transfer, dict]]:
    """Each model's rows: raw and refined, and the same from a shuffled half of the pose
    source where ``half``."""
    rows: dict[str, tuple[Transfer, dict]] = {}
    for name, (transfer, metadata) in models.items():
        inputs = {"": transfer}
        if half:
            inputs[", pose: shuffled half"] = shuffled_half(transfer, seed)
        for suffix, given in inputs.items():
            rows[name + suffix] = (given, metadata)
            rows[f"{name}{suffix}, refined"] = (refined(given), metadata)
    return rows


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


def load_model(path: Path) -> tuple[Transfer, dict]:
    """An exported model (the contract of :mod:`iep_train.export`) as a transfer function,
    and its metadata."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            model = torch.jit.load(str(path), map_location="cpu")
        metadata = json.loads(model.metadata())
    except (RuntimeError, ValueError, AttributeError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"{path}: not an exported iep model: {first}") from e

    def transfer(pose: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = model(torch.from_numpy(pose[None]), torch.from_numpy(shape[None]))
        return out[0].numpy()

    return transfer, metadata


def measure(
    transfer: Transfer, dataset: MeshDataset, triples: np.ndarray
) -> tuple[dict[str, float], list[np.ndarray]]:
    """Mean metrics of one model over the triples, and its results."""
    errors, pmds, edges, distortions, results = [], [], [], [], []
    faces = dataset.faces
    for i, j, k in triples:
        shape, truth = dataset.vertices(j), dataset.vertices(k)
        out = np.ascontiguousarray(transfer(dataset.vertices(i), shape, faces), dtype=np.float32)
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
) -> dict:
    """Measures the baselines (both trivial answers and the geometric transfer) and every model
    on every test split; writes ``report.json`` and ``report.png`` into ``out``. Returns the
    report. Each model is measured raw and refined (and from a shuffled half of the pose
    source where ``half``)."""
    out.mkdir(parents=True, exist_ok=True)
    rows = BASELINES | model_rows(models, half, seed)
    data = data.resolved()
    report: dict = {
        "data": str(data.path),
        "protocol": protocol(data),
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
        results = {}
        for name, (transfer, _) in rows.items():
            figures, results[name] = measure(transfer, dataset, triples)
            report["models"][name]["splits"][split] = figures
        if split == SPLITS[0]:
            # Pairs spread over the (sorted) triples, so that the pose sources differ.
            shown = np.unique(np.linspace(0, len(triples) - 1, picture_pairs).astype(int))
            for p in shown:
                i, j, k = triples[p]
                picture += [
                    (dataset.vertices(i), dataset.faces, "pose source"),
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
    parser.add_argument("--name", default="ours", help="the model's row name")
    parser.add_argument("--pairs", type=int, default=64, help="pairs per split")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--shuffled-half",
        action="store_true",
        help="also measure each model from a random half of the pose source's vertices",
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for report.json/.png")
    args = parser.parse_args(argv)
    if args.data is None:
        parser.error("--data is required")
    try:
        spec = data_spec(args)
        models = {args.name: load_model(args.model)} if args.model else {}
        for item in args.reference:
            name, sep, path = item.partition("=")
            if not sep or not name or not path:
                parser.error(f"--reference {item!r}: expected NAME=MODEL")
            models[name] = load_model(Path(path))
        report = evaluate(models, spec, args.out, args.pairs, args.seed, half=args.shuffled_half)
    except (ValueError, OSError) as e:
        raise SystemExit(f"error: {e}") from e
    print(f"protocol: {report['protocol']}")
    print(table(report))
    print(f"{args.out / 'report.json'}, {args.out / 'report.png'}")


if __name__ == "__main__":
    main()
