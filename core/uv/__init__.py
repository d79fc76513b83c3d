"""From seams to a UV map: cutting, flattening (LSCM, SLIM and their sparse solvers), distortion figures, packing
and export.

May import: numpy, scipy, igl, xatlas and the base modules of ``core``. Never torch, ``core.learn``,
``core.seams``, ``core.data``, ``core.pipeline`` or ``core.cli``.
"""
