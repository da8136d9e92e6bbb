"""iep on meshes no one here made (``real/`` of the shared data folder, ``../shared/data`` beside
the repository or ``$IEP_SHARED_DATA``; docs/DATA.md gives their sources and licences):

- the two SMPL bodies of Neural Pose Transfer's demo (SMPL's frame: y up, facing +z): each
  one's pose on the other, the shape source's vertices shuffled so that the model must be
  used, against the geometric transfer's answer for the pair (they share SMPL's faces): "b
  unchanged", the model with the meshes taken as they are (``up="+z", front="-y"``, no fit
  and no registration: iep before frames), with frames detected, refined, registered, fitted
  (the pose-code fit), and fitted and registered (the default);
- CesiumMan (a stylised low-poly glTF figure, 2,338 vertices, metres, y up, facing +z): its
  own walk on its bind pose, shuffled, against the geometric answer, frames detected and given;
- without any correspondence: each of these poses on MakeHuman's base mesh (13,380 vertices,
  in decimetres, MakeHuman's units) and on CesiumMan, where no answer exists: the result's
  mean distance to the pose source's surface (the pose source scaled to the shape source's
  area, both centred; vertices to nearest vertices, both ways) beside b unchanged's, and its
  edge-length error to b.

Each mesh's detected up and front first; a picture of the transfers without an answer to
``--out``.

    .venv/bin/python python-train/benchmarks/real_meshes.py [--out docs/real_meshes.png] [--model M]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import iep_geom
import numpy as np

import iep_train
from iep_train.answers import without_correspondence
from iep_train.data.preview import render_grid
from iep_train.data.shared import shared_file
from iep_train.evaluate import surface_distance

#: Each mesh and the centimetres in one of its units.
MESHES = {
    "13_643": 100.0,
    "14_664": 100.0,
    "cesiumman_bind": 100.0,
    "cesiumman_walk": 100.0,
    "makehuman": 10.0,
}


def with_answers(meshes: dict, model: Path | None) -> None:
    plain = {"fit": False, "register": False}
    rows = {
        "model, taken as they are": {"up": "+z", "front": "-y", **plain},
        "model, frames detected, refined": plain,
        "model, frames detected, registered": {"fit": False},
        "model, frames detected, fitted, refined": {"register": False},
        "model, frames detected, fitted, registered (default)": {},
        "model, frames given (+y, +z), fitted, registered": {"up": "+y", "front": "+z"},
    }
    for pose_name, shape_name in (
        ("13_643", "14_664"),
        ("14_664", "13_643"),
        ("cesiumman_walk", "cesiumman_bind"),
    ):
        pose = meshes[pose_name]
        shape, answer = without_correspondence(pose, meshes[shape_name])
        unchanged = iep_geom.disentanglement_error(shape[0], answer)
        cm = MESHES[shape_name]
        print(f"\n{pose_name}'s pose on {shape_name}, against the geometric answer")
        print("| answer | from the geometric answer | edge-length error to b |")
        print("|---|---|---|")
        print(f"| b unchanged | {cm * unchanged:.1f} cm | 0 |")
        for row, options in rows.items():
            v, _ = iep_train.transfer(pose, shape, model=model, **options)
            d = iep_geom.disentanglement_error(v, answer)
            edges = iep_geom.edge_length_error(v, shape[0], shape[1])
            print(f"| {row} | {cm * d:.1f} cm ({d / unchanged:.2f}×) | {100 * edges:.1f} % |")


def without_answers(meshes: dict, model: Path | None) -> list:
    print("\nno correspondence, no answer: distance to the pose source's surface (scaled to b)")
    print("| pose source | shape source | b unchanged | model, default | edge-length error to b |")
    print("|---|---|---|---|---|")
    picture = []
    for shape_name in ("makehuman", "cesiumman_bind"):
        shape = meshes[shape_name]
        cm = MESHES[shape_name]
        for pose_name in ("13_643", "14_664", "cesiumman_walk"):
            if pose_name.startswith(shape_name.partition("_")[0]):
                continue
            pose = meshes[pose_name]
            v, f = iep_train.transfer(pose, shape, model=model)
            unchanged = surface_distance(shape[0], pose, shape)
            d = surface_distance(v, pose, shape)
            edges = iep_geom.edge_length_error(v, *shape)
            print(
                f"| {pose_name} | {shape_name} | {cm * unchanged:.1f} cm | "
                f"{cm * d:.1f} cm ({d / unchanged:.2f}×) | {100 * edges:.1f} % |"
            )
            # Drawn in the canonical frame, each at its own size.
            turn = iep_geom.frame_rotation(*pose)
            picture += [
                ((pose[0] @ turn.T).astype(np.float32), pose[1], f"pose: {pose_name}"),
                ((shape[0] @ iep_geom.frame_rotation(*shape).T), shape[1], f"shape: {shape_name}"),
                ((v @ iep_geom.frame_rotation(*shape).T), f, "result"),
            ]
    return picture


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="a PNG of the transfers without answers")
    parser.add_argument("--model", type=Path, help="the model (default: the bundled one)")
    args = parser.parse_args()
    meshes = {name: iep_geom.load_mesh(shared_file(f"real/{name}.obj")) for name in MESHES}
    for name, (v, f) in meshes.items():
        rotation = iep_geom.frame_rotation(v, f)
        print(f"{name}: up {rotation[2].round(3)}, front {(-rotation[1]).round(3)}")
    with_answers(meshes, args.model)
    picture = without_answers(meshes, args.model)
    if args.out:
        render_grid(picture, args.out, columns=6)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
