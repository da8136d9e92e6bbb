"""IEP-GAN for unsupervised 3D pose transfer: data, model, training, evaluation and export.

All geometry (meshes, Laplacians, ranking, patch geodesics, metrics) comes from the Rust
library iep-geom through its Python binding ``iep_geom``; nothing here re-implements it.
"""

__version__ = "0.1.0"
