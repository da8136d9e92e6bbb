"""iep on meshes no one here made: the two SMPL bodies of assets/real/ (Neural Pose
Transfer's demo meshes), in SMPL's own frame, with the bundled model. Their frames are read as
SMPL's (y up, facing +z), and each one's pose put on the other without correspondence lands
within half the shape source's distance to the geometric answer (the issue's floor), the
shape source's edges kept."""

from pathlib import Path

import iep_geom
import iep_train
import numpy as np
import pytest
from iep_train.evaluate import without_correspondence

REAL = Path(__file__).resolve().parents[1] / "assets" / "real"
NAMES = ("13_643", "14_664")


@pytest.fixture(scope="module")
def meshes() -> dict:
    return {name: iep_geom.load_mesh(REAL / f"{name}.obj") for name in NAMES}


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
    assert iep_geom.disentanglement_error(v, answer) < 0.5 * unchanged
    assert iep_geom.edge_length_error(v, shape[0], shape[1]) < 0.04
