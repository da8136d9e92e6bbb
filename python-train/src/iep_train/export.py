"""Export to the model contract (``shared/DESIGN.md``): a scripted TorchScript module with

- ``encode_pose(v [B,N,3]) -> [B,P]``: the global pose code;
- ``decode(z [B,P], shape [B,M,3]) -> [B,M,3]``: the shape source re-posed by ``z``;
- ``forward(pose, shape) = decode(encode_pose(pose), shape)``;
- ``metadata() -> str``: JSON with ``format``, ``pose_dim``, the network config, the training
  data and vertex count, the normalisation, the evaluation figures and ``pose_pca`` (``mean
  [P]``, ``components [K,P]``, ``std [K]`` over the training set's pose codes).

Vertex tensors are float32 in the mesh's own units; the module centres each mesh on its
bounding-box centre and divides by the stored scale, and returns results in the shape
source's frame. N and M may differ and need not equal the training vertex count.

    python -m iep_train.export --untrained cpu --data MESH_DIR -o model.pt
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import iep_geom
import numpy as np
import torch
from torch import Tensor, nn

from iep_train.model import CONFIGS, Encoder, Generator, ModelConfig

#: Bumped on any change to the exported module's interface or metadata.
FORMAT = 1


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
    def metadata(self) -> str:
        """The contract's JSON metadata."""
        return self.metadata_json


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
        codes = model.encode_pose(training_meshes.float())
    metadata["pose_pca"] = pose_pca(codes, pca_components)
    model.metadata_json = json.dumps(metadata)
    with warnings.catch_warnings():  # TorchScript's deprecation notice in torch 2.15
        warnings.simplefilter("ignore", FutureWarning)
        scripted = torch.jit.script(model)
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        torch.jit.save(scripted, str(tmp))
    tmp.replace(path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m iep_train.export", description=__doc__)
    parser.add_argument(
        "--untrained",
        choices=sorted(CONFIGS),
        required=True,
        help="export a freshly initialised network of this config (tests, and "
        "iep-infer before a trained model exists)",
    )
    parser.add_argument(
        "--data",
        type=Path,
        required=True,
        help="a folder of OBJ/PLY meshes of one topology for the pose PCA",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--out", type=Path, required=True)
    args = parser.parse_args()

    paths = sorted(p for p in args.data.rglob("*") if p.suffix.lower() in (".obj", ".ply"))
    if not paths:
        raise SystemExit(f"{args.data}: no OBJ or PLY meshes")
    meshes = np.stack([iep_geom.load_mesh(p)[0] for p in paths])
    extent = meshes.max(axis=1) - meshes.min(axis=1)
    torch.manual_seed(args.seed)
    config = CONFIGS[args.untrained]
    path = export(
        args.out,
        Encoder(config),
        Generator(config),
        config,
        scale=float(extent.max() / 2),
        training={
            "data": str(args.data),
            "vertex_count": int(meshes.shape[1]),
            "trained": False,
            "seed": args.seed,
        },
        training_meshes=torch.from_numpy(meshes),
    )
    print(f"{path}: untrained {args.untrained} network, PCA over {len(paths)} meshes")


if __name__ == "__main__":
    main()
