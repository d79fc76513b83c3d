"""Labelled data: the MakeHuman body family, the procedural demo characters, augmentation, seam-preserving
decimation, the MH10000 dataset and style sets.

May import: numpy, scipy, trimesh, fast_simplification, the base modules of ``core``, ``core.seams`` (labels) and
``core.learn.config`` (torch-free: the name of a model folder's config file). Never torch, the rest of
``core.learn``, ``core.uv``, ``core.pipeline`` or ``core.cli``.
"""
