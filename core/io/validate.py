"""Checks every loaded mesh passes once, where it enters GraphSeam."""

from __future__ import annotations

import numpy as np

from core.errors import MeshError, warn_repair
from core.mesh import Mesh


def validate_mesh(mesh: Mesh, path=None) -> Mesh:
    """Reject unusable meshes with a clear error; warn about oddities the pipeline tolerates."""
    path = path or mesh.name
    if mesh.n_faces == 0 or mesh.n_vertices == 0:
        raise MeshError(path, "the mesh is empty (no faces)")
    if mesh.faces.ndim != 2 or mesh.faces.shape[1] != 3:
        raise MeshError(path, f"faces must be triangles, got shape {mesh.faces.shape}")
    if mesh.faces.min() < 0 or mesh.faces.max() >= mesh.n_vertices:
        raise MeshError(path, f"face indices out of range 0..{mesh.n_vertices - 1}")
    if not np.isfinite(mesh.vertices).all():
        raise MeshError(path, "vertex positions contain NaN or infinite values")
    n_nm = int(mesh.topology.nonmanifold.sum())
    if n_nm:
        warn_repair(path, f"{n_nm} non-manifold edge(s) (more than two faces); they are kept, but are never "
                          "seams and never join shells")
    zero = int((mesh.face_areas <= 1e-12 * max(mesh.mean_edge_length, 1e-30) ** 2).sum())
    if zero:
        warn_repair(path, f"{zero} face(s) have zero area; they are kept but carry no distortion weight")
    return mesh
