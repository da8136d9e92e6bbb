"""Data for IEP-GAN: the synthetic body dataset (anny), loaders for FAUST, DFAUST, MANO and
ANIMAL layouts, and the bundled sample meshes. ``python -m iep_train.data --help``."""

import numpy as np


def bounding_box_centre(v: np.ndarray) -> np.ndarray:
    """The centre of the axis-aligned bounding box of points ``[..., N, 3]``, shaped to
    broadcast against them (``[..., 1, 3]``): the centring every frame and metric here uses."""
    return (v.max(axis=-2, keepdims=True) + v.min(axis=-2, keepdims=True)) / 2
