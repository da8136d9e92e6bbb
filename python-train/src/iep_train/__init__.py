"""IEP-GAN for unsupervised 3D pose transfer: data, model, training, evaluation and export.

All geometry (meshes, Laplacians, ranking, patch geodesics, metrics) comes from the Rust
library iep-geom through its Python binding ``iep_geom``; nothing here re-implements it.
``iep_train.transfer(pose, shape, method=..., model=...)`` is the pose transfer ``iep
transfer`` runs (:mod:`iep_train.pipeline`).
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """``iep_train.transfer``: :func:`iep_train.pipeline.transfer`, imported (with torch) only
    when asked for."""
    if name == "transfer":
        from iep_train.pipeline import transfer

        return transfer
    raise AttributeError(f"module 'iep_train' has no attribute {name!r}")
