"""Triangulating polygons without inventing edges: which diagonals each polygon is split along.

A triangle stays as it is. A quad is split along its shorter diagonal, an n-gon fanned from its first corner, as
long as those diagonals are new: a diagonal that is already an edge of the mesh (a polygon edge, or another
polygon's diagonal) would give that edge a third face, a non-manifold edge the polygons do not have, and it could
split shells off the file's own UV map. Such a polygon takes the other quad diagonal, or a fan from another corner,
or ear clipping; only when no split avoids every existing edge does it keep its first one.

Everything is vectorized except the polygons in conflict (rare), which are resolved one by one in file order.
"""

from __future__ import annotations

import numpy as np


def split_polygons(positions: np.ndarray, corner_v: np.ndarray, poly_start: np.ndarray,
                   simple: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The triangles of polygons given as flat corners (polygon ``p`` is ``corner_v[poly_start[p]:poly_start[p+1]]``,
    at least 3 corners, no vertex repeated in a row).

    ``simple`` (per polygon) is False where a vertex repeats further apart: such a polygon is split as it always
    was (shorter quad diagonal, fan from the first corner), without avoiding existing edges.

    Returns ``(polygon of each triangle (T,), corners (T,3) as positions within the polygon)``, polygon by polygon
    in order, counter-clockwise as the polygon.
    """
    sizes = np.diff(poly_start)
    n_vertices = max(len(positions), 1)
    tri_poly, tri_local = _default_split(positions, corner_v, poly_start, sizes)
    edges = _polygon_edge_keys(corner_v, poly_start, sizes, n_vertices)
    diag_poly, diag_key = _diagonal_keys(corner_v, poly_start, tri_poly, tri_local, sizes, n_vertices)
    clash = _clashes(diag_key, edges)
    bad = np.zeros(len(sizes), dtype=bool)
    bad[diag_poly[clash]] = True
    bad &= simple
    if not bad.any():
        return tri_poly, tri_local
    taken = _Taken(np.sort(edges), np.sort(diag_key[~bad[diag_poly]]), n_vertices)
    redo_poly, redo_local = [], []
    for p in np.flatnonzero(bad).tolist():
        vs = corner_v[poly_start[p]:poly_start[p + 1]]
        local = _resolve(vs, positions, taken)
        redo_poly += [p] * len(local)
        redo_local += local
    keep = ~bad[tri_poly]
    tri_poly = np.r_[tri_poly[keep], np.asarray(redo_poly, dtype=np.int64)]
    tri_local = np.concatenate([tri_local[keep], np.asarray(redo_local, dtype=np.int64).reshape(-1, 3)])
    order = np.argsort(tri_poly, kind="stable")
    return tri_poly[order], tri_local[order]


def _default_split(positions, corner_v, poly_start, sizes):
    """Triangles before any conflict is looked at: quads along the shorter diagonal (the first one on a tie),
    larger polygons fanned from corner 0."""
    n_tri = np.maximum(sizes - 2, 0)
    first_tri = np.cumsum(n_tri) - n_tri
    tri_poly = np.repeat(np.arange(len(sizes)), n_tri)
    tri_local = np.empty((len(tri_poly), 3), dtype=np.int64)
    tri = np.flatnonzero(sizes == 3)
    tri_local[first_tri[tri]] = [0, 1, 2]
    quad = np.flatnonzero(sizes == 4)
    if len(quad):
        first = _first_diagonal_shorter(positions, corner_v[poly_start[quad][:, None] + np.arange(4)])
        tri_local[first_tri[quad]] = np.where(first[:, None], [0, 1, 2], [1, 2, 3])
        tri_local[first_tri[quad] + 1] = np.where(first[:, None], [0, 2, 3], [1, 3, 0])
    big = np.flatnonzero(sizes > 4)
    if len(big):
        rows = np.flatnonzero(sizes[tri_poly] > 4)
        k = rows - first_tri[tri_poly[rows]] + 1
        tri_local[rows] = np.stack([np.zeros_like(k), k, k + 1], axis=1)
    return tri_poly, tri_local


def _first_diagonal_shorter(positions: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Per quad ``(Q,4)``: whether its diagonal 0-2 is no longer than 1-3 (the split it takes)."""
    d = positions[quads[:, [0, 1]]] - positions[quads[:, [2, 3]]]
    length = np.einsum("qkx,qkx->qk", d, d)
    return length[:, 0] <= length[:, 1]


def _polygon_edge_keys(corner_v, poly_start, sizes, n_vertices) -> np.ndarray:
    """Keys ``lo * n + hi`` of every polygon edge (an edge of two polygons twice)."""
    nxt = np.arange(1, len(corner_v) + 1)
    nxt[poly_start[1:] - 1] = poly_start[:-1]
    a, b = corner_v, corner_v[nxt] if len(corner_v) else corner_v
    return np.minimum(a, b) * n_vertices + np.maximum(a, b)


def _diagonal_keys(corner_v, poly_start, tri_poly, tri_local, sizes, n_vertices):
    """``(polygon, key)`` of every diagonal the triangles add (corner edges joining non-neighbours)."""
    n = sizes[tri_poly][:, None]
    nxt = np.roll(tri_local, -1, axis=1)
    gap = (nxt - tri_local) % n
    is_diag = (gap != 1) & (gap != n - 1)
    # Each diagonal borders two triangles of its polygon, once in each direction: keep the ascending one.
    rows, cols = np.nonzero(is_diag & (tri_local < nxt))
    base = poly_start[tri_poly[rows]]
    a = corner_v[base + tri_local[rows, cols]]
    b = corner_v[base + nxt[rows, cols]]
    return tri_poly[rows], np.minimum(a, b) * n_vertices + np.maximum(a, b)


def _clashes(diag_key: np.ndarray, edge_key: np.ndarray) -> np.ndarray:
    """Which diagonals are also an edge, or also another polygon's diagonal."""
    order = np.argsort(diag_key, kind="stable")
    key = diag_key[order]
    clash = np.zeros(len(key), dtype=bool)
    same = key[1:] == key[:-1]
    clash[1:] |= same
    clash[:-1] |= same
    if len(key):
        pos = np.minimum(np.searchsorted(key, edge_key), len(key) - 1)
        clash[pos[key[pos] == edge_key]] = True
    out = np.empty_like(clash)
    out[order] = clash
    return out


def _member(keys: np.ndarray, sorted_keys: np.ndarray) -> np.ndarray:
    if len(sorted_keys) == 0:
        return np.zeros(len(keys), dtype=bool)
    pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return sorted_keys[pos] == keys


class _Taken:
    """Edges a new diagonal must avoid: the polygon edges, the diagonals of the polygons not in conflict, and
    those chosen so far."""

    def __init__(self, edges: np.ndarray, others: np.ndarray, n_vertices: int):
        self.edges, self.others, self.n = edges, others, n_vertices
        self.chosen: set[int] = set()

    def key(self, a: int, b: int) -> int:
        return min(a, b) * self.n + max(a, b)

    def any(self, keys: list[int]) -> bool:
        if any(k in self.chosen for k in keys):
            return True
        arr = np.asarray(keys, dtype=np.int64)
        return bool(_member(arr, self.edges).any() or _member(arr, self.others).any())


def _resolve(vs: np.ndarray, positions: np.ndarray, taken: _Taken) -> list[list[int]]:
    """Triangles (positions in the polygon) of one polygon in conflict, adding only edges not ``taken``."""
    vs = vs.tolist()
    n = len(vs)
    if n == 4:
        options = [[[0, 1, 2], [0, 2, 3]], [[1, 2, 3], [1, 3, 0]]]
        if not _first_diagonal_shorter(positions, np.asarray([vs]))[0]:
            options.reverse()
        fans = options
    else:
        fans = [[[s, (s + k) % n, (s + k + 1) % n] for k in range(1, n - 1)] for s in range(n)]
    for tris in fans:
        keys = [taken.key(vs[t[0]], vs[t[2]]) for t in tris[:-1]] if n > 4 else \
            [taken.key(vs[tris[0][0]], vs[tris[0][2]])]
        if not taken.any(keys):
            taken.chosen.update(keys)
            return tris
    tris = _ear_clip(vs, taken) if n > 4 else None
    if tris is None:
        tris = fans[0]
    return tris


def _ear_clip(vs: list[int], taken: _Taken) -> list[list[int]] | None:
    """Cut ears whose new edge is not taken, until a triangle is left; None when every remaining ear is taken.
    Clipping starts from the polygon's smallest vertex id, so the polygon written back from its triangles (from
    any corner) is split the same way when read again."""
    n = len(vs)
    first = vs.index(min(vs))
    remaining = [(first + k) % n for k in range(n)]
    tris, keys = [], []
    while len(remaining) > 3:
        m = len(remaining)
        for j in range(m):
            a, b, c = remaining[j - 1], remaining[j], remaining[(j + 1) % m]
            key = taken.key(vs[a], vs[c])
            if key not in keys and not taken.any([key]):
                tris.append([a, b, c])
                keys.append(key)
                del remaining[j]
                break
        else:
            return None
    taken.chosen.update(keys)
    return tris + [remaining]
