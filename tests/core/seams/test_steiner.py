import networkx as nx
import numpy as np

from core.mesh import edge_ids, shell_labels
from core.seams.steiner import distortion_steiner_tree, steiner_tree_edges
from core.seams.skeleton import seam_eligible
from tests.core.uv.test_cut import grid


def test_star_uses_the_cheap_centre():
    # Terminals 0,1,2 around centre 3: spokes cost 1, direct ring edges cost 2.5 (more than two spokes).
    edges = np.array([[0, 3], [1, 3], [2, 3], [0, 1], [1, 2], [0, 2]])
    w = np.array([1, 1, 1, 2.5, 2.5, 2.5])
    ids = steiner_tree_edges(4, edges, w, np.array([0, 1, 2]))
    assert ids.tolist() == [0, 1, 2]
    # Mehlhorn's 2-approximation takes direct terminal-terminal edges when each beats two spokes.
    w2 = np.array([1, 1, 1, 1.9, 1.9, 1.9])
    assert len(steiner_tree_edges(4, edges, w2, np.array([0, 1, 2]))) == 2


def test_tree_spans_terminals_and_matches_networkx_weight():
    rng = np.random.default_rng(3)
    g = grid(8)
    w = rng.uniform(0.1, 1.0, g.n_edges)
    terms = rng.choice(g.n_vertices, 10, replace=False)
    ids = steiner_tree_edges(g.n_vertices, g.edges, w, terms)
    G = nx.Graph()
    G.add_edges_from((int(a), int(b)) for a, b in g.edges[ids])
    assert nx.is_tree(G) and set(terms.tolist()) <= set(G.nodes)
    # Non-terminal leaves are pruned.
    assert all(G.degree(n) > 1 or n in set(terms.tolist()) for n in G.nodes)
    full = nx.Graph()
    for (a, b), x in zip(g.edges.tolist(), w.tolist()):
        full.add_edge(a, b, weight=x)
    ref = nx.algorithms.approximation.steiner_tree(full, terms.tolist(), method="mehlhorn")
    ours = w[ids].sum()
    theirs = sum(d["weight"] for _, _, d in ref.edges(data=True))
    assert ours <= 1.05 * theirs + 1e-9


def test_dst_connects_a_dangling_seam_to_the_boundary_and_keeps_shells():
    g = grid(8)
    seams = np.zeros(g.n_edges, bool)
    # An interior slit in the middle of the open grid (vertices along one row, away from the border).
    row = [3 * 9 + j for j in range(3, 6)]
    for a, b in zip(row, row[1:]):
        seams[edge_ids(g, np.array([[a, b]]))[0]] = True
    out = distortion_steiner_tree(g, seams, face_ratio=np.ones(g.n_faces))
    assert shell_labels(g, out)[0] == shell_labels(g, seams)[0] == 1
    assert not (out & ~seam_eligible(g)).any()
    # The tree joins the slit's vertices to the grid border: its edges form one connected tree touching both.
    G = nx.Graph()
    G.add_edges_from(map(tuple, g.edges[out].tolist()))
    assert nx.is_tree(G)
    assert set(row) <= set(G.nodes)
    border = set(np.unique(g.edges[g.topology.boundary]).tolist())
    assert border & set(G.nodes)


def test_dst_keep_seams_only_adds_edges():
    g = grid(8)
    seams = np.zeros(g.n_edges, bool)
    # A zig-zag slit: replaced, the tree may take a straighter path; kept, every slit edge stays a seam.
    path = [3 * 9 + 3, 3 * 9 + 4, 4 * 9 + 4, 4 * 9 + 5, 5 * 9 + 5]
    for a, b in zip(path, path[1:]):
        seams[edge_ids(g, np.array([[a, b]]))[0]] = True
    ratio = np.random.default_rng(0).random(g.n_faces) + 0.5
    kept = distortion_steiner_tree(g, seams, face_ratio=ratio, keep_seams=True)
    assert not (seams & ~kept).any() and kept.sum() > seams.sum()
    assert shell_labels(g, kept)[0] == 1
    G = nx.Graph()
    G.add_edges_from(map(tuple, g.edges[kept].tolist()))
    assert nx.is_forest(G)


def test_dst_leaves_separating_seams_alone():
    g = grid(6)
    seams = np.zeros(g.n_edges, bool)
    # A full cut across the grid: two shells, no interior seams.
    col = [i * 7 + 3 for i in range(7)]
    for a, b in zip(col, col[1:]):
        seams[edge_ids(g, np.array([[a, b]]))[0]] = True
    seams &= g.topology.interior
    out = distortion_steiner_tree(g, seams)
    assert np.array_equal(out, seams)
    assert shell_labels(g, out)[0] == 2


def test_dst_prefers_edges_across_distortion_jumps():
    g = grid(8)
    seams = np.zeros(g.n_edges, bool)
    v = 4 * 9 + 4  # the centre vertex
    nb = [v + 1, v - 1]
    for x in nb:
        seams[edge_ids(g, np.array([[v, x]]))[0]] = True
    # Faces with x < 0.5 distort 1.0, others 1.9: edges on the line x = 0.5 weigh 0.1, others 1.
    cx = g.vertices[g.faces].mean(1)[:, 0]
    ratio = np.where(cx < 0.5, 1.0, 1.9)
    out = distortion_steiner_tree(g, seams, face_ratio=ratio)
    new = out & ~seams
    xs = g.vertices[g.edges[new]][:, :, 0]
    # The path to the border runs down the x = 0.5 line.
    assert np.allclose(xs, 0.5)
