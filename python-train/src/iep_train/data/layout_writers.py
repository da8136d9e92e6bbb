"""A synthetic set written as the public datasets ship, so that every loader and protocol runs
on data we can make here (``python -m iep_train.data export --layout L --from DIR --out DIR2``):

- ``faust``: ``tr_reg_000.ply`` … ``tr_reg_099.ply`` (binary PLY), subject ``i // 10`` in pose
  ``i % 10``: the set's first ten subjects in :data:`FAUST_POSES`;
- ``dfaust``: ``registrations_m.hdf5`` and ``registrations_f.hdf5`` (by anny gender), one
  dataset ``{subject}_{sequence}`` of shape ``[N, 3, frames]`` per subject and sequence of
  :data:`~iep_train.data.poses.SEQUENCES` (interpolations between named poses, posed afresh
  with anny), subject ids from 50000, and ``faces``;
- ``objs``: every mesh as ``s{subject}_{pose}.obj`` and the labels in ``labels.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import iep_geom
import numpy as np
from tqdm import tqdm

from iep_train.atomic import atomic_path, write_text
from iep_train.data.bodies import Subject, pose_bodies, topology
from iep_train.data.layouts import LABELS
from iep_train.data.poses import SEQUENCES, sequence

LAYOUTS = ("faust", "dfaust", "objs")
#: The ten named poses of the FAUST layout, in pose-index order.
FAUST_POSES = (
    "a_pose",
    "t_pose",
    "standing",
    "arms_up",
    "arms_forward",
    "hands_on_hips",
    "squat",
    "walk_left",
    "kick_front_left",
    "bend_forward",
)
#: DFAUST's first subject id.
DFAUST_FIRST_ID = 50000


def _read_set(source: Path) -> tuple[dict, dict]:
    """A synthetic set's ``dataset.json`` and ``ground_truth.json``."""
    files = [Path(source) / name for name in ("dataset.json", "ground_truth.json")]
    for path in files:
        if not path.exists():
            raise ValueError(f"{path}: missing (export reads a synthetic set with its labels)")
    dataset, truth = (json.loads(p.read_text()) for p in files)
    return dataset, truth


def write_faust(source: Path, out: Path) -> list[Path]:
    """The FAUST layout: up to ten subjects (the first) × :data:`FAUST_POSES`."""
    _, truth = _read_set(source)
    by_label = {(m["subject"], m["pose"]): m["file"] for m in truth["meshes"]}
    subjects = sorted({m["subject"] for m in truth["meshes"]})[:10]
    written = []
    for s, subject in enumerate(subjects):
        for p, pose in enumerate(FAUST_POSES):
            file = by_label.get((subject, pose))
            if file is None:
                raise ValueError(f"{source}: no mesh of subject {subject} in pose {pose!r}")
            v, f = iep_geom.load_mesh(Path(source) / file)
            written.append(out / f"tr_reg_{10 * s + p:03d}.ply")
            iep_geom.save_mesh(written[-1], v, f)
    return written


def write_objs(source: Path, out: Path) -> list[Path]:
    """Every mesh as ``s{subject:03d}_{pose}.obj`` with ``labels.json``."""
    _, truth = _read_set(source)
    written, labels = [], []
    for m in tqdm(truth["meshes"], desc="objs", unit="mesh"):
        v, f = iep_geom.load_mesh(Path(source) / m["file"])
        name = f"s{m['subject']:03d}_{m['pose']}.obj"
        iep_geom.save_mesh(out / name, v, f)
        written.append(out / name)
        labels.append({"file": name, "subject": m["subject"], "pose": m["pose"]})
    write_text(out / LABELS, json.dumps({"meshes": labels}, indent=1))
    return [*written, out / LABELS]


def write_dfaust(source: Path, out: Path, frames: int = 12) -> list[Path]:
    """The DFAUST layout: every subject in every sequence, ``frames`` frames each."""
    import h5py

    dataset, truth = _read_set(source)
    topo = topology(dataset["topology"])
    by_gender: dict[str, dict[str, np.ndarray]] = {"m": {}, "f": {}}
    for entry in tqdm(truth["subjects"], desc="dfaust", unit="subject"):
        subject = Subject(**{k: v for k, v in entry.items() if k != "id"})
        gender = "f" if subject.gender >= 0.5 else "m"  # anny: 0 male, 1 female
        for name in SEQUENCES:
            v = topo.map(pose_bodies(subject, sequence(name, frames))).astype(np.float32)
            key = f"{DFAUST_FIRST_ID + entry['id']}_{name}"
            by_gender[gender][key] = np.ascontiguousarray(v.transpose(1, 2, 0))
    written = []
    for gender, entries in by_gender.items():
        if not entries:
            continue
        path = out / f"registrations_{gender}.hdf5"
        with atomic_path(path) as tmp:
            with h5py.File(tmp, "w") as h5:
                h5["faces"] = topo.faces.astype(np.int64)
                for key, v in entries.items():
                    h5[key] = v
        written.append(path)
    return written


def write_layout(layout: str, source: Path, out: Path) -> list[Path]:
    """The synthetic set at ``source`` written into ``out`` in ``layout``; returns the files."""
    writers = {"faust": write_faust, "dfaust": write_dfaust, "objs": write_objs}
    if layout not in writers:
        raise ValueError(f"unknown layout {layout!r} (layouts: {', '.join(LAYOUTS)})")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return writers[layout](Path(source), out)
