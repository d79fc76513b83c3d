"""Polygons to triangles and back, and welding split vertices: the steps the mesh readers and writers share.

OBJ and PLY polygons become triangles with no new vertices (:func:`triangulate_polygons`), remembering the added
diagonals so they are never taken for seams and so a writer can put the quads back (:func:`polygons_from_triangles`).
Formats that split vertices at UV seams (glTF, PLY with per-vertex UVs) are welded back by position
(:func:`weld_positions`), so the mesh topology is the connected surface and the seams come from UV values.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from core.errors import MeshError, warn_repair
from core.mesh import Mesh

WELD_RELATIVE = 1e-7
"""Positions closer than this fraction of a point set's bounding-box diagonal are welded into one vertex."""


def triangulate_polygons(path, positions: np.ndarray, texcoords: np.ndarray, polys_v: list[list[int]],
                         polys_t: list[list[int] | None], poly_group: list[int], group_names) -> Mesh:
    """The triangle :class:`Mesh` of a polygon soup read from ``path`` (named in warnings and errors).

    Args:
        positions: ``(n, 3)`` float64 vertex positions; those no polygon uses are dropped.
        texcoords: ``(t, 2)`` float64 texture coordinates.
        polys_v: per polygon, its vertex indices into ``positions`` (at least 3).
        polys_t: per polygon, its corners' indices into ``texcoords``, or None (a polygon without UVs becomes its
            own island).
        poly_group: per polygon, its index into ``group_names``.

    Consecutive repeated vertices are dropped and polygons left with fewer than three distinct vertices skipped
    (with a warning); quads are split along their shorter diagonal and n-gons fanned, with no new vertices, and
    the added diagonals are marked in ``diagonal_corners``. Metadata: ``source_vertex_ids`` (the kept rows of
    ``positions``) and ``n_polygons``.

    Raises:
        MeshError: every polygon is degenerate, or a used position or texture coordinate is not finite.
    """
    tris, tri_t, tri_g, diag = [], [], [], []
    dropped = 0
    any_uv = any(t is not None for t in polys_t)
    missing_uv = 0
    for vs, ts, g in zip(polys_v, polys_t, poly_group):
        # Drop consecutive repeats (a common export artefact) before deciding what the polygon is.
        idx = [k for k in range(len(vs)) if vs[k] != vs[k - 1]]
        if len(set(vs[k] for k in idx)) < 3:
            dropped += 1
            continue
        vs = [vs[k] for k in idx]
        ts = None if ts is None else [ts[k] for k in idx]
        n = len(vs)
        for c in _polygon_corners(vs, positions):
            tri = [vs[c[0]], vs[c[1]], vs[c[2]]]
            if len(set(tri)) < 3:
                dropped += 1
                continue
            tris.append(tri)
            tri_g.append(g)
            # Corner edge k runs c[k] -> c[k+1]; it is a polygon edge when the two are neighbours in the polygon.
            diag.append([((c[(k + 1) % 3] - c[k]) % n) not in (1, n - 1) for k in range(3)])
            if ts is None:
                tri_t.append(None)
                missing_uv += 1
            else:
                tri_t.append([ts[c[0]], ts[c[1]], ts[c[2]]])
    if not tris:
        raise MeshError(path, "every face is degenerate (repeated vertices); nothing left")
    if dropped:
        warn_repair(path, f"dropped {dropped} degenerate face(s) with repeated vertices")

    faces = np.asarray(tris, dtype=np.int64)
    corner_uvs = _corner_uvs(path, texcoords, tri_t, missing_uv) if any_uv else None
    used, faces = np.unique(faces, return_inverse=True)
    faces = faces.reshape(-1, 3)
    vertices = positions[used]
    if not np.isfinite(vertices).all():
        bad = ~np.isfinite(vertices).all(axis=1)
        first = int(used[np.flatnonzero(bad)[0]]) + 1
        raise MeshError(path, f"{int(bad.sum())} vertex position(s) are NaN or infinite (the first is vertex "
                              f"{first})")
    return Mesh(vertices=vertices, faces=faces, corner_uvs=corner_uvs,
                face_group=np.asarray(tri_g, dtype=np.int32), group_names=tuple(group_names),
                diagonal_corners=np.asarray(diag, dtype=bool), name=str(path),
                metadata={"source_vertex_ids": used, "n_polygons": len(polys_v)})


def _polygon_corners(vs: list[int], positions: np.ndarray) -> list[tuple[int, int, int]]:
    """Triangles of one polygon as corner triples (positions in ``vs``): a quad split along its shorter diagonal,
    a larger polygon fanned from its first corner."""
    n = len(vs)
    if n == 3:
        return [(0, 1, 2)]
    if n == 4:
        p = positions[vs]
        if np.linalg.norm(p[0] - p[2]) <= np.linalg.norm(p[1] - p[3]):
            return [(0, 1, 2), (0, 2, 3)]
        return [(1, 2, 3), (1, 3, 0)]
    return [(0, k, k + 1) for k in range(1, n - 1)]


def _corner_uvs(path, texcoords: np.ndarray, tri_t: list[list[int] | None], missing_uv: int) -> np.ndarray:
    """``(F, 3, 2)`` UVs of the triangles' corners from their ``texcoords`` indices (``None``: no UVs)."""
    corner_uvs = np.empty((len(tri_t), 3, 2), dtype=np.float64)
    for f, t in enumerate(tri_t):
        if t is None:
            # A face without UVs is its own island: give its corners values no other face has.
            corner_uvs[f] = -1e6 - f
        else:
            corner_uvs[f] = texcoords[t]
    if missing_uv:
        warn_repair(path, f"{missing_uv} face(s) have no texture coordinates; they are treated as cut off")
    if not np.isfinite(corner_uvs).all():
        raise MeshError(path, "texture coordinates contain NaN or infinite values")
    return corner_uvs


def polygons_from_triangles(mesh: Mesh) -> tuple[np.ndarray, np.ndarray] | None:
    """Rebuild quads split by the OBJ reader: ``(quads (Q,4), triangle ids (Q,2))`` in face order, or ``None``
    when some polygon had more than four corners. Triangles without a diagonal stay triangles (not returned)."""
    diag = mesh.diagonal_corners
    n_diag = diag.sum(axis=1)
    if (n_diag > 1).any():
        return None
    topo = mesh.topology
    diag_faces = np.nonzero(n_diag == 1)[0]
    k = np.argmax(diag[diag_faces], axis=1)
    edge = topo.face_edges[diag_faces, k]
    ef = topo.edge_faces[edge]
    partner = np.where(ef[:, 0] == diag_faces, ef[:, 1], ef[:, 0])
    first = diag_faces < partner
    a, k, b = diag_faces[first], k[first], partner[first]
    fa = mesh.faces[a]
    x = fa[np.arange(len(a)), (k + 1) % 3]
    y = fa[np.arange(len(a)), (k + 2) % 3]
    z = fa[np.arange(len(a)), k]
    fb = mesh.faces[b]
    w = fb[(fb != x[:, None]) & (fb != z[:, None])]
    if len(w) != len(a):
        return None
    return np.stack([x, y, z, w], axis=1), np.stack([a, b], axis=1)


def weld_positions(positions: np.ndarray, relative_tol: float = WELD_RELATIVE) -> tuple[np.ndarray, np.ndarray]:
    """Merge equal (and nearly equal) points. ``positions (n, 3)`` -> ``(welded (m, 3), index (n,) into it)``.

    Points within ``relative_tol`` x the bounding-box diagonal are joined (transitively); each group takes the
    position of its first point, and welded points keep the order of their first appearance (so a file written by
    :func:`core.io.gltf.write_gltf` reads back with the original vertex order).
    """
    if len(positions) == 0:
        return positions.reshape(0, 3), np.zeros(0, dtype=np.int64)
    uniq, first_seen, inverse = np.unique(positions, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first_seen, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    uniq = uniq[order]
    inverse = rank[inverse.ravel()]
    tol = relative_tol * float(np.linalg.norm(uniq.max(axis=0) - uniq.min(axis=0)))
    if tol > 0 and len(uniq) > 1:
        pairs = cKDTree(uniq).query_pairs(tol, output_type="ndarray")
        if len(pairs):
            n = len(uniq)
            graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
            _, label = connected_components(graph, directed=False)
            _, first = np.unique(label, return_index=True)
            # Relabel in order of first appearance, like ``uniq``.
            order = np.argsort(first)
            rank = np.empty_like(order)
            rank[order] = np.arange(len(order))
            uniq = uniq[np.sort(first)]
            inverse = rank[label][inverse]
    return uniq, inverse.astype(np.int64)
