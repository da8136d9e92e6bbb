"""``python -m iep_train.data``: generate the synthetic set, write it in a public dataset's
layout, pack a split into one ``.npz``, rebuild a topology's mapping file, write the bundled
sample meshes, write a sample motion, or build the body model's cache ahead of them."""

from __future__ import annotations

import argparse
import time
from dataclasses import fields
from pathlib import Path

from iep_train.data.bodies import (
    CACHE,
    TOPOLOGIES,
    Subject,
    SubjectRanges,
    build_topology,
    pose_bodies,
    save_topology,
)
from iep_train.data.layout_writers import LAYOUTS, write_layout
from iep_train.data.loaders import SyntheticBodies, pack
from iep_train.data.poses import POSES, SEQUENCES
from iep_train.data.synth import KINDS, SynthConfig, generate, write_motion, write_samples


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m iep_train.data", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    synth = commands.add_parser("synth", help="generate the synthetic body dataset")
    defaults = SynthConfig()
    synth.add_argument("--out", type=Path, required=True)
    synth.add_argument("--subjects", type=int, default=defaults.subjects)
    synth.add_argument(
        "--random-poses",
        type=int,
        default=defaults.random_poses,
        help="random poses within joint limits, beside the named library",
    )
    synth.add_argument(
        "--kind",
        choices=sorted(KINDS),
        default=defaults.kind,
        help="bodies, or left hands cut from them (on the 778-vertex hand topology)",
    )
    synth.add_argument(
        "--mirror",
        action="store_true",
        help="reflect every mesh (x → −x): right hands, as MANO ships them",
    )
    synth.add_argument(
        "--topology",
        choices=sorted(TOPOLOGIES),
        help=f"default: {defaults.topology} for bodies, hand for hands",
    )
    synth.add_argument("--seed", type=int, default=defaults.seed)
    for field in fields(SubjectRanges):
        synth.add_argument(
            f"--{field.name}",
            type=float,
            nargs=2,
            metavar=("LO", "HI"),
            default=field.default,
            help=f"anny {field.name} range in [0, 1] (default: %(default)s)",
        )
    export = commands.add_parser(
        "export", help="write a synthetic set as FAUST, DFAUST or an OBJ folder ship"
    )
    export.add_argument("--layout", choices=LAYOUTS, required=True)
    export.add_argument("--from", dest="source", type=Path, required=True, help="a synthetic set")
    export.add_argument("--out", type=Path, required=True)
    packer = commands.add_parser("pack", help="one split of a synthetic set as one .npz")
    packer.add_argument("--data", type=Path, required=True, help="a synthetic set")
    packer.add_argument("--split", default="train")
    packer.add_argument("--out", type=Path, required=True, help="the .npz to write")
    topo = commands.add_parser("topology", help="rebuild a fixed topology's mapping file")
    topo.add_argument("name", choices=sorted(TOPOLOGIES))
    samples = commands.add_parser("samples", help="write the viewer's a.obj and b.obj")
    samples.add_argument("--out", type=Path, default=Path("assets"))
    samples.add_argument("--kind", choices=sorted(KINDS), default="body")
    motion = commands.add_parser(
        "motion", help="write a sample motion (a folder of frames) on the 6,890 topology"
    )
    motion.add_argument("--sequence", choices=sorted(SEQUENCES), default="kicks")
    motion.add_argument("--frames", type=int, default=24)
    motion.add_argument("--out", type=Path, default=Path("runs/motion"))
    commands.add_parser(
        "cache",
        help=f"build anny's topology and skinning kernel into {CACHE} (about 40 s, once)",
    )
    args = parser.parse_args(argv)

    start = time.perf_counter()
    if args.command == "synth":
        config = SynthConfig(
            kind=args.kind,
            mirror=args.mirror,
            subjects=args.subjects,
            random_poses=args.random_poses,
            topology=args.topology or ("hand" if args.kind == "hand" else defaults.topology),
            seed=args.seed,
            subject_ranges=SubjectRanges(
                **{f.name: tuple(getattr(args, f.name)) for f in fields(SubjectRanges)}
            ),
        )
        try:
            dataset = generate(args.out, config)
        except ValueError as e:
            raise SystemExit(f"error: {e}") from e
        size = sum(p.stat().st_size for p in args.out.rglob("*") if p.is_file())
        counts = ", ".join(f"{k} {len(v)}" for k, v in dataset["splits"].items())
        print(
            f"{args.out}: {dataset['subjects']} subjects × {dataset['poses']} poses on "
            f"{dataset['vertices']} vertices ({counts}); {size / 1e6:.1f} MB; "
            f"{time.perf_counter() - start:.1f} s; preview {args.out / 'preview.png'}"
        )
    elif args.command == "export":
        try:
            written = write_layout(args.layout, args.source, args.out)
        except ValueError as e:
            raise SystemExit(f"error: {e}") from e
        size = sum(p.stat().st_size for p in written)
        print(
            f"{args.out}: {len(written)} files in the {args.layout} layout, {size / 1e6:.1f} MB; "
            f"{time.perf_counter() - start:.1f} s"
        )
    elif args.command == "pack":
        dataset = SyntheticBodies(args.data, args.split)
        path = pack(dataset, args.out)
        print(f"{path}: {len(dataset)} meshes, {path.stat().st_size / 1e6:.1f} MB")
    elif args.command == "motion":
        if args.frames < 1:
            raise SystemExit(f"error: --frames must be at least 1, got {args.frames}")
        paths = write_motion(args.out, args.sequence, args.frames)
        seconds = time.perf_counter() - start
        print(f"{args.out}: {len(paths)} frames of {args.sequence} ({seconds:.1f} s)")
    elif args.command == "cache":
        pose_bodies(Subject(0.5, 0.5, 0.5, 0.5, 0.5, 0.5), [POSES[0]])  # the model and a pose
        print(f"{CACHE}: anny's cache is built ({time.perf_counter() - start:.1f} s)")
    elif args.command == "topology":
        path = save_topology(build_topology(args.name))
        print(f"{path} ({time.perf_counter() - start:.1f} s)")
    else:
        for path in write_samples(args.out, args.kind):
            print(path)


if __name__ == "__main__":
    main()
