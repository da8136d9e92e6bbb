"""The networks and the TorchScript export to the model contract."""

import json
import subprocess
import sys
import warnings
from pathlib import Path

import iep_geom
import numpy as np
import pytest
import torch

from iep_train.export import FORMAT, PoseTransferModel, export, pose_pca
from iep_train.model import (
    CPU,
    PAPER,
    CooccurrenceDiscriminator,
    Discriminator,
    Encoder,
    Generator,
)

REPO = Path(__file__).resolve().parents[2]


def load(path: Path) -> torch.jit.ScriptModule:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        return torch.jit.load(str(path))


def export_command(*args: str) -> subprocess.CompletedProcess:
    """``python -m iep_train.export`` with ``args``, its output captured."""
    command = [sys.executable, "-m", "iep_train.export", *args]
    return subprocess.run(command, capture_output=True, text=True, check=False)


def centre(v: torch.Tensor) -> torch.Tensor:
    return (v.amax(dim=1, keepdim=True) + v.amin(dim=1, keepdim=True)) / 2


@pytest.mark.parametrize("config", [CPU, PAPER], ids=["cpu", "paper"])
def test_networks_take_any_vertex_count(config) -> None:
    torch.manual_seed(0)
    e, g = Encoder(config), Generator(config)
    for n, m in [(37, 500), (800, 91)]:
        z = e(torch.randn(2, n, 3))
        assert z.shape == (2, config.pose_dim)
        out = g(z, torch.randn(2, m, 3))
        assert out.shape == (2, m, 3) and out.abs().max() <= 2.0
    assert Discriminator(config)(torch.randn(3, 50, 3)).shape == (3,)
    d_lap = CooccurrenceDiscriminator(config)
    assert d_lap(torch.randn(3, 40, 3), torch.randn(3, 5, 40, 3)).shape == (3,)


def test_the_generator_is_conditioned_on_the_shape_and_the_code() -> None:
    torch.manual_seed(1)
    e, g = Encoder(CPU), Generator(CPU)
    shape = torch.randn(1, 200, 3)
    z1, z2 = e(torch.randn(1, 300, 3)), e(torch.randn(1, 300, 3) * 2)
    out = g(z1, shape)
    # Clearly, not by rounding: instance normalisation would erase a code that only entered
    # concatenated to the xyz (a per-channel constant), which once left G blind to the pose.
    by_code = (g(z2, shape) - out).abs().mean()
    by_shape = (g(z1, shape * 0.5) - out).abs().mean()
    assert by_code > 0.01 * out.abs().mean(), (by_code, out.abs().mean())
    assert by_shape > 0.01 * out.abs().mean()


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Encoder, Generator]:
    torch.manual_seed(2)
    e, g = Encoder(CPU), Generator(CPU)
    path = tmp_path_factory.mktemp("export") / "model.pt"
    export(
        path,
        e,
        g,
        CPU,
        scale=0.9,
        training={"data": "random", "vertex_count": 400},
        training_meshes=torch.randn(12, 400, 3),
        evaluation={"note": "untrained"},
    )
    return path, e.eval(), g.eval()


def test_the_reloaded_model_matches_the_eager_one(exported) -> None:
    path, e, g = exported
    model = load(path)
    pose, shape = torch.randn(2, 450, 3) + 3.0, torch.randn(2, 620, 3) - 1.0
    with torch.no_grad():
        z = e((pose - centre(pose)) / 0.9)
        expected = g(z, (shape - centre(shape)) / 0.9) * 0.9 + centre(shape)
        torch.testing.assert_close(model.encode_pose(pose), z, rtol=0, atol=1e-6)
        torch.testing.assert_close(model.decode(z, shape), expected, rtol=0, atol=1e-6)
        torch.testing.assert_close(model(pose, shape), expected, rtol=0, atol=1e-6)


def test_results_are_in_the_shape_sources_frame(exported) -> None:
    model = load(exported[0])
    pose, shape = torch.randn(1, 300, 3), torch.randn(1, 300, 3)
    offset = torch.tensor([5.0, -2.0, 7.0])
    with torch.no_grad():
        moved = model(pose + 1.0, shape + offset)
        # Rounding-level for coordinates near 7 (an ulp is 5e-7), whose last bits move with the
        # order of the networks' sums, and so with the number of threads.
        torch.testing.assert_close(moved, model(pose, shape) + offset, rtol=0, atol=2e-5)


def test_metadata_follows_the_contract(exported) -> None:
    meta = json.loads(load(exported[0]).metadata())
    assert meta["format"] == FORMAT and meta["pose_dim"] == CPU.pose_dim
    assert meta["normalisation"] == {"centre": "bounding_box", "scale": 0.9}
    assert meta["training"]["vertex_count"] == 400
    pca = meta["pose_pca"]
    assert len(pca["mean"]) == CPU.pose_dim
    assert len(pca["components"]) == len(pca["std"]) == 8
    assert all(len(row) == CPU.pose_dim for row in pca["components"])
    assert pca["std"] == sorted(pca["std"], reverse=True)


def test_the_pose_pca_is_over_every_training_mesh_encoded_in_chunks(exported) -> None:
    # The fixture's 12 meshes encoded 64 at a time; the PCA of their codes one by one is the
    # same (E reads each mesh alone), so chunking neither drops nor mixes meshes.
    path, e, g = exported
    meshes = torch.randn(12, 400, 3, generator=torch.Generator().manual_seed(7))
    with torch.no_grad():
        codes = torch.cat([load(path).encode_pose(m[None]) for m in meshes])
    expected = pose_pca(codes, 8)
    chunked = path.with_name("chunked.pt")
    training = {"data": "random", "vertex_count": 400}
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("iep_train.export.ENCODE_CHUNK", 5)  # 5 + 5 + 2
        export(chunked, e, g, CPU, scale=0.9, training=training, training_meshes=meshes)
    pca = json.loads(load(chunked).metadata())["pose_pca"]
    np.testing.assert_allclose(pca["std"], expected["std"], rtol=1e-5)
    np.testing.assert_allclose(pca["mean"], expected["mean"], rtol=1e-5, atol=1e-7)


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """The mean squared nearest-point distance from ``a`` to ``b`` plus the one back."""
    from scipy.spatial import cKDTree

    there, _ = cKDTree(b).query(a)
    back, _ = cKDTree(a).query(b)
    return float((there**2).mean() + (back**2).mean())


def test_the_pose_fit_brings_the_decoded_shape_onto_the_target(exported) -> None:
    # The target: the shape re-posed by another code, moved and made 1.5× larger; the fit,
    # told the scale, starts from a third code and lands nearer it.
    model = load(exported[0])
    g = torch.Generator().manual_seed(4)
    shape = torch.randn(1, 900, 3, generator=g)
    with torch.no_grad():
        codes = model.encode_pose(torch.randn(2, 900, 3, generator=g))
        target = model.decode(codes[:1], shape)
    target = (target - centre(target)) * 1.5 + torch.tensor([3.0, -1.0, 2.0])
    start = codes[1:]
    fitted = model.fit_pose(start, shape, target, 1 / 1.5)
    assert fitted.shape == start.shape
    with torch.no_grad():
        goal = (target - centre(target)) / 1.5 + centre(shape)
        before = chamfer(model.decode(start, shape)[0].numpy(), goal[0].numpy())
        after = chamfer(model.decode(fitted, shape)[0].numpy(), goal[0].numpy())
    assert after < 0.5 * before, (before, after)
    # It needs autograd.
    with torch.no_grad(), pytest.raises(RuntimeError, match="require grad"):
        model.fit_pose(start, shape, target, 1.0)


def test_a_model_of_an_earlier_format_is_upgraded_with_its_networks_and_metadata(
    exported, tmp_path: Path
) -> None:
    # A format-1 file: the same networks and metadata, the format 1 (its methods are a subset
    # of today's, so the current module with an older number stands in for it).
    path, e, g = exported
    metadata = json.loads(load(path).metadata())
    old = tmp_path / "old.pt"
    model = PoseTransferModel(e, g, 0.9, json.dumps({**metadata, "format": 1}))
    torch.jit.save(torch.jit.script(model), str(old))
    run = export_command("--upgrade", str(old), "-o", str(tmp_path / "new.pt"))
    assert run.returncode == 0, run.stderr
    new = load(tmp_path / "new.pt")
    assert json.loads(new.metadata()) == metadata  # the format, and nothing else, changed
    pose, shape = torch.randn(1, 300, 3), torch.randn(1, 350, 3)
    with torch.no_grad():
        torch.testing.assert_close(new(pose, shape), load(path)(pose, shape), rtol=0, atol=0)
    bad = export_command("--upgrade", str(tmp_path / "none.pt"), "-o", str(tmp_path / "x.pt"))
    assert bad.returncode != 0 and "none.pt" in bad.stderr


def test_bad_shapes_are_refused(exported) -> None:
    model = load(exported[0])
    with pytest.raises(torch.jit.Error, match=r"\[B, N, 3\]"):
        model.encode_pose(torch.randn(10, 3))
    with pytest.raises(torch.jit.Error, match="shape source's B"):
        model.decode(torch.randn(3, CPU.pose_dim), torch.randn(2, 10, 3))


def test_pose_pca_recovers_a_known_spread() -> None:
    torch.manual_seed(3)
    codes = torch.randn(4000, 3) * torch.tensor([3.0, 1.0, 0.1]) + 5.0
    pca = pose_pca(codes, 2)
    assert pca["mean"] == pytest.approx([5.0, 5.0, 5.0], abs=0.15)
    assert pca["std"] == pytest.approx([3.0, 1.0], rel=0.05)
    assert abs(pca["components"][0][0]) == pytest.approx(1.0, abs=0.01)


def test_the_export_command_writes_an_untrained_model(tmp_path: Path) -> None:
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    v, f = iep_geom.load_mesh(REPO / "assets" / "a.obj")
    for i in range(3):
        iep_geom.save_mesh(meshes / f"m{i}.obj", v * (1 + 0.1 * i), f)
    out = tmp_path / "model.pt"
    run = export_command("--untrained", "cpu", "--data", str(meshes), "-o", str(out))
    assert run.returncode == 0, run.stderr
    meta = json.loads(load(out).metadata())
    assert meta["training"]["trained"] is False and meta["training"]["vertex_count"] == 6890
    # Half the largest bounding-box extent over the meshes: the third, scaled by 1.2.
    largest = v * 1.2
    expected = float((largest.max(axis=0) - largest.min(axis=0)).max()) / 2
    assert meta["normalisation"]["scale"] == pytest.approx(expected, rel=1e-5)
