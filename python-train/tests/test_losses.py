"""The losses are wired: gradients reach G, the discriminators learn, the intrinsic loss
measures non-isometry, and a short run lowers the reconstruction loss."""

from collections.abc import Callable

import iep_geom
import numpy as np
import pytest
import scipy.sparse
import torch

from iep_train.data.bodies import Subject, pose_bodies, topology
from iep_train.data.poses import named_poses
from iep_train.losses import (
    centred_patches,
    cooccurrence_logits,
    discriminator_gan_loss,
    draw_extrinsic,
    extrinsic_generator_loss,
    generator_gan_loss,
    geodesic_targets,
    intrinsic_loss,
    link_lengths,
    poisson_disk_vertices,
    r1_penalty,
    reconstruction_loss,
    reference_patches,
    smooth,
    smoothing_operator,
)
from iep_train.model import CPU, CooccurrenceDiscriminator, Discriminator, Encoder, Generator


@pytest.fixture(scope="module")
def bodies() -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
    """Two subjects in two poses each on the 2,500 topology, bounding-box centred."""
    t = topology("2500")
    poses = named_poses()
    meshes = []
    for subject in [Subject(0.2, 0.7, 0.5, 0.4, 0.5, 0.5), Subject(0.9, 0.6, 0.6, 0.6, 0.4, 0.5)]:
        v = t.map(pose_bodies(subject, [poses["lunge_left"], poses["t_pose"]]))
        meshes.append(v - (v.max(axis=1, keepdims=True) + v.min(axis=1, keepdims=True)) / 2)
    v = torch.from_numpy(np.concatenate(meshes).astype(np.float32))
    return v[[0, 3]], v[[2, 1]], t.faces  # pose sources, shape sources (other subject)


def networks(seed: int = 0) -> tuple:
    torch.manual_seed(seed)
    return Encoder(CPU), Generator(CPU), Discriminator(CPU), CooccurrenceDiscriminator(CPU)


def small_extrinsic(pose: torch.Tensor, f: np.ndarray, seed: int, points: int | None) -> tuple:
    """The smoothing operator and a small D_Lap sample (2 references; ``points`` whole-mesh
    points, or 2 patches of 32)."""
    v = pose[0].numpy()
    sample = draw_extrinsic(
        v, f, np.random.default_rng(seed), 2, points, patches=2, k=32, max_iterations=10
    )
    return smoothing_operator(v, f), sample


def grad_norm(module: torch.nn.Module) -> float:
    return sum(float(p.grad.abs().sum()) for p in module.parameters() if p.grad is not None)


def test_smoothing_in_torch_is_iep_geoms(bodies) -> None:
    pose, _, f = bodies
    v = pose[0].numpy()
    op = smoothing_operator(v, f)
    for n in [1, 7]:
        ours = smooth(pose[:1], op, n)[0].numpy()
        np.testing.assert_allclose(ours, iep_geom.smooth(v, f, n), atol=1e-5)


def test_poisson_disk_centres_keep_their_distance(bodies) -> None:
    v = bodies[0][0].numpy()
    centres = poisson_disk_vertices(v, 0.3, np.random.default_rng(0))
    d = np.linalg.norm(v[centres][:, None] - v[centres][None], axis=-1)
    assert len(centres) >= 4 and d[~np.eye(len(centres), dtype=bool)].min() >= 0.3


def test_whole_mesh_points_cover_the_body_and_keep_apart(bodies) -> None:
    pose, _, f = bodies
    v = pose[0].numpy()
    for count in [24, 60]:
        sample = draw_extrinsic(v, f, np.random.default_rng(count), points=count)
        (points,) = sample.indices
        assert sample.indices.shape == (1, count) and len(set(points)) == count
        # Spread over the whole body: the points span most of its bounding box ...
        span = v[points].max(axis=0) - v[points].min(axis=0)
        assert np.all(span > 0.8 * (v.max(axis=0) - v.min(axis=0)))
        # ... and no two are closer than a fifth of the spacing of `count` points over its area.
        area = 0.5 * np.linalg.norm(
            np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1
        )
        d = np.linalg.norm(v[points][:, None] - v[points][None], axis=-1)
        assert d[~np.eye(count, dtype=bool)].min() > 0.2 * np.sqrt(area.sum() / count)
    patches = draw_extrinsic(v, f, np.random.default_rng(0), points=None, patches=3, k=20)
    assert patches.indices.shape == (3, 20)


def test_centred_patches_have_unit_rms_radius(bodies) -> None:
    pose = bodies[0]
    indices = np.array([[0, 1, 2, 3, 4, 5], [10, 11, 12, 13, 14, 15]])
    p = centred_patches(pose * 7.0 + 3.0, indices)
    assert p.shape == (2, 2, 6, 3)
    torch.testing.assert_close(p.mean(dim=2), torch.zeros(2, 2, 3), atol=1e-5, rtol=0)
    torch.testing.assert_close(p.pow(2).sum(-1).mean(-1), torch.ones(2, 2), atol=1e-5, rtol=0)


@pytest.mark.parametrize("points", [40, None], ids=["whole mesh", "patches"])
def test_the_extrinsic_loss_sends_a_gradient_to_g(bodies, points: int | None) -> None:
    pose, shape, f = bodies
    e, g, _, d_lap = networks()
    op, sample = small_extrinsic(pose, f, 1, points)
    fake = g(e(pose), shape)
    refs = reference_patches(pose, op, sample)
    extrinsic_generator_loss(d_lap, fake, refs, op, sample).backward()
    assert grad_norm(g) > 0 and grad_norm(e) > 0


def test_the_intrinsic_loss_sends_a_gradient_to_g(bodies) -> None:
    pose, shape, f = bodies
    e, g, _, _ = networks()
    fake = g(e(pose), shape)
    graph = iep_geom.GeodesicGraph(shape[0].numpy(), f)
    targets = geodesic_targets(graph, fake.detach().numpy(), shape.numpy(), seeds=2, k=40)
    intrinsic_loss(fake, targets).backward()
    assert grad_norm(g) > 0


def test_the_intrinsic_loss_is_zero_for_the_shape_and_grows_with_stretch(bodies) -> None:
    _, shape, f = bodies
    s = shape[:1]
    graph = iep_geom.GeodesicGraph(s[0].numpy(), f)
    targets = geodesic_targets(graph, s.numpy(), s.numpy(), seeds=4, k=300)
    assert float(intrinsic_loss(s, targets)) < 1e-5
    rotation = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert float(intrinsic_loss(s @ rotation.T + 2.0, targets)) < 1e-5  # an isometry
    mild = intrinsic_loss(s * torch.tensor([1.0, 1.0, 1.1]), targets)
    strong = intrinsic_loss(s * torch.tensor([1.0, 1.0, 1.4]), targets)
    assert 0.01 < float(mild) < float(strong)


def incidence_paths(shape: np.ndarray, f: np.ndarray, seeds: np.ndarray, k: int) -> Callable:
    """The path lengths as they were computed before the trees: each pair's path summed edge
    by edge through the pair × edge incidence matrix of the shape source."""
    graph = iep_geom.GeodesicGraph(shape, f)
    patches = [graph.path_incidence(graph.patch(int(s), k)) for s in seeds]
    coo = scipy.sparse.vstack(patches, "csr").tocoo()
    indices = torch.from_numpy(np.vstack([coo.row, coo.col]).astype(np.int64))
    matrix = torch.sparse_coo_tensor(indices, coo.data, coo.shape, check_invariants=True)
    edges = torch.from_numpy(iep_geom.edges(f))

    def paths(x: torch.Tensor) -> torch.Tensor:
        lengths = (x[edges[:, 0]] - x[edges[:, 1]]).norm(dim=-1)
        return torch.sparse.mm(matrix, lengths.unsqueeze(1)).squeeze(1)

    return paths


def test_the_trees_give_the_incidence_loss_and_gradient(bodies) -> None:
    """Over the same top-ranked patches the trees give the incidence matrix's path lengths,
    loss and gradient to float precision (shortest paths on these bodies are unique)."""
    pose, shape, f = bodies
    output = pose.clone().requires_grad_(True)  # another subject in another pose
    graph = iep_geom.GeodesicGraph(shape[0].numpy(), f)
    targets = geodesic_targets(graph, pose.numpy(), shape.numpy(), seeds=4, k=300)
    ours = targets.trees.path_lengths(link_lengths(pose, targets).numpy())
    theirs, geodesics = [], []
    for b in range(len(shape)):
        ranking = graph.distortion_ranking_pair(pose[b].numpy(), shape[b].numpy())
        paths = incidence_paths(shape[b].numpy(), f, iep_geom.top_n(ranking, 4), 300)
        theirs.append(paths(output[b]))
        geodesics.append(paths(shape[b]))
    theirs, geodesics = torch.stack(theirs), torch.stack(geodesics)
    torch.testing.assert_close(targets.lengths, geodesics, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(
        torch.from_numpy(ours).view_as(theirs), theirs.detach(), rtol=1e-5, atol=1e-6
    )
    loss = intrinsic_loss(output, targets)
    before = ((theirs - geodesics).abs().mean(dim=1) / geodesics.mean(dim=1)).mean()
    torch.testing.assert_close(loss, before, rtol=1e-5, atol=0)
    (loss_grad,) = torch.autograd.grad(loss, output)
    (before_grad,) = torch.autograd.grad(before, output)
    assert float(loss) > 0.01
    # |·| may flip where a path's two sums differ in the last bit: the gradients agree in
    # norm, not at every vertex.
    assert float((loss_grad - before_grad).norm() / before_grad.norm()) < 1e-2


def test_the_intrinsic_loss_gradient_matches_finite_differences(bodies) -> None:
    pose, shape, f = bodies
    graph = iep_geom.GeodesicGraph(shape[0].numpy(), f)
    targets = geodesic_targets(graph, pose.numpy(), shape.numpy(), seeds=2, k=60)
    x = pose.clone().requires_grad_(True)
    (gradient,) = torch.autograd.grad(intrinsic_loss(x, targets), x)
    direction = torch.randn(x.shape, generator=torch.Generator().manual_seed(1))
    h = 1e-4  # small, so that few pairs' |path − geodesic| change sign in between
    with torch.no_grad():
        up = intrinsic_loss(pose + h * direction, targets).double()
        down = intrinsic_loss(pose - h * direction, targets).double()
    numeric = (up - down) / (2 * h)
    analytic = (gradient.double() * direction.double()).sum()
    assert float(abs(numeric - analytic)) < 2e-2 * float(abs(analytic))


def test_both_discriminators_learn_from_one_step(bodies) -> None:
    pose, shape, f = bodies
    e, g, d, d_lap = networks()
    op, sample = small_extrinsic(pose, f, 2, 40)
    before = [p.detach().clone() for p in [*d.parameters(), *d_lap.parameters()]]
    with torch.no_grad():
        fake = g(e(pose), shape)
    real = shape.clone().requires_grad_(True)
    real_logits = d(real)
    loss = discriminator_gan_loss(real_logits, d(fake)) + 0.1 * r1_penalty(real_logits, [real])
    refs = reference_patches(pose, op, sample)
    real_pairs = cooccurrence_logits(d_lap, pose, refs, op, sample)
    fake_pairs = cooccurrence_logits(d_lap, fake, refs, op, sample)
    loss = loss + discriminator_gan_loss(real_pairs, fake_pairs)
    optimiser = torch.optim.Adam([*d.parameters(), *d_lap.parameters()], lr=1e-3)
    loss.backward()
    optimiser.step()
    after = [*d.parameters(), *d_lap.parameters()]
    changed = [not torch.equal(a, b) for a, b in zip(before, after, strict=True)]
    n_d = len(list(d.parameters()))
    assert any(changed[:n_d]) and any(changed[n_d:])


def test_thirty_iterations_lower_the_reconstruction_loss(bodies) -> None:
    pose, shape, _ = bodies
    meshes = torch.cat([pose, shape])
    e, g, d, _ = networks(3)
    optimiser = torch.optim.Adam([*e.parameters(), *g.parameters()], lr=1e-3, betas=(0.0, 0.99))
    d_optimiser = torch.optim.Adam(d.parameters(), lr=1e-4, betas=(0.0, 0.99))
    losses = []
    for _ in range(30):
        output = g(e(meshes), meshes)
        rec = reconstruction_loss(output, meshes)
        loss = rec + 0.01 * generator_gan_loss(d(output))
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        d_loss = discriminator_gan_loss(d(meshes), d(output.detach()))
        d_optimiser.zero_grad()
        d_loss.backward()
        d_optimiser.step()
        losses.append(rec.item())
    assert np.mean(losses[-5:]) < 0.5 * np.mean(losses[:5]), losses
