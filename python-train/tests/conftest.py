import json
from dataclasses import replace
from pathlib import Path

import iep_geom
import numpy as np
import pytest

from iep_train.config import TRAIN_CONFIGS, TrainConfig
from iep_train.data.synth import SynthConfig, generate

REPO = Path(__file__).resolve().parents[2]

#: A small synthetic set: 3 subjects in the named poses and 2 random ones, 2,500 vertices.
SMALL = SynthConfig(subjects=3, random_poses=2, topology="2500", seed=11, preview_count=4)


#: Tiny D_Lap and geodesic patches and few smoothing steps, so that a test iteration is fast.
TINY = replace(
    TRAIN_CONFIGS["cpu"],
    stages=(2, 2, 2),
    batch_size=2,
    extrinsic_references=2,
    extrinsic_points=24,
    extrinsic_patches=2,
    extrinsic_patch_size=16,
    max_smoothing=4,
    intrinsic_seeds=2,
    intrinsic_patch_size=40,
    checkpoint_every=1000,
    log_every=1,
)


def config_file(tmp_path: Path, config: TrainConfig = TINY) -> str:
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(config.to_json()))
    return str(path)


@pytest.fixture(scope="session")
def synth_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synth")
    generate(root, SMALL)
    return root


@pytest.fixture(scope="session")
def body() -> tuple[np.ndarray, np.ndarray]:
    """The bundled 6,890-vertex body (assets/README.md says how it was made)."""
    return iep_geom.load_mesh(REPO / "assets" / "body_6890.obj")


def grid(cells_x: int, cells_y: int, spacing: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A planar grid in z = 0 with (cells_x + 1) × (cells_y + 1) vertices, row by row."""
    row = cells_x + 1
    xs, ys = np.meshgrid(np.arange(cells_x + 1), np.arange(cells_y + 1))
    v = np.stack([xs.ravel() * spacing, ys.ravel() * spacing, np.zeros(xs.size)], axis=1)
    faces = []
    for j in range(cells_y):
        for i in range(cells_x):
            a = j * row + i
            faces += [[a, a + 1, a + row + 1], [a, a + row + 1, a + row]]
    return v.astype(np.float32), np.array(faces, dtype=np.int64)


def edge_graph(v: np.ndarray, f: np.ndarray):
    """The mesh's edge graph as a scipy csgraph, built independently of iep_geom."""
    import scipy.sparse as sp

    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    w = np.linalg.norm(v[e[:, 0]].astype(np.float64) - v[e[:, 1]], axis=1)
    n = len(v)
    return sp.csr_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n)), e
