"""The training configuration: the loss weights, every switch of the objective, the schedule,
the named configs, a run folder's ``config.json``, and the command line that builds one."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass, field, fields, replace
from enum import Enum
from pathlib import Path

import iep_geom

from iep_train.atomic import write_text
from iep_train.data.layouts import DataSpec, add_data_arguments, data_spec


@dataclass(frozen=True)
class LossWeights:
    """Weights of the objective's terms."""

    rec: float = 1.0
    gan_rec: float = 0.01
    gan_transfer: float = 0.01
    extrinsic: float = 0.1
    intrinsic: float = 1.0
    teacher: float = 1.0
    self_supervision: float = 1.0


class Sampling(str, Enum):
    """What G re-poses of each training mesh (and, under the teacher, what E reads of each pose
    source): answers that exclude each other, so one field (``--resample``, ``--subsample``
    and ``--topologies`` choose it). All but ``VERTICES`` need the teacher without the GAN and
    the intrinsic loss: the discriminators and the geodesics need the topology's vertices."""

    #: Every vertex of the training topology (E, under the teacher: a random half to all).
    VERTICES = "vertices"
    #: E's pose sources and G's shape sources as random surface samples of varying density and
    #: count (``resample_points`` apart), the teacher's targets carried to the shape samples by
    #: the same barycentric weights.
    RESAMPLE = "resample"
    #: One random subset of the topology's vertices each iteration for G (pose and shape
    #: sources alike; the losses read the same vertices) and its own for E, each a fraction of
    #: the vertices drawn from ``subsample_fraction``: every per-vertex cost shrinks with it.
    SUBSAMPLE = "subsample"
    #: G's shape sources (and the pose source where G reconstructs it) on one of several
    #: topologies of the training surface each iteration, the teacher's targets carried to them
    #: by barycentric weights (the topology itself, decimations and remeshings at 1,000-10,000
    #: vertices: :mod:`iep_train.data.retopology`); E reads the pose source as a random half to
    #: all of one such topology's vertices or, half the time, as ``resample_points`` surface
    #: samples of varying density.
    TOPOLOGIES = "topologies"


@dataclass(frozen=True)
class TrainConfig:
    """Everything a run depends on; saved as the run's ``config.json``."""

    model: str = "paper"
    #: Lengths of stages 1, 2 and 3 in iterations.
    stages: tuple[int, int, int] = (10_000, 20_000, 70_000)
    batch_size: int = 4
    lr: float = 5e-5
    betas: tuple[float, float] = (0.0, 0.99)
    weights: LossWeights = field(default_factory=LossWeights)
    #: R1 weight γ (the penalty is γ/2 · ‖∇D(real)‖²), for D and D_Lap, applied lazily every
    #: ``r1_every`` iterations with its weight scaled to match (StyleGAN2).
    r1_gamma: float = 0.1
    r1_every: int = 4
    ema_decay: float = 0.999
    #: D_Lap's inputs: reference smoothings; Poisson-disk points over the whole mesh (the
    #: reference code's input, the default) or, with ``extrinsic_points`` None, local patches
    #: (patches per mesh, vertices per patch); and the largest smoothing count (counts are
    #: drawn from 1..=this).
    extrinsic_references: int = 3
    extrinsic_points: int | None = 60
    extrinsic_patches: int = 4
    extrinsic_patch_size: int = 64
    max_smoothing: int = iep_geom.MAX_SMOOTHING_ITERATIONS
    #: The intrinsic loss: top-N seeds and k vertices per patch.
    intrinsic_seeds: int = iep_geom.DEFAULT_SEEDS
    intrinsic_patch_size: int = iep_geom.DEFAULT_PATCH_SIZE
    #: The paper's ablations.
    use_dlap: bool = True
    use_geodesic: bool = True
    adaptive_seeds: bool = True
    #: The discriminators D and D_Lap and their GAN terms.
    use_gan: bool = True
    #: The geometric teacher: the correspondence transfer of each pair as a pseudo-target, and
    #: pose codes from shuffled subsets of the pose source's vertices (needs no labels).
    teacher: bool = False
    #: What G (and, under the teacher, E) reads of each mesh.
    sampling: Sampling = Sampling.VERTICES
    resample_points: tuple[int, int] = (1_000, 10_000)
    subsample_fraction: tuple[float, float] = (0.25, 0.5)
    #: The ARAP self-supervision: G(E(x), swung(x)) = x, with x's extremities swung by ARAP
    #: (:mod:`iep_train.self_supervision`; needs no labels).
    self_supervision: bool = False
    #: The supervised NPT-style reference (reads ground-truth labels; not IEP-GAN).
    supervised: bool = False
    checkpoint_every: int = 500
    log_every: int = 10
    seed: int = 0

    def __post_init__(self) -> None:
        if self.sampling is not Sampling.VERTICES and not (
            self.teacher and not self.use_gan and not self.use_geodesic
        ):
            raise ValueError(
                f"{self.sampling.value} needs the teacher without the GAN and the intrinsic loss "
                "(--teacher --no-gan --no-geodesic): the discriminators and the geodesics need "
                "the topology's vertices"
            )
        low, high = self.resample_points
        if not 3 <= low <= high:
            raise ValueError(f"resample_points {self.resample_points}: expected 3 ≤ low ≤ high")
        low, high = self.subsample_fraction
        if not 0 < low <= high <= 1:
            raise ValueError(
                f"subsample_fraction {self.subsample_fraction}: expected 0 < low ≤ high ≤ 1"
            )

    @property
    def iterations(self) -> int:
        return sum(self.stages)

    def stage(self, iteration: int) -> int:
        """The stage (1, 2 or 3) of a 0-based iteration."""
        s1, s2, _ = self.stages
        return 1 if iteration < s1 else 2 if iteration < s1 + s2 else 3

    def to_json(self) -> dict:
        return asdict(self) | {"sampling": self.sampling.value}

    @classmethod
    def from_json(cls, data: dict) -> TrainConfig:
        data = dict(data)
        # Runs written before ``sampling`` kept one boolean per answer.
        chosen = [name for name in OLD_SAMPLING_SWITCHES if data.pop(name, False)]
        if len(chosen) > 1:
            raise ValueError(f"{' and '.join(chosen)} are answers to what G sees: pick one")
        if chosen:
            data["sampling"] = chosen[0]
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown config keys: {', '.join(unknown)}")
        if "sampling" in data:
            data["sampling"] = Sampling(data["sampling"])
        if "weights" in data:
            data["weights"] = LossWeights(**data["weights"])
        for key in ("stages", "betas", "resample_points", "subsample_fraction"):
            if key in data:
                data[key] = tuple(data[key])
        return cls(**data)


#: The switches a config.json kept before :class:`Sampling` (read, never written).
OLD_SAMPLING_SWITCHES = ("resample", "subsample", "topologies")

#: The paper's schedule and rates, and a CPU-sized one: a small network, a larger learning rate
#: (β1 0 as the paper's) and a short schedule that fits hours on two cores.
TRAIN_CONFIGS = {
    "paper": TrainConfig(),
    "cpu": TrainConfig(model="cpu", stages=(1_500, 1_500, 2_000), lr=2e-4, checkpoint_every=250),
}
TRAIN_CONFIGS["cpu-wide"] = replace(TRAIN_CONFIGS["cpu"], model="cpu-wide")


def write_config(run: Path, config: TrainConfig, data: DataSpec) -> None:
    """Writes the run folder's ``config.json``: the data (path, layout, held-out labels) and
    the full config."""
    text = json.dumps({**data.to_json(), **config.to_json()}, indent=2) + "\n"
    write_text(run / "config.json", text)


def read_config(run: Path) -> tuple[TrainConfig, DataSpec]:
    """A run folder's config and data."""
    path = run / "config.json"
    if not path.exists():
        raise ValueError(f"{run}: not a run folder (no config.json)")
    data = json.loads(path.read_text())
    spec_keys = DataSpec(Path()).to_json().keys()
    config = TrainConfig.from_json({k: v for k, v in data.items() if k not in spec_keys})
    return config, DataSpec.from_json(data)


def parse_args(argv: list[str] | None, description: str) -> argparse.Namespace:
    """The command line of ``python -m iep_train.train``."""
    parser = argparse.ArgumentParser(
        prog="python -m iep_train.train",
        description=description,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--config",
        default="cpu",
        help=f"a named config ({', '.join(TRAIN_CONFIGS)}) or a config.json",
    )
    add_data_arguments(
        parser,
        "the training data: a synthetic set (python -m iep_train.data synth), a FAUST, DFAUST "
        "or OBJ folder, or a packed .npz (python -m iep_train.data pack)",
    )
    parser.add_argument("--out", type=Path, help="the run folder to create")
    parser.add_argument("--resume", type=Path, metavar="RUN", help="continue a run folder")
    parser.add_argument(
        "--stages",
        type=int,
        nargs=3,
        metavar=("S1", "S2", "S3"),
        help="stage lengths in iterations (with --resume: extend the run)",
    )
    parser.add_argument(
        "--stop-at", type=int, metavar="N", help="stop (with a checkpoint) after iteration N"
    )
    parser.add_argument(
        "--time-budget",
        type=float,
        metavar="SECONDS",
        help="stop (with a checkpoint) once this much wall time has passed; --resume goes on",
    )
    parser.add_argument("--seed", type=int)
    parser.add_argument(
        "--profile",
        type=int,
        metavar="N",
        help="time N iterations of the last stage in parts, print the table and exit (no run)",
    )
    parser.add_argument("--checkpoint-every", type=int)
    parser.add_argument(
        "--supervised",
        action="store_true",
        help="train the supervised NPT-style reference (reads ground truth)",
    )
    parser.add_argument(
        "--teacher",
        action="store_true",
        help="the geometric teacher: the correspondence transfer of each pair as its target",
    )
    sampling = parser.add_mutually_exclusive_group()
    sampling.add_argument(
        "--resample",
        dest="sampling",
        action="store_const",
        const=Sampling.RESAMPLE,
        help="with --teacher: pose and shape sources as random surface samples (1,000-10,000 "
        "points of varying density), not the topology's vertices",
    )
    sampling.add_argument(
        "--subsample",
        dest="sampling",
        action="store_const",
        const=Sampling.SUBSAMPLE,
        help="with --teacher: G and E each read a random quarter to half of the topology's "
        "vertices an iteration, the losses the same vertices",
    )
    sampling.add_argument(
        "--topologies",
        dest="sampling",
        action="store_const",
        const=Sampling.TOPOLOGIES,
        help="with --teacher: G's shape sources on the training topology, its decimations and "
        "remeshings (1,000-10,000 vertices), the teacher's targets carried to them; E's pose "
        "sources subsets of them or surface samples of varying density",
    )
    parser.add_argument(
        "--self-supervision",
        action="store_true",
        help="the ARAP self-supervision: G(E(x), x with its extremities swung) = x",
    )
    parser.add_argument("--no-gan", action="store_true", help="without D, D_Lap and GAN terms")
    parser.add_argument("--no-dlap", action="store_true", help="ablation: without D_Lap")
    parser.add_argument(
        "--dlap-patches",
        action="store_true",
        help="ablation: D_Lap on four local patches (as first bundled) instead of whole-mesh "
        "Poisson-disk points",
    )
    parser.add_argument("--no-geodesic", action="store_true", help="ablation: no intrinsic loss")
    parser.add_argument(
        "--random-seeds",
        action="store_true",
        help="ablation: random instead of adaptive geodesic patch seeds",
    )
    args = parser.parse_args(argv)
    if args.profile is not None and args.data is None:
        parser.error("--profile needs --data")
    if args.resume is None and args.profile is None and (args.data is None or args.out is None):
        parser.error("give --data and --out for a new run, or --resume RUN")
    return args


def configure(args: argparse.Namespace) -> tuple[TrainConfig, DataSpec, Path | None]:
    """The run's config, data and folder (none for ``--profile`` without ``--out``) from the
    command line."""
    if args.resume is not None:
        config, data = read_config(args.resume)
        run = args.resume
    else:
        if args.config in TRAIN_CONFIGS:
            config = TRAIN_CONFIGS[args.config]
        else:
            config = TrainConfig.from_json(json.loads(Path(args.config).read_text()))
        data, run = data_spec(args), args.out
        overrides = {
            "seed": args.seed,
            "supervised": args.supervised or None,
            "use_dlap": False if args.no_dlap else None,
            "use_gan": False if args.no_gan else None,
            "teacher": args.teacher or None,
            "sampling": args.sampling,
            "self_supervision": args.self_supervision or None,
            "use_geodesic": False if args.no_geodesic else None,
            "adaptive_seeds": False if args.random_seeds else None,
        }
        config = replace(config, **{k: v for k, v in overrides.items() if v is not None})
        if args.dlap_patches:
            config = replace(config, extrinsic_points=None)
    if args.stages is not None:
        config = replace(config, stages=tuple(args.stages))
    if args.checkpoint_every is not None:
        config = replace(config, checkpoint_every=args.checkpoint_every)
    return config, data, Path(run) if run is not None else None
