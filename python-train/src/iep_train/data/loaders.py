"""Datasets with one interface: each item is a dict with ``vertices`` (float32 ``[N, 3]``),
``faces`` (int64 ``[M, 3]``), ``subject`` and ``pose`` (``-1`` / ``""`` where unknown or not
loaded) and ``name``. Every dataset holds meshes of one topology.

- :class:`SyntheticBodies`: a set made by :mod:`iep_train.data.synth`.
- :class:`PackedMeshes`: one split of a set in a single ``.npz`` (:func:`pack`), for machines
  that get the data as one file (``scripts/train-gpu.sh``).
- :class:`Faust`: ``tr_reg_XXX.ply`` (subject = i // 10, pose = i % 10).
- :class:`Dfaust`: ``registrations_m.hdf5`` / ``registrations_f.hdf5``, one dataset per
  ``<subject>_<sequence>`` of shape vertices × 3 × frames.
- :class:`ObjFolder`: a folder of OBJ meshes of one topology (MANO hands, ANIMAL), with a
  mirror option for left hands.

Each mesh (for DFAUST, its topology) is checked with ``iep_geom.validate``; wrong layouts,
mixed topologies and invalid meshes raise ``ValueError`` naming the file.
"""

from __future__ import annotations

import json
import re
from abc import ABC, abstractmethod
from pathlib import Path

import iep_geom
import numpy as np
import torch
from torch.utils.data import Dataset

from iep_train.atomic import atomic_path


def check_mesh(v: np.ndarray, f: np.ndarray, origin: str) -> None:
    """Raises ``ValueError`` naming ``origin`` if the mesh has degenerate faces or
    non-manifold edges (``iep_geom.validate``)."""
    report = iep_geom.validate(v, f)
    problems = []
    if len(report["degenerate_faces"]):
        problems.append(
            f"{len(report['degenerate_faces'])} degenerate faces "
            f"(first: face {report['degenerate_faces'][0]})"
        )
    if len(report["non_manifold_edges"]):
        problems.append(
            f"{len(report['non_manifold_edges'])} non-manifold edges "
            f"(first: {report['non_manifold_edges'][0].tolist()})"
        )
    if problems:
        raise ValueError(f"{origin}: invalid mesh: {'; '.join(problems)}")


class MeshDataset(Dataset, ABC):
    """Meshes of one topology, all in memory or read on demand by :meth:`vertices`."""

    def __init__(
        self, faces: np.ndarray, names: list[str], subjects: list[int], poses: list[str]
    ) -> None:
        self.faces = np.asarray(faces, dtype=np.int64)
        self.names, self.subjects, self.poses = names, subjects, poses

    def __len__(self) -> int:
        return len(self.names)

    @abstractmethod
    def vertices(self, index: int) -> np.ndarray:
        """The vertices of item ``index``."""

    def __getitem__(self, index: int) -> dict:
        return {
            "vertices": torch.from_numpy(np.ascontiguousarray(self.vertices(index), np.float32)),
            "faces": torch.from_numpy(self.faces),
            "subject": self.subjects[index],
            "pose": self.poses[index],
            "name": self.names[index],
        }


class _InMemory(MeshDataset):
    def __init__(
        self,
        meshes: list[np.ndarray],
        faces: np.ndarray,
        names: list[str],
        subjects: list[int],
        poses: list[str],
    ) -> None:
        super().__init__(faces, names, subjects, poses)
        self._meshes = meshes

    def vertices(self, index: int) -> np.ndarray:
        return self._meshes[index]


def _load_same_topology(paths: list[Path]) -> tuple[list[np.ndarray], np.ndarray]:
    """Loads meshes that must share one topology; checks each. Several topologies are refused
    up front, each named with a file: training, the teacher and the metrics all need one set of
    faces (give each topology its own folder)."""
    meshes: list[np.ndarray] = []
    groups: dict[tuple[int, bytes], tuple[np.ndarray, list[Path]]] = {}
    for path in paths:
        v, f = iep_geom.load_mesh(path)
        key = (len(v), f.tobytes())
        if key not in groups:
            check_mesh(v, f, str(path))
            groups[key] = (f, [])
        groups[key][1].append(path)
        meshes.append(v)
    found = list(groups.values())
    if len(found) > 1:
        listed = "; ".join(
            f"{n} vertices, {len(f)} faces: {len(members)} meshes (e.g. {members[0].name})"
            for (n, _), (f, members) in groups.items()
        )
        raise ValueError(
            f"{found[1][1][0]}: mixed topologies: its faces differ from {found[0][1][0]}'s; "
            "one topology per folder is needed (the teacher, the losses and the metrics share "
            f"faces); found {len(found)}: {listed}"
        )
    return meshes, found[0][0]


class Selection(MeshDataset):
    """The items ``indices`` of another dataset, with its labels only where ``labels``."""

    def __init__(self, parent: MeshDataset, indices: list[int], labels: bool = False) -> None:
        super().__init__(
            parent.faces,
            [parent.names[i] for i in indices],
            [parent.subjects[i] if labels else -1 for i in indices],
            [parent.poses[i] if labels else "" for i in indices],
        )
        self.parent, self.indices = parent, list(indices)

    def vertices(self, index: int) -> np.ndarray:
        return self.parent.vertices(self.indices[index])


class SyntheticBodies(_InMemory):
    """A split of a synthetic set. Ground truth (subject, pose) is read only with
    ``labels=True``: training leaves it ``False``."""

    def __init__(self, root: Path, split: str = "train", labels: bool = False) -> None:
        root = Path(root)
        dataset_file = root / "dataset.json"
        if not dataset_file.exists():
            raise ValueError(
                f"{root}: not a synthetic set (no dataset.json); make one with "
                "`python -m iep_train.data synth --out DIR`"
            )
        dataset = json.loads(dataset_file.read_text())
        if split not in dataset["splits"]:
            raise ValueError(
                f"{dataset_file}: no split {split!r} (splits: {', '.join(dataset['splits'])})"
            )
        files = dataset["splits"][split]
        subjects, poses = [-1] * len(files), [""] * len(files)
        if labels:
            truth = {
                m["file"]: m for m in json.loads((root / "ground_truth.json").read_text())["meshes"]
            }
            subjects = [truth[f]["subject"] for f in files]
            poses = [truth[f]["pose"] for f in files]
        meshes, faces = _load_same_topology([root / f for f in files])
        super().__init__(meshes, faces, files, subjects, poses)


#: Bumped when the arrays of a packed set change.
PACKED_FORMAT = 1


def pack(dataset: MeshDataset, out: Path) -> Path:
    """Writes ``dataset``'s meshes to one ``.npz`` (``vertices`` float32 ``[S, N, 3]``,
    ``faces``, ``names``, ``format``), atomically; no labels travel."""
    vertices = np.stack([dataset.vertices(i) for i in range(len(dataset))]).astype(np.float32)
    with atomic_path(Path(out)) as tmp:
        np.savez(
            tmp,
            format=PACKED_FORMAT,
            vertices=vertices,
            faces=dataset.faces,
            names=np.array(dataset.names),
        )
    return Path(out)


class PackedMeshes(_InMemory):
    """A set written by :func:`pack`: meshes of one topology, no labels."""

    def __init__(self, path: Path) -> None:
        path = Path(path)
        try:
            data = np.load(path)
            found = set(data.files)
        except (OSError, ValueError) as e:
            raise ValueError(f"{path}: not a packed mesh set ({e})") from e
        missing = {"format", "vertices", "faces", "names"} - found
        if missing:
            raise ValueError(f"{path}: not a packed mesh set (no {', '.join(sorted(missing))})")
        if int(data["format"]) != PACKED_FORMAT:
            raise ValueError(
                f"{path}: packed format {int(data['format'])}, expected {PACKED_FORMAT}"
            )
        vertices, faces = data["vertices"], data["faces"].astype(np.int64)
        if vertices.ndim != 3 or vertices.shape[2] != 3 or len(vertices) != len(data["names"]):
            raise ValueError(f"{path}: vertices of shape {vertices.shape}, expected [S, N, 3]")
        check_mesh(vertices[0], faces, f"{path}: {data['names'][0]}")
        names = [str(n) for n in data["names"]]
        super().__init__(list(vertices), faces, names, [-1] * len(names), [""] * len(names))


class Faust(_InMemory):
    """FAUST's registrations ``tr_reg_000.ply`` … ``tr_reg_099.ply`` (any subset):
    subject = i // 10, pose = i % 10."""

    PATTERN = re.compile(r"tr_reg_(\d{3})\.ply$")

    def __init__(self, root: Path) -> None:
        root = Path(root)
        found = sorted(
            (int(m.group(1)), p) for p in root.glob("*.ply") if (m := self.PATTERN.search(p.name))
        )
        if not found:
            raise ValueError(f"{root}: no FAUST registrations (expected tr_reg_XXX.ply)")
        meshes, faces = _load_same_topology([p for _, p in found])
        super().__init__(
            meshes,
            faces,
            [p.name for _, p in found],
            [i // 10 for i, _ in found],
            [str(i % 10) for i, _ in found],
        )


class Dfaust(MeshDataset):
    """DFAUST's ``registrations_{m,f}.hdf5``. ``frames="all"`` takes every frame;
    ``frames="limp"`` follows LIMP's protocol of four representative frames per subject and
    sequence (here: the frames at 1/8, 3/8, 5/8 and 7/8 of the sequence). Frames are read from
    the files on demand."""

    FILES = ("registrations_m.hdf5", "registrations_f.hdf5")

    def __init__(self, root: Path, frames: str = "all") -> None:
        import h5py

        if frames not in ("all", "limp"):
            raise ValueError(f"frames must be 'all' or 'limp', got {frames!r}")
        root = Path(root)
        paths = [root / f for f in self.FILES if (root / f).exists()]
        if not paths:
            raise ValueError(
                f"{root}: no DFAUST registrations (expected {' or '.join(self.FILES)})"
            )
        self._index: list[tuple[Path, str, int]] = []
        names, subjects, poses, faces = [], [], [], None
        for path in paths:
            with h5py.File(path, "r") as h5:
                if "faces" not in h5:
                    raise ValueError(f"{path}: no 'faces' dataset")
                f = np.asarray(h5["faces"], dtype=np.int64)
                if faces is not None and not np.array_equal(f, faces):
                    raise ValueError(
                        f"{path}: mixed topologies: its faces differ from {paths[0]}'s"
                    )
                faces = f
                keys = sorted(k for k in h5 if k != "faces")
                for key in keys:
                    subject, _, sequence = key.partition("_")
                    shape = h5[key].shape
                    if not sequence or not subject.isdigit() or len(shape) != 3 or shape[1] != 3:
                        raise ValueError(
                            f"{path}: dataset {key!r} is not <subject>_<sequence> "
                            f"of vertices × 3 × frames (shape {shape})"
                        )
                    count = shape[2]
                    chosen = (
                        range(count)
                        if frames == "all"
                        else sorted(
                            {min(count - 1, int(count * q)) for q in (1 / 8, 3 / 8, 5 / 8, 7 / 8)}
                        )
                    )
                    for frame in chosen:
                        self._index.append((path, key, frame))
                        names.append(f"{key}/{frame}")
                        subjects.append(int(subject))
                        poses.append(f"{sequence}/{frame}")
                first = np.asarray(h5[keys[0]][:, :, 0])
                check_mesh(first.astype(np.float32), faces, f"{path}")
        super().__init__(faces, names, subjects, poses)

    def vertices(self, index: int) -> np.ndarray:
        import h5py

        path, key, frame = self._index[index]
        with h5py.File(path, "r") as h5:
            return np.asarray(h5[key][:, :, frame])


class ObjFolder(_InMemory):
    """Every ``*.obj`` in a folder (MANO hands, ANIMAL), one topology. With ``mirror=True``
    each mesh is reflected (x → −x, faces reversed so that normals still point outwards): left
    hands become right hands."""

    def __init__(self, root: Path, mirror: bool = False) -> None:
        root = Path(root)
        paths = sorted(root.glob("*.obj"))
        if not paths:
            raise ValueError(f"{root}: no OBJ meshes")
        meshes, faces = _load_same_topology(paths)
        if mirror:
            meshes = [v * np.float32([-1.0, 1.0, 1.0]) for v in meshes]
            faces = faces[:, ::-1].copy()
        super().__init__(
            meshes, faces, [p.name for p in paths], [-1] * len(paths), [p.stem for p in paths]
        )
