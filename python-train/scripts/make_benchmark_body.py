"""Make the bundled 6,890-vertex body mesh used by the geodesic-cost benchmark.

An adult anny body (``anny-noeyes-notongue``, 13,348 vertices) in its rest A-pose, decimated
with fast-simplification (``agg=3``, which stays manifold at this size) to exactly 6,890
vertices, SMPL's count, so that timings compare with the paper's Table 1.

    ANNY_CACHE_DIR=.cache/anny WARP_CACHE_PATH=.cache/warp \\
        .venv/bin/python python-train/scripts/make_benchmark_body.py assets/body_6890.obj
"""

from __future__ import annotations

import argparse
from pathlib import Path

import anny
import fast_simplification
import numpy as np
import torch

TARGET_VERTICES = 6890


def rest_body() -> tuple[np.ndarray, np.ndarray]:
    """A young-adult, gender-neutral anny body in the rest pose, in metres."""
    model = anny.Anny(
        rig="anny", topology="anny-noeyes-notongue", pose_parameterization="local-ref"
    )
    pose = torch.eye(4).repeat(1, len(model.bone_labels), 1, 1)
    phenotype = {"gender": torch.tensor([0.5]), "age": torch.tensor([2.0 / 3.0])}
    out = model(pose_parameters=pose, phenotype_kwargs=phenotype)
    vertices = out["vertices"][0].detach().double().numpy()
    faces = model.faces.detach().numpy().astype(np.int64)
    return vertices, faces


def decimate_to(
    vertices: np.ndarray, faces: np.ndarray, target: int
) -> tuple[np.ndarray, np.ndarray]:
    """Decimate to exactly ``target`` vertices, searching the face target that gives it."""
    # A closed genus-0 surface has F = 2 (V - 2): start there and correct by the miss.
    face_target = 2 * (target - 2)
    for _ in range(40):
        v, f = fast_simplification.simplify(vertices, faces, target_count=face_target, agg=3)
        if len(v) == target:
            return v, f
        face_target += 2 * (target - len(v))
    raise RuntimeError(f"could not reach exactly {target} vertices (last: {len(v)})")


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    lines = [f"# anny rest body decimated to {len(vertices)} vertices (make_benchmark_body.py)"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    args = parser.parse_args()
    vertices, faces = rest_body()
    v, f = decimate_to(vertices, faces, TARGET_VERTICES)
    write_obj(args.out, v, f)
    print(f"{args.out}: {len(v)} vertices, {len(f)} faces (from {len(vertices)} / {len(faces)})")


if __name__ == "__main__":
    main()
