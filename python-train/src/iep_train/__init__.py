"""IEP-GAN for unsupervised 3D pose transfer: data, model, training, evaluation and export.

All geometry (meshes, Laplacians, ranking, patch geodesics, metrics) comes from the Rust
library iep-geom through its Python binding ``iep_geom``; nothing here re-implements it.
``iep_train.transfer(pose, shape, method=..., model=...)`` is the pose transfer ``iep
transfer`` runs, ``iep_train.retarget(frames, shape, ...)`` the motion retargeting ``iep
retarget`` runs (:mod:`iep_train.pipeline`).
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """``iep_train.transfer`` and ``iep_train.retarget``: :func:`iep_train.pipeline.transfer`
    and :func:`iep_train.pipeline.retarget`, imported (with torch) only when asked for."""
    if name in ("transfer", "retarget"):
        from iep_train import pipeline

        return getattr(pipeline, name)
    raise AttributeError(f"module 'iep_train' has no attribute {name!r}")
