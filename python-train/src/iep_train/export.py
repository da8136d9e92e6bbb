"""Export to the model contract (``docs/MODEL_CONTRACT.md``): a scripted TorchScript module with

- ``encode_pose(v [B,N,3]) -> [B,P]``: the global pose code;
- ``decode(z [B,P], shape [B,M,3]) -> [B,M,3]``: the shape source re-posed by ``z``;
- ``forward(pose, shape) = decode(encode_pose(pose), shape)``;
- ``fit_pose(z [B,P], shape [B,M,3], target [B,T,3], scale: float) -> [B,P]``: the pose codes
  fitted so that ``decode(z, shape)`` lies on the target's points (the pose source's, scaled
  by ``scale`` about its bounding-box centre to the shape source's size and put at the shape
  source's bounding-box centre, where results are): :data:`FIT_STEPS` Adam steps on ``z`` of
  the sum of the two one-sided mean squared nearest-point distances, read on
  :data:`FIT_POINTS` evenly spread points of each a step; run with autograd on;
- ``metadata() -> str``: JSON with ``format``, ``pose_dim``, the network config, the training
  data and vertex count, the normalisation, the evaluation figures and ``pose_pca`` (``mean
  [P]``, ``components [K,P]``, ``std [K]`` over the training set's pose codes).

Vertex tensors are float32 in the mesh's own units; the module centres each mesh on its
bounding-box centre and divides by the stored scale, and returns results in the shape
source's frame. N and M may differ and need not equal the training vertex count.

    python -m iep_train.export runs/NAME -o model.pt [--evaluation report.json]
    python -m iep_train.export --untrained cpu --data MESH_DIR -o model.pt
    python -m iep_train.export --upgrade OLD.pt -o model.pt     # an earlier format, written again

From a run folder it exports the EMA of E and G from ``checkpoint.pt``, with the pose PCA over
the run's training split; ``--evaluation`` embeds a report of :mod:`iep_train.evaluate`.
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from pathlib import Path

import iep_geom
import numpy as np
import torch
from torch import Tensor, nn
from torch.optim.swa_utils import AveragedModel

from iep_train.atomic import atomic_path
from iep_train.config import read_config
from iep_train.data.batches import normalisation_scale
from iep_train.data.layouts import training_set
from iep_train.model import CONFIGS, Encoder, Generator, ModelConfig

#: Bumped on any change to the exported module's interface or metadata.
FORMAT = 2
#: The pose-code fit (``fit_pose``): Adam steps, their rate, and the points of the result and
#: of the target each step reads (the distances are a product of the two counts).
FIT_STEPS = 60
FIT_RATE = 0.1
FIT_POINTS = 800
#: Training meshes encoded at a time for the pose PCA: E's features for all of a large set at
#: once would not fit in memory (10,400 meshes of 2,500 vertices: 13 GB a layer).
ENCODE_CHUNK = 64


class PoseTransferModel(nn.Module):
    """E and G behind the model contract's interface, with the normalisation inside."""

    def __init__(
        self, encoder: Encoder, generator: Generator, scale: float, metadata_json: str
    ) -> None:
        super().__init__()
        self.encoder = encoder
        self.generator = generator
        self.scale = scale
        self.metadata_json = metadata_json
        self.fit_steps = FIT_STEPS
        self.fit_rate = FIT_RATE
        self.fit_points = FIT_POINTS

    def _centre(self, v: Tensor, name: str) -> Tensor:
        if v.dim() != 3 or v.size(2) != 3:
            raise ValueError(f"{name} must have shape [B, N, 3]")
        return (v.amax(dim=1, keepdim=True) + v.amin(dim=1, keepdim=True)) / 2.0

    @torch.jit.export
    def encode_pose(self, v: Tensor) -> Tensor:
        """The pose code ``[B, P]`` of meshes ``[B, N, 3]``."""
        return self.encoder((v - self._centre(v, "v")) / self.scale)

    @torch.jit.export
    def decode(self, z: Tensor, shape: Tensor) -> Tensor:
        """The shape source ``[B, M, 3]`` re-posed by pose codes ``[B, P]``."""
        centre = self._centre(shape, "shape")
        if z.dim() != 2 or z.size(0) != shape.size(0):
            raise ValueError("z must have shape [B, P], with the shape source's B")
        return self.generator(z, (shape - centre) / self.scale) * self.scale + centre

    def forward(self, pose: Tensor, shape: Tensor) -> Tensor:
        """``shape`` in the pose of ``pose``."""
        return self.decode(self.encode_pose(pose), shape)

    @torch.jit.export
    def fit_pose(self, z: Tensor, shape: Tensor, target: Tensor, scale: float) -> Tensor:
        """Pose codes ``[B, P]`` fitted so that ``decode(z, shape)`` lies on ``target``'s points
        scaled by ``scale`` (see the module's documentation). Needs autograd on."""
        centre = self._centre(shape, "shape")
        if z.dim() != 2 or z.size(0) != shape.size(0) or target.size(0) != shape.size(0):
            raise ValueError("z, shape and target must share B")
        # The target where G answers: about the shape source's bounding-box centre, as the
        # result is, so that the fit sees (and keeps) the result's place too.
        goal = (target - self._centre(target, "target")) * scale + centre
        z = z.detach()
        moment = torch.zeros_like(z)
        second = torch.zeros_like(z)
        for step in range(self.fit_steps):
            z = z.detach().requires_grad_(True)
            seen = shape[:, _spread(shape.size(1), self.fit_points, step)]
            result = self.generator(z, (seen - centre) / self.scale) * self.scale + centre
            d = torch.cdist(result, goal[:, _spread(goal.size(1), self.fit_points, step)])
            d = d.square()
            loss = d.amin(dim=2).mean() + d.amin(dim=1).mean()
            grad = torch.autograd.grad([loss], [z])[0]
            if grad is None:
                raise RuntimeError("fit_pose needs autograd on")
            # Adam (β 0.9 and 0.999, bias-corrected), its rate falling to zero along a half
            # cosine so that the last steps settle.
            moment = 0.9 * moment + 0.1 * grad
            second = 0.999 * second + 0.001 * grad.square()
            m = moment / (1 - 0.9 ** (step + 1))
            v = second / (1 - 0.999 ** (step + 1))
            rate = self.fit_rate * 0.5 * (1 + math.cos(math.pi * step / self.fit_steps))
            z = z.detach() - rate * m / (v.sqrt() + 1e-8)
        return z.detach()

    @torch.jit.export
    def metadata(self) -> str:
        """The contract's JSON metadata."""
        return self.metadata_json


def _spread(n: int, count: int, step: int) -> Tensor:
    """``count`` indices (all ``n`` where fewer) spread evenly over ``0..n`` and shifted by a
    large stride each ``step``, so that the steps read different points."""
    if count >= n:
        return torch.arange(n)
    return (torch.arange(count) * n // count + step * 7919) % n


def pose_pca(codes: Tensor, components: int) -> dict[str, list]:
    """Principal directions of pose codes ``[S, P]``: ``mean [P]``, ``components [K, P]`` (unit
    rows, by falling variance) and ``std [K]`` along each."""
    codes = codes.double()
    mean = codes.mean(dim=0)
    _, singular, vh = torch.linalg.svd(codes - mean, full_matrices=False)
    k = min(components, vh.shape[0])
    std = singular[:k] / max(1, codes.shape[0] - 1) ** 0.5
    return {"mean": mean.tolist(), "components": vh[:k].tolist(), "std": std.tolist()}


def export(
    path: Path,
    encoder: Encoder,
    generator: Generator,
    config: ModelConfig,
    *,
    scale: float,
    training: dict,
    training_meshes: Tensor,
    evaluation: dict | None = None,
    pca_components: int = 8,
) -> Path:
    """Scripts E and G into the contract and saves it atomically. ``training_meshes [S, N, 3]``
    (in the mesh units) give the pose PCA."""
    encoder, generator = encoder.eval(), generator.eval()
    metadata = {
        "format": FORMAT,
        "pose_dim": config.pose_dim,
        "config": config.as_dict(),
        "training": training,
        "normalisation": {"centre": "bounding_box", "scale": scale},
        "evaluation": evaluation or {},
    }
    model = PoseTransferModel(encoder, generator, scale, "")
    with torch.no_grad():
        chunks = training_meshes.float().split(ENCODE_CHUNK)
        codes = torch.cat([model.encode_pose(chunk) for chunk in chunks])
    metadata["pose_pca"] = pose_pca(codes, pca_components)
    return _save(path, PoseTransferModel(encoder, generator, scale, json.dumps(metadata)))


def _save(path: Path, model: PoseTransferModel) -> Path:
    """Scripts ``model`` and saves it atomically."""
    with warnings.catch_warnings():  # TorchScript's deprecation notice in torch 2.15
        warnings.simplefilter("ignore", FutureWarning)
        scripted = torch.jit.script(model)
        with atomic_path(Path(path)) as tmp:
            torch.jit.save(scripted, str(tmp))
    return Path(path)


def upgrade(old: Path, out: Path) -> Path:
    """An exported model of an earlier format written again in this one: its E and G, scale
    and metadata (training, evaluation, pose PCA) as they are, the format and the methods
    today's (format 2 added ``fit_pose``). For a model whose run folder is gone."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        try:
            scripted = torch.jit.load(str(old), map_location="cpu")
            metadata = json.loads(scripted.metadata())
        except (RuntimeError, ValueError, AttributeError) as e:
            raise ValueError(f"{old}: not an exported iep model: {e}") from e
    config = ModelConfig(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in metadata["config"].items()}
    )
    encoder, generator = Encoder(config), Generator(config)
    encoder.load_state_dict(scripted.encoder.state_dict())
    generator.load_state_dict(scripted.generator.state_dict())
    scale = metadata["normalisation"]["scale"]
    metadata["format"] = FORMAT
    model = PoseTransferModel(encoder.eval(), generator.eval(), scale, json.dumps(metadata))
    return _save(out, model)


def export_run(run: Path, out: Path, evaluation: dict | None = None) -> Path:
    """Exports a training run's EMA networks (see :mod:`iep_train.train`)."""
    config, data = read_config(run)
    path = run / "checkpoint.pt"
    if not path.exists():
        raise ValueError(f"{run}: no checkpoint.pt yet")
    state = torch.load(path, map_location="cpu", weights_only=False)
    model = CONFIGS[config.model]
    encoder, generator = AveragedModel(Encoder(model)), AveragedModel(Generator(model))
    encoder.load_state_dict(state["ema_encoder"])
    generator.load_state_dict(state["ema_generator"])
    dataset = training_set(data)
    meshes = np.stack([dataset.vertices(i) for i in range(len(dataset))])
    return export(
        out,
        encoder.module,
        generator.module,
        model,
        scale=state["scale"],
        training={
            "data": str(data.path),
            "data_format": data.resolved().format,
            "vertex_count": state["vertex_count"],
            "trained": True,
            "iterations": state["iteration"],
            "supervised": config.supervised,
            "config": config.to_json(),
        },
        training_meshes=torch.from_numpy(meshes),
        evaluation=evaluation,
    )


def export_untrained(name: str, data: Path, out: Path, seed: int) -> Path:
    """Exports a freshly initialised network, with the pose PCA over a folder of meshes."""
    paths = sorted(p for p in data.rglob("*") if p.suffix.lower() in (".obj", ".ply"))
    if not paths:
        raise ValueError(f"{data}: no OBJ or PLY meshes")
    meshes = np.stack([iep_geom.load_mesh(p)[0] for p in paths])
    torch.manual_seed(seed)
    config = CONFIGS[name]
    return export(
        out,
        Encoder(config),
        Generator(config),
        config,
        scale=normalisation_scale(meshes),
        training={
            "data": str(data),
            "vertex_count": int(meshes.shape[1]),
            "trained": False,
            "seed": seed,
        },
        training_meshes=torch.from_numpy(meshes),
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m iep_train.export",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("run", type=Path, nargs="?", help="a training run folder")
    parser.add_argument(
        "--upgrade",
        type=Path,
        metavar="MODEL",
        help="instead of a run: an exported model of an earlier format, written again in this "
        "one with its networks and metadata",
    )
    parser.add_argument(
        "--untrained",
        choices=sorted(CONFIGS),
        help="instead of a run: a freshly initialised network of this config (tests, and "
        "iep-infer before a trained model exists)",
    )
    parser.add_argument(
        "--data", type=Path, help="with --untrained: OBJ/PLY meshes of one topology for the PCA"
    )
    parser.add_argument("--evaluation", type=Path, help="a report.json to embed in the metadata")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if sum(x is not None for x in (args.run, args.untrained, args.upgrade)) != 1:
        parser.error("give a run folder, --untrained CONFIG or --upgrade MODEL")
    try:
        if args.upgrade is not None:
            path = upgrade(args.upgrade, args.out)
            print(f"{path}: {args.upgrade} in format {FORMAT}")
        elif args.run is not None:
            evaluation = None
            if args.evaluation is not None:
                evaluation = json.loads(args.evaluation.read_text())
            path = export_run(args.run, args.out, evaluation)
            print(f"{path}: {args.run} (EMA of E and G)")
        else:
            if args.data is None:
                parser.error("--untrained needs --data")
            path = export_untrained(args.untrained, args.data, args.out, args.seed)
            print(f"{path}: untrained {args.untrained} network")
    except (ValueError, OSError) as e:
        raise SystemExit(f"error: {e}") from e


if __name__ == "__main__":
    main()
