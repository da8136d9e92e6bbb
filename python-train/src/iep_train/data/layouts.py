"""Dataset layouts and their evaluation protocols: which layout a path holds, and how it splits
into a training set and the three test splits every layout shares (``unseen_subjects``,
``unseen_poses``, ``unseen_both``).

Formats (``--format``, detected from the path where unambiguous):

- ``synthetic``: a set made by ``python -m iep_train.data synth`` (``dataset.json``); its splits
  are the ones ``dataset.json`` lists.
- ``faust``: ``tr_reg_XXX.ply`` (subject ``i // 10``, pose ``i % 10``; the ground truth of
  subject ``s`` in pose ``p`` is ``tr_reg_{10 s + p}``).
- ``dfaust``: ``registrations_{m,f}.hdf5``; subjects × sequences, LIMP's four frames of each
  sequence; the pose of a frame is ``(sequence, frame)``, so the ground truth exists only where
  the shape source's subject has that frame of that sequence.
- ``objs``: a folder of OBJ meshes of one topology (MANO hands, ANIMAL); labels, where a
  ``labels.json`` gives them (``{"meshes": [{"file", "subject", "pose"}]}``), split it like the
  others; without one the whole folder trains and nothing can be evaluated.
- ``packed``: a training split in one ``.npz`` (``python -m iep_train.data pack``).

FAUST, DFAUST and labelled OBJ folders split by held-out subjects and held-out pose families
(FAUST: the pose; DFAUST: the sequence; OBJ: the pose without a ``_left``/``_right`` side),
chosen on the command line or, by default, the last fifth of each in sorted order (FAUST:
subjects 8 and 9, poses 8 and 9). Labels choose the split only: no loss reads them.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

from iep_train.data.loaders import (
    Dfaust,
    Faust,
    MeshDataset,
    ObjFolder,
    PackedMeshes,
    Selection,
    SyntheticBodies,
)
from iep_train.data.synth import pose_family

FORMATS = ("synthetic", "faust", "dfaust", "objs", "packed")
SPLITS = ("train", "unseen_subjects", "unseen_poses", "unseen_both")
#: The file an OBJ folder's labels live in.
LABELS = "labels.json"
#: The share of subjects and of pose families held out by default.
HOLDOUT_FRACTION = 0.2


def detect_format(path: Path) -> str:
    """The layout at ``path``; ``ValueError`` naming what was found where none or several
    match."""
    path = Path(path)
    if path.suffix == ".npz":
        return "packed"
    if not path.is_dir():
        raise ValueError(f"{path}: no such folder (expected a dataset folder or a packed .npz)")
    if (path / "dataset.json").exists():
        return "synthetic"  # its metadata decides, whatever else the folder holds
    found = {
        "faust": sorted(p.name for p in path.glob("tr_reg_*.ply")),
        "dfaust": sorted(p.name for p in path.glob("registrations_*.hdf5")),
        "objs": sorted(p.name for p in path.glob("*.obj")),
    }
    matches = [name for name, files in found.items() if files]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise ValueError(
            f"{path}: no dataset found (expected dataset.json, tr_reg_XXX.ply, "
            "registrations_{m,f}.hdf5 or *.obj)"
        )
    listed = "; ".join(f"{m}: {found[m][0]} and {len(found[m]) - 1} more" for m in matches)
    raise ValueError(f"{path}: ambiguous layout ({listed}); choose one with --format")


@dataclass(frozen=True)
class DataSpec:
    """What a run trains on or an evaluation measures: a path, its layout and, for layouts
    that split by labels, the held-out subjects and pose families (``None``: the default)."""

    path: Path
    format: str = "auto"
    holdout_subjects: tuple[str, ...] | None = None
    holdout_poses: tuple[str, ...] | None = None

    def resolved(self) -> DataSpec:
        """The spec with its format detected (``auto``) or checked."""
        if self.format == "auto":
            return replace(self, format=detect_format(self.path))
        if self.format not in FORMATS:
            raise ValueError(f"unknown format {self.format!r} (formats: {', '.join(FORMATS)})")
        if self.format == "synthetic" and (self.holdout_subjects or self.holdout_poses):
            raise ValueError(
                f"{self.path}: a synthetic set's splits are fixed by its dataset.json; "
                "--holdout-subjects and --holdout-poses apply to faust, dfaust and objs"
            )
        return self

    def to_json(self) -> dict:
        return {
            "data": str(self.path),
            "data_format": self.format,
            "holdout_subjects": list(self.holdout_subjects) if self.holdout_subjects else None,
            "holdout_poses": list(self.holdout_poses) if self.holdout_poses else None,
        }

    @classmethod
    def from_json(cls, data: dict) -> DataSpec:
        """From :meth:`to_json`'s keys (a run's ``config.json``; older ones name the path
        alone)."""
        return cls(
            Path(data["data"]),
            data.get("data_format", "auto"),
            tuple(data["holdout_subjects"]) if data.get("holdout_subjects") else None,
            tuple(data["holdout_poses"]) if data.get("holdout_poses") else None,
        )


def _labelled(spec: DataSpec) -> MeshDataset | None:
    """The whole labelled dataset of a faust, dfaust or objs spec (``None``: an OBJ folder
    without labels)."""
    if spec.format == "faust":
        return Faust(spec.path)
    if spec.format == "dfaust":
        return Dfaust(spec.path, frames="limp")
    labels_file = spec.path / LABELS
    if not labels_file.exists():
        return None  # checked before loading: the caller loads an unlabelled folder itself
    folder = ObjFolder(spec.path)
    try:
        entries = {m["file"]: m for m in json.loads(labels_file.read_text())["meshes"]}
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(
            f"{labels_file}: expected {{'meshes': [{{'file', 'subject', 'pose'}}]}} ({e})"
        ) from e
    missing = [name for name in folder.names if name not in entries]
    if missing:
        raise ValueError(f"{labels_file}: no labels for {missing[0]} ({len(missing)} meshes)")
    folder.subjects = [entries[n]["subject"] for n in folder.names]
    folder.poses = [str(entries[n]["pose"]) for n in folder.names]
    return folder


def family(format: str, pose: str) -> str:
    """The held-out unit a pose belongs to in ``format``'s protocol."""
    if format == "dfaust":
        return pose.partition("/")[0]
    if format == "faust":
        return pose
    return pose_family(pose)


def _sorted(values: set[str]) -> list[str]:
    """Numerically where every value is a number, else alphabetically."""
    if all(v.lstrip("-").isdigit() for v in values):
        return sorted(values, key=int)
    return sorted(values)


def holdout(spec: DataSpec, dataset: MeshDataset) -> tuple[list[str], list[str]]:
    """The held-out subjects and pose families of a labelled dataset: the spec's, checked to
    exist, or the last :data:`HOLDOUT_FRACTION` of each."""
    chosen = []
    for given, values, what in (
        (spec.holdout_subjects, {str(s) for s in dataset.subjects}, "subject"),
        (spec.holdout_poses, {family(spec.format, p) for p in dataset.poses}, "pose"),
    ):
        ordered = _sorted(values)
        if given is None:
            chosen.append(ordered[len(ordered) - math.ceil(HOLDOUT_FRACTION * len(ordered)) :])
            continue
        unknown = [g for g in given if g not in values]
        if unknown:
            raise ValueError(
                f"{spec.path}: no {what} {unknown[0]!r} to hold out ({what}s: {', '.join(ordered)})"
            )
        chosen.append(list(given))
    return chosen[0], chosen[1]


def split_indices(spec: DataSpec, dataset: MeshDataset) -> dict[str, list[int]]:
    """Each split's mesh indices in a labelled dataset."""
    subjects, families = (set(h) for h in holdout(spec, dataset))
    splits: dict[str, list[int]] = {name: [] for name in SPLITS}
    for i, (s, p) in enumerate(zip(dataset.subjects, dataset.poses, strict=True)):
        new_subject, new_pose = str(s) in subjects, family(spec.format, p) in families
        splits[SPLITS[new_subject + 2 * new_pose]].append(i)
    return splits


def open_split(spec: DataSpec, split: str, labels: bool = False) -> MeshDataset:
    """One split of ``spec``'s data (``labels``: with subjects and poses, for the evaluation
    and the supervised reference)."""
    spec = spec.resolved()
    if split not in SPLITS:
        raise ValueError(f"no split {split!r} (splits: {', '.join(SPLITS)})")
    if spec.format == "synthetic":
        return SyntheticBodies(spec.path, split, labels=labels)
    if spec.format == "packed":
        if split != "train" or labels:
            raise ValueError(f"{spec.path}: a packed set is a training split without labels")
        return PackedMeshes(spec.path)
    dataset = _labelled(spec)
    if dataset is None:
        if split != "train" or labels:
            raise ValueError(
                f"{spec.path}: an OBJ folder without {LABELS} has no subjects or poses, so "
                f"nothing to evaluate on; write {LABELS} ({{'meshes': [{{'file', 'subject', "
                "'pose'}]}) to split it"
            )
        return ObjFolder(spec.path)
    indices = split_indices(spec, dataset)[split]
    if split == "train" and not indices:
        raise ValueError(f"{spec.path}: every mesh is held out; nothing left to train on")
    return Selection(dataset, indices, labels)


def protocol(spec: DataSpec) -> str:
    """A one-line description of ``spec``'s evaluation protocol, for reports."""
    spec = spec.resolved()
    if spec.format == "synthetic":
        return f"synthetic set {spec.path}: the splits of its dataset.json"
    dataset = _labelled(spec) if spec.format != "packed" else None
    if dataset is None:
        return f"{spec.format} {spec.path}: training only (no labels)"
    subjects, families = holdout(spec, dataset)
    rule = {
        "faust": "subject i // 10, pose i % 10 of tr_reg_XXX; ground truth tr_reg_{10 s + p}",
        "dfaust": "subjects × sequences, LIMP's four frames; ground truth where the shape "
        "source's subject has the same frame of the same sequence",
        "objs": f"subjects and poses from {LABELS}",
    }[spec.format]
    return (
        f"{spec.format} {spec.path}: {rule}; held out: subjects {' '.join(subjects)}, "
        f"pose families {' '.join(families)}"
    )


def training_set(spec: DataSpec, labels: bool = False) -> MeshDataset:
    """The training meshes of ``spec`` (``labels`` for the supervised reference)."""
    return open_split(spec, "train", labels)


def add_data_arguments(parser: argparse.ArgumentParser, help: str) -> None:
    """``--data`` (``help`` says what it is), ``--format``, ``--holdout-subjects`` and
    ``--holdout-poses``: the options every command that reads a dataset shares."""
    parser.add_argument("--data", type=Path, help=help)
    parser.add_argument(
        "--format",
        choices=("auto", *FORMATS),
        default="auto",
        help="the layout of --data (default: detected from the folder)",
    )
    for what, example in (("subjects", "8 9"), ("poses", "8 9")):
        parser.add_argument(
            f"--holdout-{what}",
            nargs="+",
            metavar=what[:-1].upper(),
            help=f"faust, dfaust, objs: the held-out {what} (pose families; e.g. {example}; "
            "default: the last fifth in sorted order)",
        )


def data_spec(args: argparse.Namespace) -> DataSpec:
    """The :class:`DataSpec` of :func:`add_data_arguments`'s options, resolved."""
    return DataSpec(
        args.data,
        args.format,
        tuple(args.holdout_subjects) if args.holdout_subjects else None,
        tuple(args.holdout_poses) if args.holdout_poses else None,
    ).resolved()
