"""The Distortion Steiner Tree (paper section 5.3) and the Mehlhorn Steiner-tree approximation it uses.

See docs/postprocess.md for exactly how terminals and weights are chosen. In short, for seams ``S``:

1. Shells are the face components of the mesh cut along ``S``. A seam edge is *separating* when its two faces lie
   in different shells, and *interior* (a dangling, incomplete seam) when both faces lie in the same shell.
2. The mesh is cut along ``S`` (plus the cuts that make every shell flattenable) and flattened with one LSCM
   solve, each shell scaled so its UV area equals its 3D area; ``D_f`` is each face's UV/3D area ratio.
3. Each edge that joins two faces of one shell gets the weight ``max(1 - |D_f1 - D_f2|, min_weight)``.
4. In each shell that has interior seams, the terminals are the vertices of its interior seams plus its boundary
   (the separating seams around it and any open mesh boundary), which is already cut and so counts as one
   terminal reached at no cost. The Steiner tree (Mehlhorn's 2-approximation) over these terminals replaces the
   interior seams. Separating seams are kept, so the shells stay as they were.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra, minimum_spanning_tree

from core.arrays import unique
from core.uv.cut import cut_mesh
from core.mesh import Mesh, check_edge_array, shell_labels

VIRTUAL_WEIGHT = 1e-9


def steiner_tree_edges(n_nodes: int, edges: np.ndarray, weights: np.ndarray, terminals: np.ndarray) -> np.ndarray:
    """Mehlhorn's Steiner tree approximation on an undirected graph (works per connected component).

    Args:
        n_nodes: number of nodes.
        edges: ``(M, 2)`` int node pairs; weights: ``(M,)`` positive.
        terminals: node ids to connect (terminals in different components give one tree per component).

    Returns the ids (into ``edges``) of the tree edges, sorted.

    Steps: multi-source Dijkstra from all terminals (Voronoi regions); each edge between two regions is a bridge
    of weight ``d(u) + w + d(v)``; the MST of the terminal graph of cheapest bridges; each MST edge expanded to
    its path; the MST of the union of paths; non-terminal leaves pruned.
    """
    terminals = unique(np.asarray(terminals, dtype=np.int64))
    if len(terminals) < 2 or not len(edges):
        return np.zeros(0, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.int64)
    weights = np.asarray(weights, dtype=np.float64)
    # Keep the lightest of any parallel edges so that the sparse graph holds the right weight.
    lo, hi = edges.min(1), edges.max(1)
    order = np.lexsort((weights, hi, lo))
    keep = order[np.r_[True, (lo[order][1:] != lo[order][:-1]) | (hi[order][1:] != hi[order][:-1])]]
    keep = keep[lo[keep] != hi[keep]]
    g = sp.coo_matrix((np.r_[weights[keep], weights[keep]], (np.r_[lo[keep], hi[keep]], np.r_[hi[keep], lo[keep]])),
                      shape=(n_nodes, n_nodes)).tocsr()
    dist, pred, source = dijkstra(g, indices=terminals, min_only=True, return_predecessors=True)
    u, v, w = lo[keep], hi[keep], weights[keep]
    su, sv = source[u], source[v]
    bridge = (su >= 0) & (sv >= 0) & (su != sv) & np.isfinite(dist[u]) & np.isfinite(dist[v])
    if not bridge.any():
        return np.zeros(0, dtype=np.int64)
    bu, bv, bw = u[bridge], v[bridge], w[bridge]
    cost = dist[bu] + bw + dist[bv]
    ta, tb = np.minimum(su[bridge], sv[bridge]), np.maximum(su[bridge], sv[bridge])
    o = np.lexsort((cost, tb, ta))
    first = o[np.r_[True, (ta[o][1:] != ta[o][:-1]) | (tb[o][1:] != tb[o][:-1])]]
    tg = sp.coo_matrix((cost[first], (ta[first], tb[first])), shape=(n_nodes, n_nodes)).tocsr()
    mst = minimum_spanning_tree(tg).tocoo()
    # Map the MST's terminal pairs back to their bridge edges.
    pair_to_bridge = {(int(a), int(b)): int(k) for a, b, k in zip(ta[first], tb[first], first)}
    # Edge lookup by vertex pair: ``keep`` is sorted by (lo, hi), so one searchsorted finds any pair.
    keep_keys = lo[keep] * n_nodes + hi[keep]

    def edge_index(pairs: list) -> np.ndarray:
        p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        return keep[np.searchsorted(keep_keys, p.min(1) * n_nodes + p.max(1))]

    pairs: list[tuple[int, int]] = []
    for a, b in zip(mst.row.tolist(), mst.col.tolist()):
        k = pair_to_bridge[(min(a, b), max(a, b))]
        x, y = int(bu[k]), int(bv[k])
        pairs.append((x, y))
        for z in (x, y):
            while pred[z] >= 0:
                p = int(pred[z])
                pairs.append((z, p))
                z = p
    ids = unique(edge_index(pairs))
    # MST of the union (paths may overlap into cycles), then prune non-terminal leaves.
    ug = sp.coo_matrix((weights[ids], (edges[ids].min(1), edges[ids].max(1))), shape=(n_nodes, n_nodes)).tocsr()
    t = minimum_spanning_tree(ug).tocoo()
    ids = edge_index(np.stack([t.row, t.col], 1)) if t.nnz else np.zeros(0, dtype=np.int64)
    is_term = np.zeros(n_nodes, dtype=bool)
    is_term[terminals] = True
    while len(ids):
        ends = edges[ids]
        deg = np.bincount(ends.reshape(-1), minlength=n_nodes)
        leaf = (deg == 1) & ~is_term
        drop = leaf[ends[:, 0]] | leaf[ends[:, 1]]
        if not drop.any():
            break
        ids = ids[~drop]
    return np.sort(ids)


def preview_face_ratio(mesh: Mesh, seams: np.ndarray, faces: np.ndarray | None = None) -> np.ndarray:
    """``(F,)`` D_f of a quick map cut along ``seams``: the shells made flattenable (``core.uv.cut.make_discs``),
    one LSCM solve, each shell scaled so its UV area equals its 3D area. Used only to weigh DST edges, so the
    rare folded face of a raw LSCM map (|a_f| is used) is not repaired here. With ``faces`` (face ids) only the
    shells holding them are solved (elsewhere D_f is meaningless)."""
    from core.uv.cut import make_discs
    from core.uv.distortion import face_distortion
    from core.uv.flatten import lscm_shells
    from core.uv.shell_maps import normalize_shells

    _, _, cut = make_discs(mesh, seams)
    shells = np.arange(cut.n_shells) if faces is None else unique(cut.shell_of_face[faces])
    uv = normalize_shells(cut, lscm_shells(cut, shells))
    uv = np.where(np.isfinite(uv), uv, 0.0)
    return face_distortion(mesh, uv[cut.faces], cut.shell_of_face)["r"]


def distortion_steiner_tree(mesh: Mesh, seams: np.ndarray, face_ratio: np.ndarray | None = None,
                            min_weight: float = 0.01, keep_seams: bool = False) -> np.ndarray:
    """Connect the interior (non-separating) seams of every shell by a distortion-weighted Steiner tree.

    Args:
        mesh: the mesh; seams: ``(E,)`` bool.
        face_ratio: ``(F,)`` D_f of the map cut along ``seams`` (default: computed here with a preview unwrap).
        min_weight: floor that keeps ``1 - |D_f1 - D_f2|`` positive.
        keep_seams: the interior seams weigh almost nothing (1e-9) in the tree, so the tree keeps them and adds
            the edges that connect them; False (the paper): the tree edges replace the interior seams.

    Returns the new seams ``(E,)`` bool.
    """
    from core.seams.skeleton import seam_eligible

    seams = check_edge_array(mesh, seams, "seams").astype(bool) & mesh.topology.interior
    topo = mesh.topology
    _, shell = shell_labels(mesh, seams)
    ef = topo.edge_faces
    interior_seam = seams & (shell[ef[:, 0]] == shell[np.maximum(ef[:, 1], 0)])
    if not interior_seam.any():
        return seams
    if face_ratio is None:
        # Only the shells with interior seams get a Steiner tree, so only their D_f is needed.
        face_ratio = preview_face_ratio(mesh, seams, ef[interior_seam, 0])
    separating = seams & ~interior_seam
    cm = cut_mesh(mesh, separating)
    ct = cm.topology
    n_c = len(cm.vertices)
    src = cm.edge_to_source
    eligible = seam_eligible(mesh)
    real = (ct.edge_face_count == 2) & eligible[src]
    re = np.flatnonzero(real)
    cef = ct.edge_faces[re]
    w = np.maximum(1.0 - np.abs(face_ratio[cef[:, 0]] - face_ratio[cef[:, 1]]), min_weight)
    if keep_seams:
        w[interior_seam[src[re]]] = VIRTUAL_WEIGHT
    # One virtual node per shell joined to its boundary vertices at (almost) no cost.
    bverts = unique(ct.edges[ct.edge_face_count == 1])
    virtual = n_c + cm.shell_of_vertex[bverts]
    all_edges = np.r_[ct.edges[re], np.stack([bverts, virtual], 1)]
    all_w = np.r_[w, np.full(len(bverts), VIRTUAL_WEIGHT)]
    # Terminals: cut vertices of interior seams (each is one cut edge, joining two faces of one shell) ...
    term_edges = re[interior_seam[src[re]]]
    terms = unique(ct.edges[term_edges])
    # ... plus the boundary of every shell that holds interior seams.
    shells_with = unique(cm.shell_of_vertex[terms])
    has_boundary = np.zeros(cm.n_shells, dtype=bool)
    has_boundary[cm.shell_of_vertex[bverts]] = True
    terms = np.r_[terms, n_c + shells_with[has_boundary[shells_with]]]
    tree = steiner_tree_edges(n_c + cm.n_shells, all_edges, all_w, terms)
    tree = tree[tree < len(re)]
    out = separating.copy()
    out[src[re[tree]]] = True
    return out
