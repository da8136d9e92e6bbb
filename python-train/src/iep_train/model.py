"""The IEP-GAN networks (paper §3.6, adapted so that any vertex count works).

- :class:`Encoder` E: PointNet, per-vertex 1×1 convolutions 3 → 64 → 128 → P with InstanceNorm
  and ReLU, global max-pool: the global pose code (the reference code keeps a per-vertex code
  and hard-codes 6,890 vertices; the paper's global code lets vertex counts differ).
- :class:`Generator` G: per vertex, [pose code, shape xyz] → SPAdaIN ResBlocks conditioned on
  the shape source's xyz (NPT) and modulated by the pose code → ``2 · tanh`` coordinates.
- :class:`Discriminator` D: PointNet, global pool, two fully connected layers → logit.
- :class:`CooccurrenceDiscriminator` D_Lap: a shared PointNet encoder of patches; the judged
  patch's features, the mean features of reference patches and their absolute difference →
  logit (a plain concatenation was seen not to learn; the difference made it learn).

All vertex tensors are ``[B, N, 3]`` in the normalised frame (see :mod:`iep_train.export`).
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass, replace
from functools import partial
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn
from torch.optim.swa_utils import AveragedModel

if TYPE_CHECKING:
    from iep_train.config import TrainConfig


@dataclass(frozen=True)
class ModelConfig:
    """Widths of the networks."""

    pose_dim: int = 512
    encoder_widths: tuple[int, ...] = (64, 128)
    generator_widths: tuple[int, ...] = (1024, 512, 256)
    discriminator_widths: tuple[int, ...] = (64, 128, 256)
    discriminator_hidden: int = 128

    def as_dict(self) -> dict:
        return asdict(self)


#: The paper's setting.
PAPER = ModelConfig()
#: Small enough to train on a 2-core CPU.
CPU = ModelConfig(
    pose_dim=128,
    encoder_widths=(64, 128),
    generator_widths=(128, 64, 32),
    discriminator_widths=(32, 64, 128),
    discriminator_hidden=64,
)
#: The CPU networks with G twice as wide (and a pose code to match): the capacity step.
CPU_WIDE = replace(CPU, pose_dim=256, generator_widths=(256, 128, 64))
CONFIGS = {"paper": PAPER, "cpu": CPU, "cpu-wide": CPU_WIDE}


def _points_first(v: Tensor) -> Tensor:
    """``[B, N, 3]`` → ``[B, 3, N]`` for 1×1 convolutions."""
    return v.transpose(1, 2)


class Encoder(nn.Module):
    """E: vertices ``[B, N, 3]`` → pose code ``[B, P]``."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        widths = (3, *config.encoder_widths, config.pose_dim)
        for a, b in itertools.pairwise(widths):
            layers += [nn.Conv1d(a, b, 1), nn.InstanceNorm1d(b), nn.ReLU()]
        self.net = nn.Sequential(*layers)

    def forward(self, v: Tensor) -> Tensor:
        return self.net(_points_first(v)).max(dim=2).values


class SPAdaIN(nn.Module):
    """Spatially adaptive instance normalisation: features normalised per instance, then scaled
    and shifted per vertex by affine maps of the shape source's xyz (NPT), plus per channel by
    affine maps of the pose code.

    The pose-code terms are ours: with a global code (the same for every vertex), a code that
    only enters concatenated to the xyz is a per-channel constant after the first 1×1
    convolution, which instance normalisation subtracts away, so G would ignore the pose. Here
    the code modulates every normalisation, as AdaIN styles do."""

    def __init__(self, channels: int, pose_dim: int) -> None:
        super().__init__()
        self.norm = nn.InstanceNorm1d(channels, affine=False)
        self.gamma = nn.Conv1d(3, channels, 1)
        self.beta = nn.Conv1d(3, channels, 1)
        self.pose_gamma = nn.Linear(pose_dim, channels)
        self.pose_beta = nn.Linear(pose_dim, channels)

    def forward(self, x: Tensor, shape: Tensor, z: Tensor) -> Tensor:
        gamma = self.gamma(shape) + self.pose_gamma(z).unsqueeze(2)
        beta = self.beta(shape) + self.pose_beta(z).unsqueeze(2)
        return self.norm(x) * gamma + beta


class SPAdaINResBlock(nn.Module):
    """Two SPAdaIN → ReLU → 1×1 convolution steps and a skip connection (a learned one where
    the width changes)."""

    def __init__(self, channels_in: int, channels_out: int, pose_dim: int) -> None:
        super().__init__()
        self.norm1 = SPAdaIN(channels_in, pose_dim)
        self.conv1 = nn.Conv1d(channels_in, channels_in, 1)
        self.norm2 = SPAdaIN(channels_in, pose_dim)
        self.conv2 = nn.Conv1d(channels_in, channels_out, 1)
        self.skip_norm = SPAdaIN(channels_in, pose_dim)
        self.skip_conv = nn.Conv1d(channels_in, channels_out, 1)

    def forward(self, x: Tensor, shape: Tensor, z: Tensor) -> Tensor:
        y = self.conv1(torch.relu(self.norm1(x, shape, z)))
        y = self.conv2(torch.relu(self.norm2(y, shape, z)))
        return y + self.skip_conv(torch.relu(self.skip_norm(x, shape, z)))


class Generator(nn.Module):
    """G: pose code ``[B, P]`` and shape source ``[B, M, 3]`` → the shape source re-posed,
    ``[B, M, 3]``."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        widths, p = config.generator_widths, config.pose_dim
        self.inp = nn.Conv1d(p + 3, widths[0], 1)
        self.blocks = nn.ModuleList(
            [SPAdaINResBlock(a, b, p) for a, b in itertools.pairwise(widths)]
        )
        self.out_norm = SPAdaIN(widths[-1], p)
        self.out = nn.Conv1d(widths[-1], 3, 1)

    def forward(self, z: Tensor, shape: Tensor) -> Tensor:
        s = _points_first(shape)
        code = z.unsqueeze(2).expand(-1, -1, s.shape[2])
        x = self.inp(torch.cat([code, s], dim=1))
        for block in self.blocks:
            x = block(x, s, z)
        x = self.out(torch.relu(self.out_norm(x, s, z)))
        return (2.0 * torch.tanh(x)).transpose(1, 2)


class PointNetFeatures(nn.Module):
    """Per-point 1×1 convolutions with LeakyReLU, then a global max-pool: ``[B, N, 3]`` →
    ``[B, C]``."""

    def __init__(self, widths: tuple[int, ...]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for a, b in itertools.pairwise((3, *widths)):
            layers += [nn.Conv1d(a, b, 1), nn.LeakyReLU(0.2)]
        self.net = nn.Sequential(*layers)

    def forward(self, v: Tensor) -> Tensor:
        return self.net(_points_first(v)).max(dim=2).values


class Discriminator(nn.Module):
    """D: a mesh's vertices ``[B, N, 3]`` → realness logit ``[B]``."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.features = PointNetFeatures(config.discriminator_widths)
        self.head = nn.Sequential(
            nn.Linear(config.discriminator_widths[-1], config.discriminator_hidden),
            nn.LeakyReLU(0.2),
            nn.Linear(config.discriminator_hidden, 1),
        )

    def forward(self, v: Tensor) -> Tensor:
        return self.head(self.features(v)).squeeze(1)


class CooccurrenceDiscriminator(nn.Module):
    """D_Lap: judged patches ``[B, K, 3]`` against reference patches ``[B, R, K, 3]`` (patches
    of Laplacian smoothings of the pose source) → logit ``[B]``: do they come from one pose?"""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        width = config.discriminator_widths[-1]
        self.features = PointNetFeatures(config.discriminator_widths)
        self.head = nn.Sequential(
            nn.Linear(3 * width, config.discriminator_hidden),
            nn.LeakyReLU(0.2),
            nn.Linear(config.discriminator_hidden, 1),
        )

    def forward(self, judged: Tensor, references: Tensor) -> Tensor:
        b, r, k, _ = references.shape
        f = self.features(judged)
        refs = self.features(references.reshape(b * r, k, 3)).reshape(b, r, -1).mean(dim=1)
        return self.head(torch.cat([f, refs, (f - refs).abs()], dim=1)).squeeze(1)


# --- what training holds -----------------------------------------------------------------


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
