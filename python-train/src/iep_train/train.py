"""Training IEP-GAN (docs/TRAINING.md: the objective, the configs, the switches).

    python -m iep_train.train --config cpu --data DATA --out runs/NAME
    python -m iep_train.train --resume runs/NAME
    torchrun --nproc_per_node 2 -m iep_train.train --config cpu --data DATA --out runs/NAME

Three stages, their lengths in the config: (1) reconstruction ``G(E(x), x) ≈ x`` with its GAN
loss; (2) plus the swap ``G(E(x¹), x²)``, its GAN loss and the extrinsic (co-occurrence) loss;
(3) plus the intrinsic (regional geodesic) loss, re-ranked every iteration. Unsupervised: the
training data are read with ``labels=False``; the ground-truth file is never opened (FAUST,
DFAUST and labelled OBJ folders: labels choose the training split, and no loss sees them). The
``--supervised`` switch trains the NPT-style reference instead (``‖G(E(x¹), x²) − y‖²`` against
the ground-truth pair ``y``), the one path that reads labels; its runs say so in their config.

``--teacher`` adds the geometric teacher, which needs no labels either: training meshes share
one topology, so the correspondence transfer ``T(x¹, x²)`` (``iep_geom``) of each random pair
is a pseudo-target, ``‖G(E(x¹′), x²) − T(x¹, x²)‖²``, with ``x¹′`` the pose source's vertices
in a random order and a random subset of them (half to all), so that the pose code never
leans on the vertex order; with ``--resample``, E's pose sources and G's shape sources are
random surface samples instead (1,000–10,000 points of varying density), the teacher's
targets carried to G's samples by the same barycentric weights; with ``--topologies``, G's
shape sources are the vertices of one of several topologies of the training surface (its own,
decimations, remeshings: :mod:`iep_train.data.retopology`), carried the same way.
``--self-supervision`` adds ``‖G(E(x), swung(x)) − x‖²``, with ``swung(x)`` x's extremities
turned by ARAP (:mod:`iep_train.self_supervision`), no label either. ``--no-gan`` drops both
discriminators and their terms. D_Lap judges 60 Poisson-disk points over the whole smoothed mesh
(``--dlap-patches``: four local patches instead).

A run folder holds ``config.json`` (the full config, written at the start), ``checkpoint.pt``
(written atomically every ``checkpoint_every`` iterations, at the end and on Ctrl-C or
SIGTERM: every network, optimiser, EMA and RNG state, so ``--resume`` continues exactly) and
``tensorboard/`` (scalars). Under ``torchrun`` each process trains on its own batches and the
gradients are averaged with ``all_reduce`` (gloo on CPU, NCCL on CUDA): see
:mod:`iep_train.distributed`."""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import iep_geom
import numpy as np
import torch
from torch import Tensor
from tqdm import tqdm

from iep_train import losses
from iep_train.atomic import atomic_path
from iep_train.config import Sampling, TrainConfig, configure, parse_args, write_config
from iep_train.data import bounding_box_centre
from iep_train.data.batches import Batches, at
from iep_train.data.layouts import DataSpec
from iep_train.distributed import Distributed
from iep_train.model import CONFIGS, Networks
from iep_train.objective import Phase, Term, objective
from iep_train.passes import DiscriminatorPass, GeneratorPass, Step, frozen
from iep_train.profile import Profile
from iep_train.self_supervision import find_extremities, swing
from iep_train.signals import stop_requests

#: Bumped when a checkpoint's contents change.
CHECKPOINT_FORMAT = 1


class Trainer:
    """One run: the networks, the data, the schedule, and one method per step."""

    def __init__(self, config: TrainConfig, data: DataSpec, run: Path, group: Distributed) -> None:
        self.config, self.data, self.run, self.group = config, data.resolved(), Path(run), group
        self.model_config = CONFIGS[config.model]
        torch.manual_seed(config.seed)
        self.nets = Networks.create(config, self.model_config, group.device)
        group.broadcast([self.nets.encoder, self.nets.generator])
        group.broadcast([self.nets.discriminator, self.nets.dlap])
        self.batches = Batches(self.data, config, group.rank, group.device)
        self.operator = losses.smoothing_operator(self.batches.meshes_raw[0], self.batches.faces)
        self.operator = self.operator.to(group.device)
        # The intrinsic loss's graph: built once, every shape source is a pose of it.
        self.geodesic_graph = iep_geom.GeodesicGraph(self.batches.meshes_raw[0], self.batches.faces)
        if config.self_supervision:
            self.extremities = find_extremities(self.batches.meshes_raw[0], self.batches.faces)
        self.terms = objective(config)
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
            "data": str(self.data.path),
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
            with atomic_path(path) as tmp:
                torch.save(state, tmp)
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
        """One iteration: D's step where the objective has D terms this iteration, then G's,
        then the EMA networks. Returns every applied term, unweighted."""
        part = self.profile.part
        with part("iteration"):
            with part("batch"):
                step = Step(self, *self.batches.draw())
            applied = [t for t in self.terms if t.applies(step.stage, self.iteration)]
            d_terms = [t for t in applied if t.phase is Phase.DISCRIMINATOR]
            logs = {}
            if d_terms:
                with part("D and D_Lap step"):
                    logs = self.discriminator_step(step, d_terms)
            g_terms = [t for t in applied if t.phase is Phase.GENERATOR]
            logs |= self.generator_step(step, g_terms)
            with part("EMA"):
                self.nets.ema_encoder.update_parameters(self.nets.encoder)
                self.nets.ema_generator.update_parameters(self.nets.generator)
        return logs

    def discriminator_step(self, step: Step, terms: list[Term]) -> dict[str, float]:
        n = self.nets
        differentiated = {t.differentiates for t in terms if t.differentiates is not None}
        results = DiscriminatorPass(self, step, differentiated)
        values = {t.name: t(results) for t in terms}
        loss = sum(t.weight * values[t.name] for t in terms)
        n.d_optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.group.average_gradients([*n.discriminator.parameters(), *n.dlap.parameters()])
        n.d_optimiser.step()
        return {k: v.item() for k, v in values.items()}

    def generator_step(self, step: Step, terms: list[Term]) -> dict[str, float]:
        n = self.nets
        with frozen(n.discriminator, n.dlap):
            results = GeneratorPass(self, step)
            values = {t.name: t(results) for t in terms}
            self._generator_update(sum(t.weight * values[t.name] for t in terms))
        return {k: v.item() for k, v in values.items()}

    def _generator_update(self, loss: Tensor) -> None:
        n = self.nets
        with self.profile.part("G backward and update"):
            n.g_optimiser.zero_grad(set_to_none=True)
            loss.backward()
            self.group.average_gradients([*n.encoder.parameters(), *n.generator.parameters()])
            n.g_optimiser.step()

    def teacher_pose_sources(self, pose: Tensor) -> Tensor:
        """What E sees of the pose sources under the teacher (see :class:`Sampling`): random
        surface samples; half the time those and else a random half to all of one topology's
        vertices in a random order; or their vertices in a random order, a random half to all
        of them (a ``subsample_fraction`` of them when subsampling)."""
        c, batches = self.config, self.batches
        topologies = c.sampling is Sampling.TOPOLOGIES
        if c.sampling is Sampling.RESAMPLE or (topologies and batches.rng.random() < 0.5):
            return at(pose, batches.surface_samples(*c.resample_points))
        if topologies:
            return at(pose, batches.retopology(0.5, 1))
        subsample = c.sampling is Sampling.SUBSAMPLE
        fraction = c.subsample_fraction if subsample else (0.5, 1)
        return pose[:, batches.vertex_subset(*fraction)]

    def generator_points(self) -> Callable[[Tensor], Tensor]:
        """What G sees of this iteration's meshes ``[B, N, 3]`` (and where its per-vertex
        losses are read, see :class:`Sampling`): every vertex, one random subset of them,
        random surface samples, or the vertices of one of the surface's topologies (so that a
        per-vertex quantity, the teacher's targets included, carries over exactly)."""
        c, batches = self.config, self.batches
        if c.sampling is Sampling.RESAMPLE:
            where = batches.surface_samples(*c.resample_points)
            return lambda meshes: at(meshes, where)
        if c.sampling is Sampling.TOPOLOGIES:
            topology = batches.retopology()
            return lambda meshes: at(meshes, topology)
        if c.sampling is Sampling.SUBSAMPLE:
            keep = batches.vertex_subset(*c.subsample_fraction)
            return lambda meshes: meshes[:, keep]
        return lambda meshes: meshes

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

    def geodesic_targets(self, swap: Tensor, shape: Tensor) -> losses.GeodesicTargets:
        """The intrinsic loss's targets for each swapped mesh against its shape source, on
        patches re-ranked from this iteration's output."""
        c = self.config
        return losses.geodesic_targets(
            self.geodesic_graph,
            swap.detach().cpu().numpy(),
            shape.cpu().numpy(),
            seeds=c.intrinsic_seeds,
            k=c.intrinsic_patch_size,
            rng=None if c.adaptive_seeds else self.batches.rng,
        )

    # --- the loop --------------------------------------------------------------------------

    def train(self, stop_at: int | None = None, budget_s: float | None = None) -> None:
        """Trains to the end of the schedule (or to iteration ``stop_at``, or until ``budget_s``
        seconds have passed: every process stops at the same iteration), checkpointing every
        ``checkpoint_every`` iterations, at the end, and on Ctrl-C or SIGTERM."""
        end = min(self.config.iterations, stop_at or self.config.iterations)
        writer = None
        if self.group.main:
            try:
                from torch.utils.tensorboard import SummaryWriter

                writer = SummaryWriter(self.run / "tensorboard")
            except ImportError:  # a machine whose torch came alone (scripts/train-gpu.sh)
                print("tensorboard is not installed: no scalars are written", file=sys.stderr)
        bar = tqdm(
            total=end,
            initial=self.iteration,
            desc=self.run.name,
            disable=not self.group.main,
            dynamic_ncols=True,
        )

        def report(logs: dict[str, float]) -> None:
            stage = 0 if self.config.supervised else self.config.stage(self.iteration - 1)
            bar.set_postfix({"stage": stage, **{k: f"{v:.4g}" for k, v in logs.items()}})
            if writer is not None:
                for key, value in logs.items():
                    writer.add_scalar(f"loss/{key}", value, self.iteration)

        logs: dict[str, float] = {}
        # Ctrl-C and SIGTERM only ask: the loop stops between iterations, so that a checkpoint
        # never holds half an iteration's updates, and every process stops at the same one.
        start = time.monotonic()
        try:
            with stop_requests() as stop:
                while self.iteration < end:
                    # One gather an iteration for both: whether a process was asked to stop,
                    # and whether the time budget is spent (an iteration of the paper networks
                    # on a CPU takes seconds, so the budget is looked at before every one).
                    spent = budget_s is not None and time.monotonic() - start > budget_s
                    flags = self.group.gather((stop.asked, spent))
                    asked, over = any(a for a, _ in flags), any(s for _, s in flags)
                    if asked:
                        self.save()
                        bar.close()
                        where = f"{self.run / 'checkpoint.pt'} at iteration {self.iteration}"
                        print(f"\ninterrupted: {where}", file=sys.stderr)
                        raise KeyboardInterrupt
                    if over:
                        if logs and self.iteration % self.config.log_every:
                            report(logs)  # the losses the run stopped at
                        break
                    logs = self.step()
                    self.iteration += 1
                    bar.update()
                    if self.iteration % self.config.log_every == 0 or self.iteration == end:
                        report(logs)
                    if self.iteration % self.config.checkpoint_every == 0:
                        self.save()
        finally:
            if writer is not None:
                writer.close()
        bar.close()
        self.group.check_in_sync(self.nets.generator, "G")
        self.save()


def profile(config: TrainConfig, data: DataSpec, run: Path, iterations: int) -> str:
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
    args = parse_args(argv, __doc__)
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
