"""Checks every loaded mesh passes once, where it enters GraphSeam."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from core.errors import MeshError, warn_repair
from core.mesh import Mesh


def validate_mesh(mesh: Mesh, path=None, drop_duplicates: bool = True) -> Mesh:
    """Reject unusable meshes with a clear error; warn about oddities the pipeline tolerates.

    With ``drop_duplicates`` (the loaders), faces that repeat an earlier face exactly (the same corners in the same
    cyclic order) are dropped with a warning, as Blender's and xatlas' clean-up do: they add no surface, only
    non-manifold edges, and a file of millions of copies over a few vertices would otherwise cost gigabytes. A face
    and its reverse (a two-sided leaf or card) are both kept. The Blender exchange keeps every face (its faces
    map one to one onto Blender's polygons)."""
    path = path or mesh.name
    if mesh.n_faces == 0 or mesh.n_vertices == 0:
        raise MeshError(path, "the mesh is empty (no faces)")
    if mesh.faces.ndim != 2 or mesh.faces.shape[1] != 3:
        raise MeshError(path, f"faces must be triangles, got shape {mesh.faces.shape}")
    if mesh.faces.min() < 0 or mesh.faces.max() >= mesh.n_vertices:
        raise MeshError(path, f"face indices out of range 0..{mesh.n_vertices - 1}")
    if not np.isfinite(mesh.vertices).all():
        raise MeshError(path, "vertex positions contain NaN or infinite values")
    if drop_duplicates:
        mesh = drop_duplicate_faces(mesh, path)
    n_nm = int(mesh.topology.nonmanifold.sum())
    if n_nm:
        warn_repair(path, f"{n_nm} non-manifold edge(s) (more than two faces); they are kept, but are never "
                          "seams and never join shells")
    zero = int((mesh.face_areas <= 1e-12 * max(mesh.mean_edge_length, 1e-30) ** 2).sum())
    if zero:
        warn_repair(path, f"{zero} face(s) have zero area; they are kept but carry no distortion weight")
    return mesh


def drop_duplicate_faces(mesh: Mesh, path=None) -> Mesh:
    """``mesh`` without the faces that repeat an earlier one exactly (same corners, same cyclic order), with a
    warning naming how many; the mesh itself when there are none. Vertices are unchanged."""
    faces = mesh.faces
    first = np.argmin(faces, axis=1)
    rolled = faces[np.arange(len(faces))[:, None], (first[:, None] + np.arange(3)) % 3]
    _, keep = np.unique(rolled, axis=0, return_index=True)
    if len(keep) == len(faces):
        return mesh
    keep = np.sort(keep)
    warn_repair(path or mesh.name, f"dropped {len(faces) - len(keep)} duplicate face(s) (the same corners as an "
                                   "earlier face)")
    return replace(mesh, faces=faces[keep], face_group=mesh.face_group[keep],
                   diagonal_corners=mesh.diagonal_corners[keep],
                   corner_uvs=None if mesh.corner_uvs is None else mesh.corner_uvs[keep], metadata=dict(mesh.metadata))
