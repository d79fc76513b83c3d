"""Skeletonization of thick seam candidates into seams exactly one edge thick (paper section 5.3).

The candidate edges (probability at or above the threshold) and the faces they enclose form a complex: a vertex
is a candidate when a candidate edge touches it, and a polygon (a triangle, or a quad made of two triangles joined
by a triangulation diagonal) is *filled* when all of its edges are candidates. Thinning removes vertices from
this complex, lowest vertex probability first (vertex probability = max over its incident edges), one at a time:

- *simple* vertices only, whose removal keeps the complex's topology (components and loops). With ``k`` candidate
  edges and ``m`` filled polygons around a vertex, its link in the complex is ``k - m`` separate arcs, or a full
  circle when every polygon around it is filled; the vertex is simple exactly when ``k - m == 1``;
- and only if afterwards every removed vertex is still within ``distance`` candidate edges of the remaining
  vertices (so a long thin branch is shortened by at most ``distance`` edges instead of eaten away).

Seams are the candidate edges between remaining vertices. A polygon whose edges are all still seams (left where the
distance rule stopped the thinning) loses its lowest-probability edge, so no one-polygon shell survives.

"One edge thick", as tested: no face or polygon has all of its edges seams; every seam is a candidate; the seams
have as many connected components as the candidates; every candidate vertex is within ``distance`` edges of a
seam vertex (or is one).
"""

from __future__ import annotations

import heapq
import weakref
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from core.arrays import ranges, unique, unique_pairs
from core.mesh import Mesh, check_edge_array


@dataclass(frozen=True, eq=False)
class PolygonTopology:
    """Polygons of a mesh (triangles joined across triangulation diagonals) and their edges.

    Attributes:
        polygon_of_face: ``(F,)`` int64.
        edge_ptr, edge_ids: CSR list of each polygon's edges (diagonals inside it excluded).
        edge_polygons: ``(E, 2)`` int64 the (up to two) polygons each edge bounds, ``-1`` where none.
        eligible: ``(E,)`` bool edges that can be seams (manifold interior, not a triangulation diagonal).
        vertex_ptr, vertex_ids: CSR list of each polygon's vertices.
    """

    polygon_of_face: np.ndarray
    edge_ptr: np.ndarray
    edge_ids: np.ndarray
    edge_polygons: np.ndarray
    eligible: np.ndarray
    vertex_ptr: np.ndarray
    vertex_ids: np.ndarray

    def polygon_vertices(self, polygons: np.ndarray) -> dict[int, list[int]]:
        """The vertices of each of ``polygons`` as Python lists (for the thinning loop, which touches only the
        polygons next to candidate edges, so no mesh-sized list is built)."""
        polygons = np.asarray(polygons, dtype=np.int64)
        start, stop = self.vertex_ptr[polygons], self.vertex_ptr[polygons + 1]
        flat = self.vertex_ids[ranges(start, stop - start)].tolist()
        bounds = np.r_[0, np.cumsum(stop - start)].tolist()
        return {p: flat[bounds[i]:bounds[i + 1]] for i, p in enumerate(polygons.tolist())}

    @property
    def n_polygons(self) -> int:
        return len(self.edge_ptr) - 1


_CACHE: "weakref.WeakKeyDictionary[Mesh, PolygonTopology]" = weakref.WeakKeyDictionary()


def seam_eligible(mesh: Mesh) -> np.ndarray:
    """``(E,)`` bool: edges that can carry a seam (manifold interior and not a triangulation diagonal)."""
    return mesh.topology.interior & ~mesh.diagonal_edges


def polygon_topology(mesh: Mesh) -> PolygonTopology:
    """The polygons of ``mesh`` (cached per mesh object)."""
    cached = _CACHE.get(mesh)
    if cached is not None:
        return cached
    topo = mesh.topology
    n_f = mesh.n_faces
    diag = mesh.diagonal_edges & topo.interior
    ef = topo.edge_faces
    d = np.flatnonzero(diag)
    g = sp.coo_matrix((np.ones(len(d)), (ef[d, 0], ef[d, 1])), shape=(n_f, n_f)).tocsr()
    _, poly = connected_components(g, directed=False)
    poly = poly.astype(np.int64)
    fe = topo.face_edges
    pairs = np.stack([np.repeat(poly, 3), fe.reshape(-1)], 1)
    pairs = pairs[~diag[pairs[:, 1]]]
    pairs = unique_pairs(pairs)
    n_p = int(poly.max()) + 1 if n_f else 0
    ptr = np.zeros(n_p + 1, dtype=np.int64)
    np.cumsum(np.bincount(pairs[:, 0], minlength=n_p), out=ptr[1:])
    edge_polygons = np.full((topo.n_edges, 2), -1, dtype=np.int64)
    order = np.lexsort((pairs[:, 0], pairs[:, 1]))
    pe = pairs[order]
    first = np.r_[True, pe[1:, 1] != pe[:-1, 1]]
    edge_polygons[pe[first, 1], 0] = pe[first, 0]
    second = ~first
    edge_polygons[pe[second, 1], 1] = pe[second, 0]
    # Vertices of each polygon: unique (polygon, vertex) pairs from its faces, as CSR.
    pv = unique_pairs(np.stack([np.repeat(poly, 3), mesh.faces.reshape(-1)], 1))
    vptr = np.searchsorted(pv[:, 0], np.arange(n_p + 1))
    pt = PolygonTopology(polygon_of_face=poly, edge_ptr=ptr, edge_ids=pairs[:, 1].copy(),
                         edge_polygons=edge_polygons, eligible=seam_eligible(mesh), vertex_ptr=vptr,
                         vertex_ids=pv[:, 1].copy())
    _CACHE[mesh] = pt
    return pt


def vertex_probabilities(mesh: Mesh, probabilities: np.ndarray) -> np.ndarray:
    """``(V,)`` max probability over each vertex's seam-eligible incident edges (0 where none)."""
    p = np.where(seam_eligible(mesh), probabilities, 0.0)
    out = np.zeros(mesh.n_vertices)
    e = mesh.edges
    np.maximum.at(out, e[:, 0], p)
    np.maximum.at(out, e[:, 1], p)
    return out


def skeletonize(mesh: Mesh, candidates: np.ndarray, probabilities: np.ndarray, distance: int = 3) -> np.ndarray:
    """Thin candidate seam edges ``(E,)`` bool into a one-edge-thick skeleton ``(E,)`` bool (see module doc).

    ``probabilities`` ``(E,)`` order the removals (lowest vertex probability first, ties by vertex id);
    ``distance`` is the skeleton distance in edges (0 keeps every candidate vertex).
    """
    candidates = check_edge_array(mesh, candidates, "candidates").astype(bool)
    probabilities = check_edge_array(mesh, probabilities, "probabilities").astype(np.float64)
    pt = polygon_topology(mesh)
    cand = candidates & pt.eligible
    ce = np.flatnonzero(cand)
    if not len(ce):
        return cand
    pv = vertex_probabilities(mesh, probabilities)
    ptr_l, nbr_v_l, nbr_e_l, verts, deg_all = _candidate_graph(mesh.edges, ce, mesh.n_vertices)
    verts_l = verts.tolist()
    # Everything below lives on the candidates only (dicts and sets), so the cost follows their number, not the
    # mesh size.
    in_r = set(verts_l)
    active = set(ce.tolist())
    deg = dict(zip(verts_l, deg_all[verts].tolist()))
    edge_poly, pc_l, psize_l, poly_vertices, nfilled_l = _polygon_fill(pt, ce)
    dist = dict.fromkeys(verts_l, 0)
    pv_l = dict(zip(verts_l, pv[verts].tolist()))
    heap = [(pv_l[v], v) for v in verts_l]
    heapq.heapify(heap)
    queued = set(verts_l)
    while heap:
        _, v = heapq.heappop(heap)
        queued.discard(v)
        if v not in in_r or deg[v] - nfilled_l.get(v, 0) != 1:
            continue
        new = _distances_without(v, dist, ptr_l, nbr_v_l, distance)
        if new is None:
            continue
        dist.update(new)
        in_r.discard(v)
        for k in range(ptr_l[v], ptr_l[v + 1]):
            e = nbr_e_l[k]
            if e not in active:
                continue
            active.discard(e)
            u = nbr_v_l[k]
            deg[u] -= 1
            deg[v] -= 1
            for p in edge_poly[e]:
                if p < 0:
                    continue
                if pc_l[p] == psize_l[p]:
                    for w in poly_vertices[p]:
                        nfilled_l[w] -= 1
                pc_l[p] -= 1
            if u in in_r and u not in queued:
                heapq.heappush(heap, (pv_l[u], u))
                queued.add(u)
        # Vertices whose distance grew may free others later; nothing else changes.
    seams = np.zeros(mesh.n_edges, dtype=bool)
    seams[np.fromiter(active, dtype=np.int64, count=len(active))] = True
    return _open_filled_polygons(pt, seams, probabilities)


def _candidate_graph(edges: np.ndarray, ce: np.ndarray, n_v: int):
    """The static graph of the candidate edges ``ce`` (ids into ``edges (E, 2)``) as CSR over the ``n_v``
    vertices, in Python lists for fast scalar access: ``(ptr, neighbour vertex, neighbour edge id, candidate
    vertices (sorted array), candidate degree of every vertex (n_v,) array)``."""
    a, b = edges[ce, 0], edges[ce, 1]
    rows = np.r_[a, b]
    order = np.argsort(rows, kind="stable")
    nbr_v = np.r_[b, a][order]
    nbr_e = np.r_[ce, ce][order]
    counts = np.bincount(rows, minlength=n_v)
    ptr = np.zeros(n_v + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    return ptr.tolist(), nbr_v.tolist(), nbr_e.tolist(), unique(rows), counts


def _polygon_fill(pt: PolygonTopology, ce: np.ndarray):
    """Polygon fill counts of the candidate edges ``ce``: ``(polygons of each edge {e: (p0, p1)}, candidate edges
    per touched polygon {p: n}, edges per touched polygon {p: n}, each touched polygon's corners, filled
    polygons around each vertex {v: n})``; a polygon is around ``v`` when it has ``v`` as a corner, and filled
    when all its edges are candidates."""
    ep = pt.edge_polygons[ce]
    edge_poly = dict(zip(ce.tolist(), ep.tolist()))
    touched = unique(ep[ep >= 0])
    pc_arr = np.bincount(ep[ep >= 0], minlength=pt.n_polygons)[touched]
    ps_arr = np.diff(pt.edge_ptr)[touched]
    pc_l = dict(zip(touched.tolist(), pc_arr.tolist()))
    psize_l = dict(zip(touched.tolist(), ps_arr.tolist()))
    poly_vertices = pt.polygon_vertices(touched)
    nfilled_l: dict[int, int] = {}
    for p in touched[pc_arr == ps_arr].tolist():
        for v in poly_vertices[p]:
            nfilled_l[v] = nfilled_l.get(v, 0) + 1
    return edge_poly, pc_l, psize_l, poly_vertices, nfilled_l


def _distances_without(v: int, dist: dict, ptr_l: list, nbr_v_l: list, distance: int) -> dict | None:
    """New skeleton distances ``{vertex: d}`` if ``v`` leaves the remaining set, or None when some vertex would
    exceed ``distance``. ``dist`` holds the current distances, ``ptr_l`` / ``nbr_v_l`` the candidate graph."""
    def neighbours(x):
        return nbr_v_l[ptr_l[x]:ptr_l[x + 1]]

    in_a = {v}
    level = [v]
    while level:
        nxt = set()
        for x in level:
            dx = dist[x] + 1
            for y in neighbours(x):
                if y not in in_a and dist[y] == dx:
                    nxt.add(y)
        level = []
        for y in nxt:
            dy = dist[y] - 1
            if all(z in in_a for z in neighbours(y) if dist[z] == dy):
                in_a.add(y)
                level.append(y)
    new = {}
    h = []
    for x in in_a:
        best = min((dist[z] + 1 for z in neighbours(x) if z not in in_a), default=None)
        if best is not None:
            h.append((best, x))
    heapq.heapify(h)
    while h:
        d, x = heapq.heappop(h)
        if x in new:
            continue
        if d > distance:
            return None
        new[x] = d
        for y in neighbours(x):
            if y in in_a and y not in new:
                heapq.heappush(h, (d + 1, y))
    if len(new) < len(in_a):
        return None
    return new


def _open_filled_polygons(pt: PolygonTopology, seams: np.ndarray, probabilities: np.ndarray) -> np.ndarray:
    """Drop the lowest-probability edge of every polygon whose edges are all seams."""
    seams = seams.copy()
    cnt = np.bincount(pt.edge_polygons[seams][pt.edge_polygons[seams] >= 0], minlength=pt.n_polygons)
    full = np.flatnonzero(cnt == np.diff(pt.edge_ptr))
    for p in full.tolist():
        ids = pt.edge_ids[pt.edge_ptr[p]:pt.edge_ptr[p + 1]]
        if seams[ids].all():
            seams[ids[np.argmin(probabilities[ids])]] = False
    return seams


def one_edge_thick(mesh: Mesh, seams: np.ndarray) -> bool:
    """True when no polygon (or face) has all of its edges seams."""
    pt = polygon_topology(mesh)
    seams = np.asarray(seams, dtype=bool)
    cnt = np.bincount(pt.edge_polygons[seams][pt.edge_polygons[seams] >= 0], minlength=pt.n_polygons)
    if (cnt == np.diff(pt.edge_ptr)).any():
        return False
    return not seams[mesh.topology.face_edges].all(axis=1).any()
