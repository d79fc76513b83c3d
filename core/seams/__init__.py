"""Seam post-processing: probabilities to clean seams (threshold, skeleton, threshold-nested sweep, Distortion
Steiner Tree, seam ends), the tuning of those settings on labelled meshes, seam edits and seam label sidecars.

May import: numpy, scipy, networkx, the base modules of ``core`` and ``core.uv`` (the Steiner tree and the tuning
flatten shells to measure distortion). Never torch, ``core.learn``, ``core.data``, ``core.pipeline`` or ``core.cli``.
"""
