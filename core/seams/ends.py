"""Seam ends: close short gaps between seam ends, and prune short spurs.

A network that classifies edges one by one leaves two kinds of local error at the ends of seams (measured on
MH10000 in docs/postprocess.md): a seam broken by one or two missing edges of middling probability (the loop
around a limb stays open, so two shells flatten as one), and a one- or two-edge stub sticking out of a seam that
ends nowhere. Artist seams have neither: their dead ends are whole seams (four edges or more on MakeHuman), not
stubs. Two rules fix them, in this order:

1. ``close_gaps``: from every open seam end (a vertex with one seam edge, not on the mesh boundary), the most
   probable path of at most ``max_gap`` seam-eligible edges to another seam vertex or the mesh boundary is added
   when the geometric mean of its probabilities is at least ``min_probability`` and the cut it makes leaves no shell
   below ``min_shell_faces``. Ends are served best path first, so two ends facing each other share one bridge.
2. ``prune_spurs``: every branch of at most ``max_spur`` edges from an open end to a junction (a vertex with three
   or more seam edges), and every free piece of at most ``max_spur`` edges, is removed. Removing a branch never
   changes the shells: its edges have the same shell on both sides.
"""

from __future__ import annotations

import heapq

import numpy as np
import scipy.sparse as sp

from core.mesh import Mesh, check_edge_array
from core.seams.nested import cuts_off_small_shell

EPS = 1e-6


def seam_degree(mesh: Mesh, seams: np.ndarray) -> np.ndarray:
    """``(V,)`` int: seam edges at each vertex."""
    e = mesh.edges[np.asarray(seams, dtype=bool)]
    return np.bincount(e.reshape(-1), minlength=mesh.n_vertices)


def boundary_vertices(mesh: Mesh) -> np.ndarray:
    """``(V,)`` bool: vertices on the open mesh boundary (a seam reaching them is not open)."""
    out = np.zeros(mesh.n_vertices, dtype=bool)
    out[mesh.edges[mesh.topology.boundary].reshape(-1)] = True
    return out


def open_ends(mesh: Mesh, seams: np.ndarray) -> np.ndarray:
    """Vertex ids with exactly one seam edge that are not on the mesh boundary."""
    return np.flatnonzero((seam_degree(mesh, seams) == 1) & ~boundary_vertices(mesh))


def _vertex_edges(mesh: Mesh, usable: np.ndarray) -> sp.csr_matrix:
    """CSR ``(V, E)`` over the ``usable`` edges only: row ``v`` lists the usable edges at ``v``."""
    e = np.flatnonzero(usable)
    ends = mesh.edges[e]
    rows = ends.reshape(-1)
    cols = np.repeat(e, 2)
    return sp.csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(mesh.n_vertices, mesh.n_edges))


def _near_along_seams(endpoints: tuple[list, list], start: int, seam_incident: sp.csr_matrix, depth: int) -> set[int]:
    """Vertices within ``depth`` seam edges of ``start`` (a bridge to them would only cut a sliver off its own
    seam). ``endpoints``: the two endpoint columns of ``mesh.edges`` as lists (list indexing keeps the searches fast)."""
    first, second = endpoints
    indptr, indices = seam_incident.indptr, seam_incident.indices
    seen, frontier = {start}, [start]
    for _ in range(depth):
        nxt = []
        for v in frontier:
            for e in indices[indptr[v]:indptr[v + 1]].tolist():
                for w in (first[e], second[e]):
                    if w not in seen:
                        seen.add(w)
                        nxt.append(w)
        frontier = nxt
    return seen


def _best_bridge(endpoints: tuple[list, list], start: int, cost: list, incident: sp.csr_matrix, is_target: np.ndarray,
                 max_gap: int, excluded: set[int]) -> tuple[float, list[int]] | None:
    """The cheapest path (sum of ``cost``) of at most ``max_gap`` usable edges from ``start`` to a target vertex
    not in ``excluded``, entering no target before its end; ``(cost, edge ids)`` or None. ``endpoints`` and ``cost``:
    the endpoint columns of ``mesh.edges`` and the edge costs, as lists."""
    first, second = endpoints
    indptr, indices = incident.indptr, incident.indices
    best: tuple[float, list[int]] | None = None
    # (cost so far, hops, vertex, path, the path's vertices); a label-setting search over (vertex, hops) states.
    heap = [(0.0, 0, start, [], (start,))]
    settled: dict[tuple[int, int], float] = {}
    while heap:
        c, hops, v, path, visited = heapq.heappop(heap)
        if best is not None and c >= best[0]:
            break
        if v != start and is_target[v]:
            if v not in excluded:
                best = (c, path)
            continue
        if hops == max_gap:
            continue
        for e in indices[indptr[v]:indptr[v + 1]].tolist():
            if path and e == path[-1]:
                continue
            a = first[e]
            w = second[e] if a == v else a
            if w in visited:  # the start, or a vertex the path already went through: no loops
                continue
            nc = c + cost[e]
            key = (w, hops + 1)
            if settled.get(key, np.inf) <= nc:
                continue
            settled[key] = nc
            heapq.heappush(heap, (nc, hops + 1, w, path + [e], visited + (w,)))
    return best


def close_gaps(mesh: Mesh, probabilities: np.ndarray, seams: np.ndarray, eligible: np.ndarray, max_gap: int = 2,
               min_probability: float = 0.05, min_shell_faces: int = 0) -> np.ndarray:
    """Seams ``(E,)`` bool with short gaps closed (rule 1 of the module doc). ``eligible``: ``(E,)`` bool edges
    that may become seams."""
    seams = check_edge_array(mesh, seams, "seams").astype(bool).copy()
    if max_gap <= 0:
        return seams
    p = np.clip(np.asarray(probabilities, dtype=np.float64), EPS, 1.0)
    cost = -np.log(p)
    limit = -np.log(max(float(min_probability), EPS))
    usable = np.asarray(eligible, dtype=bool) & ~seams
    incident = _vertex_edges(mesh, usable)
    boundary = boundary_vertices(mesh)
    deg = seam_degree(mesh, seams)
    ends = open_ends(mesh, seams)
    if len(ends) == 0:
        return seams
    is_target = (deg > 0) | boundary
    seam_incident = _vertex_edges(mesh, seams)
    endpoints, cost_list = (mesh.edges[:, 0].tolist(), mesh.edges[:, 1].tolist()), cost.tolist()
    candidates = []
    for v in ends.tolist():
        near = _near_along_seams(endpoints, v, seam_incident, 2 * max_gap + 2)
        found = _best_bridge(endpoints, v, cost_list, incident, is_target, max_gap, near)
        if found is not None and found[0] / len(found[1]) <= limit:
            candidates.append((found[0] / len(found[1]), v, found[1]))
    candidates.sort(key=lambda t: (t[0], t[1]))
    topo = mesh.topology
    face_edges, edge_faces, interior = topo.face_edges, topo.edge_faces, topo.interior
    for _, v, path in candidates:
        if deg[v] != 1 or seams[path].any():
            continue  # an earlier bridge already reached this end, or took part of this path
        seams[path] = True
        if min_shell_faces > 1 and any(cuts_off_small_shell(face_edges, edge_faces, interior, seams, e,
                                                            min_shell_faces) for e in path):
            seams[path] = False
            continue
        np.add.at(deg, mesh.edges[path].reshape(-1), 1)
    return seams


def prune_spurs(mesh: Mesh, seams: np.ndarray, max_spur: int = 2, probabilities: np.ndarray | None = None,
                max_probability: float = 1.0) -> np.ndarray:
    """Seams ``(E,)`` bool without short stubs (rule 2 of the module doc). With ``probabilities``, a stub whose
    mean probability is at least ``max_probability`` is kept."""
    seams = check_edge_array(mesh, seams, "seams").astype(bool).copy()
    if max_spur <= 0:
        return seams
    deg = seam_degree(mesh, seams)
    boundary = boundary_vertices(mesh)
    incident = _vertex_edges(mesh, seams)
    indptr, indices = incident.indptr, incident.indices
    edges = mesh.edges
    remove: list[int] = []
    for v in open_ends(mesh, seams).tolist():
        chain, prev, cur = [], -1, v
        while True:
            nxt = [e for e in indices[indptr[cur]:indptr[cur + 1]].tolist() if e != prev]
            if len(nxt) != 1:
                break
            e = nxt[0]
            chain.append(e)
            if len(chain) > max_spur:
                break
            a, b = edges[e]
            cur, prev = int(b if a == cur else a), e
            if deg[cur] != 2 or boundary[cur]:
                break
        if len(chain) > max_spur:
            continue
        if probabilities is not None and float(np.mean(probabilities[chain])) >= max_probability:
            continue
        end_deg = deg[cur]
        if end_deg >= 3 or (end_deg == 1 and not boundary[cur]):
            remove.extend(chain)  # a stub at a junction, or a free piece (found from both ends: harmless)
    seams[remove] = False
    return seams


def clean_seam_ends(mesh: Mesh, probabilities: np.ndarray, seams: np.ndarray, eligible: np.ndarray,
                    max_gap: int = 2, min_probability: float = 0.05, max_spur: int = 2,
                    spur_max_probability: float = 1.0, min_shell_faces: int = 0) -> np.ndarray:
    """``close_gaps`` then ``prune_spurs``."""
    closed = close_gaps(mesh, probabilities, seams, eligible, max_gap, min_probability, min_shell_faces)
    return prune_spurs(mesh, closed, max_spur, np.asarray(probabilities, dtype=np.float64), spur_max_probability)
