"""Cutting a mesh along seams into shells, and the extra cuts that make every shell a topological disc.

A *shell* is a set of faces joined across interior edges that are not seams (``core.mesh.shell_labels``). The cut
mesh gives each shell its own copy of every vertex it touches: face corners at the same source vertex share a cut
vertex exactly when they are joined through a chain of non-seam interior edges around that vertex. A seam edge
whose endpoints are not split by any other seam therefore cuts nothing; :func:`effective_seams` says which seams
really cut.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra, minimum_spanning_tree

from core.arrays import unique, unique_pairs
from core.errors import GraphSeamError
from core.mesh import Mesh, build_edge_topology, check_edge_array


@dataclass(frozen=True, eq=False)
class CutMesh:
    """A mesh cut open along seams.

    Attributes:
        vertices: ``(Vc, 3)`` float64 positions of the cut vertices.
        faces: ``(F, 3)`` int64, face ``f`` of the source mesh over cut vertices (same face order and corners).
        source_vertex: ``(Vc,)`` int64, the source mesh vertex each cut vertex copies.
        shell_of_face: ``(F,)`` int64 shell id, ``0 .. n_shells-1``.
        shell_of_vertex: ``(Vc,)`` int64 shell of each cut vertex (a cut vertex lies in exactly one shell).
        n_shells: number of shells.
        edge_to_source: ``(Ec,)`` int64 canonical source edge id of each cut-mesh edge (over ``topology.edges``).
    """

    vertices: np.ndarray
    faces: np.ndarray
    source_vertex: np.ndarray
    shell_of_face: np.ndarray
    shell_of_vertex: np.ndarray
    n_shells: int
    edge_to_source: np.ndarray

    @cached_property
    def topology(self):
        """Edge topology of the cut faces (cut-mesh edges are over cut vertex ids)."""
        return build_edge_topology(self.faces)

    @cached_property
    def shell_stats(self) -> dict:
        """Per shell ``(n_shells,)`` int64 arrays: ``faces``, ``vertices``, ``edges``, ``boundary_loops``,
        ``euler`` (V - E + F) and ``genus`` ((2 - euler - loops) / 2)."""
        topo = self.topology
        n = self.n_shells
        nf = np.bincount(self.shell_of_face, minlength=n)
        nv = np.bincount(self.shell_of_vertex, minlength=n)
        edge_shell = self.shell_of_vertex[topo.edges[:, 0]]
        ne = np.bincount(edge_shell, minlength=n)
        loops = np.zeros(n, dtype=np.int64)
        bnd = topo.boundary
        if bnd.any():
            be = topo.edges[bnd]
            g = sp.coo_matrix((np.ones(len(be)), (be[:, 0], be[:, 1])),
                              shape=(len(self.vertices),) * 2).tocsr()
            _, lab = connected_components(g, directed=False)
            bverts = unique(be)
            # Each boundary component is a loop; count components per shell.
            comp_shell = unique_pairs(np.stack([lab[bverts], self.shell_of_vertex[bverts]], 1))
            loops = np.bincount(comp_shell[:, 1], minlength=n)
        euler = nv - ne + nf
        genus = (2 - euler - loops) // 2
        return {"faces": nf, "vertices": nv, "edges": ne, "boundary_loops": loops, "euler": euler,
                "genus": genus}

    @cached_property
    def is_disc(self) -> np.ndarray:
        """``(n_shells,)`` bool: the shell is a topological disc (one boundary loop, genus 0)."""
        s = self.shell_stats
        return (s["boundary_loops"] == 1) & (s["euler"] == 1)

    @cached_property
    def is_flattenable(self) -> np.ndarray:
        """``(n_shells,)`` bool: genus 0 with at least one boundary loop (a disc, or a disc with holes: both
        have a planar map without further cuts)."""
        s = self.shell_stats
        return (s["boundary_loops"] >= 1) & (s["genus"] == 0)


def cut_mesh(mesh: Mesh, seams: np.ndarray) -> CutMesh:
    """Cut ``mesh`` along ``seams`` ``(E,)`` bool (only manifold interior edges can be seams; boundary and
    non-manifold edges always separate faces)."""
    seams = check_edge_array(mesh, seams, "seams").astype(bool)
    topo = mesh.topology
    n_f = mesh.n_faces
    faces = mesh.faces
    join = topo.interior & ~seams
    e_ids = np.flatnonzero(join)
    start = topo.incidence_ptr[e_ids]
    f1, k1 = topo.incidence_face[start], topo.incidence_corner[start]
    f2, k2 = topo.incidence_face[start + 1], topo.incidence_corner[start + 1]
    # Corner ids 3f+k. In face f1 the edge runs a=F[f1,k1] -> b=F[f1,k1+1]; match the two corners of f2 by vertex.
    c1a = 3 * f1 + k1
    c1b = 3 * f1 + (k1 + 1) % 3
    c2a = 3 * f2 + k2
    c2b = 3 * f2 + (k2 + 1) % 3
    same = faces[f1, k1] == faces[f2, k2]  # inconsistently oriented neighbours
    rows = np.r_[c1a, c1b]
    cols = np.r_[np.where(same, c2a, c2b), np.where(same, c2b, c2a)]
    n_c = 3 * n_f
    g = sp.coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n_c, n_c)).tocsr()
    _, corner_vertex = connected_components(g, directed=False)
    corner_vertex = corner_vertex.astype(np.int64)
    # Renumber cut vertices in order of first corner so the result is deterministic and compact.
    n_vc = int(corner_vertex.max()) + 1 if n_c else 0
    first = np.full(n_vc, n_c, dtype=np.int64)
    np.minimum.at(first, corner_vertex, np.arange(n_c))
    order = np.argsort(first, kind="stable")
    rank = np.empty(n_vc, dtype=np.int64)
    rank[order] = np.arange(n_vc)
    corner_vertex = rank[corner_vertex]
    first = first[order]
    cut_faces = corner_vertex.reshape(n_f, 3)
    source_vertex = faces.reshape(-1)[first]
    # Shells: components of the cut mesh = faces joined across non-seam interior edges.
    fg = sp.coo_matrix((np.ones(len(f1), dtype=np.int8), (f1, f2)), shape=(n_f, n_f)).tocsr()
    n_shells, shell_of_face = connected_components(fg, directed=False)
    shell_of_face = shell_of_face.astype(np.int64)
    shell_of_vertex = np.empty(n_vc, dtype=np.int64)
    shell_of_vertex[cut_faces.reshape(-1)] = np.repeat(shell_of_face, 3)
    cut_topo = build_edge_topology(cut_faces)
    edge_to_source = np.empty(cut_topo.n_edges, dtype=np.int64)
    edge_to_source[cut_topo.face_edges.reshape(-1)] = topo.face_edges.reshape(-1)
    cm = CutMesh(vertices=mesh.vertices[source_vertex], faces=cut_faces, source_vertex=source_vertex,
                 shell_of_face=shell_of_face, shell_of_vertex=shell_of_vertex, n_shells=int(n_shells),
                 edge_to_source=edge_to_source)
    cm.__dict__["topology"] = cut_topo
    return cm


def effective_seams(mesh: Mesh, cut: CutMesh) -> np.ndarray:
    """``(E,)`` bool: interior source edges whose two faces use different cut vertices at either endpoint,
    i.e. the seams that really open the surface (a lone seam edge with unsplit endpoints cuts nothing)."""
    topo = mesh.topology
    # A source interior edge maps to two cut edges when it is cut, one when it is not.
    counts = np.bincount(cut.edge_to_source, minlength=mesh.n_edges)
    return topo.interior & (counts >= 2)


def _edge_graph(n: int, edges: np.ndarray, weights: np.ndarray) -> sp.csr_matrix:
    return sp.coo_matrix((np.r_[weights, weights], (np.r_[edges[:, 0], edges[:, 1]],
                                                     np.r_[edges[:, 1], edges[:, 0]])), shape=(n, n)).tocsr()


def _closing_cut(cut: CutMesh, shell: int) -> list[int]:
    """Two cut-mesh edges ``u-v-w`` through one vertex of a closed shell: the fewest edges that open it into a
    disc whose boundary has at least three vertices (one edge would leave a two-vertex slit, which no planar
    triangle map can fill without degenerate faces). The vertex is the one with the largest angle defect."""
    faces = cut.faces[cut.shell_of_face == shell]
    v = cut.vertices
    e0 = v[faces[:, 1]] - v[faces[:, 0]]
    e1 = v[faces[:, 2]] - v[faces[:, 1]]
    e2 = v[faces[:, 0]] - v[faces[:, 2]]

    def angle(a, b):
        na = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        return np.arccos(np.clip(np.einsum("ij,ij->i", a, b) / np.maximum(na, 1e-300), -1, 1))

    ang = np.stack([angle(e0, -e2), angle(e1, -e0), angle(e2, -e1)], 1)
    total = np.zeros(len(v))
    np.add.at(total, faces.reshape(-1), ang.reshape(-1))
    verts = unique(faces)
    centre = int(verts[np.argmax(2 * np.pi - total[verts])])
    ring = unique(faces[(faces == centre).any(1)])
    ring = ring[ring != centre]
    topo = cut.topology
    from core.mesh import edge_ids as _edge_ids

    class _M:  # edge_ids needs only .edges and .n_vertices
        edges = topo.edges
        n_vertices = len(v)

    # Pick u, w: two ring vertices that are not joined by an edge (so the two cut edges do not bound a face).
    u = int(ring[0])
    others = [int(w) for w in ring[1:] if _edge_ids(_M, np.array([[u, w]]))[0] < 0]
    w = others[len(others) // 2] if others else int(ring[len(ring) // 2])
    ids = _edge_ids(_M, np.array([[u, centre], [centre, w]]))
    return [int(i) for i in ids if i >= 0]


def _handle_cuts(cut: CutMesh, shell: int, connect_boundaries: bool = False) -> list[int]:
    """Cut-mesh edges that cut the handles of a shell with boundary: a tree-cotree cut graph in which each
    boundary loop is contracted to one node (so the shell becomes a closed surface of the same genus). ``T`` is the
    shortest-path tree from one boundary, the cotree is a maximum spanning tree of the dual graph weighted by the
    length of each edge's loop (Erickson & Whittlesey's greedy system of loops); each of the ``2g`` leftover edges
    closes one loop. With ``connect_boundaries`` all loops are contracted into one node instead, giving
    ``2g + b - 1`` loops whose cuts also join every boundary loop into one (the shell becomes a disc)."""
    topo = cut.topology
    in_shell = cut.shell_of_vertex[topo.edges[:, 0]] == shell
    interior = in_shell & (topo.edge_face_count == 2)
    boundary = in_shell & (topo.edge_face_count == 1)
    n = len(cut.vertices)
    be = topo.edges[boundary]
    bverts = unique(be)
    if connect_boundaries:
        loop_of = np.zeros(len(bverts), dtype=np.int64)
    else:
        g0 = sp.coo_matrix((np.ones(len(be)), (np.searchsorted(bverts, be[:, 0]), np.searchsorted(bverts, be[:, 1]))),
                           shape=(len(bverts),) * 2).tocsr()
        _, loop_of = connected_components(g0, directed=False)
    n_nodes = n + int(loop_of.max()) + 1
    root = n
    node = np.arange(n_nodes)
    node[bverts] = n + loop_of
    ie = np.flatnonzero(interior)
    ends = node[topo.edges[ie]]
    length = np.linalg.norm(cut.vertices[topo.edges[ie, 0]] - cut.vertices[topo.edges[ie, 1]], axis=1)
    length = np.maximum(length, 1e-12)
    # Keep the shortest edge of each contracted vertex pair (contraction makes parallel edges), for the tree.
    lo, hi = ends.min(1), ends.max(1)
    order = np.lexsort((length, hi, lo))
    key = lo[order] * n_nodes + hi[order]
    first = np.r_[True, key[1:] != key[:-1]]
    best = order[first]
    best = best[lo[best] != hi[best]]
    best_keys = lo[best] * n_nodes + hi[best]  # sorted: ``order`` sorts by (lo, hi)

    def step_edge(x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Index into ``ie`` of the tree step between contracted nodes ``x`` and ``p`` (arrays)."""
        return best[np.searchsorted(best_keys, np.minimum(x, p) * n_nodes + np.maximum(x, p))]

    g = _edge_graph(n_nodes, ends[best], length[best])
    dist, pred = dijkstra(g, indices=root, return_predecessors=True)
    in_tree = np.zeros(len(ie), dtype=bool)
    reached = np.flatnonzero((pred >= 0) & (np.arange(n_nodes) != root))
    in_tree[step_edge(reached, pred[reached])] = True
    # Dual graph over the shell's faces across interior non-tree edges, weighted by loop length (max tree).
    efaces = topo.edge_faces[ie]
    cand = ~in_tree
    loop_len = np.nan_to_num(dist[ends[:, 0]] + dist[ends[:, 1]], posinf=0.0) + length
    w = loop_len[cand]
    big = float(w.max()) + 1.0 if len(w) else 1.0
    nf_all = len(cut.faces)
    fa, fb = efaces[cand].min(1), efaces[cand].max(1)
    dg = sp.coo_matrix((big - w + 1e-9, (fa, fb)), shape=(nf_all, nf_all)).tocsr()
    cot = minimum_spanning_tree(dg).tocoo()
    cot_key = np.sort(np.minimum(cot.row, cot.col).astype(np.int64) * nf_all + np.maximum(cot.row, cot.col))
    cand_key = fa.astype(np.int64) * nf_all + fb
    pos = np.minimum(np.searchsorted(cot_key, cand_key), max(len(cot_key) - 1, 0))
    in_cotree = (cot_key[pos] == cand_key) if len(cot_key) else np.zeros(len(cand_key), dtype=bool)
    # Each of the 2g leftover edges closes a loop: it and the tree paths from its two ends to the root.
    out: set[int] = set()
    for i in np.flatnonzero(cand)[~in_cotree].tolist():
        out.add(int(ie[i]))
        for x in ends[i].tolist():
            path = []
            while x != root and pred[x] >= 0:
                path.append((x, int(pred[x])))
                x = path[-1][1]
            if path:
                xs, ps = np.asarray(path, dtype=np.int64).T
                out.update(ie[step_edge(xs, ps)].tolist())
    return sorted(out)


def make_discs(mesh: Mesh, seams: np.ndarray, shells: np.ndarray | None = None,
               connect_boundaries: bool = False) -> tuple[np.ndarray, np.ndarray, CutMesh]:
    """Add the cut edges that make every shell flattenable (genus 0 with a boundary).

    Closed shells get the two-edge :func:`_closing_cut`; shells of genus > 0 get the handle loops of
    :func:`_handle_cuts`. Shells with several boundary loops and genus 0 are left as they are (a planar map
    with holes exists), unless ``connect_boundaries`` is set for the shells listed in ``shells`` (ids in the cut
    of ``seams``), which are then cut into true discs (used as a fallback when such a shell will not flatten).

    Returns ``(seams + added cuts, added source edge ids (K,) int64 sorted, the final CutMesh)``.
    Raises :class:`GraphSeamError` if a shell still cannot be flattened (it would mean non-manifold input).
    """
    seams = check_edge_array(mesh, seams, "seams").astype(bool) & mesh.topology.interior
    added: list[int] = []
    cut = cut_mesh(mesh, seams)

    def apply(new_cut_edges: list[int]):
        nonlocal seams, cut
        if not new_cut_edges:
            return
        src = cut.edge_to_source[np.asarray(new_cut_edges, dtype=np.int64)]
        src = src[mesh.topology.interior[src] & ~seams[src]]
        seams = seams.copy()
        seams[src] = True
        added.extend(src.tolist())
        cut = cut_mesh(mesh, seams)

    if connect_boundaries and shells is not None and len(shells):
        # Shell ids refer to the cut of the input seams; join each one's boundary loops (handles included).
        st = cut.shell_stats
        apply([e for s in np.asarray(shells).tolist() if st["boundary_loops"][s] >= 1
               for e in _handle_cuts(cut, s, connect_boundaries=True)])
    stats = cut.shell_stats
    apply([e for s in np.flatnonzero(stats["boundary_loops"] == 0).tolist() for e in _closing_cut(cut, s)])
    stats = cut.shell_stats
    apply([e for s in np.flatnonzero((stats["boundary_loops"] > 0) & (stats["genus"] > 0)).tolist()
           for e in _handle_cuts(cut, s)])
    if not cut.is_flattenable.all():
        bad = np.flatnonzero(~cut.is_flattenable)
        st = cut.shell_stats
        s = int(bad[0])
        raise GraphSeamError(f"{mesh.name}: shell {s} cannot be cut into a disc (boundary loops "
                             f"{st['boundary_loops'][s]}, genus {st['genus'][s]}); the mesh is probably "
                             "non-manifold around it")
    return seams, np.unique(np.asarray(added, dtype=np.int64)), cut


def relief_cuts(mesh: Mesh, cut: CutMesh, shells: np.ndarray) -> np.ndarray:
    """Source edge ids of one extra cut path per listed shell: the shortest path (along the shell's uncut edges,
    by 3D length) from the shell's boundary to the shell vertex farthest from it.

    A disc stays a disc when such a slit is cut into it, and its boundary grows where the surface is farthest
    from any cut, which is what a shell that flattens only with folded faces lacks (e.g. a whole closed body
    opened by a two-edge cut). Shells without a boundary or without uncut edges get nothing.
    """
    ct = cut.topology
    e = ct.edges
    n_v = len(cut.vertices)
    lengths = np.linalg.norm(cut.vertices[e[:, 1]] - cut.vertices[e[:, 0]], axis=1)
    keys = e[:, 0] * n_v + e[:, 1]
    added: list[np.ndarray] = []
    for s in np.asarray(shells, dtype=np.int64).tolist():
        in_shell = cut.shell_of_vertex[e[:, 0]] == s
        inner = in_shell & ~ct.boundary
        bverts = unique(e[in_shell & ct.boundary])
        if not len(bverts) or not inner.any():
            continue
        g = _edge_graph(n_v, e[inner], np.maximum(lengths[inner], 1e-12))
        dist, pred = dijkstra(g, indices=bverts, min_only=True, return_predecessors=True)[:2]
        verts = np.flatnonzero(cut.shell_of_vertex == s)
        d = dist[verts]
        d[~np.isfinite(d)] = -1.0
        far = int(verts[np.argmax(d)])
        if d.max() <= 0:
            continue
        path = []
        v = far
        while pred[v] >= 0:
            u = int(pred[v])
            path.append(min(u, v) * n_v + max(u, v))
            v = u
        cut_edges = np.searchsorted(keys, np.asarray(path, dtype=np.int64))
        added.append(cut.edge_to_source[cut_edges])
    return np.unique(np.concatenate(added)) if added else np.zeros(0, dtype=np.int64)
