"""Per-face, per-edge and per-vertex geometry of a triangle list: the one place these formulas live.

Plain numpy functions on ``vertices (V, 3)`` float64 and ``faces (F, 3)`` int vertex indices (or ``edges (E, 2)``),
with no :class:`~core.mesh.Mesh` needed, so that the mesh's cached properties, the learned features, the flattener
and the file writers all compute face normals, face areas, vertex normals and edge lengths the same way, to the
last bit. Every face quantity comes from one cross product ``(p1 - p0) x (p2 - p0)``, whose length is twice the
face area; degenerate faces give zero vectors, never NaN.
"""

from __future__ import annotations

import numpy as np


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F, 3)`` float64 unnormalized face normals ``(p1 - p0) x (p2 - p0)``, counter-clockwise faces pointing
    out; each one's length is twice the face's area (zero for a degenerate face)."""
    p = vertices[faces]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def double_face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F,)`` float64 twice the area of each face (the length of its :func:`face_normals` vector)."""
    return np.linalg.norm(face_normals(vertices, faces), axis=1)


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F,)`` float64 area of each face, ``>= 0``."""
    return 0.5 * double_face_areas(vertices, faces)


def unit_face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F, 3)`` float64 unit face normals (zero vectors for degenerate faces)."""
    fn = face_normals(vertices, faces)
    return fn / np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, fallback=None) -> np.ndarray:
    """``(V, 3)`` float64 area-weighted unit vertex normals: the sum of the :func:`face_normals` of the faces
    around each vertex, normalized.

    Where that sum is zero (an unreferenced vertex, or faces that cancel) the row is ``fallback`` (a 3-vector;
    default: the zero vector). The sum runs face by face in corner order (one ``bincount`` per coordinate), so
    the result is the same for every caller to the last bit.
    """
    n_v = len(vertices)
    fn = np.repeat(face_normals(vertices, faces), 3, axis=0)
    corners = np.asarray(faces).reshape(-1)
    n = np.stack([np.bincount(corners, weights=fn[:, c], minlength=n_v) for c in range(3)], axis=1)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    out = n / np.where(length > 0, length, 1.0)
    if fallback is not None:
        out[length[:, 0] <= 0] = fallback
    return out


def edge_lengths(vertices: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``(E,)`` float64 length of each edge ``edges (E, 2)`` (vertex index pairs, either order)."""
    return np.linalg.norm(vertices[edges[:, 1]] - vertices[edges[:, 0]], axis=1)
