"""One iteration's intermediate results, computed once and on first use: the inputs D's and
G's steps share (:class:`Step`), what D's terms read (:class:`DiscriminatorPass`) and what
G's terms read (:class:`GeneratorPass`); the terms themselves are :mod:`iep_train.objective`'s,
which names these results as their inputs."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import cached_property
from typing import TYPE_CHECKING

import torch
from torch import Tensor

from iep_train import losses

if TYPE_CHECKING:
    from iep_train.train import Trainer


class Step:
    """One iteration's inputs, shared by D's and G's steps: the batch, its stage, and D_Lap's
    sample and reference patches, drawn on first use."""

    def __init__(self, trainer: Trainer, pose: Tensor, shape: Tensor, truth: Tensor) -> None:
        self.trainer, self.pose, self.shape, self.truth = trainer, pose, shape, truth
        self.stage = trainer.config.stage(trainer.iteration)

    @cached_property
    def sample(self) -> losses.ExtrinsicSample:
        c, batches = self.trainer.config, self.trainer.batches
        return losses.draw_extrinsic(
            batches.meshes_raw[0],
            batches.faces,
            batches.rng,
            references=c.extrinsic_references,
            points=c.extrinsic_points,
            patches=c.extrinsic_patches,
            k=c.extrinsic_patch_size,
            max_iterations=c.max_smoothing,
        )

    @cached_property
    def refs(self) -> Tensor:
        with torch.no_grad():
            return losses.reference_patches(self.pose, self.trainer.operator, self.sample)


class DiscriminatorPass:
    """What D's step's terms read, each computed on first use: G's fakes (no gradient), and
    D's and D_Lap's logits of real and fake meshes."""

    def __init__(self, trainer: Trainer, step: Step, differentiated: set[str]) -> None:
        self.nets, self.operator, self.step = trainer.nets, trainer.operator, step
        self.differentiated = differentiated

    @cached_property
    def fakes(self) -> list[Tensor]:
        n, step = self.nets, self.step
        with torch.no_grad():
            code = n.encoder(step.pose)
            fakes = [n.generator(code, step.pose)]
            if step.stage >= 2:
                fakes.append(n.generator(code, step.shape))
        return fakes

    def judged_real(self, name: str) -> Tensor:
        return self.step.pose.detach().requires_grad_(name in self.differentiated)

    @cached_property
    def real(self) -> Tensor:
        return self.judged_real("real")

    @cached_property
    def judged(self) -> Tensor:
        return self.judged_real("judged")

    @cached_property
    def real_logits(self) -> Tensor:
        return self.nets.discriminator(self.real)

    @cached_property
    def fake_logits(self) -> Tensor:
        return self.nets.discriminator(torch.cat(self.fakes))

    def pairs(self, meshes: Tensor) -> Tensor:
        step = self.step
        return losses.cooccurrence_logits(
            self.nets.dlap, meshes, step.refs, self.operator, step.sample
        )

    @cached_property
    def real_pairs(self) -> Tensor:
        return self.pairs(self.judged)

    @cached_property
    def fake_pairs(self) -> Tensor:
        return self.pairs(self.fakes[1])


class GeneratorPass:
    """What G's step's terms read, each computed on first use: the pose code, G's
    reconstruction and swap (on what G sees of the sources), D's logits of them, and the
    label-free targets."""

    def __init__(self, trainer: Trainer, step: Step) -> None:
        self.trainer, self.step = trainer, step
        self.nets, self.operator = trainer.nets, trainer.operator
        self.pose, self.shape, self.truth = step.pose, step.shape, step.truth
        teacher = trainer.config.teacher
        self.code = self.nets.encoder(
            trainer.teacher_pose_sources(self.pose) if teacher else self.pose
        )
        # G re-poses what it sees of the sources (all their vertices, a subset of them, or
        # surface samples), and each per-vertex loss reads the same points.
        self.seen = trainer.generator_points()
        self.pose_seen = self.seen(self.pose)
        self.dlap = self.nets.dlap

    @property
    def sample(self) -> losses.ExtrinsicSample:
        return self.step.sample

    @property
    def refs(self) -> Tensor:
        return self.step.refs

    @cached_property
    def rec(self) -> Tensor:
        return self.nets.generator(self.code, self.pose_seen)

    @cached_property
    def rec_logits(self) -> Tensor:
        return self.nets.discriminator(self.rec)

    @cached_property
    def swap(self) -> Tensor:
        return self.nets.generator(self.code, self.seen(self.shape))

    @cached_property
    def swap_logits(self) -> Tensor:
        return self.nets.discriminator(self.swap)

    @cached_property
    def teacher_targets(self) -> Tensor:
        with self.trainer.profile.part("teacher targets (iep_geom)"):
            return self.seen(self.trainer.teacher_targets(self.pose, self.shape))

    @cached_property
    def swung_rec(self) -> Tensor:
        with self.trainer.profile.part("swung pose sources (iep_geom)"):
            swung = self.trainer.swung(self.pose)
        return self.nets.generator(self.code, swung)

    @cached_property
    def geodesic_targets(self) -> losses.GeodesicTargets:
        with self.trainer.profile.part("intrinsic loss (geodesic targets)"):
            return self.trainer.geodesic_targets(self.swap, self.shape)


@contextmanager
def frozen(*modules: torch.nn.Module) -> Iterator[None]:
    """``modules``' parameters without gradients for the block (D's and D_Lap's during G's
    step: G's backward then stops at their inputs)."""
    parameters = [p for m in modules for p in m.parameters() if p.requires_grad]
    for p in parameters:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in parameters:
            p.requires_grad_(True)
