"""The iep_geom binding: every function against closed-form cases and independent scipy/numpy
computations (which would catch a wrong binding as well as wrong Rust)."""

import os
import subprocess
import sys
from pathlib import Path

import iep_geom
import numpy as np
import pytest
import scipy.sparse as sp
from conftest import REPO, edge_graph, grid
from scipy.sparse.csgraph import dijkstra as scipy_dijkstra


def right_triangle() -> tuple[np.ndarray, np.ndarray]:
    return np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]])


# --- IO -------------------------------------------------------------------------------------


@pytest.mark.parametrize("ext", ["obj", "ply"])
def test_save_and_load_round_trip(tmp_path: Path, body, ext: str) -> None:
    v, f = body
    path = tmp_path / f"body.{ext}"
    iep_geom.save_mesh(path, v, f)
    v2, f2 = iep_geom.load_mesh(path)
    assert v2.dtype == np.float32 and f2.dtype == np.int64
    np.testing.assert_array_equal(v2, v)
    np.testing.assert_array_equal(f2, f)


def test_load_keeps_vertex_order_and_unreferenced_vertices(tmp_path: Path) -> None:
    path = tmp_path / "m.obj"
    path.write_text("v 0 0 0\nv 9 9 9\nv 1 0 0\nv 0 1 0\nf 4 1 3\n")
    v, f = iep_geom.load_mesh(path)
    assert v.shape == (4, 3) and v[1].tolist() == [9, 9, 9]
    assert f.tolist() == [[3, 0, 2]]
    assert iep_geom.validate(v, f)["unreferenced_vertices"].tolist() == [1]


def test_a_file_without_faces_loads_as_points_only(tmp_path: Path) -> None:
    path = tmp_path / "scan.obj"
    path.write_text("v 0 0 0\nv 1 2 3\n")
    with pytest.raises(ValueError, match=r"scan\.obj.*no faces"):
        iep_geom.load_mesh(path)
    assert iep_geom.load_points(path).tolist() == [[0, 0, 0], [1, 2, 3]]


def test_load_errors_name_the_file_and_line(tmp_path: Path) -> None:
    with pytest.raises(OSError, match=r"missing\.obj"):
        iep_geom.load_mesh(tmp_path / "missing.obj")
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match=r"bad\.obj, line 2"):
        iep_geom.load_mesh(bad)


def test_save_into_missing_folder_is_an_os_error(tmp_path: Path) -> None:
    v, f = right_triangle()
    with pytest.raises(OSError):
        iep_geom.save_mesh(tmp_path / "no" / "such" / "dir.obj", v, f)


def test_bad_arrays_are_value_errors_naming_the_element() -> None:
    v, f = right_triangle()
    with pytest.raises(ValueError, match="face 0 refers to vertex 5"):
        iep_geom.uniform_laplacian(v, np.array([[0, 1, 5]]))
    with pytest.raises(ValueError, match="face 0 has an invalid vertex index -1"):
        iep_geom.uniform_laplacian(v, np.array([[0, 1, -1]]))
    v_nan = v.copy()
    v_nan[2, 1] = np.nan
    with pytest.raises(ValueError, match="vertex 2"):
        iep_geom.mass_matrix(v_nan, f)
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        iep_geom.mass_matrix(v[:, :2], f)
    with pytest.raises(ValueError, match="no faces"):
        iep_geom.mass_matrix(v, np.zeros((0, 3), np.int64))


def test_validate_reports_what_it_finds(body) -> None:
    report = iep_geom.validate(*body)
    assert report["closed_manifold"] and report["components"] == 1
    v, f = grid(3, 3)
    report = iep_geom.validate(v, f)
    assert report["boundary_edges"] == 12 and not report["closed_manifold"]


# --- Laplacians -----------------------------------------------------------------------------


def test_uniform_laplacian_is_adjacency_minus_degree(body) -> None:
    v, f = body
    graph, _ = edge_graph(v, f)
    adjacency = ((graph + graph.T) > 0).astype(np.float64)
    expected = adjacency - sp.diags(np.asarray(adjacency.sum(axis=1)).ravel())
    got = iep_geom.uniform_laplacian(v, f)
    assert isinstance(got, sp.csr_matrix)
    assert abs(got - expected).max() == 0


def test_cotan_laplacian_closed_forms_and_structure(body) -> None:
    v, f = right_triangle()
    lap = iep_geom.cotan_laplacian(v, f).toarray()
    # The right angle at vertex 0 faces edge 1–2 (cot 90° = 0); the 45° angles face the others.
    np.testing.assert_allclose(lap[0, 1], 0.5, atol=1e-12)
    np.testing.assert_allclose(lap[1, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(lap.sum(axis=1), 0.0, atol=1e-12)

    lap = iep_geom.cotan_laplacian(*body)
    assert abs(lap - lap.T).max() < 1e-12
    np.testing.assert_allclose(np.asarray(lap.sum(axis=1)).ravel(), 0.0, atol=1e-9)
    x = np.random.default_rng(0).standard_normal((len(body[0]), 4))
    assert np.all(np.einsum("ij,ij->j", x, lap @ x) <= 1e-9)  # negative semi-definite


def test_laplacian_and_mass_match_libigl(body) -> None:
    """One sign convention with libigl: cotmatrix and barycentric massmatrix, entry for entry."""
    import igl

    v, f = body
    v64 = v.astype(np.float64)
    assert abs(iep_geom.cotan_laplacian(v, f) - igl.cotmatrix(v64, f)).max() < 1e-9
    igl_mass = igl.massmatrix(v64, f, igl.MASSMATRIX_TYPE_BARYCENTRIC)
    assert abs(iep_geom.mass_matrix(v, f) - igl_mass).max() < 1e-12


def test_cotan_laplacian_reproduces_linear_functions_on_a_grid() -> None:
    v, f = grid(6, 5, 0.3)
    values = 2.0 * v[:, 0] - 3.0 * v[:, 1] + 1.0
    lf = iep_geom.cotan_laplacian(v, f) @ values
    interior = (v[:, 0] > 0) & (v[:, 0] < v[:, 0].max()) & (v[:, 1] > 0) & (v[:, 1] < v[:, 1].max())
    np.testing.assert_allclose(lf[interior], 0.0, atol=1e-6)


def test_mass_matrix_is_diagonal_and_sums_to_the_area() -> None:
    v, f = grid(4, 3, 0.5)
    mass = iep_geom.mass_matrix(v, f)
    assert mass.nnz == len(v)
    np.testing.assert_allclose(mass.sum(), 2.0 * 1.5, rtol=1e-6)
    # Vertex 0 is a corner of both triangles of the first cell, each of area 0.125.
    assert mass[0, 0] == pytest.approx(2 * 0.125 / 3)


# --- smoothing and ranking ------------------------------------------------------------------


def test_smooth_one_step_closed_form() -> None:
    v, f = grid(2, 2)
    v[4, 2] = 1.0  # lift the centre; its neighbours lie in the plane
    smoothed = iep_geom.smooth(v, f, 1)
    assert smoothed[4, 2] == pytest.approx(0.5)
    assert iep_geom.smooth(v, f, 1, lam=0.25)[4, 2] == pytest.approx(0.75)
    np.testing.assert_array_equal(iep_geom.smooth(v, f, 0), v)


def test_smoothing_group_is_seeded_and_matches_smooth(body) -> None:
    v, f = body
    iterations, copies = iep_geom.smoothing_group(v, f, 3, 7)
    assert copies.shape == (3, len(v), 3)
    assert np.all((iterations >= 1) & (iterations <= 100))
    for it, copy in zip(iterations, copies, strict=True):
        np.testing.assert_array_equal(copy, iep_geom.smooth(v, f, int(it)))
    again, _ = iep_geom.smoothing_group(v, f, 3, 7)
    np.testing.assert_array_equal(again, iterations)


def test_distortion_ranking_matches_the_paper_formula(body) -> None:
    v, f = body
    _, e = edge_graph(v, f)
    squared = np.sum((v[e[:, 0]].astype(np.float64) - v[e[:, 1]]) ** 2, axis=1)
    expected = np.bincount(e[:, 0], squared, len(v)) + np.bincount(e[:, 1], squared, len(v))
    np.testing.assert_allclose(iep_geom.distortion_ranking(v, f), expected, rtol=1e-5)


def test_distortion_ranking_pair(body) -> None:
    v, f = body
    rotation = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], np.float32)
    assert iep_geom.distortion_ranking_pair(v, v @ rotation.T + 1, f).max() < 1e-9
    pulled = v.copy()
    pulled[123] += np.float32([0.05, 0.0, 0.0])
    scores = iep_geom.distortion_ranking_pair(v, pulled, f)
    assert iep_geom.top_n(scores, 1).tolist() == [123]
    with pytest.raises(ValueError, match="topology"):
        iep_geom.distortion_ranking_pair(v, v[:-1], f)


def test_top_n() -> None:
    assert iep_geom.top_n(np.array([0.5, 3.0, 1.0, 3.0]), 3).tolist() == [1, 3, 2]


# --- geodesics ------------------------------------------------------------------------------


def test_edges_are_the_unique_sorted_edges(body) -> None:
    v, f = body
    _, expected = edge_graph(v, f)
    np.testing.assert_array_equal(iep_geom.edges(f), expected)
    extended = iep_geom.edges(f, "edges+opposite")
    np.testing.assert_array_equal(extended[: len(expected)], expected)
    assert len(extended) > len(expected)
    with pytest.raises(ValueError, match="connectivity"):
        iep_geom.edges(f, "geodesic")


def test_dijkstra_matches_scipy(body) -> None:
    v, f = body
    graph, _ = edge_graph(v, f)
    expected = scipy_dijkstra(graph, directed=False, indices=17)
    np.testing.assert_allclose(iep_geom.dijkstra(v, f, 17), expected, rtol=1e-5, atol=1e-7)


def test_dijkstra_on_a_grid_and_disconnected_meshes() -> None:
    v, f = grid(4, 4)
    d = iep_geom.dijkstra(v, f, 0)
    assert d[4] == 4.0 and d[24] == pytest.approx(4 * np.sqrt(2))
    two = np.concatenate([v, v + 10]), np.concatenate([f, f + len(v)])
    d = iep_geom.dijkstra(*two, 0)
    assert np.all(np.isinf(d[len(v) :])) and not np.any(np.isnan(d))
    with pytest.raises(ValueError, match="reachable"):
        iep_geom.patch(*two, 0, len(v) + 1)
    with pytest.raises(ValueError, match="out of range"):
        iep_geom.dijkstra(v, f, 10_000)


def test_patch_is_the_k_nearest(body) -> None:
    v, f = body
    graph, _ = edge_graph(v, f)
    d = scipy_dijkstra(graph, directed=False, indices=42)
    patch = iep_geom.patch(v, f, 42, 300)
    assert patch[0] == 42 and len(set(patch.tolist())) == 300
    np.testing.assert_array_less(d[patch].max(), np.sort(d)[300] + 1e-6)
    assert np.all(np.diff(d[patch]) >= -1e-6)


def test_patch_geodesics_match_scipy_on_the_induced_subgraph(body) -> None:
    v, f = body
    graph, _ = edge_graph(v, f)
    symmetric = graph + graph.T
    patches = iep_geom.patch_geodesics(v, f, np.array([5, 4000]), 300)
    assert len(patches) == 2
    for seed, (vertices, distances) in zip([5, 4000], patches, strict=True):
        assert vertices[0] == seed and distances.shape == (300, 300)
        sub = symmetric[vertices][:, vertices]
        expected = scipy_dijkstra(sub, directed=False)
        np.testing.assert_allclose(distances, expected, rtol=1e-5, atol=1e-6)


def test_all_pairs_matches_scipy_and_respects_the_budget() -> None:
    v, f = grid(12, 9, 0.1)
    v[:, 2] = np.sin(v[:, 0] * 7) * 0.05  # not flat, so that paths are not all ties
    graph, _ = edge_graph(v, f)
    expected = scipy_dijkstra(graph, directed=False)
    for mode in ["edges", "edges+opposite"]:
        got = iep_geom.all_pairs_geodesics(v, f, connectivity=mode)
        np.testing.assert_allclose(got, got.T, rtol=1e-5, atol=1e-6)
        if mode == "edges":
            np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)
        else:  # more links can only shorten paths
            assert np.all(got <= expected + 1e-6) and np.any(got < expected - 1e-4)
    with pytest.raises(ValueError, match="budget"):
        iep_geom.all_pairs_geodesics(v, f, budget_bytes=1000)


@pytest.mark.parametrize("mode", ["edges", "edges+opposite"])
def test_path_incidence_gives_the_patch_distances(body, mode: str) -> None:
    v, f = body
    graph = iep_geom.GeodesicGraph(v, f, mode)
    patch = graph.patch(900, 80)
    ((vertices, distances),) = graph.patch_geodesics(np.array([900]), 80)
    np.testing.assert_array_equal(vertices, patch)
    incidence = iep_geom.path_incidence(v, f, patch, connectivity=mode)
    links = iep_geom.edges(f, mode)
    assert incidence.shape == (80 * 79 // 2, len(links)) == (80 * 79 // 2, graph.link_count)
    lengths = np.linalg.norm(v[links[:, 0]] - v[links[:, 1]], axis=1)
    i, j = np.triu_indices(80, 1)
    np.testing.assert_allclose(incidence @ lengths, distances[i, j], rtol=1e-5, atol=1e-6)
    # On another pose of the same topology, the same paths give that pose's lengths.
    stretched = v * np.float32([1.0, 1.0, 1.2])
    lengths2 = np.linalg.norm(stretched[links[:, 0]] - stretched[links[:, 1]], axis=1)
    assert np.all(incidence @ lengths2 >= incidence @ lengths - 1e-6)


def test_geodesic_graph_methods_equal_the_functions(body) -> None:
    v, f = body
    graph = iep_geom.GeodesicGraph(v, f)
    np.testing.assert_array_equal(graph.dijkstra(3), iep_geom.dijkstra(v, f, 3))
    np.testing.assert_array_equal(graph.patch(3, 50), iep_geom.patch(v, f, 3, 50))
    assert graph.vertex_count == len(v)
    np.testing.assert_array_equal(graph.distortion_ranking(), iep_geom.distortion_ranking(v, f))
    moved = v * 1.5
    np.testing.assert_array_equal(
        graph.distortion_ranking(moved), iep_geom.distortion_ranking(moved, f)
    )
    np.testing.assert_array_equal(
        graph.distortion_ranking_pair(v, moved), iep_geom.distortion_ranking_pair(v, moved, f)
    )
    with pytest.raises(ValueError, match="topology"):
        graph.distortion_ranking(v[:10])
    with pytest.raises(ValueError, match="connectivity"):
        iep_geom.GeodesicGraph(v, f, "exact")


# --- metrics --------------------------------------------------------------------------------


def test_geodesic_distortion(body) -> None:
    v, f = body
    assert iep_geom.geodesic_distortion(v, v * 1.1, f, 64) == pytest.approx(0.1, abs=1e-4)
    rotation = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], np.float32)
    assert iep_geom.geodesic_distortion(v, v @ rotation.T, f, 64) < 1e-5
    squashed = v * np.float32([1.0, 1.0, 0.5])
    assert iep_geom.geodesic_distortion(v, squashed, f, 64, seed=3) > 0.05


def test_pmd_and_disentanglement_error_closed_form() -> None:
    a = np.array([[0, 0, 0], [1, 0, 0]], np.float32)
    b = np.array([[0, 3, 0], [1, 5, 0]], np.float32)
    # After centring each on its bounding-box centre, b is a with ±1 in y.
    assert iep_geom.pmd(a, b) == pytest.approx(1.0)
    assert iep_geom.disentanglement_error(a, b) == pytest.approx(1.0)
    assert iep_geom.pmd(a, a + 7) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="vertex i"):
        iep_geom.pmd(a, b[:1])


# --- ARAP and the transfer through vertex correspondence ------------------------------------


def icosphere() -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    return sphere.vertices.astype(np.float32), sphere.faces.astype(np.int64)


def test_arap_agrees_with_libigl_with_hard_handles() -> None:
    """libigl's ARAP ('spokes' energy, the one we minimise) and ours, from the same start with
    the same hard handles and the same number of local–global iterations."""
    import igl

    v, f = icosphere()
    # Every cotangent weight is positive here, so our clamping at zero changes nothing.
    off_diagonal = iep_geom.cotan_laplacian(v, f).tocoo()
    assert off_diagonal.data[off_diagonal.row != off_diagonal.col].min() > 0
    bottom, top = np.flatnonzero(v[:, 2] < -0.7), np.flatnonzero(v[:, 2] > 0.7)
    handles = np.concatenate([bottom, top])
    turn = np.array([[np.cos(0.6), -np.sin(0.6), 0], [np.sin(0.6), np.cos(0.6), 0], [0, 0, 1]])
    targets = v.astype(np.float64).copy()
    targets[top] = targets[top] @ turn.T + [0.3, 0.0, 0.4]

    for iterations in [1, 5]:
        data = igl.ARAPData()
        data.energy = igl.ARAP_ENERGY_TYPE_SPOKES
        data.max_iter = iterations
        igl.arap_precomputation(v.astype(np.float64), f, 3, handles.astype(np.int32), data)
        theirs = igl.arap_solve(targets[handles], data, v.astype(np.float64))
        ours = iep_geom.Arap(v, f, hard=handles).deform(v, targets, iterations)
        assert ours.dtype == np.float32
        np.testing.assert_allclose(ours[handles], targets[handles], atol=1e-6)
        moved = np.abs(theirs - v).max()
        assert moved > 0.1  # a real deformation, not the rest shape
        np.testing.assert_allclose(ours, theirs, atol=2e-5 * moved)


def test_arap_local_and_global_steps_compose_to_deform() -> None:
    v, f = icosphere()
    arap = iep_geom.Arap(v, f, soft=np.arange(len(v)), soft_weights=1e-3)
    assert arap.mean_diagonal > 0
    squeezed = v * np.array([1.0, 1.0, 0.5], np.float32)
    rotations = arap.rotations(squeezed)
    assert rotations.shape == (len(v), 3, 3)
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-9)
    np.testing.assert_allclose(
        arap.solve(rotations, squeezed), arap.deform(squeezed, squeezed, 1), atol=1e-6
    )
    # Rigidly turned: every rotation is the turn, and the solve gives the turned sphere back.
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    turned = (v @ turn.T).astype(np.float32)
    np.testing.assert_allclose(
        arap.rotations(turned), np.broadcast_to(turn, (len(v), 3, 3)), atol=1e-5
    )
    np.testing.assert_allclose(arap.deform(turned, turned, 3), turned, atol=1e-5)


def test_arap_errors_are_value_errors_naming_the_element() -> None:
    v, f = icosphere()
    with pytest.raises(ValueError, match="at least one constrained vertex"):
        iep_geom.Arap(v, f)
    with pytest.raises(ValueError, match=f"vertex {len(v)} is out of range"):
        iep_geom.Arap(v, f, hard=[len(v)])
    with pytest.raises(ValueError, match="soft_weights has 2 entries for 3 soft vertices"):
        iep_geom.Arap(v, f, soft=[0, 1, 2], soft_weights=[1.0, 2.0])
    arap = iep_geom.Arap(v, f, hard=[0])
    with pytest.raises(ValueError, match=r"shape \(n, 3, 3\)"):
        arap.solve(np.zeros((len(v), 3, 2)), v)
    with pytest.raises(ValueError, match="rest shape of"):
        arap.deform(v[:-1], v[:-1])


def test_correspondence_transfer_of_a_body_onto_itself_and_onto_another(body) -> None:
    v, f = body
    np.testing.assert_allclose(iep_geom.correspondence_transfer(v, v, f), v, atol=1e-5)
    # Pose: the body with its upper half turned a quarter about the vertical axis through its
    # centre; shape: the body 20 % wider. The result keeps the shape's edges and takes the pose.
    centre = (v.min(0) + v.max(0)) / 2
    upper = v[:, 2] > centre[2]
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], np.float32)
    pose = v.copy()
    pose[upper] = (v[upper] - centre) @ turn.T + centre
    shape = v * np.array([1.2, 1.0, 1.0], np.float32)
    result = iep_geom.correspondence_transfer(pose, shape, f)
    assert result.dtype == np.float32 and result.shape == v.shape
    edge = iep_geom.edge_length_error
    assert edge(result, shape, f) < 0.5 * edge(pose, shape, f)
    # Away from the seam, the upper half is turned like the pose's (checked on x/y extents).
    top = v[:, 2] > centre[2] + 0.3 * (v[:, 2].max() - centre[2])
    width, depth, _ = np.ptp(result[top], axis=0)
    assert depth > 1.1 * width  # the wider axis now runs along y
    with pytest.raises(ValueError, match="positions given for a topology"):
        iep_geom.correspondence_transfer(pose[:-1], shape, f)
    with pytest.raises(ValueError, match="at least one iteration"):
        iep_geom.correspondence_transfer(pose, shape, f, iterations=0)


def test_the_refinement_options_are_exported() -> None:
    assert iep_geom.REFINE_ITERATIONS == 30 and iep_geom.REFINE_POSITION_WEIGHT == 2e-4
    assert iep_geom.REFINE_LINK_PARTS is True


def test_edge_length_error_closed_form() -> None:
    v, f = right_triangle()
    assert iep_geom.edge_length_error(v * 3, v, f) == pytest.approx(2.0)
    assert iep_geom.edge_length_error(v + 5, v, f) == 0.0


def test_surface_area_closed_form() -> None:
    v, f = grid(4, 3, 0.5)
    assert iep_geom.surface_area(v, f) == pytest.approx(2.0 * 1.5)
    assert iep_geom.surface_area(v * 2, f) == pytest.approx(4 * 2.0 * 1.5)


def test_meshes_of_one_face_array_share_a_topology_and_others_do_not() -> None:
    # The binding keeps the topology of the face array it saw last: a new face array of the
    # same size and vertex count must still be read, and new positions used.
    v, f = grid(6, 5, 0.5)
    v[:, 2] = np.random.default_rng(3).uniform(0.0, 1.0, len(v))
    other = f.copy()
    other[::2, 2], other[1::2, 0] = f[1::2, 2], f[::2, 1]  # each cell split by its other diagonal
    assert not np.array_equal(np.sort(other, axis=1), np.sort(f, axis=1))

    def area(v: np.ndarray, f: np.ndarray) -> float:
        u, w = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
        return float(np.linalg.norm(np.cross(u, w), axis=1).sum() / 2)

    assert area(v, f) != pytest.approx(area(v, other))
    for vertices, faces in [(v, f), (v, other), (v * 2, other), (v, f), (v * 3, f)]:
        assert iep_geom.surface_area(vertices, faces) == pytest.approx(area(vertices, faces))


def test_area_scale_brings_a_pose_source_to_an_area_and_leaves_points_alone() -> None:
    v, f = grid(4, 3, 0.5)  # area 3
    assert iep_geom.area_scale(v, f, 12.0) == pytest.approx(2.0)
    assert iep_geom.area_scale(v * 3, f, 3.0) == pytest.approx(1 / 3)
    assert iep_geom.area_scale(v, None, 12.0) == 1.0  # a point set has no area
    assert iep_geom.area_scale(v, f, 0.0) == 1.0


def test_a_write_that_runs_out_of_room_says_so_and_keeps_the_previous_file(tmp_path) -> None:
    """Under a file-size limit (``ulimit -f``; a full disk fails the same way) saving a mesh
    fails with "no space", the file written before is intact and no partial file remains."""
    import resource
    import signal
    import subprocess
    import sys

    v, _ = iep_geom.load_mesh(REPO / "assets" / "a.obj")
    path = tmp_path / "body.obj"
    small = v[:3], np.array([[0, 1, 2]])
    iep_geom.save_mesh(path, *small)
    before = path.read_bytes()

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a killed process
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))

    code = (
        "import sys, iep_geom; v, f = iep_geom.load_mesh(sys.argv[1]); "
        "iep_geom.save_mesh(sys.argv[2], v, f)"
    )
    run = subprocess.run(
        [sys.executable, "-c", code, str(REPO / "assets" / "a.obj"), str(path)],
        capture_output=True,
        text=True,
        preexec_fn=limit,
    )
    assert run.returncode != 0
    assert "body.obj: no space to write it" in run.stderr, run.stderr[-1000:]
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["body.obj"]


def test_frame_rotation_reads_a_body_in_smpls_frame_and_takes_given_axes() -> None:
    v, f = iep_geom.load_mesh(REPO / "assets" / "a.obj")
    np.testing.assert_array_equal(iep_geom.frame_rotation(v, f), np.eye(3))
    ours_to_smpl = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=np.float64)
    turned = (v @ ours_to_smpl.T).astype(np.float32)
    rotation = iep_geom.frame_rotation(turned, f)
    np.testing.assert_allclose(rotation, ours_to_smpl.T, atol=1e-12)
    np.testing.assert_allclose(turned @ rotation.T, v, atol=1e-6)
    # Given axes win; a point set takes what is given, the canonical frame otherwise.
    told = iep_geom.frame_rotation(turned, f, up="+z", front="-y")
    np.testing.assert_array_equal(told, np.eye(3))
    np.testing.assert_array_equal(iep_geom.frame_rotation(turned), np.eye(3))
    np.testing.assert_allclose(
        iep_geom.frame_rotation(turned, None, "+y", "+z"), ours_to_smpl.T, atol=1e-12
    )
    with pytest.raises(ValueError, match="not an axis"):
        iep_geom.frame_rotation(v, f, up="up")
    with pytest.raises(ValueError, match="parallel"):
        iep_geom.frame_rotation(v, f, up="+x", front="-x")


def test_registration_fits_onto_a_mesh_or_points_and_refuses_bad_options() -> None:
    # A flat strip fitted onto the same strip folded up by 45° at its middle rises with it.
    n = 9
    xs, ys = np.meshgrid(np.linspace(0, 2, n), np.linspace(0, 0.25, 2), indexing="ij")
    flat = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1).astype(np.float32)
    faces = np.array(
        [
            [2 * i + a, 2 * i + b, 2 * i + c]
            for i in range(n - 1)
            for a, b, c in ((0, 2, 1), (1, 2, 3))
        ]
    )
    folded = flat.copy()
    beyond = flat[:, 0] > 1
    folded[beyond, 2] = (flat[beyond, 0] - 1) / np.sqrt(2)
    folded[beyond, 0] = 1 + (flat[beyond, 0] - 1) / np.sqrt(2)
    registration = iep_geom.Registration(flat, faces, weights=[0.1])
    for onto in [(folded, faces), (folded, None)]:
        fitted = registration.fit(flat, *onto)
        rise = fitted[-1, 2] - fitted[0, 2]
        assert abs(rise - 1 / np.sqrt(2)) < 0.15, rise
    with pytest.raises(ValueError, match="rounds"):
        iep_geom.Registration(flat, faces, rounds=0)
    with pytest.raises(ValueError, match="vertices"):
        registration.fit(flat[:-1], folded, faces)


def test_registration_matches_a_pose_source_at_the_shape_sources_area() -> None:
    """b already in a's pose (the geometric answer), registered onto that answer made a
    quarter larger: matched at b's area it stays near the answer, matched at the pose
    source's own size it is pulled outwards, b's edges stretched."""
    a, _ = iep_geom.load_mesh(REPO / "assets" / "a.obj")
    b, faces = iep_geom.load_mesh(REPO / "assets" / "b.obj")
    answer = iep_geom.correspondence_transfer(a, b, faces)
    centre = (answer.max(0) + answer.min(0)) / 2
    larger = ((answer - centre) * 1.25 + centre).astype(np.float32)
    fits = {
        match: iep_geom.Registration(b, faces, match_area=match).fit(answer, larger, faces)
        for match in (True, False)
    }
    error = {m: iep_geom.disentanglement_error(fit, answer) for m, fit in fits.items()}
    edges = {m: iep_geom.edge_length_error(fit, b, faces) for m, fit in fits.items()}
    assert error[True] < 0.5 * error[False], error
    assert edges[True] < edges[False], edges


def test_keeping_freed_memory_stops_the_page_faults_of_repeated_regional_calls() -> None:
    # In a fresh process each, since the setting is for the whole process and for good.
    script = """
import resource, sys, iep_geom
if sys.argv[1] == "keep":
    iep_geom.keep_freed_memory()
v, f = iep_geom.load_mesh(sys.argv[2])
graph = iep_geom.GeodesicGraph(v, f)
seeds = iep_geom.top_n(graph.distortion_ranking(), 4)
for _ in range(5):
    graph.patch_geodesics(seeds, 300)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(50):
    graph.patch_geodesics(seeds, 300)
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 50)
"""
    body = str(REPO / "assets" / "body_6890.obj")
    faults = {}
    for mode in ["default", "keep"]:
        out = subprocess.run(
            [sys.executable, "-c", script, mode, body],
            capture_output=True,
            text=True,
            check=True,
            env={k: v for k, v in os.environ.items() if not k.startswith(("MALLOC_", "GLIBC_"))},
        )
        faults[mode] = float(out.stdout)
    # Four fresh 300 × 300 float32 matrices a call are 352 pages: with glibc's defaults most
    # are faulted in anew every call; kept, the freed ones are reused.
    assert faults["default"] > 50, faults
    assert faults["keep"] < 5, faults


def test_mapped_transfer_carries_a_rigid_turn_to_a_body_of_other_faces(body) -> None:
    """The body (the pose source) and the same body with its vertices reversed (the shape
    source, other faces, posed as the body is): a turn and a move of the body's frame turn and
    move the shape source; and of three frames, the body as it is is the nearest pose."""
    v, f = body
    n = len(v)
    s, fs = v[::-1].copy(), (n - 1 - f)[:, ::-1].copy()
    mapped = iep_geom.MappedTransfer(v, f, s, fs, s)
    c, sn = np.cos(0.4), np.sin(0.4)
    turn = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]], dtype=np.float32)
    frame = v @ turn.T + np.float32([0.5, 0, 0.2])
    got = mapped.transfer(frame)
    np.testing.assert_allclose(got, s @ turn.T + np.float32([0.5, 0, 0.2]), atol=2e-3)
    with pytest.raises(ValueError, match="vertices"):
        mapped.transfer(v[:10])
    bent = [v + np.float32([0.05, 0, 0]) * (v[:, 2:3] - v[:, 2].min()) ** 2 * k for k in (2, 0, 1)]
    assert iep_geom.nearest_pose(bent, f, s, fs) == 1
