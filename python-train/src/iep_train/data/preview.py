"""Preview grids of meshes as PNG (matplotlib, flat Lambert shading, seen from the front)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from iep_train.atomic import atomic_path
from iep_train.data import bounding_box_centre


def render_grid(
    meshes: list[tuple[np.ndarray, np.ndarray, str]],
    path: Path,
    columns: int = 6,
    panel_inches: float = 2.2,
) -> Path:
    """Renders ``(vertices, faces, title)`` meshes side by side into a PNG, written atomically.

    Bodies face −Y with Z up (anny's frame), so the camera looks along +Y.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    rows = -(-len(meshes) // columns)
    fig = plt.figure(figsize=(columns * panel_inches, rows * panel_inches * 1.3))
    light = np.array([0.3, -1.0, 0.6])
    light /= np.linalg.norm(light)
    for i, (v, f, title) in enumerate(meshes):
        ax = fig.add_subplot(rows, columns, i + 1, projection="3d")
        triangles = v[f]
        normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12
        shade = 0.25 + 0.75 * np.clip(normals @ light, 0.0, 1.0)
        colours = np.outer(shade, [0.78, 0.66, 0.58])
        ax.add_collection3d(Poly3DCollection(triangles, facecolors=colours, linewidths=0))
        centre = bounding_box_centre(v)[0]
        half = (v.max(axis=0) - v.min(axis=0)).max() / 2
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=5, azim=-90)
        ax.set_axis_off()
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=80)
    plt.close(fig)
    return Path(path)
