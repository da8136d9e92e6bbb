"""Make the bundled 6,890-vertex body mesh used by the geodesic-cost benchmark.

The rest body of :mod:`iep_train.data.bodies` (a young-adult, gender-neutral anny body on
``anny-noeyes-notongue``, 13,348 vertices, rest A-pose, metres), decimated to exactly 6,890
vertices, SMPL's count, so that timings compare with the paper's Table 1. These are the
decimated vertices themselves, not the fixed topology's barycentric mapping of them.

    .venv/bin/python python-train/scripts/make_benchmark_body.py assets/body_6890.obj
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from iep_train.atomic import write_text
from iep_train.data.bodies import decimate, reference_faces, rest_body

TARGET_VERTICES = 6890


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    lines = [f"# anny rest body decimated to {len(vertices)} vertices (make_benchmark_body.py)"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    write_text(path, "\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    args = parser.parse_args()
    full = rest_body()
    v, f = decimate(full, reference_faces(), TARGET_VERTICES)
    write_obj(args.out, v, f)
    print(f"{args.out}: {len(v)} vertices, {len(f)} faces (from {len(full)})")


if __name__ == "__main__":
    main()
