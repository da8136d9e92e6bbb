"""Model files for iep-infer's tests, written by python-train's own export code.

    .venv/bin/python crates/iep-infer/tests/make_fixtures.py OUT_DIR

- ``model.pt``: a freshly initialised ``cpu`` network, exported to the model contract, with
  the pose PCA over the bundled sample meshes.
- ``truncated.pt``: its first kilobyte.
- ``no_contract.pt``: a TorchScript module with ``forward`` alone.
- ``format99.pt``: the contract's methods, metadata of format 99.
- ``bad_output.pt``: ``encode_pose`` returns one value more than ``pose_dim``.
- ``state_dict.pt``: a state dict saved with ``torch.save`` (weights, not a module).
"""

import json
import sys
import warnings
from pathlib import Path

import iep_geom
import torch
from iep_train.export import PoseTransferModel, export
from iep_train.model import CPU, Encoder, Generator
from torch import Tensor, nn

REPO = Path(__file__).resolve().parents[3]


class ForwardOnly(nn.Module):
    def forward(self, x: Tensor) -> Tensor:
        return x * 2


class LongCode(PoseTransferModel):
    @torch.jit.export
    def encode_pose(self, v: Tensor) -> Tensor:
        z = self.encoder((v - self._centre(v, "v")) / self.scale)
        return torch.cat([z, z[:, :1]], dim=1)


def main() -> None:
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)
    encoder, generator = Encoder(CPU), Generator(CPU)
    meshes = torch.stack(
        [torch.from_numpy(iep_geom.load_mesh(REPO / "assets" / f"{n}.obj")[0]) for n in "ab"]
    )
    training = {"data": "assets/a.obj, assets/b.obj", "vertex_count": 6890, "trained": False}
    model = export(
        out / "model.pt",
        encoder,
        generator,
        CPU,
        scale=0.93,
        training=training,
        training_meshes=meshes,
    )
    (out / "truncated.pt").write_bytes(model.read_bytes()[:1024])
    metadata = json.loads(torch.jit.load(str(model)).metadata())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        torch.jit.save(torch.jit.script(ForwardOnly()), str(out / "no_contract.pt"))
        wrong = PoseTransferModel(encoder, generator, 0.93, json.dumps({**metadata, "format": 99}))
        torch.jit.save(torch.jit.script(wrong), str(out / "format99.pt"))
        long = LongCode(encoder, generator, 0.93, json.dumps(metadata))
        torch.jit.save(torch.jit.script(long), str(out / "bad_output.pt"))
    torch.save(nn.Linear(3, 3).state_dict(), out / "state_dict.pt")


if __name__ == "__main__":
    main()
