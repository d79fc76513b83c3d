"""Learning seams: per-edge features, dual graphs, seam networks, training, checkpoints, metrics, prediction and
the named training recipes.

May import: numpy, scipy, torch, torch_geometric, and the base modules of ``core`` (``mesh``, ``arrays``,
``errors``, ``progress``, ``versioned``, ``geometry``, ``io``). Never ``core.seams``, ``core.uv``, ``core.data``,
``core.pipeline`` or ``core.cli``. torch is imported by the modules that need it; importing ``core.learn`` itself
costs nothing.
"""
