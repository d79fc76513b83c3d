"""Blender mesh data <-> GraphSeam results, pure standard library (tested without bpy).

GraphSeam answers with Blender vertex indices: seams as vertex pairs, UVs per polygon corner in the exchange
document's corner order. These functions turn them into Blender edge flags and loop values, and measure the UV
islands of a loop UV map the way an artist sees them (polygons joined across an edge whose two sides agree in UV).
"""

from __future__ import annotations

UV_TOLERANCE = 1e-5
"""Two corner UVs closer than this (max norm) are the same point (GraphSeam's own UV tolerance)."""


def edge_index(edge_vertices) -> dict:
    """``{(lo, hi): edge}`` of a flat ``[a0, b0, a1, b1, ...]`` edge list (Blender's ``mesh.edges`` order)."""
    out = {}
    for i in range(len(edge_vertices) // 2):
        a, b = edge_vertices[2 * i], edge_vertices[2 * i + 1]
        out[(a, b) if a < b else (b, a)] = i
    return out


def seam_flags(edge_vertices, pairs) -> tuple:
    """``(flags, unmatched)``: one bool per Blender edge, True for the edges of the flat vertex ``pairs``, and how
    many pairs are no edge of the mesh."""
    index = edge_index(edge_vertices)
    flags = [False] * (len(edge_vertices) // 2)
    unmatched = 0
    for i in range(len(pairs) // 2):
        a, b = pairs[2 * i], pairs[2 * i + 1]
        e = index.get((a, b) if a < b else (b, a))
        if e is None:
            unmatched += 1
        else:
            flags[e] = True
    return flags, unmatched


def seam_pairs(edge_vertices, flags) -> list:
    """The flat, sorted vertex pairs ``[a0, b0, ...]`` (``a < b``) of the edges whose flag is set."""
    pairs = []
    for i, flag in enumerate(flags):
        if flag:
            a, b = edge_vertices[2 * i], edge_vertices[2 * i + 1]
            pairs.append((a, b) if a < b else (b, a))
    return [v for pair in sorted(pairs) for v in pair]


def polygon_starts(polygon_sizes) -> list:
    """The first corner of each polygon in the flat corner lists."""
    starts, total = [], 0
    for n in polygon_sizes:
        starts.append(total)
        total += n
    return starts


def corner_order(loop_starts, loop_totals) -> list:
    """Blender loop index of each polygon corner, polygon after polygon (identity when the loops are in polygon
    order, as Blender keeps them)."""
    return [s + k for s, n in zip(loop_starts, loop_totals) for k in range(n)]


def _find(parent: list, i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


def _same(uvs, a: int, b: int, tol: float) -> bool:
    return abs(uvs[2 * a] - uvs[2 * b]) <= tol and abs(uvs[2 * a + 1] - uvs[2 * b + 1]) <= tol


def uv_islands(polygon_sizes, polygon_vertices, corner_uvs, tol: float = UV_TOLERANCE) -> tuple:
    """``(count, island of each polygon)`` of a UV map given per polygon corner (flat ``[u0, v0, u1, ...]``):
    polygons sharing an edge are in one island when they give both endpoints the same UV (within ``tol``)."""
    n_p = len(polygon_sizes)
    parent = list(range(n_p))
    sides = {}
    for p, (start, n) in enumerate(zip(polygon_starts(polygon_sizes), polygon_sizes)):
        for k in range(n):
            ca, cb = start + k, start + (k + 1) % n
            a, b = polygon_vertices[ca], polygon_vertices[cb]
            key, corners = ((a, b), (ca, cb)) if a < b else ((b, a), (cb, ca))
            first = sides.setdefault(key, (p, corners))
            if first[0] != p and _same(corner_uvs, first[1][0], corners[0], tol) \
                    and _same(corner_uvs, first[1][1], corners[1], tol):
                parent[_find(parent, p)] = _find(parent, first[0])
    roots, island = {}, []
    for p in range(n_p):
        island.append(roots.setdefault(_find(parent, p), len(roots)))
    return len(roots), island


def same_partition(a, b) -> bool:
    """Whether two labellings group the same items together (label values may differ)."""
    if len(a) != len(b):
        return False
    forward, backward = {}, {}
    for x, y in zip(a, b):
        if forward.setdefault(x, y) != y or backward.setdefault(y, x) != x:
            return False
    return True
