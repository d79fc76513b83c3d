import networkx as nx
import numpy as np
import pytest

from core.learn.dual import augmented_dual, dual_graph, edge_values, line_graph
from core.errors import GraphSeamError
from core.mesh import Mesh
from tests.core.learning_meshes import uv_cube


def one_triangle():
    return Mesh(vertices=np.eye(3), faces=np.array([[0, 1, 2]]), name="tri")


def pairs(edge_index):
    return set(map(tuple, edge_index.T.tolist()))


def test_line_graph_of_a_triangle_joins_every_edge_pair():
    d = line_graph(one_triangle())
    assert d.n_nodes == 3
    assert pairs(d.edge_index) == {(a, b) for a in range(3) for b in range(3) if a != b}


def test_line_graph_matches_networkx_and_is_sorted_by_target():
    m = uv_cube(3)
    d = line_graph(m, seed=3)
    g = nx.Graph()
    g.add_edges_from(map(tuple, m.edges.tolist()))
    index = {tuple(e): i for i, e in enumerate(m.edges.tolist())}
    expected = set()
    for a, b in nx.line_graph(g).edges():
        ia, ib = index[tuple(sorted(a))], index[tuple(sorted(b))]
        expected |= {(ia, ib), (ib, ia)}
    assert pairs(d.edge_index) == expected
    assert len(expected) == d.edge_index.shape[1]  # no duplicates, no self loops
    assert (np.diff(d.edge_index[1]) >= 0).all()


def test_line_graph_orders_are_random_seeded_and_cover_both_orders():
    m = uv_cube(3)
    a, b, c = line_graph(m, 1), line_graph(m, 1), line_graph(m, 2)
    assert np.array_equal(a.endpoints, b.endpoints)
    assert not np.array_equal(a.endpoints, c.endpoints)
    assert np.array_equal(np.sort(a.endpoints, axis=1), m.edges)
    flipped = (a.endpoints[:, 0] > a.endpoints[:, 1]).mean()
    assert 0.3 < flipped < 0.7


def test_augmented_dual_has_two_nodes_per_edge_with_both_orders():
    m = uv_cube(2)
    line = line_graph(m)
    aug = augmented_dual(m)
    e = m.n_edges
    assert aug.n_nodes == 2 * e
    assert np.array_equal(aug.endpoints[0::2], m.edges) and np.array_equal(aug.endpoints[1::2], m.edges[:, ::-1])
    assert np.array_equal(aug.node_edge, np.repeat(np.arange(e), 2))
    got = pairs(aug.edge_index)
    for k in range(e):
        assert (2 * k, 2 * k + 1) in got and (2 * k + 1, 2 * k) in got
    deg_line = np.bincount(line.edge_index[1], minlength=e)
    deg_aug = np.bincount(aug.edge_index[1], minlength=2 * e)
    assert np.array_equal(deg_aug, np.repeat(2 * deg_line + 1, 2))
    assert (np.diff(aug.edge_index[1]) >= 0).all()


def test_edge_values_maps_nodes_back_to_canonical_edges():
    m = uv_cube(2)
    line = dual_graph(m, "line")
    v = np.arange(m.n_edges, dtype=np.float32)
    assert np.array_equal(edge_values(line, v), v)
    aug = dual_graph(m, "augmented")
    node = np.zeros(aug.n_nodes, dtype=np.float32)
    node[0::2], node[1::2] = 0.2, 0.6
    assert np.allclose(edge_values(aug, node), 0.4)
    with pytest.raises(ValueError, match="expected"):
        edge_values(aug, v)


def test_unknown_dual_kind():
    with pytest.raises(GraphSeamError, match="unknown dual graph 'star'"):
        dual_graph(uv_cube(2), "star")
