"""The objective as objects (docs/TRAINING.md, "The objective").

Each term declares the step that minimises it (D's or G's), the first stage it is on, its
weight, how often it applies (R1's lazy regularisation) and the intermediate results it reads,
by name; :func:`objective` composes the terms a config turns on. A step computes its
intermediate results once, on first use (``iep_train.train``'s passes), and sums its terms."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

from torch import Tensor

from iep_train import losses
from iep_train.config import TrainConfig


class Phase(Enum):
    """The step that minimises a term."""

    DISCRIMINATOR = "D"
    GENERATOR = "G"


@dataclass(frozen=True)
class Term:
    """One term of the objective: ``weight · loss(*inputs)``, in ``phase``'s step, from
    ``stage`` on, every ``every`` iterations. ``name`` is its key in the logs (and in
    :class:`iep_train.config.LossWeights` where the config weighs it)."""

    name: str
    phase: Phase
    stage: int
    weight: float
    inputs: tuple[str, ...]
    loss: Callable[..., Tensor]
    every: int = 1
    #: The input the loss differentiates by (R1: the judged real meshes), which must then
    #: carry gradients.
    differentiates: str | None = None

    def applies(self, stage: int, iteration: int) -> bool:
        """Whether the term is part of this iteration's loss."""
        return stage >= self.stage and iteration % self.every == 0

    def __call__(self, results: object) -> Tensor:
        """The unweighted term, its inputs read from ``results`` by name."""
        return self.loss(*(getattr(results, name) for name in self.inputs))


def r1_penalty(logits: Tensor, real: Tensor) -> Tensor:
    """:func:`iep_train.losses.r1_penalty` of one judged input."""
    return losses.r1_penalty(logits, [real])


def objective(config: TrainConfig) -> tuple[Term, ...]:
    """The terms ``config`` turns on, in the order they are computed (which fixes the order of
    the random draws some of them make, so a resumed run continues exactly)."""
    D, G = Phase.DISCRIMINATOR, Phase.GENERATOR
    c, w = config, config.weights
    reconstruction = losses.reconstruction_loss
    if c.supervised:
        return (
            Term("supervised", G, 1, 1.0, ("swap", "truth"), reconstruction),
            Term("rec", G, 1, 1.0, ("rec", "pose"), reconstruction),
        )
    dlap = c.use_gan and c.use_dlap
    # StyleGAN2's lazy R1: γ/2 · ‖∇D(real)‖², every r1_every iterations, scaled to match.
    r1 = c.r1_gamma / 2 * c.r1_every
    chosen = [
        (
            c.use_gan,
            Term("d", D, 1, 1.0, ("real_logits", "fake_logits"), losses.discriminator_gan_loss),
        ),
        (c.use_gan, Term("r1", D, 1, r1, ("real_logits", "real"), r1_penalty, c.r1_every, "real")),
        (
            dlap,
            Term("d_lap", D, 2, 1.0, ("real_pairs", "fake_pairs"), losses.discriminator_gan_loss),
        ),
        (
            dlap,
            Term("r1_lap", D, 2, r1, ("real_pairs", "judged"), r1_penalty, c.r1_every, "judged"),
        ),
        (True, Term("rec", G, 1, w.rec, ("rec", "pose_seen"), reconstruction)),
        (c.use_gan, Term("gan_rec", G, 1, w.gan_rec, ("rec_logits",), losses.generator_gan_loss)),
        (c.teacher, Term("teacher", G, 1, w.teacher, ("swap", "teacher_targets"), reconstruction)),
        (
            c.self_supervision,
            Term(
                "self_supervision", G, 1, w.self_supervision, ("swung_rec", "pose"), reconstruction
            ),
        ),
        (
            c.use_gan,
            Term("gan_transfer", G, 2, w.gan_transfer, ("swap_logits",), losses.generator_gan_loss),
        ),
        (
            dlap,
            Term(
                "extrinsic",
                G,
                2,
                w.extrinsic,
                ("dlap", "swap", "refs", "operator", "sample"),
                losses.extrinsic_generator_loss,
            ),
        ),
        (
            c.use_geodesic,
            Term(
                "intrinsic", G, 3, w.intrinsic, ("swap", "geodesic_targets"), losses.intrinsic_loss
            ),
        ),
    ]
    return tuple(term for on, term in chosen if on)
