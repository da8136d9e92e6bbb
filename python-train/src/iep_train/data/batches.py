"""Training batches: the training meshes in the model's frame and random pose / shape source
pairs drawn from them."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from iep_train.config import Sampling, TrainConfig
from iep_train.data import bounding_box_centre
from iep_train.data.layouts import DataSpec, training_set
from iep_train.data.retopology import Retopology, retopologies


def normalisation_scale(meshes: np.ndarray) -> float:
    """The model's scale for meshes ``[S, N, 3]``: half the set's largest bounding-box extent."""
    extent = meshes.max(axis=1) - meshes.min(axis=1)
    return float(extent.max() / 2)


def normalise(meshes: np.ndarray) -> tuple[Tensor, float]:
    """Meshes ``[S, N, 3]`` centred on their bounding-box centres and divided by the set's scale
    (half its largest extent): the frame the exported model works in. Returns them and the
    scale."""
    scale = normalisation_scale(meshes)
    centred = (meshes - bounding_box_centre(meshes)) / scale
    return torch.from_numpy(centred.astype(np.float32)), scale


class Batches:
    """Random pose / shape source batches from the training meshes (and, for the supervised
    reference, the ground-truth pairs), from a seeded numpy generator."""

    def __init__(
        self, data: DataSpec, config: TrainConfig, rank: int, device: torch.device
    ) -> None:
        dataset = training_set(data, labels=config.supervised)
        self.faces = dataset.faces
        self.meshes_raw = np.stack([dataset.vertices(i) for i in range(len(dataset))])
        meshes, self.scale = normalise(self.meshes_raw)
        self.meshes = meshes.to(device)
        # The first training mesh's face areas and centroids, the weights surface samples start
        # from (the topology's, so computed once).
        corners = meshes[0].numpy().astype(np.float64)[self.faces]
        edges = corners[:, 1:] - corners[:, :1]
        self.face_areas = np.linalg.norm(np.cross(edges[:, 0], edges[:, 1]), axis=1)
        self.face_centroids = corners.mean(axis=1)
        self.rng = np.random.default_rng([config.seed, rank])
        #: With ``Sampling.TOPOLOGIES``: the training surface's topologies, its own first.
        self.retopologies: list[Retopology] = []
        if config.sampling is Sampling.TOPOLOGIES:
            self.retopologies = retopologies(meshes[0].numpy(), self.faces, config.seed)
        self.batch_size = config.batch_size
        self.pairs: dict[tuple[int, str], int] = {}
        if config.supervised:
            self.subjects, self.poses = dataset.subjects, dataset.poses
            self.pairs = {
                (s, p): i
                for i, (s, p) in enumerate(zip(dataset.subjects, dataset.poses, strict=True))
            }

    def vertex_subset(self, low: float, high: float) -> Tensor:
        """One random subset of the topology's vertices in a random order, for every mesh of a
        batch at once: between ``low`` and ``high`` of them (fractions). Returns their indices,
        ``int64[m]``."""
        n = self.meshes.shape[1]
        keep = int(self.rng.integers(int(low * n), int(high * n) + 1))
        return torch.from_numpy(self.rng.permutation(n)[:keep]).to(self.meshes.device)

    def surface_samples(self, low: int, high: int) -> tuple[Tensor, Tensor]:
        """A random point set on the training topology's surface, for every mesh of a batch at
        once: between ``low`` and ``high`` points, each a face and barycentric weights, drawn
        with a density that varies across the body (the faces' areas on the first training mesh
        times ``exp(σ ⟨u, centroid⟩)`` for a random direction ``u`` and ``σ`` in [0, 2]). Returns
        the corner vertices ``int64[m, 3]`` and weights ``float32[m, 3]`` for :func:`at`."""
        f = self.faces
        u = self.rng.normal(size=3)
        tilt = self.rng.uniform(0, 2) * self.face_centroids @ (u / np.linalg.norm(u))
        weight = self.face_areas * np.exp(tilt - tilt.max())
        count = int(self.rng.integers(low, high + 1))
        chosen = self.rng.choice(len(f), count, p=weight / weight.sum())
        r1, r2 = np.sqrt(self.rng.random(count)), self.rng.random(count)
        bary = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)
        device = self.meshes.device
        return (
            torch.from_numpy(f[chosen].astype(np.int64)).to(device),
            torch.from_numpy(bary.astype(np.float32)).to(device),
        )

    def retopology(self, low: float = 1, high: float = 1) -> tuple[Tensor, Tensor]:
        """The vertices of one of the training surface's :attr:`retopologies` for every mesh of
        a batch at once: between ``low`` and ``high`` of them (fractions), in a random order.
        Each topology is drawn with a chance inverse to its vertex count, so that each gets the
        same share of G's per-vertex work. Returns corners and weights for :func:`at`."""
        inverse = np.array([1 / len(t) for t in self.retopologies])
        topology = self.retopologies[self.rng.choice(len(inverse), p=inverse / inverse.sum())]
        n = len(topology)
        keep = self.rng.permutation(n)[: int(self.rng.integers(int(low * n), int(high * n) + 1))]
        device = self.meshes.device
        return (
            torch.from_numpy(topology.corners[keep]).to(device),
            torch.from_numpy(topology.weights[keep]).to(device),
        )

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


def at(vertices: Tensor, samples: tuple[Tensor, Tensor]) -> Tensor:
    """Points ``[B, m, 3]`` of meshes ``[B, N, 3]`` at :meth:`Batches.surface_samples` (or
    :meth:`Batches.retopology`): each a
    barycentric combination of one face's corners (so any per-vertex quantity of the topology,
    a teacher's target included, carries over exactly)."""
    corners, weights = samples
    return (vertices[:, corners] * weights[None, :, :, None]).sum(dim=2)
