"""The IEP-GAN losses (docs/TRAINING.md, "The objective").

All geometry comes from ``iep_geom``; what must carry a gradient to G (smoothing of the fake
branch, path lengths on G's output) is done in torch with matrices ``iep_geom`` builds. The
reference code's bugs are not copied: its co-occurrence discriminator got no gradient to G
(its patches were made in numpy from detached tensors), and its geodesic loss compared the
diagonal ``gt[idx, idx]`` of the last patch only; here every pair of every patch counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import iep_geom
import numpy as np
import scipy.sparse as sp
import torch
import torch.nn.functional as F
from torch import Tensor

from iep_train.model import CooccurrenceDiscriminator

# --- reconstruction and adversarial -------------------------------------------------------


def reconstruction_loss(output: Tensor, target: Tensor) -> Tensor:
    """``‖x − G(E(x), x)‖²``, the mean squared vertex error."""
    return ((output - target) ** 2).sum(dim=-1).mean()


def generator_gan_loss(fake_logits: Tensor) -> Tensor:
    """The non-saturating generator loss ``softplus(−D(fake))``."""
    return F.softplus(-fake_logits).mean()


def discriminator_gan_loss(real_logits: Tensor, fake_logits: Tensor) -> Tensor:
    """``softplus(−D(real)) + softplus(D(fake))``."""
    return F.softplus(-real_logits).mean() + F.softplus(fake_logits).mean()


def r1_penalty(real_logits: Tensor, real_inputs: list[Tensor]) -> Tensor:
    """R1: the squared gradient norm of D's output at real inputs (which must require grad)."""
    grads = torch.autograd.grad(real_logits.sum(), real_inputs, create_graph=True)
    return sum(g.pow(2).flatten(1).sum(dim=1).mean() for g in grads)


# --- the extrinsic (co-occurrence) loss ---------------------------------------------------


def smoothing_operator(v: np.ndarray, f: np.ndarray) -> Tensor:
    """``D⁻¹ L`` of ``iep_geom.uniform_laplacian`` as a sparse torch matrix: one smoothing step
    is ``x ← x + λ (D⁻¹ L) x`` (the mean of the one-ring minus x)."""
    lap = iep_geom.uniform_laplacian(v, f)
    degree = -lap.diagonal()
    step = sp.diags(1.0 / np.where(degree > 0, degree, 1.0)) @ lap
    coo = step.tocoo()
    indices = torch.from_numpy(np.vstack([coo.row, coo.col]).astype(np.int64))
    values = torch.from_numpy(coo.data).float()
    return torch.sparse_coo_tensor(indices, values, coo.shape, check_invariants=True)


def smooth(x: Tensor, operator: Tensor, iterations: int, lam: float = 0.5) -> Tensor:
    """Differentiable Laplacian smoothing of ``x [B, N, 3]`` (the same step as
    ``iep_geom.smooth``), so that gradients reach whatever made ``x``. The batch is smoothed
    as one ``[N, 3B]`` matrix: one sparse product per step."""
    b, n, _ = x.shape
    y = x.transpose(0, 1).reshape(n, 3 * b)
    for _ in range(iterations):
        y = y + lam * torch.sparse.mm(operator, y)
    return y.reshape(n, b, 3).transpose(0, 1)


def poisson_disk_vertices(v: np.ndarray, radius: float, rng: np.random.Generator) -> np.ndarray:
    """Vertices at least ``radius`` apart (Euclidean), by dart throwing over a random order: a
    vertex is kept unless an earlier kept one lies within ``radius``. Each kept vertex rules
    out its neighbourhood in one vectorised step, so the loop runs once per kept vertex."""
    order = rng.permutation(len(v))
    alive = np.ones(len(v), dtype=bool)
    chosen: list[int] = []
    while alive.any():
        i = order[np.argmax(alive[order])]  # the first vertex in order not yet ruled out
        chosen.append(int(i))
        alive &= np.linalg.norm(v - v[i], axis=1) >= radius
        alive[i] = False
    return np.array(chosen, dtype=np.int64)


def poisson_disk_sample(
    v: np.ndarray, f: np.ndarray, count: int, rng: np.random.Generator
) -> np.ndarray:
    """``count`` vertices spread over the whole surface: :func:`poisson_disk_vertices` with a
    radius of about the spacing of ``count`` points over the mesh's area, shrunk until the
    throw yields at least ``count``, then the first ``count`` of the throw's random order."""
    area = iep_geom.mass_matrix(v, f).diagonal().sum()  # the lumped masses sum to the area
    radius = float(np.sqrt(area / count))
    while len(chosen := poisson_disk_vertices(v, radius, rng)) < count:
        radius *= 0.8
    return chosen[:count]


def patch_indices(v: np.ndarray, f: np.ndarray, centres: np.ndarray, k: int) -> np.ndarray:
    """``[C, k]`` vertex indices of the k nearest vertices (by edge-graph distance) of each
    centre."""
    graph = iep_geom.GeodesicGraph(v, f)
    return np.stack([graph.patch(int(c), k) for c in centres])


def centred_patches(x: Tensor, indices: np.ndarray) -> Tensor:
    """``[B, C, k, 3]`` point sets of ``x [B, N, 3]``, each centred on its mean and scaled to
    unit RMS radius, so that D_Lap judges the shape of a pose, not position or body size."""
    p = x[:, torch.from_numpy(indices)]
    p = p - p.mean(dim=2, keepdim=True)
    return p / p.pow(2).sum(dim=-1).mean(dim=2, keepdim=True).sqrt().unsqueeze(-1).clamp_min(1e-8)


@dataclass(frozen=True)
class ExtrinsicSample:
    """One draw of D_Lap's inputs: smoothing iteration counts (the judged mesh's and the
    references') and the vertex indices of the point sets it judges: ``[1, P]`` for one
    whole-mesh Poisson-disk set, ``[C, k]`` for C local patches."""

    judged_iterations: int
    reference_iterations: tuple[int, ...]
    indices: np.ndarray


def draw_extrinsic(
    v: np.ndarray,
    f: np.ndarray,
    rng: np.random.Generator,
    references: int = 3,
    points: int | None = 60,
    patches: int = 4,
    k: int = 64,
    max_iterations: int = iep_geom.MAX_SMOOTHING_ITERATIONS,
) -> ExtrinsicSample:
    """Random smoothing counts from ``1..=max_iterations`` and either ``points`` Poisson-disk
    vertices over the whole mesh (the reference code's D_Lap input, which keeps the body's
    layout) or, with ``points=None``, ``patches`` local patches of ``k`` vertices around
    Poisson-disk centres (where a piece of thigh looks alike in every pose)."""
    if points is not None:
        indices = poisson_disk_sample(v, f, points, rng)[None]
    else:
        extent = float((v.max(axis=0) - v.min(axis=0)).max())
        centres = poisson_disk_vertices(v, extent / 4, rng)[:patches]
        indices = patch_indices(v, f, centres, k)
    counts = rng.integers(1, max_iterations + 1, size=references + 1)
    return ExtrinsicSample(int(counts[0]), tuple(int(c) for c in counts[1:]), indices)


def reference_patches(pose_source: Tensor, operator: Tensor, sample: ExtrinsicSample) -> Tensor:
    """``[B, C, R, k, 3]``: the sample's patches of each reference smoothing of the pose
    source, computed once per iteration and shared by D_Lap's real, fake and G terms."""
    return torch.stack(
        [
            centred_patches(smooth(pose_source, operator, n), sample.indices)
            for n in sample.reference_iterations
        ],
        dim=2,
    )


def cooccurrence_logits(
    d_lap: CooccurrenceDiscriminator,
    judged: Tensor,
    references: Tensor,
    operator: Tensor,
    sample: ExtrinsicSample,
) -> Tensor:
    """D_Lap's logits ``[B · C]``: patches of a smoothing of ``judged`` against the same
    patches of smoothings of the pose source (:func:`reference_patches`), one logit per
    patch."""
    b, c, k = judged.shape[0], *sample.indices.shape
    judged_p = centred_patches(smooth(judged, operator, sample.judged_iterations), sample.indices)
    return d_lap(judged_p.reshape(b * c, k, 3), references.reshape(b * c, -1, k, 3))


def extrinsic_generator_loss(
    d_lap: CooccurrenceDiscriminator,
    fake: Tensor,
    references: Tensor,
    operator: Tensor,
    sample: ExtrinsicSample,
) -> Tensor:
    """The extrinsic loss for G: the swapped mesh's smoothed patches must pass for the pose
    source's own (non-saturating); its gradient reaches G through the differentiable
    smoothing."""
    return generator_gan_loss(cooccurrence_logits(d_lap, fake, references, operator, sample))


# --- the intrinsic (regional geodesic) loss ------------------------------------------------


@dataclass(frozen=True)
class GeodesicTargets:
    """For a batch of shape sources: the shortest-path trees of their top-ranked patches (every
    pair's path inside its patch, from ``iep_geom``) and each path's length on its shape source."""

    trees: iep_geom.PathTrees
    links: Tensor  # [L, 2], into the batch's vertices flattened to [B·N]
    lengths: Tensor  # [B, P]


def geodesic_targets(
    graph: iep_geom.GeodesicGraph,
    outputs: np.ndarray,
    shapes: np.ndarray,
    seeds: int = iep_geom.DEFAULT_SEEDS,
    k: int = iep_geom.DEFAULT_PATCH_SIZE,
    rng: np.random.Generator | None = None,
) -> GeodesicTargets:
    """Re-ranks each pair with ``distortion_ranking_pair(output, shape)``, takes the top
    ``seeds`` vertices (or, given ``rng``, random ones: the paper's ablation), and builds their
    patches' shortest-path trees on the shape sources ``[B, N, 3]`` (poses of ``graph``'s
    topology), all patches of the batch in one parallel call."""
    n = graph.vertex_count
    if rng is None:
        top = [
            iep_geom.top_n(graph.distortion_ranking_pair(o, s), seeds)
            for o, s in zip(outputs, shapes, strict=True)
        ]
    else:
        top = [rng.choice(n, size=seeds, replace=False) for _ in shapes]
    trees = graph.path_trees(shapes, np.stack(top), k)
    return GeodesicTargets(
        trees,
        torch.from_numpy(trees.links),
        torch.from_numpy(trees.targets).view(len(shapes), -1),
    )


class _RelativePathError(torch.autograd.Function):
    """Each mesh's intrinsic loss from the lengths of the trees' links: the paths measured
    down the trees and compared with their targets in ``iep_geom``, the gradient sent back up
    the trees there too, so that no per-pair array passes through torch."""

    @staticmethod
    def forward(
        ctx: torch.autograd.function.FunctionCtx, links: Tensor, trees: iep_geom.PathTrees
    ) -> Tensor:
        paths = trees.path_lengths(links.detach().float().cpu().numpy())
        ctx.trees, ctx.paths = trees, paths  # type: ignore[attr-defined]
        return torch.from_numpy(trees.relative_error(paths)).to(links.device)

    @staticmethod
    def backward(ctx: torch.autograd.function.FunctionCtx, grad: Tensor) -> tuple[Tensor, None]:
        trees, paths = ctx.trees, ctx.paths  # type: ignore[attr-defined]
        links = trees.relative_error_backward(paths, grad.detach().float().cpu().numpy())
        return torch.from_numpy(links).to(grad.device), None


def link_lengths(output: Tensor, targets: GeodesicTargets) -> Tensor:
    """The lengths on ``output [B, N, 3]`` of the trees' links, ``[L]``, differentiably."""
    flat = output.reshape(-1, 3)
    e = targets.links.to(output.device)
    return (flat[e[:, 0]] - flat[e[:, 1]]).norm(dim=-1)


def intrinsic_loss(output: Tensor, targets: GeodesicTargets) -> Tensor:
    """Mean over the batch of: mean |path length on ``output [B, N, 3]`` − geodesic on the
    shape source| over every pair of every patch, relative to the mean geodesic; 0 for an
    isometry of each shape source."""
    return _RelativePathError.apply(link_lengths(output, targets), targets.trees).mean()
