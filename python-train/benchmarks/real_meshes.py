"""The two real SMPL bodies of ``assets/real/`` (Neural Pose Transfer's demo meshes: another
body model, SMPL's frame, no one here made them): each one's pose on the other, the shape
source's vertices shuffled so that the model must be used, measured against the geometric
transfer's answer for the pair (they share SMPL's faces) after centring, beside "b
unchanged": the model with the meshes taken as they are (``up="+z", front="-y"``, no
registration: iep before frames), with frames detected, and with frames and registration
(the default). Also each mesh's detected up and front.

    .venv/bin/python python-train/benchmarks/real_meshes.py
"""

from __future__ import annotations

from pathlib import Path

import iep_geom

import iep_train
from iep_train.evaluate import without_correspondence

REAL = Path(__file__).resolve().parents[2] / "assets" / "real"


def main() -> None:
    meshes = {name: iep_geom.load_mesh(REAL / f"{name}.obj") for name in ("13_643", "14_664")}
    for name, (v, f) in meshes.items():
        rotation = iep_geom.frame_rotation(v, f)
        print(f"{name}: up {rotation[2].round(3)}, front {(-rotation[1]).round(3)}")
    rows = {
        "model, taken as they are": {"up": "+z", "front": "-y", "register": False},
        "model, frames detected": {"register": False},
        "model, frames and registration (default)": {},
    }
    for pose_name, shape_name in (("13_643", "14_664"), ("14_664", "13_643")):
        pose = meshes[pose_name]
        shape, answer = without_correspondence(pose, meshes[shape_name])
        unchanged = iep_geom.disentanglement_error(shape[0], answer)
        print(f"\n{pose_name}'s pose on {shape_name}")
        print("| answer | from the geometric answer | edge-length error |")
        print("|---|---|---|")
        print(f"| b unchanged | {100 * unchanged:.1f} cm | 0 |")
        for row, options in rows.items():
            v, _ = iep_train.transfer(pose, shape, **options)
            d = iep_geom.disentanglement_error(v, answer)
            edges = iep_geom.edge_length_error(v, shape[0], shape[1])
            print(f"| {row} | {100 * d:.1f} cm ({d / unchanged:.2f}×) | {100 * edges:.1f} % |")


if __name__ == "__main__":
    main()
