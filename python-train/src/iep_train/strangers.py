"""The protocol on meshes no one here made (the shared data folder: docs/DATA.md says what
each is), run by ``python -m iep_train.evaluate --strangers``.

Every case has a true answer and no vertex correspondence left for the model to lean on:

- **characters** (stylized and game figures, glTF, posed by their own skeletons): the shape
  source is a character at rest, the pose source the same character at the middle of one of
  its animations; the answer is that posed mesh in the rest mesh's vertex order;
- **scans** of other body models: FAUST registrations (pose source subject s¹ in pose p,
  shape source s² ≠ s¹ in pose q ≠ p, answer s² in pose p: one vertex order for all), SCAPE
  (one subject: its near-rest scan as the shape source, each other pose as the pose source)
  and TOSCA's dense humans (two poses of one mesh each).

The pose source reaches iep with its vertices in a random order (so the faces differ and the
default path runs the model), in its file's frame, size and units. Rows: "shape unchanged",
the geometric transfer with the true correspondence (what the same bodies give where faces
are shared), iep's default path (``iep_train.transfer``: fitted, refined, registered), and
the default path with the pose source turned 30° about its up axis (a rigid motion of the
pose source must not change the result). Errors are mean vertex distances to the answer
after the rigid motion that best aligns them (:func:`aligned_error`), in the shape source's
units, each also as a ratio to "shape unchanged": iep puts the pose on the shape source in the
shape source's own frame, while an answer keeps the global turn of the pose source's scan or
animation (a FAUST subject turned aside, a character that falls), which is not part of the
pose. Edge errors are relative edge-length errors to the answer; "broken contacts" counts the pairs
of parts of a mesh of several that touch at rest and that a result leaves apart
(:func:`broken_contacts`).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import iep_geom
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from iep_train.atomic import write_text
from iep_train.data.preview import render_grid
from iep_train.data.shared import shared_file
from iep_train.pipeline import transfer

#: The characters: file → (short name, how many of its animations to pose it by).
CHARACTERS = {
    "characters/kenney_platformer_character.glb": ("kenney", 2),
    "characters/quaternius_platformer_Character.glb": ("platformer", 3),
    "characters/quaternius_cyberpunk_Character.glb": ("cyberpunk", 3),
    "characters/quaternius_mech_Stan.glb": ("mech", 3),
}
#: FAUST registrations as (subject, pose) → file; pairs are drawn among them.
FAUST = {
    (2, 0): "020", (2, 6): "026", (3, 2): "032", (3, 8): "038", (6, 0): "060",
    (6, 8): "068", (8, 0): "080", (8, 6): "086", (9, 2): "092", (9, 8): "098",
}  # fmt: skip
#: SCAPE's near-rest scan (the shape source) and its other poses.
SCAPE = ("mesh001", ("mesh008", "mesh040", "mesh045", "mesh070"))
#: TOSCA's humans: (shape source, pose source) of one mesh.
TOSCA = (("michael0", "michael5"), ("victoria1", "victoria7"))
#: The turn of the pose source about its up axis in the "turned" row.
TURN_DEGREES = 30.0
ROWS = (
    "shape unchanged",
    "geometric, true correspondence",
    "iep",
    f"iep, turned {TURN_DEGREES:g}°",
)


@dataclass(frozen=True)
class Case:
    """One pair with its answer: the pose source (in the answer's vertex order and faces),
    the shape source and the answer (sharing ``faces``), and the files' up axis."""

    group: str
    name: str
    pose: np.ndarray
    shape: np.ndarray
    faces: np.ndarray
    answer: np.ndarray
    up: str


def characters(limit: int | None = None) -> Iterator[Case]:
    """Each character at rest, posed at the middle of some of its animations: those that move
    it away from rest (by 3 % of its size on average at least), one from the middle of each
    equal share of the file's list of those."""
    for relative, (short, count) in CHARACTERS.items():
        scene = iep_geom.GltfScene(shared_file(relative))
        rest, faces = scene.rest()
        size = float(np.linalg.norm(rest.max(axis=0) - rest.min(axis=0)))
        moving = []
        for clip in scene.clips:
            frames, _ = scene.motion(clip, fps=10.0)
            posed = frames[len(frames) // 2]
            if iep_geom.disentanglement_error(posed, rest) > 0.03 * size:
                moving.append((clip, posed))
        if not moving:
            raise ValueError(f"{relative}: no animation moves the character from rest")
        chosen = sorted({(2 * k + 1) * len(moving) // (2 * count) for k in range(count)})
        for clip, posed in [moving[k] for k in chosen][:limit]:
            name = f"{short} {clip.split('|')[-1]}"  # Quaternius: "CharacterArmature|Run"
            yield Case("characters", name, posed, rest, faces, posed, "+y")


def scans(limit: int | None = None) -> Iterator[Case]:
    """FAUST pairs across subjects, SCAPE's poses on its near-rest scan, TOSCA's humans."""

    def faust(key: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        return iep_geom.load_mesh(shared_file(f"scans/faust/tr_reg_{FAUST[key]}.obj"))

    triples = [
        (a, b, (b[0], a[1]))
        for a in FAUST
        for b in FAUST
        if a[0] != b[0] and a[1] != b[1] and (b[0], a[1]) in FAUST
    ]
    for a, b, truth in triples[::3][:limit]:
        (pose, faces), (shape, _), (answer, _) = faust(a), faust(b), faust(truth)
        name = f"FAUST {FAUST[a]}→{FAUST[b]}"
        yield Case("scans", name, pose, shape, faces, answer, "+y")
    shape, faces = iep_geom.load_mesh(shared_file(f"scans/scape/{SCAPE[0]}.obj"))
    for other in SCAPE[1][:limit]:
        pose, _ = iep_geom.load_mesh(shared_file(f"scans/scape/{other}.obj"))
        yield Case("scans", f"SCAPE {other[-3:]}→{SCAPE[0][-3:]}", pose, shape, faces, pose, "+x")
    for rest, posed in TOSCA[:limit]:
        shape, faces = iep_geom.load_mesh(shared_file(f"scans/tosca/{rest}.obj"))
        pose, _ = iep_geom.load_mesh(shared_file(f"scans/tosca/{posed}.obj"))
        yield Case("scans", f"TOSCA {posed}→{rest}", pose, shape, faces, pose, "+z")


def shuffled(v: np.ndarray, f: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with its vertices in a random order (the same surface, no correspondence)."""
    order = np.random.default_rng(seed).permutation(len(v))
    return np.ascontiguousarray(v[order]), np.argsort(order)[f]


def turned(v: np.ndarray, up: str) -> np.ndarray:
    """``v`` turned by :data:`TURN_DEGREES` about the axis ``up`` names, through its centre."""
    axis = np.eye(3)["xyz".index(up[1])] * (1 if up[0] == "+" else -1)
    turn = Rotation.from_rotvec(np.radians(TURN_DEGREES) * axis).as_matrix()
    centre = v.mean(axis=0)
    return ((v - centre) @ turn.T + centre).astype(np.float32)


def aligned_error(result: np.ndarray, answer: np.ndarray) -> float:
    """The mean vertex distance from ``result`` to ``answer`` (one vertex order) after the
    rotation and translation that align them best (Kabsch: least squares over the vertices)."""
    a = result.astype(np.float64) - result.mean(axis=0)
    b = answer.astype(np.float64) - answer.mean(axis=0)
    turn, _ = Rotation.align_vectors(b, a)
    return float(np.linalg.norm(turn.apply(a) - b, axis=1).mean())


#: Parts are in contact at rest within this share of the body's size (the diagonal of its
#: bounding box), and a contact is broken where their gap grows by :data:`BROKEN` of it.
CONTACT, BROKEN = 0.02, 0.05


def broken_contacts(result: np.ndarray, shape: np.ndarray, faces: np.ndarray) -> int:
    """How many pairs of the shape source's parts (connected components) that touch at rest
    (within :data:`CONTACT` of the body's size) lie apart in ``result`` (their gap grown by
    :data:`BROKEN` of it): a robot's plate or a piece of clothing left behind."""
    n = len(shape)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    graph = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    if count < 2:
        return 0
    size = float(np.linalg.norm(shape.max(axis=0) - shape.min(axis=0)))
    tree = cKDTree(shape)
    broken = 0
    for a in range(count):
        inside = np.flatnonzero(labels == a)
        near = tree.query_ball_point(shape[inside], CONTACT * size)
        for b in {labels[j] for js in near for j in js} - set(range(a + 1)):
            other = labels == b
            at_rest = cKDTree(shape[other]).query(shape[inside])[0].min()
            now = cKDTree(result[other]).query(result[inside])[0].min()
            broken += int(now > at_rest + BROKEN * size)
    return broken


def answers(case: Case, model: Path | None, seed: int) -> dict[str, np.ndarray]:
    """Every row's result for one case."""
    shape = (case.shape, case.faces)
    pose = shuffled(case.pose, case.faces, seed)
    default = {"model": model}
    return {
        ROWS[0]: case.shape,
        ROWS[1]: iep_geom.correspondence_transfer(case.pose, case.shape, case.faces),
        ROWS[2]: transfer(pose, shape, **default)[0],
        ROWS[3]: transfer((turned(pose[0], case.up), pose[1]), shape, **default)[0],
    }


def evaluate(out: Path, model: Path | None = None, limit: int | None = None, seed: int = 0) -> dict:
    """Runs the protocol (at most ``limit`` cases of each kind) and writes ``report.json`` and
    ``report.png`` (per case: pose source | shape source | iep | answer) into ``out``."""
    cases = [*characters(limit), *scans(limit)]
    report: dict = {"model": str(model) if model else "bundled", "cases": [], "groups": {}}
    pictures = []
    for case in tqdm(cases, desc="pairs", unit="pair"):
        results = answers(case, model, seed)
        unchanged = aligned_error(case.shape, case.answer)
        rows = {}
        for row, result in results.items():
            error = aligned_error(result, case.answer)
            rows[row] = {
                "error": error,
                "ratio": error / unchanged,
                "edge_length_error": iep_geom.edge_length_error(result, case.answer, case.faces),
                "broken_contacts": broken_contacts(result, case.shape, case.faces),
            }
        report["cases"].append({"group": case.group, "name": case.name, "rows": rows})
        # Drawn upright (the renderer's frame: z up, facing −y), each from its own surface.
        upright = iep_geom.frame_rotation(case.answer, case.faces, case.up).T
        panels = {
            case.name: case.pose,
            "shape source": case.shape,
            f"iep ({rows[ROWS[2]]['ratio']:.2f}×)": results[ROWS[2]],
            "answer": case.answer,
        }
        pictures += [(v @ upright, case.faces, title) for title, v in panels.items()]
    for group in sorted({c["group"] for c in report["cases"]}):
        mine = [c for c in report["cases"] if c["group"] == group]
        report["groups"][group] = {
            row: {
                "mean_ratio": float(np.mean([c["rows"][row]["ratio"] for c in mine])),
                "max_ratio": float(np.max([c["rows"][row]["ratio"] for c in mine])),
                "mean_edge_length_error": float(
                    np.mean([c["rows"][row]["edge_length_error"] for c in mine])
                ),
                "broken_contacts": int(sum(c["rows"][row]["broken_contacts"] for c in mine)),
                "pairs": len(mine),
            }
            for row in ROWS
        }
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
    render_grid(pictures, out / "report.png", columns=8)
    return report


def table(report: dict) -> str:
    """The report as Markdown: each case's ratios, then each group's mean and worst."""
    lines = ["| pair | " + " | ".join(ROWS) + " |", "|---|" + "---|" * len(ROWS)]
    for case in report["cases"]:
        cells = [f"{case['rows'][row]['ratio']:.2f}×" for row in ROWS]
        lines.append(f"| {case['name']} | " + " | ".join(cells) + " |")
    for group, rows in report["groups"].items():
        cells = [f"{rows[r]['mean_ratio']:.2f}× (worst {rows[r]['max_ratio']:.2f}×)" for r in ROWS]
        lines.append(f"| **{group}, mean** | " + " | ".join(cells) + " |")
    return "\n".join(lines)
