import pytest
import torch
from torch_geometric.nn import GATConv, GCNConv, GINConv, SAGEConv
from torch_geometric.nn.aggr import LSTMAggregation, MaxAggregation, MeanAggregation

from core.learn.config import ARCHITECTURES, ConfigError, FeatureConfig, ModelConfig
from core.learn.dual import line_graph
from core.learn.features import node_features
from core.learn.models import FAST_ARCH, build_model
from core.learn.models.layers import SageGcn
from tests.core.learning_meshes import uv_cube

FEATURES = FeatureConfig(vertex=("position", "normal"), edge=("dihedral",))


@pytest.fixture(scope="module")
def graph():
    m = uv_cube(2)
    d = line_graph(m, seed=0)
    x = torch.from_numpy(node_features(m, FEATURES, d.endpoints, d.node_edge))
    return x, torch.from_numpy(d.edge_index)


@pytest.mark.parametrize("arch", ARCHITECTURES)
def test_every_architecture_gives_two_logits_per_node_and_trains(arch, graph):
    x, ei = graph
    torch.manual_seed(0)
    model = build_model(FEATURES, ModelConfig(arch=arch, hidden=8))
    net = model.network
    out = net(x, ei)
    assert out.shape == (len(x), 2) and torch.isfinite(out).all()
    out.sum().backward()
    no_grad = [n for n, p in net.named_parameters() if p.grad is None]
    assert no_grad == []
    assert len(net.convs) == 3 and len(net.skips) == 3


def test_layer_types_follow_the_paper(graph):
    cfg = lambda a: build_model(FEATURES, ModelConfig(arch=a)).network  # noqa: E731
    gat = cfg("gat")
    assert all(isinstance(c, GATConv) and c.heads == 3 and c.dropout == 0.2 and c.concat for c in gat.convs)
    assert isinstance(gat.output, GATConv) and gat.output.heads == 5 and not gat.output.concat
    assert gat.convs[0].out_channels == 64
    assert isinstance(cfg("gcn").convs[0], GCNConv)
    assert isinstance(cfg("sage-mean").convs[0].aggr_module, MeanAggregation)
    pool = cfg("sage-pool").convs[0]
    assert isinstance(pool.aggr_module, MaxAggregation) and pool.project
    assert isinstance(cfg("sage-lstm").convs[0].aggr_module, LSTMAggregation)
    sg = cfg("sage-gcn").convs[0]
    assert isinstance(sg, SageGcn) and not sg.conv.root_weight
    gin = cfg("gin").convs[0]
    assert isinstance(gin, GINConv) and sum(isinstance(l, torch.nn.Linear) for l in gin.nn) == 2
    fast = cfg("fast")
    assert type(fast.convs[0]) is type(cfg(FAST_ARCH).convs[0])
    assert all(isinstance(c, SAGEConv) or not FAST_ARCH.startswith("sage") for c in fast.convs)


def test_residual_is_added_after_each_layer(graph):
    """With every convolution zeroed, each residual layer passes its input through unchanged."""
    x, ei = graph
    net = build_model(FEATURES, ModelConfig(arch="sage-mean", hidden=8)).network
    with torch.no_grad():
        for conv in net.convs:
            for p in conv.parameters():
                p.zero_()
        h = torch.relu(net.input(x))
        assert torch.allclose(net(x, ei), net.output(h), atol=1e-6)


def test_lstm_aggregator_needs_the_target_sorted_index(graph):
    x, ei = graph
    net = build_model(FEATURES, ModelConfig(arch="sage-lstm", hidden=4)).network
    net(x, ei)  # core.learn.dual sorts by target
    shuffled = ei[:, torch.randperm(ei.shape[1], generator=torch.Generator().manual_seed(0))]
    with pytest.raises(ValueError):
        net(x, shuffled)


def test_sage_mean_is_permutation_equivariant(graph):
    x, ei = graph
    net = build_model(FEATURES, ModelConfig(arch="sage-mean", hidden=8)).network.eval()
    perm = torch.randperm(len(x), generator=torch.Generator().manual_seed(1))
    inv = torch.argsort(perm)
    out = net(x, ei)
    out_p = net(x[perm], inv[ei])
    assert torch.allclose(out_p, out[perm], atol=1e-5)


def test_bad_model_configs_are_rejected():
    with pytest.raises(ConfigError, match="unknown architecture 'mlp'"):
        ModelConfig(arch="mlp")
    with pytest.raises(ConfigError, match="unknown dual graph"):
        ModelConfig(dual="star")
    with pytest.raises(ConfigError, match="positive"):
        ModelConfig(layers=0)


def test_configs_round_trip_through_json():
    from core.learn.config import TrainConfig
    c = TrainConfig(features=FEATURES, model=ModelConfig(arch="gat", hidden=16), lr=1e-3, max_seconds=5.0)
    assert TrainConfig.from_json(c.to_json()) == c
    doc = c.to_dict()
    assert doc["schema_version"] == 1 and doc["model"]["arch"] == "gat"
    doc["schema_version"] = 99
    with pytest.raises(ConfigError, match="schema_version 99"):
        TrainConfig.from_dict(doc)
    with pytest.raises(ConfigError, match="unknown field"):
        ModelConfig.from_dict({"arch": "gcn", "colour": 1})


def test_fast_is_stored_as_its_concrete_architecture():
    model = build_model(FEATURES, ModelConfig(arch="fast"))
    assert model.config.arch == FAST_ARCH != "fast"
