"""Polygons to triangles and back, and welding split vertices: the steps the mesh readers and writers share.

OBJ and PLY polygons become triangles with no new vertices (:func:`triangulate_polygons`, or
:func:`triangulate_flat` for polygons as flat arrays), along diagonals that are not already edges of the mesh
(:mod:`core.io.triangulate`); the added diagonals are remembered in ``Mesh.diagonal_corners`` so they are never
taken for seams and so a writer can put the polygons back (:func:`mesh_polygons`). Formats that split vertices at
UV seams (glTF, PLY with per-vertex UVs) are welded back by position (:func:`weld_positions`), so the mesh topology
is the connected surface and the seams come from UV values.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from core.errors import MeshError, warn_repair
from core.io.triangulate import split_polygons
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

    See :func:`triangulate_flat`, which this calls with the polygons as flat arrays.
    """
    sizes = np.fromiter((len(p) for p in polys_v), dtype=np.int64, count=len(polys_v))
    poly_start = np.r_[0, np.cumsum(sizes)]
    corner_v = np.fromiter((v for p in polys_v for v in p), dtype=np.int64, count=int(poly_start[-1]))
    corner_t = None
    if any(t is not None for t in polys_t):
        corner_t = np.fromiter((x for p, t in zip(polys_v, polys_t) for x in (t if t is not None else [-1] * len(p))),
                               dtype=np.int64, count=int(poly_start[-1]))
    return triangulate_flat(path, positions, texcoords, corner_v, corner_t, poly_start,
                            np.asarray(poly_group, dtype=np.int32), group_names)


def triangulate_flat(path, positions: np.ndarray, texcoords: np.ndarray, corner_v: np.ndarray,
                     corner_t: np.ndarray | None, poly_start: np.ndarray, poly_group: np.ndarray,
                     group_names) -> Mesh:
    """The triangle :class:`Mesh` of polygons given as flat arrays: polygon ``p`` has the corners
    ``poly_start[p]:poly_start[p+1]`` of ``corner_v`` (indices into ``positions``) and ``corner_t`` (into
    ``texcoords``, -1 where a corner has none; None: no UVs at all). A polygon has UVs when all its corners do.

    Consecutive repeated vertices are dropped and polygons left with fewer than three distinct vertices skipped
    (with a warning); quads are split along their shorter diagonal and n-gons fanned, with no new vertices and no
    diagonal that is already an edge (:func:`core.io.triangulate.split_polygons`); the added diagonals are marked
    in ``diagonal_corners``. Metadata: ``source_vertex_ids`` (the kept rows of ``positions``) and ``n_polygons``.

    Raises:
        MeshError: every polygon is degenerate, or a used position or texture coordinate is not finite.
    """
    n_polys = len(poly_start) - 1
    sizes = np.diff(poly_start)
    has_uv = None
    if corner_t is not None and n_polys:
        has_uv = np.logical_and.reduceat(corner_t >= 0, poly_start[:-1]) & (sizes > 0)
    sel, kept, k_start, simple = _clean_polygons(corner_v, poly_start, len(positions))
    k_v = corner_v if sel is None else corner_v[sel]
    dropped = n_polys - len(kept)
    tri_poly, tri_local = split_polygons(positions, k_v, k_start, simple)
    corners = k_start[tri_poly][:, None] + tri_local
    tris = k_v[corners]
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    if not ok.all():
        dropped += int((~ok).sum())
        tri_poly, tri_local, corners, tris = tri_poly[ok], tri_local[ok], corners[ok], tris[ok]
    if not len(tris):
        raise MeshError(path, "every face is degenerate (repeated vertices); nothing left")
    if dropped:
        warn_repair(path, f"dropped {dropped} degenerate face(s) with repeated vertices")
    n = np.diff(k_start)[tri_poly][:, None]
    gap = (tri_local[:, [1, 2, 0]] - tri_local) % n
    corner_uvs = None
    if has_uv is not None and has_uv.any():
        k_t = corner_t if sel is None else corner_t[sel]
        corner_uvs = _corner_uvs(path, texcoords, k_t[corners], has_uv[kept][tri_poly])
    used = np.flatnonzero(np.bincount(tris.reshape(-1), minlength=len(positions)))
    renumber = np.zeros(len(positions), dtype=np.int64)
    renumber[used] = np.arange(len(used))
    vertices = positions[used]
    if not np.isfinite(vertices).all():
        bad = ~np.isfinite(vertices).all(axis=1)
        first = int(used[np.flatnonzero(bad)[0]]) + 1
        raise MeshError(path, f"{int(bad.sum())} vertex position(s) are NaN or infinite (the first is vertex "
                              f"{first})")
    return Mesh(vertices=vertices, faces=renumber[tris], corner_uvs=corner_uvs,
                face_group=np.asarray(poly_group, dtype=np.int32)[kept][tri_poly], group_names=tuple(group_names),
                diagonal_corners=(gap != 1) & (gap != n - 1), name=str(path),
                metadata={"source_vertex_ids": used, "n_polygons": n_polys})


def _clean_polygons(corner_v: np.ndarray, poly_start: np.ndarray, n_positions: int):
    """Polygons without consecutive repeated vertices, and only those with at least three distinct ones.

    Returns ``(corners kept (mask, None: all), polygons kept (ids), their corner starts (K+1,), simple (K,):
    no vertex repeated at all)``.
    """
    n_polys = len(poly_start) - 1
    sizes = np.diff(poly_start)
    poly_of = np.repeat(np.arange(n_polys), sizes)
    prev = np.arange(len(corner_v)) - 1
    prev[poly_start[:-1][sizes > 0]] = poly_start[1:][sizes > 0] - 1
    keep = corner_v != corner_v[prev] if len(corner_v) else np.zeros(0, dtype=bool)
    if not keep.all():
        sizes = np.bincount(poly_of[keep], minlength=n_polys)
    k_start = np.r_[0, np.cumsum(sizes)]
    k_v = corner_v[keep]
    # Distinct vertices: a triangle without consecutive repeats has three; a quad may repeat opposite corners.
    distinct = np.minimum(sizes, 3)
    quad = np.flatnonzero(sizes == 4)
    q = k_v[k_start[quad][:, None] + np.arange(4)]
    distinct[quad] = 4 - (q[:, 0] == q[:, 2]) - (q[:, 1] == q[:, 3])
    big = sizes > 4
    if big.any():
        n_v = max(n_positions, int(corner_v.max()) + 1)
        in_big = np.repeat(big, sizes)
        distinct[big] = count_distinct(np.repeat(np.arange(n_polys), sizes)[in_big], k_v[in_big], n_polys, n_v)[big]
    valid = distinct >= 3
    kept = np.flatnonzero(valid)
    if valid.all():
        return (None if keep.all() else keep), kept, k_start, distinct == sizes
    sel = keep.copy()
    sel[keep] = np.repeat(valid, sizes)
    return sel, kept, np.r_[0, np.cumsum(sizes[kept])], (distinct == sizes)[kept]


def _corner_uvs(path, texcoords: np.ndarray, tri_t: np.ndarray, has_uv: np.ndarray) -> np.ndarray:
    """``(F, 3, 2)`` UVs of the triangles' corners from their ``texcoords`` indices ``tri_t (F,3)``, for the
    triangles whose polygon ``has_uv``."""
    if has_uv.all():
        corner_uvs = texcoords[tri_t]
    else:
        corner_uvs = np.empty((len(tri_t), 3, 2), dtype=np.float64)
        corner_uvs[has_uv] = texcoords[tri_t[has_uv]]
        # A face without UVs is its own island: give its corners values no other face has.
        missing = np.flatnonzero(~has_uv)
        corner_uvs[missing] = (-1e6 - missing.astype(np.float64))[:, None, None]
        warn_repair(path, f"{len(missing)} face(s) have no texture coordinates; they are treated as cut off")
    if not np.isfinite(corner_uvs).all():
        raise MeshError(path, "texture coordinates contain NaN or infinite values")
    return corner_uvs


def mesh_polygons(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The polygons ``mesh``'s triangles were split from (by a reader: ``diagonal_corners``), in face order.

    Returns ``(polygon of each face (F,), corner vertices (N,), polygon start (P+1,))``: polygon ``p`` is
    ``corners[start[p]:start[p+1]]``, counter-clockwise as its triangles, starting at the first corner of its first
    triangle (where the reader starts it, so it splits the same way when read again), and polygons are numbered by
    their first face. Triangles that are no polygon's part, and the triangles of a group that does not make one
    simple polygon (a diagonal with other faces on it, a boundary that is not one loop), are their own polygons.
    """
    faces, n_faces = mesh.faces, mesh.n_faces
    label = _polygon_labels(mesh)
    n_comp = int(label.max()) + 1 if n_faces else 0
    size = np.bincount(label, minlength=n_comp) + 2
    first_face = np.full(n_comp, n_faces, dtype=np.int64)
    np.minimum.at(first_face, label, np.arange(n_faces))
    # Boundary half-edges of each group (the corner edges that are not diagonals), sorted by (group, start).
    f, k = np.nonzero(~mesh.diagonal_corners)
    nv = max(mesh.n_vertices, 1)
    key = label[f] * nv + faces[f, k]
    order = np.argsort(key, kind="stable")
    f, k, key = f[order], k[order], key[order]
    comp, a, b = label[f], faces[f, k], faces[f, (k + 1) % 3]
    ok = (size > 3) & (np.bincount(comp, minlength=n_comp) == size)
    ok[comp[1:][key[1:] == key[:-1]]] = False
    succ = _lookup(key, comp * nv + b)
    ok[comp[succ < 0]] = False
    start = _lookup(key, np.arange(n_comp) * nv + faces[np.minimum(first_face, n_faces - 1), 0])
    ok &= start >= 0
    # Walk every good group's boundary loop at once, one corner per step.
    comps = np.flatnonzero(ok)
    m = size[comps]
    offsets = np.r_[0, np.cumsum(m)]
    corners = np.empty(offsets[-1], dtype=np.int64)
    cur = start[comps]
    for j in range(int(m.max()) if len(m) else 0):
        live = np.flatnonzero(j < m)
        corners[offsets[live] + j] = a[cur[live]]
        cur[live] = succ[cur[live]]
    distinct = count_distinct(np.repeat(np.arange(len(comps)), m), corners, len(comps), nv)
    good = (cur == start[comps]) & (distinct == m)
    return _assemble(faces, label, first_face, comps, corners, offsets, good)


def _polygon_labels(mesh: Mesh) -> np.ndarray:
    """Groups of faces joined across the diagonals both of whose corners say so (the edge has just those two
    faces): ``(F,)`` group id."""
    topo = mesh.topology
    diag = mesh.diagonal_corners
    marks = np.bincount(topo.face_edges[diag], minlength=topo.n_edges)
    joined = np.flatnonzero((marks == 2) & (topo.edge_face_count == 2))
    pairs = topo.edge_faces[joined]
    n = mesh.n_faces
    graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _lookup(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Position of each of ``keys`` in ``sorted_keys``, -1 where absent."""
    if len(sorted_keys) == 0:
        return np.full(len(keys), -1, dtype=np.int64)
    pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return np.where(sorted_keys[pos] == keys, pos, -1)


def _assemble(faces, label, first_face, comps, corners, offsets, good):
    """:func:`mesh_polygons`' result from the walked loops: the good ones, and every other face on its own."""
    m = np.diff(offsets)
    poly_comp, poly_size = comps[good], m[good]
    in_poly = np.zeros(len(first_face), dtype=bool)
    in_poly[poly_comp] = True
    lone = np.flatnonzero(~in_poly[label])
    sizes = np.r_[poly_size, np.full(len(lone), 3)].astype(np.int64)
    all_corners = np.concatenate([corners[np.repeat(good, m)], faces[lone].reshape(-1)])
    all_start = np.cumsum(sizes) - sizes
    # Polygons in order of their first face: the good groups and the lone triangles together.
    order = np.argsort(np.r_[first_face[poly_comp], lone], kind="stable")
    out_sizes = sizes[order]
    out_corners = all_corners[np.repeat(all_start[order], out_sizes) + within(out_sizes)]
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    comp_poly = np.full(len(first_face), -1, dtype=np.int64)
    comp_poly[poly_comp] = rank[: len(poly_comp)]
    face_poly = comp_poly[label]
    face_poly[lone] = rank[len(poly_comp):]
    return face_poly, out_corners, np.r_[0, np.cumsum(out_sizes)]


def count_distinct(group: np.ndarray, values: np.ndarray, n_groups: int, n_values: int) -> np.ndarray:
    """``(n_groups,)`` how many distinct ``values`` (each in ``[0, n_values)``) each ``group`` id has."""
    key = np.sort(group * n_values + values)
    first = np.r_[True, key[1:] != key[:-1]] if len(key) else np.zeros(0, dtype=bool)
    return np.bincount(key[first] // n_values, minlength=n_groups)


def within(sizes: np.ndarray) -> np.ndarray:
    """``0..s-1`` for each of ``sizes``, concatenated."""
    return np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)


def polygons_from_triangles(mesh: Mesh) -> tuple[np.ndarray, np.ndarray] | None:
    """The quads a reader split: ``(quads (Q,4), their two triangles (Q,2))`` in face order, or ``None`` when some
    polygon had more than four corners (:func:`mesh_polygons` gives any polygons). Triangles stay out."""
    face_poly, corners, start = mesh_polygons(mesh)
    sizes = np.diff(start)
    if (sizes > 4).any():
        return None
    quads = np.flatnonzero(sizes == 4)
    faces_of = np.argsort(face_poly, kind="stable")
    tri_start = np.cumsum(np.bincount(face_poly, minlength=len(sizes))) - (sizes - 2)
    tris = faces_of[tri_start[quads][:, None] + np.arange(2)]
    return corners[start[quads][:, None] + np.arange(4)], tris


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
