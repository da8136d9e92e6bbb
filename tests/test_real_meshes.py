"""iep on meshes no one here made (``real/`` of the shared data folder, which the repository
never carries: skipped, naming the path, where it is absent), with the bundled model: the two SMPL
bodies of Neural Pose Transfer's demo in SMPL's own frame (read as y up, facing +z; each one's
pose put on the other without correspondence lands within half the shape source's distance to
the geometric answer, the issue's floor, its edges kept); CesiumMan, a stylised glTF figure,
walking on its own bind pose; MakeHuman's base mesh, in decimetres, in a real SMPL pose."""

import iep_geom
import iep_train
import numpy as np
import pytest
from iep_train.answers import without_correspondence
from iep_train.data.shared import shared_file
from iep_train.evaluate import surface_distance

NAMES = ("13_643", "14_664")


def real(name: str) -> tuple[np.ndarray, np.ndarray]:
    """``real/{name}.obj`` of the shared data folder; the test is skipped where it is absent."""
    try:
        return iep_geom.load_mesh(shared_file(f"real/{name}.obj"))
    except FileNotFoundError as absent:
        pytest.skip(str(absent))


@pytest.fixture(scope="module")
def meshes() -> dict:
    return {name: real(name) for name in NAMES}


def test_their_frames_are_read_as_smpls(meshes: dict) -> None:
    smpl = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)  # into ours
    for v, f in meshes.values():
        np.testing.assert_array_equal(iep_geom.frame_rotation(v, f), smpl)


@pytest.mark.parametrize("pose_name, shape_name", [NAMES, NAMES[::-1]])
def test_a_real_pose_on_a_real_body_without_correspondence(
    meshes: dict, pose_name: str, shape_name: str
) -> None:
    pose = meshes[pose_name]
    shape, answer = without_correspondence(pose, meshes[shape_name])
    unchanged = iep_geom.disentanglement_error(shape[0], answer)
    v, faces = iep_train.transfer(pose, shape)
    np.testing.assert_array_equal(faces, shape[1])
    # The goal on real meshes (0.3×; the bundle: 0.20× and 0.13×).
    assert iep_geom.disentanglement_error(v, answer) < 0.3 * unchanged
    assert iep_geom.edge_length_error(v, shape[0], shape[1]) < 0.04


def test_cesiumman_walks_on_its_own_bind_pose() -> None:
    """A stylised glTF figure (another model, 2,338 vertices, in its own frame), its own walk
    put on its bind pose without correspondence, both frames read from the bodies (a round
    waist and a back foot pointing down once turned each 90°)."""
    pose = real("cesiumman_walk")
    shape, answer = without_correspondence(pose, real("cesiumman_bind"))
    unchanged = iep_geom.disentanglement_error(shape[0], answer)
    v, _ = iep_train.transfer(pose, shape)
    # The floor on real meshes (0.5×; the bundle: 0.41×).
    assert iep_geom.disentanglement_error(v, answer) < 0.5 * unchanged
    assert iep_geom.edge_length_error(v, shape[0], shape[1]) < 0.02


def test_a_body_in_decimetres_takes_a_pose_in_metres(meshes: dict) -> None:
    """MakeHuman's base mesh (its own topology, in MakeHuman's decimetres) in a real SMPL pose
    (metres): the result stays in decimetres, nearer the pose source's surface than b
    unchanged by more than half, b's edges kept."""
    shape = real("makehuman")
    pose = meshes["14_664"]
    v, _ = iep_train.transfer(pose, shape)
    assert np.ptp(v, axis=0).max() > 10  # a body of 1.7 m in decimetres
    unchanged = surface_distance(shape[0], pose, shape)
    assert surface_distance(v, pose, shape) < 0.4 * unchanged
    assert iep_geom.edge_length_error(v, *shape) < 0.03
