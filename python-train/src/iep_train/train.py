"""Training IEP-GAN (shared/DESIGN.md, "The objective and its schedule").

    python -m iep_train.train --config cpu --data DATA --out runs/NAME
    python -m iep_train.train --resume runs/NAME
    torchrun --nproc_per_node 2 -m iep_train.train --config cpu --data DATA --out runs/NAME

Three stages, their lengths in the config: (1) reconstruction ``G(E(x), x) ≈ x`` with its GAN
loss; (2) plus the swap ``G(E(x¹), x²)``, its GAN loss and the extrinsic (co-occurrence) loss;
(3) plus the intrinsic (regional geodesic) loss, re-ranked every iteration. Unsupervised: the
training data are read with ``labels=False``; the ground-truth file is never opened. The
``--supervised`` switch trains the NPT-style reference instead (``‖G(E(x¹), x²) − y‖²`` against
the ground-truth pair ``y``), the one path that reads labels; its runs say so in their config.

``--teacher`` adds the geometric teacher, which needs no labels either: training meshes share
one topology, so the correspondence transfer ``T(x¹, x²)`` (``iep_geom``) of each random pair
is a pseudo-target, ``‖G(E(x¹′), x²) − T(x¹, x²)‖²``, with ``x¹′`` the pose source's vertices
in a random order and a random subset of them (half to all), so that the pose code never
leans on the vertex order. ``--self-supervision`` adds ``‖G(E(x), swung(x)) − x‖²``, with
``swung(x)`` x's extremities turned by ARAP (:mod:`iep_train.self_supervision`), no label
either. ``--no-gan`` drops both discriminators and their terms. D_Lap judges 60 Poisson-disk
points over the whole smoothed mesh, as the reference code does; ``--dlap-patches`` gives it
the four local patches of the first bundled model instead.

A run folder holds ``config.json`` (the full config, copied at the start), ``checkpoint.pt``
(written atomically every ``checkpoint_every`` iterations, at the end and on Ctrl-C or
SIGTERM: every network, optimiser, EMA and RNG state, so ``--resume`` continues exactly) and
``tensorboard/`` (scalars). Under ``torchrun`` each process trains on its own batches and the
gradients are averaged with ``all_reduce`` (gloo on CPU, NCCL on CUDA), as StyleGAN2-ADA does:
DistributedDataParallel's wrapper does not support the double backward of the R1 penalty.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, fields, replace
from functools import partial
from pathlib import Path

import iep_geom
import numpy as np
import torch
import torch.distributed as dist
from torch import Tensor, nn
from torch.optim.swa_utils import AveragedModel
from tqdm import tqdm

from iep_train import losses
from iep_train.data import bounding_box_centre
from iep_train.data.loaders import SyntheticBodies
from iep_train.model import (
    CONFIGS,
    CooccurrenceDiscriminator,
    Discriminator,
    Encoder,
    Generator,
    ModelConfig,
)
from iep_train.self_supervision import find_extremities, swing

#: Bumped when a checkpoint's contents change.
CHECKPOINT_FORMAT = 1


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
    max_smoothing: int = 100
    #: The intrinsic loss: top-N seeds and k vertices per patch.
    intrinsic_seeds: int = 4
    intrinsic_patch_size: int = 300
    #: The paper's ablations.
    use_dlap: bool = True
    use_geodesic: bool = True
    adaptive_seeds: bool = True
    #: The discriminators D and D_Lap and their GAN terms.
    use_gan: bool = True
    #: The geometric teacher: the correspondence transfer of each pair as a pseudo-target, and
    #: pose codes from shuffled subsets of the pose source's vertices (needs no labels).
    teacher: bool = False
    #: The ARAP self-supervision: G(E(x), swung(x)) = x, with x's extremities swung by ARAP
    #: (:mod:`iep_train.self_supervision`; needs no labels).
    self_supervision: bool = False
    #: The supervised NPT-style reference (reads ground-truth labels; not IEP-GAN).
    supervised: bool = False
    checkpoint_every: int = 500
    log_every: int = 10
    seed: int = 0

    @property
    def iterations(self) -> int:
        return sum(self.stages)

    def stage(self, iteration: int) -> int:
        """The stage (1, 2 or 3) of a 0-based iteration."""
        s1, s2, _ = self.stages
        return 1 if iteration < s1 else 2 if iteration < s1 + s2 else 3

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown config keys: {', '.join(unknown)}")
        data = dict(data)
        if "weights" in data:
            data["weights"] = LossWeights(**data["weights"])
        for key in ("stages", "betas"):
            if key in data:
                data[key] = tuple(data[key])
        return cls(**data)


#: The paper's schedule and rates, and a CPU-sized one: a small network, a larger learning rate
#: (β1 0 as the paper's) and a short schedule that fits hours on two cores.
TRAIN_CONFIGS = {
    "paper": TrainConfig(),
    "cpu": TrainConfig(model="cpu", stages=(1_500, 1_500, 2_000), lr=2e-4, checkpoint_every=250),
}
TRAIN_CONFIGS["cpu-wide"] = replace(TRAIN_CONFIGS["cpu"], model="cpu-wide")


def normalise(meshes: np.ndarray) -> tuple[Tensor, float]:
    """Meshes ``[S, N, 3]`` centred on their bounding-box centres and divided by the set's scale
    (half its largest extent): the frame the exported model works in. Returns them and the
    scale."""
    extent = meshes.max(axis=1) - meshes.min(axis=1)
    scale = float(extent.max() / 2)
    centred = (meshes - bounding_box_centre(meshes)) / scale
    return torch.from_numpy(centred.astype(np.float32)), scale


@dataclass
class Networks:
    """E, G, D and D_Lap, the EMA of E and G, and the optimisers."""

    encoder: Encoder
    generator: Generator
    discriminator: Discriminator
    dlap: CooccurrenceDiscriminator
    ema_encoder: AveragedModel
    ema_generator: AveragedModel
    g_optimiser: torch.optim.Optimizer
    d_optimiser: torch.optim.Optimizer

    @classmethod
    def create(cls, config: TrainConfig, model: ModelConfig, device: torch.device) -> Networks:
        e, g = Encoder(model).to(device), Generator(model).to(device)
        d, d_lap = Discriminator(model).to(device), CooccurrenceDiscriminator(model).to(device)
        ema = partial(_ema_with_warmup, decay=config.ema_decay)
        kwargs = {"lr": config.lr, "betas": config.betas}
        return cls(
            e,
            g,
            d,
            d_lap,
            AveragedModel(e, avg_fn=ema, use_buffers=True),
            AveragedModel(g, avg_fn=ema, use_buffers=True),
            torch.optim.Adam([*e.parameters(), *g.parameters()], **kwargs),
            torch.optim.Adam([*d.parameters(), *d_lap.parameters()], **kwargs),
        )

    def modules(self) -> dict[str, nn.Module | torch.optim.Optimizer]:
        return {
            "encoder": self.encoder,
            "generator": self.generator,
            "discriminator": self.discriminator,
            "dlap": self.dlap,
            "ema_encoder": self.ema_encoder,
            "ema_generator": self.ema_generator,
            "g_optimiser": self.g_optimiser,
            "d_optimiser": self.d_optimiser,
        }


def _ema_with_warmup(average: Tensor, current: Tensor, count: Tensor, decay: float) -> Tensor:
    """One EMA step whose decay ramps up, ``min(decay, (1 + n) / (10 + n))``, so that an early
    checkpoint's average is not mostly the random initialisation."""
    d = min(decay, (1 + float(count)) / (10 + float(count)))
    return d * average + (1 - d) * current


class Distributed:
    """The process group under ``torchrun`` (one process otherwise): rank, size, and the
    gradient average that keeps the replicas equal."""

    def __init__(self) -> None:
        self.size = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        cuda = torch.cuda.is_available()
        if cuda:
            local = int(os.environ.get("LOCAL_RANK", "0"))
            torch.cuda.set_device(local)
            self.device = torch.device("cuda", local)
        else:
            self.device = torch.device("cpu")
        if self.size > 1:
            dist.init_process_group("nccl" if cuda else "gloo")

    @property
    def main(self) -> bool:
        return self.rank == 0

    def average_gradients(self, parameters: Iterable[nn.Parameter]) -> None:
        if self.size == 1:
            return
        for p in parameters:
            if p.grad is not None:
                dist.all_reduce(p.grad)
                p.grad /= self.size

    def broadcast(self, modules: Iterable[nn.Module]) -> None:
        """Rank 0's parameters and buffers to every process."""
        if self.size == 1:
            return
        for module in modules:
            for t in module.state_dict().values():
                dist.broadcast(t, 0)

    def gather(self, obj: object) -> list:
        if self.size == 1:
            return [obj]
        out: list = [None] * self.size
        dist.all_gather_object(out, obj)
        return out

    def check_in_sync(self, module: nn.Module, name: str) -> None:
        """Raises if the replicas of ``module`` have drifted apart."""
        total = float(sum(p.double().sum() for p in module.state_dict().values()))
        sums = self.gather(total)
        if any(s != sums[0] for s in sums):
            raise RuntimeError(f"{name}: replicas differ across processes: {sums}")

    def close(self) -> None:
        if self.size > 1:
            dist.destroy_process_group()


class Batches:
    """Random pose / shape source batches from the training meshes (and, for the supervised
    reference, the ground-truth pairs), from a seeded numpy generator."""

    def __init__(self, data: Path, config: TrainConfig, rank: int, device: torch.device) -> None:
        dataset = SyntheticBodies(data, "train", labels=config.supervised)
        self.faces = dataset.faces
        self.meshes_raw = np.stack([dataset.vertices(i) for i in range(len(dataset))])
        meshes, self.scale = normalise(self.meshes_raw)
        self.meshes = meshes.to(device)
        self.rng = np.random.default_rng([config.seed, rank])
        self.batch_size = config.batch_size
        self.pairs: dict[tuple[int, str], int] = {}
        if config.supervised:
            self.subjects, self.poses = dataset.subjects, dataset.poses
            self.pairs = {
                (s, p): i
                for i, (s, p) in enumerate(zip(dataset.subjects, dataset.poses, strict=True))
            }

    def __iter__(self) -> Iterator[tuple[Tensor, Tensor, Tensor | None]]:
        while True:
            yield self.draw()

    def shuffled_subset(self, pose: Tensor) -> Tensor:
        """The pose sources' vertices in one random order, a random half to all of them."""
        n = pose.shape[1]
        keep = int(self.rng.integers(n // 2, n + 1))
        return pose[:, torch.from_numpy(self.rng.permutation(n)[:keep]).to(pose.device)]

    def draw(self) -> tuple[Tensor, Tensor, Tensor | None]:
        """Pose sources, shape sources and (supervised only) ground truth ``[B, N, 3]``."""
        n = len(self.meshes)
        if not self.pairs:
            a = self.rng.integers(0, n, self.batch_size)
            b = self.rng.integers(0, n, self.batch_size)
            return self.meshes[a], self.meshes[b], None
        a, b, y = [], [], []
        while len(a) < self.batch_size:
            i, j = (int(k) for k in self.rng.integers(0, n, 2))
            target = self.pairs.get((self.subjects[j], self.poses[i]))
            if target is not None:
                a.append(i), b.append(j), y.append(target)
        return self.meshes[a], self.meshes[b], self.meshes[y]


class Profile:
    """Wall time spent in each part of the iterations, summed (``--profile`` prints it)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    @contextmanager
    def part(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - start

    def table(self, iterations: int) -> str:
        """Milliseconds per iteration of each part and its share of the whole iteration (the
        part named ``iteration``); the rest is the networks' forward passes and the losses."""
        whole = self.seconds["iteration"]
        parts = {k: v for k, v in self.seconds.items() if k != "iteration"}
        parts["forward passes and losses (the rest)"] = whole - sum(parts.values())
        lines = [f"{'part':<40}{'ms / iteration':>16}{'share':>8}"]
        for name, seconds in parts.items():
            lines.append(f"{name:<40}{1000 * seconds / iterations:>16.1f}{seconds / whole:>8.0%}")
        lines.append(f"{'one iteration':<40}{1000 * whole / iterations:>16.1f}{1:>8.0%}")
        return "\n".join(lines)


@dataclass(frozen=True)
class Step:
    """One unsupervised iteration's inputs, shared by the D and G steps: the batch, its stage,
    and D_Lap's sample and reference patches (``None`` when D_Lap is off or not yet on)."""

    pose: Tensor
    shape: Tensor
    stage: int
    sample: losses.ExtrinsicSample | None
    refs: Tensor | None


class Trainer:
    """One run: the networks, the data, the schedule, and one method per step."""

    def __init__(self, config: TrainConfig, data: Path, run: Path, group: Distributed) -> None:
        self.config, self.data, self.run, self.group = config, Path(data), Path(run), group
        self.model_config = CONFIGS[config.model]
        torch.manual_seed(config.seed)
        self.nets = Networks.create(config, self.model_config, group.device)
        group.broadcast([self.nets.encoder, self.nets.generator])
        group.broadcast([self.nets.discriminator, self.nets.dlap])
        self.batches = Batches(self.data, config, group.rank, group.device)
        self.operator = losses.smoothing_operator(self.batches.meshes_raw[0], self.batches.faces)
        self.operator = self.operator.to(group.device)
        if config.self_supervision:
            self.extremities = find_extremities(self.batches.meshes_raw[0], self.batches.faces)
        self.iteration = 0
        self.profile = Profile()

    # --- checkpoints -----------------------------------------------------------------------

    def state(self) -> dict:
        rng = {
            "numpy": self.batches.rng.bit_generator.state,
            "torch": torch.get_rng_state(),
            "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
        }
        return {
            "format": CHECKPOINT_FORMAT,
            "iteration": self.iteration,
            "config": self.config.to_json(),
            "data": str(self.data),
            "scale": self.batches.scale,
            "vertex_count": int(self.batches.meshes.shape[1]),
            "rng": self.group.gather(rng),
            **{k: m.state_dict() for k, m in self.nets.modules().items()},
        }

    def save(self) -> Path:
        """Writes ``checkpoint.pt`` atomically (rank 0; every rank takes part in the gather)."""
        state = self.state()
        path = self.run / "checkpoint.pt"
        if self.group.main:
            tmp = path.with_name(path.name + ".tmp")
            torch.save(state, tmp)
            tmp.replace(path)
        return path

    def load(self, path: Path) -> None:
        state = torch.load(path, map_location=self.group.device, weights_only=False)
        if state.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(
                f"{path}: checkpoint format {state.get('format')!r}, expected {CHECKPOINT_FORMAT}"
            )
        for key, module in self.nets.modules().items():
            module.load_state_dict(state[key])
        self.iteration = state["iteration"]
        rngs = state["rng"]
        if len(rngs) != self.group.size:
            raise ValueError(
                f"{path}: saved by {len(rngs)} processes, resumed with {self.group.size}"
            )
        rng = rngs[self.group.rank]
        self.batches.rng.bit_generator.state = rng["numpy"]
        torch.set_rng_state(rng["torch"].cpu())
        if rng["cuda"]:
            torch.cuda.set_rng_state_all([s.cpu() for s in rng["cuda"]])

    # --- one iteration ---------------------------------------------------------------------

    def step(self) -> dict[str, float]:
        part = self.profile.part
        with part("iteration"):
            with part("batch"):
                pose, shape, truth = self.batches.draw()
            if self.config.supervised:
                logs = self.supervised_step(pose, shape, truth)
            else:
                logs = self.unsupervised_step(pose, shape)
            with part("EMA"):
                self.nets.ema_encoder.update_parameters(self.nets.encoder)
                self.nets.ema_generator.update_parameters(self.nets.generator)
        return logs

    def unsupervised_step(self, pose: Tensor, shape: Tensor) -> dict[str, float]:
        stage = self.config.stage(self.iteration)
        sample = None
        if stage >= 2 and self.config.use_dlap and self.config.use_gan:
            c = self.config
            sample = losses.draw_extrinsic(
                self.batches.meshes_raw[0],
                self.batches.faces,
                self.batches.rng,
                references=c.extrinsic_references,
                points=c.extrinsic_points,
                patches=c.extrinsic_patches,
                k=c.extrinsic_patch_size,
                max_iterations=c.max_smoothing,
            )
        refs = None
        if sample is not None:
            with torch.no_grad():
                refs = losses.reference_patches(pose, self.operator, sample)
        step = Step(pose, shape, stage, sample, refs)
        logs = {}
        if self.config.use_gan:
            with self.profile.part("D and D_Lap step"):
                logs = self.discriminator_step(step)
        return logs | self.generator_step(step)

    def discriminator_step(self, step: Step) -> dict[str, float]:
        n, c = self.nets, self.config
        pose, shape, stage, sample, refs = step.pose, step.shape, step.stage, step.sample, step.refs
        with torch.no_grad():
            code = n.encoder(pose)
            fakes = [n.generator(code, pose)]
            if stage >= 2:
                fakes.append(n.generator(code, shape))
        r1 = self.iteration % c.r1_every == 0
        r1_weight = c.r1_gamma / 2 * c.r1_every
        real = pose.detach().requires_grad_(r1)
        real_logits = n.discriminator(real)
        fake_logits = n.discriminator(torch.cat(fakes))
        loss = loss_d = losses.discriminator_gan_loss(real_logits, fake_logits)
        if r1:
            loss = loss + r1_weight * losses.r1_penalty(real_logits, [real])
        logs = {"d": loss_d.item()}
        if sample is not None:
            judged = pose.detach().requires_grad_(r1)
            real_pairs = losses.cooccurrence_logits(n.dlap, judged, refs, self.operator, sample)
            fake_pairs = losses.cooccurrence_logits(n.dlap, fakes[1], refs, self.operator, sample)
            loss_lap = losses.discriminator_gan_loss(real_pairs, fake_pairs)
            loss = loss + loss_lap
            if r1:
                loss = loss + r1_weight * losses.r1_penalty(real_pairs, [judged])
            logs["d_lap"] = loss_lap.item()
        n.d_optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.group.average_gradients([*n.discriminator.parameters(), *n.dlap.parameters()])
        n.d_optimiser.step()
        return logs

    def generator_step(self, step: Step) -> dict[str, float]:
        n, c, w = self.nets, self.config, self.config.weights
        pose, shape, stage, sample, refs = step.pose, step.shape, step.stage, step.sample, step.refs
        code = n.encoder(self.batches.shuffled_subset(pose) if c.teacher else pose)
        rec = n.generator(code, pose)
        terms = {"rec": losses.reconstruction_loss(rec, pose)}
        if c.use_gan:
            terms["gan_rec"] = losses.generator_gan_loss(n.discriminator(rec))
        swap = n.generator(code, shape) if stage >= 2 or c.teacher else None
        if c.teacher:
            with self.profile.part("teacher targets (iep_geom)"):
                targets = self.teacher_targets(pose, shape)
            terms["teacher"] = losses.reconstruction_loss(swap, targets)
        if c.self_supervision:
            with self.profile.part("swung pose sources (iep_geom)"):
                swung = self.swung(pose)
            terms["self_supervision"] = losses.reconstruction_loss(n.generator(code, swung), pose)
        if stage >= 2:
            if c.use_gan:
                terms["gan_transfer"] = losses.generator_gan_loss(n.discriminator(swap))
            if sample is not None:
                terms["extrinsic"] = losses.extrinsic_generator_loss(
                    n.dlap, swap, refs, self.operator, sample
                )
            if stage >= 3 and c.use_geodesic:
                with self.profile.part("intrinsic loss (geodesic targets)"):
                    terms["intrinsic"] = self.intrinsic(swap, shape)
        loss = sum(getattr(w, k) * v for k, v in terms.items())
        self._generator_update(loss)
        return {k: v.item() for k, v in terms.items()}

    def teacher_targets(self, pose: Tensor, shape: Tensor) -> Tensor:
        """The correspondence transfer of each pair, centred on its bounding box (the frame G
        answers in)."""
        faces = self.batches.faces
        targets = []
        for a, b in zip(pose.cpu().numpy(), shape.cpu().numpy(), strict=True):
            t = iep_geom.correspondence_transfer(a, b, faces)
            targets.append(t - bounding_box_centre(t))
        return torch.from_numpy(np.stack(targets)).to(pose.device)

    def swung(self, pose: Tensor) -> Tensor:
        """Each pose source with its extremities swung by ARAP (the self-supervision's shape
        sources)."""
        faces, rng = self.batches.faces, self.batches.rng
        swung = [swing(x, faces, self.extremities, rng) for x in pose.cpu().numpy()]
        return torch.from_numpy(np.stack(swung).astype(np.float32)).to(pose.device)

    def intrinsic(self, swap: Tensor, shape: Tensor) -> Tensor:
        """The regional geodesic loss of each swapped mesh against its shape source, on patches
        re-ranked from this iteration's output."""
        c, faces = self.config, self.batches.faces
        rng = None if c.adaptive_seeds else self.batches.rng
        total = swap.new_zeros(())
        for out, s in zip(swap, shape, strict=True):
            targets = losses.geodesic_targets(
                out.detach().cpu().numpy(),
                s.cpu().numpy(),
                faces,
                seeds=c.intrinsic_seeds,
                k=c.intrinsic_patch_size,
                rng=rng,
            )
            targets = losses.GeodesicTargets(
                *(t.to(swap.device) for t in (targets.incidence, targets.edges, targets.lengths))
            )
            total = total + losses.intrinsic_loss(out, targets)
        return total / len(swap)

    def supervised_step(self, pose: Tensor, shape: Tensor, truth: Tensor) -> dict[str, float]:
        n = self.nets
        code = n.encoder(pose)
        terms = {
            "supervised": losses.reconstruction_loss(n.generator(code, shape), truth),
            "rec": losses.reconstruction_loss(n.generator(code, pose), pose),
        }
        self._generator_update(sum(terms.values()))
        return {k: v.item() for k, v in terms.items()}

    def _generator_update(self, loss: Tensor) -> None:
        n = self.nets
        with self.profile.part("G backward and update"):
            n.g_optimiser.zero_grad(set_to_none=True)
            loss.backward()
            self.group.average_gradients([*n.encoder.parameters(), *n.generator.parameters()])
            n.g_optimiser.step()

    # --- the loop --------------------------------------------------------------------------

    def train(self, stop_at: int | None = None, budget_s: float | None = None) -> None:
        """Trains to the end of the schedule (or to iteration ``stop_at``, or until ``budget_s``
        seconds have passed: every process stops at the same iteration), checkpointing every
        ``checkpoint_every`` iterations, at the end, and on Ctrl-C or SIGTERM."""
        from torch.utils.tensorboard import SummaryWriter

        end = min(self.config.iterations, stop_at or self.config.iterations)
        writer = SummaryWriter(self.run / "tensorboard") if self.group.main else None
        bar = tqdm(
            total=end,
            initial=self.iteration,
            desc=self.run.name,
            disable=not self.group.main,
            dynamic_ncols=True,
        )
        previous = signal.signal(signal.SIGTERM, _interrupt)
        start = time.monotonic()
        try:
            while self.iteration < end:
                if budget_s is not None and self.iteration % 10 == 0:
                    over = any(self.group.gather(time.monotonic() - start > budget_s))
                    if over:
                        break
                logs = self.step()
                self.iteration += 1
                bar.update()
                if self.iteration % self.config.log_every == 0 or self.iteration == end:
                    stage = 0 if self.config.supervised else self.config.stage(self.iteration - 1)
                    bar.set_postfix({"stage": stage, **{k: f"{v:.4g}" for k, v in logs.items()}})
                    if writer is not None:
                        for key, value in logs.items():
                            writer.add_scalar(f"loss/{key}", value, self.iteration)
                if self.iteration % self.config.checkpoint_every == 0:
                    self.save()
        except KeyboardInterrupt:
            self.save()
            bar.close()
            print(
                f"\ninterrupted: {self.run / 'checkpoint.pt'} at iteration {self.iteration}",
                file=sys.stderr,
            )
            raise
        finally:
            signal.signal(signal.SIGTERM, previous)
            if writer is not None:
                writer.close()
        bar.close()
        self.group.check_in_sync(self.nets.generator, "G")
        self.save()


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def write_config(run: Path, config: TrainConfig, data: Path) -> None:
    path = run / "config.json"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps({"data": str(data), **config.to_json()}, indent=2) + "\n")
    tmp.replace(path)


def read_config(run: Path) -> tuple[TrainConfig, Path]:
    """A run folder's config and data path."""
    path = run / "config.json"
    if not path.exists():
        raise ValueError(f"{run}: not a run folder (no config.json)")
    data = json.loads(path.read_text())
    return TrainConfig.from_json({k: v for k, v in data.items() if k != "data"}), Path(data["data"])


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m iep_train.train",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--config",
        default="cpu",
        help=f"a named config ({', '.join(TRAIN_CONFIGS)}) or a config.json",
    )
    parser.add_argument(
        "--data", type=Path, help="a synthetic set (python -m iep_train.data synth)"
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


def configure(args: argparse.Namespace) -> tuple[TrainConfig, Path, Path | None]:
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
        data, run = args.data, args.out
        overrides = {
            "seed": args.seed,
            "supervised": args.supervised or None,
            "use_dlap": False if args.no_dlap else None,
            "use_gan": False if args.no_gan else None,
            "teacher": args.teacher or None,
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
    return config, Path(data), Path(run) if run is not None else None


def profile(config: TrainConfig, data: Path, run: Path, iterations: int) -> str:
    """The per-part time table of ``iterations`` iterations in the config's last stage (so that
    every term it has is on), after one untimed warm-up iteration."""
    trainer = Trainer(config, data, run, Distributed())
    last = max(i for i, length in enumerate(config.stages) if length > 0)
    trainer.iteration = sum(config.stages[:last])
    trainer.step()
    trainer.profile = Profile()
    for _ in range(iterations):
        trainer.step()
    return trainer.profile.table(iterations)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    config, data, run = configure(args)
    if args.profile is not None:
        with tempfile.TemporaryDirectory(prefix="iep-profile-") as scratch:
            print(profile(config, data, Path(scratch), args.profile))
        return
    assert run is not None  # parse_args asks for --out or --resume
    group = Distributed()
    try:
        if args.resume is None and (run / "checkpoint.pt").exists():
            raise SystemExit(f"{run}: already holds a run; continue it with --resume {run}")
        trainer = Trainer(config, data, run, group)
        if args.resume is not None:
            trainer.load(run / "checkpoint.pt")
        if group.main:
            run.mkdir(parents=True, exist_ok=True)
            write_config(run, config, data)
        trainer.train(args.stop_at, args.time_budget)
    except KeyboardInterrupt:
        sys.exit(130)
    finally:
        group.close()


if __name__ == "__main__":
    main()
