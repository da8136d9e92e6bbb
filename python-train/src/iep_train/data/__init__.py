"""Data for IEP-GAN: the synthetic body dataset (anny), loaders for FAUST, DFAUST, MANO and
ANIMAL layouts, and the bundled sample meshes. ``python -m iep_train.data --help``."""
