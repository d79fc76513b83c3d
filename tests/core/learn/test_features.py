import numpy as np
import pytest

from core.learn.config import FeatureConfig
from core.errors import GraphSeamError
from core.learn.features import (EDGE_FEATURES, VERTEX_FEATURES, angle_defect, direction_products, edge_feature_matrix,
                           edge_features, feature_dim, node_features, normalized_positions, register_edge_feature,
                           scaled_gaussian_curvature, signed_dihedral, straightness, vertex_feature_matrix,
                           vertex_normals)
from core.mesh import Mesh
from tests.core.learning_meshes import uv_cube


def flat_grid(n=3):
    t = np.linspace(0, 1, n + 1)
    xx, yy = np.meshgrid(t, t, indexing="ij")
    v = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    f = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
            f += [(a, b, c), (a, c, d)]
    return Mesh(vertices=v, faces=np.array(f), name="grid")


def test_positions_fill_unit_box_and_ignore_placement():
    m = uv_cube(3, noise=0.05, seed=1)
    p = normalized_positions(m)
    assert np.isclose(np.abs(p).max(), 1.0)
    moved = m.with_vertices(m.vertices * 7.5 + np.array([3.0, -2.0, 10.0]))
    assert np.allclose(normalized_positions(moved), p)


def test_every_registered_feature_is_invariant_to_scale_and_translation():
    m = uv_cube(3, noise=0.05, seed=2)
    moved = m.with_vertices(m.vertices * 0.013 + 4.0)
    names_v, names_e = tuple(VERTEX_FEATURES), tuple(EDGE_FEATURES)
    assert np.allclose(vertex_feature_matrix(m, names_v), vertex_feature_matrix(moved, names_v), atol=1e-5)
    assert np.allclose(edge_feature_matrix(m, names_e), edge_feature_matrix(moved, names_e), atol=1e-5)


def test_normals_of_a_flat_grid_point_up():
    assert np.allclose(vertex_normals(flat_grid()), [0, 0, 1])


def test_angle_defect_of_a_closed_cube_sums_to_4pi_and_sits_at_the_corners():
    m = uv_cube(4)
    defect = angle_defect(m)
    assert np.isclose(defect.sum(), 4 * np.pi)  # Gauss-Bonnet, genus 0
    corners = np.isclose(np.abs(m.vertices).min(axis=1), 0.5)
    assert corners.sum() == 8
    assert np.allclose(defect[corners], np.pi / 2)
    assert np.allclose(defect[~corners], 0, atol=1e-12)


def test_curvature_is_zero_on_flat_interior_and_boundary_defect_uses_pi():
    g = flat_grid(3)
    k = scaled_gaussian_curvature(g)[:, 0]
    assert np.allclose(k, np.arcsinh(angle_defect(g) / np.bincount(
        g.faces.ravel(), weights=np.repeat(g.face_areas / 3, 3)) * g.mean_edge_length ** 2))
    # Straight boundary vertices have defect pi - pi = 0; the four grid corners pi - pi/2.
    d = angle_defect(g)
    corner = np.isin(np.arange(g.n_vertices), [0, 3, 12, 15])
    assert np.allclose(d[corner], np.pi / 2) and np.allclose(d[~corner], 0)


def test_dihedral_is_half_at_cube_edges_and_zero_elsewhere():
    m = uv_cube(4)
    d = signed_dihedral(m)[:, 0]
    assert np.allclose(d[m.uv_seams], 0.5)  # the seams of this cube are exactly its 90-degree convex edges
    assert np.allclose(d[~m.uv_seams], 0.0)


def test_dihedral_sign_flips_for_concave_folds():
    g = flat_grid(2)
    v = g.vertices.copy()
    v[:, 2] = np.abs(v[:, 0] - 0.5)  # a valley along x = 0.5
    d = signed_dihedral(g.with_vertices(v))[:, 0]
    mid = np.isclose(g.vertices[g.edges[:, 0], 0], 0.5) & np.isclose(g.vertices[g.edges[:, 1], 0], 0.5)
    assert mid.sum() == 2 and (d[mid] < 0).all() and np.allclose(d[mid], d[mid][0])


def test_edge_features_layout_and_endpoint_order():
    m = uv_cube(3)
    cfg = FeatureConfig(vertex=("position", "normal"), edge=("length_ratio",))
    assert feature_dim(cfg) == 2 * 6 + 1
    x = edge_features(m, cfg)
    assert x.shape == (m.n_edges, 13) and x.dtype == np.float32
    swapped = edge_features(m, cfg, m.edges[:, ::-1])
    assert np.array_equal(swapped[:, :6], x[:, 6:12]) and np.array_equal(swapped[:, 12], x[:, 12])
    assert np.isclose(x[:, 12].mean(), 1.0)
    pos = normalized_positions(m).astype(np.float32)
    assert np.array_equal(x[:, :3], pos[m.edges[:, 0]])


def test_unknown_feature_is_one_clear_error():
    with pytest.raises(GraphSeamError, match="unknown vertex feature 'colour'"):
        FeatureConfig(vertex=("colour",))
    with pytest.raises(GraphSeamError, match="at least one feature"):
        FeatureConfig(vertex=(), edge=())


def test_registry_takes_new_features():
    @register_edge_feature("test_constant", 2)
    def _const(mesh):
        return np.full((mesh.n_edges, 2), 3.0)

    try:
        cfg = FeatureConfig(vertex=("position",), edge=("test_constant",))
        m = uv_cube(2)
        x = node_features(m, cfg, m.edges, np.arange(m.n_edges))
        assert x.shape == (m.n_edges, 8) and np.all(x[:, 6:] == 3.0)
    finally:
        del EDGE_FEATURES["test_constant"]


def test_fourier_features_are_bounded_and_match_positions():
    m = uv_cube(3)
    f = vertex_feature_matrix(m, ("position_fourier",))
    p = normalized_positions(m)
    assert f.shape == (m.n_vertices, 36) and np.abs(f).max() <= 1.0
    assert np.allclose(f[:, 0], np.sin(np.pi * p[:, 0]), atol=1e-6)


def test_direction_products_are_the_outer_product_of_the_unit_direction():
    m = uv_cube(3, noise=0.05, seed=4)
    d = m.vertices[m.edges[:, 1]] - m.vertices[m.edges[:, 0]]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    x = direction_products(m)
    # Squared entries sum to 1 on the diagonal, and the off-diagonal entries carry the sqrt(2) that makes the
    # feature's Euclidean norm that of d d^T (Frobenius norm 1).
    assert np.allclose(x[:, :3].sum(axis=1), 1.0)
    assert np.allclose(np.linalg.norm(x, axis=1), 1.0)
    assert np.allclose(x[:, 3], np.sqrt(2) * d[:, 0] * d[:, 1])
    # The same whichever way the edge runs.
    flipped = Mesh(vertices=m.vertices, faces=m.faces[:, ::-1], name="flipped")
    assert np.allclose(direction_products(flipped), x)


def test_direction_products_of_axis_edges_on_a_flat_grid():
    g = flat_grid(2)
    x = direction_products(g)
    d = g.vertices[g.edges[:, 1]] - g.vertices[g.edges[:, 0]]
    along_x = np.isclose(d[:, 1], 0)
    assert np.allclose(x[along_x], [1, 0, 0, 0, 0, 0])
    diagonal = ~np.isclose(d[:, 0], 0) & ~np.isclose(d[:, 1], 0)
    assert np.allclose(x[diagonal, :2], 0.5) and np.allclose(np.abs(x[diagonal, 3]), np.sqrt(2) / 2)


def test_straightness_sees_collinear_continuations_on_a_grid():
    g = flat_grid(3)
    s = straightness(g)
    assert s.shape == (g.n_edges, 2) and np.all(s[:, 0] <= s[:, 1])
    assert np.all((s >= -1 - 1e-12) & (s <= 1 + 1e-12))
    # An axis edge between interior-column vertices continues straight on through both ends.
    v = g.vertices
    e = g.edges
    inner = lambda p: (p > 0.01) & (p < 0.99)  # noqa: E731
    mid_row = np.isclose(v[e[:, 0], 1], v[e[:, 1], 1]) & inner(v[e[:, 0], 0]) & inner(v[e[:, 1], 0])
    assert mid_row.any() and np.allclose(s[mid_row], 1.0)
    # A lone triangle has no straight continuation: every other edge at a corner is 60 degrees away.
    tri = Mesh(vertices=np.array([[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0]]), faces=np.array([[0, 1, 2]]))
    assert np.allclose(straightness(tri), -0.5)
