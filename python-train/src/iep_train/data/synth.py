"""The synthetic datasets: subjects × poses of anny bodies (or of their left hands,
:mod:`iep_train.data.hands`) on a fixed topology.

Layout of a generated set::

    ROOT/dataset.json       format, topology, seed, counts, and the splits (file lists only)
    ROOT/ground_truth.json  every mesh's subject and pose, with all their parameters
    ROOT/meshes/sSSS_POSE.obj
    ROOT/preview.png        a grid of a sample of the meshes

Training reads ``dataset.json`` alone: ground truth is kept in its own file so that the
unsupervised path never even loads it. Splits: ``train`` (seen subjects in seen poses) and
three test splits, ``unseen_subjects`` (held-out subjects in seen poses), ``unseen_poses``
(seen subjects in held-out poses) and ``unseen_both``. Poses are held out by family (a pose
and its mirror image go together), from the named library only, the same families in every set
(:attr:`Kind.held_out`): random poses always train.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import iep_geom
import numpy as np
from tqdm import tqdm

from iep_train.atomic import write_text
from iep_train.data.bodies import (
    TOPOLOGIES,
    Subject,
    SubjectRanges,
    Topology,
    pose_bodies,
    sample_subjects,
    topology,
)
from iep_train.data.hands import named_hand_poses, place_hands, random_hand_pose
from iep_train.data.loaders import check_mesh
from iep_train.data.poses import POSES, Pose, random_pose, sequence
from iep_train.data.preview import render_grid

FORMAT = 1


@dataclass(frozen=True)
class Kind:
    """What a set is made of: its named poses, its random pose sampler, where each mesh is
    placed once mapped onto the topology, and whether its meshes are closed surfaces."""

    named: Callable[[], list[Pose]]
    random: Callable[[np.random.Generator, str], Pose]
    place: Callable[[np.ndarray, Topology], np.ndarray]
    closed: bool
    #: The named pose families every set of this kind holds out, whatever its seed, so that a
    #: model trained on one set never saw another set's unseen poses (those the default set,
    #: seed 0, drew when each seed drew its own).
    held_out: frozenset[str]


KINDS = {
    "body": Kind(
        lambda: list(POSES),
        random_pose,
        lambda v, _: v,
        closed=True,
        held_out=frozenset({"bend_forward", "hands_on_hips", "kick_front", "run", "wave"}),
    ),
    "hand": Kind(
        named_hand_poses,
        random_hand_pose,
        place_hands,
        closed=False,
        held_out=frozenset({"claw", "point", "relaxed"}),
    ),
}


@dataclass(frozen=True)
class SynthConfig:
    """What :func:`generate` makes. The defaults are the default training set."""

    subjects: int = 20
    subject_ranges: SubjectRanges = field(default_factory=SubjectRanges)
    #: Random poses within joint limits beside the named library; always training poses (the
    #: held-out pose families are drawn from the named ones).
    random_poses: int = 100
    topology: str = "6890"
    seed: int = 0
    #: Reflect every mesh (x → −x, faces re-wound so that normals still point outwards): right
    #: hands, as MANO ships them, from anny's left.
    mirror: bool = False
    test_subject_fraction: float = 0.2
    #: The named pose families held out; None: the kind's (:attr:`Kind.held_out`), the same in
    #: every set.
    held_out_families: tuple[str, ...] | None = None
    preview_count: int = 12
    #: ``body`` or ``hand`` (:data:`KINDS`); a hand set needs the ``hand`` topology.
    kind: str = "body"


def pose_family(name: str) -> str:
    """A pose's family: its name without a ``_left``/``_right`` side."""
    for side in ("_left", "_right"):
        if name.endswith(side):
            return name[: -len(side)]
    return name


def _held_out(items: list[str], fraction: float, rng: np.random.Generator) -> set[str]:
    count = min(len(items) - 1, max(1, round(fraction * len(items)))) if len(items) > 1 else 0
    return {items[i] for i in rng.permutation(len(items))[:count]}


def generate(root: Path, config: SynthConfig = SynthConfig()) -> dict:
    """Generates the set into ``root`` (deterministic from ``config.seed``); returns the
    contents of ``dataset.json``."""
    root = Path(root)
    kind = KINDS[config.kind]
    if (TOPOLOGIES[config.topology].bones is None) != (config.kind == "body"):
        raise ValueError(f"a {config.kind} set cannot use the {config.topology!r} topology")
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(config.seed)
    subjects = sample_subjects(config.subjects, config.seed, config.subject_ranges)
    named = kind.named()
    poses: list[Pose] = named + [
        kind.random(rng, f"random_{i:04d}") for i in range(config.random_poses)
    ]
    topo = topology(config.topology)
    faces = topo.faces[:, ::-1].copy() if config.mirror else topo.faces
    reflect = np.array([-1.0 if config.mirror else 1.0, 1.0, 1.0])

    families = sorted({pose_family(p.name) for p in named})
    unseen_families = set(config.held_out_families or kind.held_out)
    # The permutation that once drew each seed's own families, still drawn so that the
    # subjects held out after it stay those of every earlier set of the seed.
    rng.permutation(len(families))
    unseen_subjects = {
        int(i)
        for i in _held_out(
            [str(i) for i in range(len(subjects))], config.test_subject_fraction, rng
        )
    }

    meshes, splits = [], {"train": [], "unseen_subjects": [], "unseen_poses": [], "unseen_both": []}
    for s, subject in enumerate(tqdm(subjects, desc="subjects", unit="subject")):
        placed = kind.place(topo.map(pose_bodies(subject, poses)), topo)
        vertices = (placed * reflect).astype(np.float32)
        for pose, v in zip(poses, vertices, strict=True):
            file = f"meshes/s{s:03d}_{pose.name}.obj"
            check_mesh(v, faces, file)
            if kind.closed and not iep_geom.validate(v, faces)["closed_manifold"]:
                raise ValueError(f"{file}: not a closed, connected manifold")
            iep_geom.save_mesh(root / file, v, faces)
            meshes.append({"file": file, "subject": s, "pose": pose.name})
            new_subject = s in unseen_subjects
            new_pose = pose_family(pose.name) in unseen_families
            split = {
                (False, False): "train",
                (True, False): "unseen_subjects",
                (False, True): "unseen_poses",
                (True, True): "unseen_both",
            }
            splits[split[(new_subject, new_pose)]].append(file)

    dataset = {
        "format": FORMAT,
        "kind": config.kind,
        "mirrored": config.mirror,
        "topology": config.topology,
        "subject_ranges": asdict(config.subject_ranges),
        "vertices": int(topo.weights.shape[0]),
        "seed": config.seed,
        "subjects": len(subjects),
        "poses": len(poses),
        "splits": splits,
    }
    ground_truth = {
        "format": FORMAT,
        "subjects": [{"id": i, **s.as_dict()} for i, s in enumerate(subjects)],
        "poses": [
            {"name": p.name, "angles": {b: list(a) for b, a in sorted(p.angles.items())}}
            for p in poses
        ],
        "meshes": meshes,
    }
    write_text(root / "dataset.json", json.dumps(dataset, indent=1))
    write_text(root / "ground_truth.json", json.dumps(ground_truth, indent=1))

    sample = meshes[:: max(1, len(meshes) // config.preview_count)][: config.preview_count]
    render_grid(
        [
            (iep_geom.load_mesh(root / m["file"])[0], faces, f"s{m['subject']} {m['pose']}")
            for m in sample
        ],
        root / "preview.png",
    )
    return dataset


#: The viewer's sample pairs per kind: (file, subject, pose).
SAMPLES = {
    "body": (
        ("a.obj", Subject(0.9, 0.65, 0.7, 0.4, 0.6, 0.5), "kick_side_left"),
        ("b.obj", Subject(0.1, 0.75, 0.3, 0.7, 0.4, 0.5), "standing"),
    ),
    "hand": (
        ("a.obj", Subject(0.9, 0.65, 0.7, 0.4, 0.6, 0.5), "count_3"),
        ("b.obj", Subject(0.1, 0.75, 0.3, 0.7, 0.4, 0.5), "flat"),
    ),
}


def write_samples(out: Path, kind: str = "body") -> list[Path]:
    """The viewer's meshes: ``a.obj``, a slim subject (anny gender 0.9, female), the pose
    source, and ``b.obj``, a heavier subject (gender 0.1, male), the shape source. Bodies (on
    the 6,890 topology): a kicking sideways, b standing; hands: a counting three, b flat."""
    topo = topology("6890" if kind == "body" else "hand")
    by_name = {p.name: p for p in KINDS[kind].named()}
    Path(out).mkdir(parents=True, exist_ok=True)
    paths = []
    for file, subject, pose in SAMPLES[kind]:
        mapped = topo.map(pose_bodies(subject, [by_name[pose]]))
        v = KINDS[kind].place(mapped, topo)[0].astype(np.float32)
        iep_geom.save_mesh(Path(out) / file, v, topo.faces)
        paths.append(Path(out) / file)
    return paths


def write_motion(out: Path, name: str = "kicks", frames: int = 24) -> list[Path]:
    """A sample motion on the 6,890-vertex topology: the viewer's pose source subject (``a.obj``'s)
    through ``frames`` frames of :data:`~iep_train.data.poses.SEQUENCES` ``[name]`` (key poses
    interpolated per bone, posed by anny), as ``{frame:03}.obj`` in ``out``; frame 0 is the
    sequence's first key pose."""
    topo = topology("6890")
    _, subject, _ = SAMPLES["body"][0]
    mapped = topo.map(pose_bodies(subject, sequence(name, frames)))
    placed = KINDS["body"].place(mapped, topo).astype(np.float32)
    Path(out).mkdir(parents=True, exist_ok=True)
    paths = [Path(out) / f"{k:03}.obj" for k in range(frames)]
    for path, v in zip(paths, placed, strict=True):
        iep_geom.save_mesh(path, v, topo.faces)
    return paths
