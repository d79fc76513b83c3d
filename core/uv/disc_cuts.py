"""The extra cuts that make a shell flattenable or relieve it: the two-edge closing cut of a closed shell, the
handle loops of a shell of genus > 0 (tree-cotree), and relief slits from the boundary into a shell that folds.

Every function takes a :class:`~core.uv.cut.CutMesh` and returns cut-mesh edge ids (or source edge ids for
:func:`relief_cuts`); :func:`core.uv.cut.make_discs` applies them.

No cut runs along a polygon's triangulation diagonal while another way exists (:func:`priced`): a cut there would
split the polygon between two sides of a seam, which no polygon file (OBJ, Blender) can hold, so the exported mesh
would lose the polygon. The polygon edges alone always connect a polygon mesh, so the detour is short.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra, minimum_spanning_tree

from core.arrays import unique
from core.mesh import Mesh

if TYPE_CHECKING:
    from core.uv.cut import CutMesh


DIAGONAL_PENALTY = 1e3
"""A cut edge on a triangulation diagonal costs this many times its price: it is taken only where no path along
polygon edges exists."""


def priced(cut: CutMesh, edge_ids: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``weights`` of the cut-mesh edges ``edge_ids``, times :data:`DIAGONAL_PENALTY` on triangulation diagonals."""
    if cut.diagonal is None:
        return weights
    return np.where(cut.diagonal[edge_ids], weights * DIAGONAL_PENALTY, weights)


def edge_graph(n: int, edges: np.ndarray, weights: np.ndarray) -> sp.csr_matrix:
    return sp.coo_matrix((np.r_[weights, weights], (np.r_[edges[:, 0], edges[:, 1]],
                                                     np.r_[edges[:, 1], edges[:, 0]])), shape=(n, n)).tocsr()


def closing_cut(cut: CutMesh, shell: int) -> list[int]:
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
    topo = cut.topology
    from core.mesh import edge_ids as _edge_ids

    class _M:  # edge_ids needs only .edges and .n_vertices
        edges = topo.edges
        n_vertices = len(v)

    ring = unique(faces[(faces == centre).any(1)])
    ring = ring[ring != centre]
    if cut.diagonal is not None:  # cut along polygon edges where the vertex has two of them
        spoke = _edge_ids(_M, np.stack([np.full(len(ring), centre), ring], 1))
        along = ring[~cut.diagonal[spoke]]
        ring = along if len(along) >= 2 else ring

    # Pick u, w: two ring vertices that are not joined by an edge (so the two cut edges do not bound a face).
    u = int(ring[0])
    others = [int(w) for w in ring[1:] if _edge_ids(_M, np.array([[u, w]]))[0] < 0]
    w = others[len(others) // 2] if others else int(ring[len(ring) // 2])
    ids = _edge_ids(_M, np.array([[u, centre], [centre, w]]))
    return [int(i) for i in ids if i >= 0]


def handle_cuts(cut: CutMesh, shell: int, connect_boundaries: bool = False) -> list[int]:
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
    length = priced(cut, ie, np.maximum(length, 1e-12))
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

    g = edge_graph(n_nodes, ends[best], length[best])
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
        g = edge_graph(n_v, e[inner], priced(cut, np.flatnonzero(inner), np.maximum(lengths[inner], 1e-12)))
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
