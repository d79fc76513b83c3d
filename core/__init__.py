"""GraphSeam core: meshes, seam labels, learning, post-processing and unwrapping.

Nothing in this package imports Qt, pyvista or ``graphseam_gui``.
"""

__version__ = "0.1.0"
