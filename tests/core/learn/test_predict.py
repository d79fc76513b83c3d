import numpy as np
import torch

from core.learn.config import FeatureConfig, ModelConfig
from core.learn.dual import dual_graph
from core.learn.features import node_features
from core.learn.models import build_model
from core.learn.predict import _GRAPH_CACHE, predict, prepare_graph
from tests.core.learning_meshes import uv_cube

FEATURES = FeatureConfig(vertex=("position", "normal"), edge=("dihedral",))


def test_probabilities_over_canonical_edges_match_a_manual_forward():
    torch.manual_seed(0)
    model = build_model(FEATURES, ModelConfig(arch="sage-mean", hidden=8, dual_seed=5))
    mesh = uv_cube(3)
    p = predict(mesh, model)
    assert p.shape == (mesh.n_edges,) and p.dtype == np.float32
    assert (p >= 0).all() and (p <= 1).all()
    d = dual_graph(mesh, "line", seed=5)
    x = torch.from_numpy(node_features(mesh, FEATURES, d.endpoints, d.node_edge))
    with torch.no_grad():
        manual = torch.softmax(model.network.eval()(x, torch.from_numpy(d.edge_index)), 1)[:, 1].numpy()
    assert np.allclose(p, manual, atol=1e-6)


def test_augmented_dual_averages_both_orders():
    torch.manual_seed(1)
    model = build_model(FEATURES, ModelConfig(arch="gcn", hidden=8, dual="augmented"))
    mesh = uv_cube(2)
    d = dual_graph(mesh, "augmented")
    x = torch.from_numpy(node_features(mesh, FEATURES, d.endpoints, d.node_edge))
    with torch.no_grad():
        node = torch.softmax(model.network.eval()(x, torch.from_numpy(d.edge_index)), 1)[:, 1].numpy()
    assert np.allclose(predict(mesh, model), (node[0::2] + node[1::2]) / 2, atol=1e-6)


def test_graph_cache_is_per_mesh_and_keyed_by_config():
    mesh = uv_cube(2)
    a = prepare_graph(mesh, FEATURES, ModelConfig())
    assert prepare_graph(mesh, FEATURES, ModelConfig()) is a
    b = prepare_graph(mesh, FeatureConfig(vertex=("position",)), ModelConfig())
    assert b is not a and b[0].shape[1] == 6
    moved = mesh.with_vertices(mesh.vertices * 2)
    assert prepare_graph(moved, FEATURES, ModelConfig()) is not a
    assert mesh in _GRAPH_CACHE


def test_predict_does_not_change_training_mode_or_threads():
    model = build_model(FEATURES, ModelConfig(arch="sage-mean", hidden=4))
    model.network.train()
    threads = torch.get_num_threads()
    predict(uv_cube(2), model, threads=1)
    assert model.network.training and torch.get_num_threads() == threads


def test_averaging_endpoint_orders_pairs_each_order_with_its_reverse():
    import pytest

    from core.errors import GraphSeamError
    from core.learn.predict import order_seeds

    torch.manual_seed(2)
    model = build_model(FEATURES, ModelConfig(arch="sage-mean", hidden=8, dual_seed=3))
    mesh = uv_cube(3)
    assert order_seeds(model.config, 4) == [(3, False), (3, True), (4, False), (4, True)]
    a, b = dual_graph(mesh, "line", seed=3), dual_graph(mesh, "line", seed=3, reverse=True)
    assert np.array_equal(a.endpoints, b.endpoints[:, ::-1])  # the reverse swaps every node's order
    assert np.array_equal(np.sort(a.endpoints, axis=1), mesh.edges)

    def one(d):
        x = torch.from_numpy(node_features(mesh, FEATURES, d.endpoints, d.node_edge))
        with torch.no_grad():
            return torch.softmax(model.network.eval()(x, torch.from_numpy(d.edge_index)), 1)[:, 1].numpy()

    assert np.array_equal(predict(mesh, model, orders=1), predict(mesh, model))
    both = predict(mesh, model, orders=2)
    assert both.dtype == np.float32 and np.allclose(both, (one(a) + one(b)) / 2, atol=1e-6)
    assert not np.allclose(one(a), one(b), atol=1e-6)  # the orders do differ, so the average is not a no-op
    with pytest.raises(GraphSeamError, match="orders must be at least 1"):
        predict(mesh, model, orders=0)
    aug = build_model(FEATURES, ModelConfig(arch="gcn", hidden=8, dual="augmented"))
    assert order_seeds(aug.config, 4) == [(0, False)]  # the augmented dual holds both orders already
    assert np.array_equal(predict(mesh, aug, orders=4), predict(mesh, aug))
