"""The numpy forward pass computes what the torch network computes (to 1e-5), architecture by architecture."""

import numpy as np
import pytest
import torch

from core.learn.config import FeatureConfig, ModelConfig
from core.learn.infer import as_numpy, as_torch, is_numpy_model
from core.learn.models import build_model
from core.learn.models.numpy_network import NUMPY_ARCHS, GraphOperators, NumpySeamNetwork
from core.learn.predict import predict
from tests.core.learning_meshes import uv_cube

FEATURES = FeatureConfig(vertex=("position", "normal", "gaussian_curvature"), edge=("dihedral", "length_ratio"))
TOL = 1e-5


def _open_box():
    """A cube without one side's faces: boundary edges, vertices of several valences."""
    from core.geometry import unit_face_normals
    from core.mesh import Mesh

    cube = uv_cube(3, noise=0.05, seed=4)
    keep = unit_face_normals(cube.vertices, cube.faces)[:, 2] < 0.9  # drop the top side
    return Mesh(vertices=cube.vertices, faces=cube.faces[keep], name="open_box")


MESHES = {"cube": lambda: uv_cube(3), "noisy_cube": lambda: uv_cube(4, noise=0.03, seed=1), "open_box": _open_box}


def _model(arch: str, dual: str = "line", seed: int = 0):
    torch.manual_seed(seed)
    model = build_model(FEATURES, ModelConfig(arch=arch, hidden=16, layers=3, dual=dual, dual_seed=seed))
    with torch.no_grad():
        for name, p in model.network.named_parameters():
            if name.endswith("eps"):
                p.fill_(0.25)  # a trained GIN's eps is not 0
            elif arch == "gin":
                p.mul_(0.5)  # GIN's sums grow with the degree: keep its probabilities off 0 and 1
    return model


@pytest.mark.parametrize("dual", ["line", "augmented"])
@pytest.mark.parametrize("arch", NUMPY_ARCHS)
def test_numpy_probabilities_match_torch(arch, dual):
    model = _model(arch, dual)
    fast = as_numpy(model)
    assert is_numpy_model(fast) and not is_numpy_model(model)
    for name, make in MESHES.items():
        mesh = make()
        for orders in (1, 2):
            p_torch, p_numpy = predict(mesh, model, orders=orders), predict(mesh, fast, orders=orders)
            assert p_numpy.dtype == np.float32 and p_numpy.shape == (mesh.n_edges,)
            assert np.abs(p_numpy - p_torch).max() < TOL, (arch, dual, name, orders)
            assert p_torch.std() > 1e-3, "probabilities this flat would not test the layers"


def test_round_trip_to_torch_gives_the_same_network():
    model = _model("sage-mean", seed=3)
    back = as_torch(as_numpy(model))
    assert not is_numpy_model(back) and as_torch(model) is model and as_numpy(as_numpy(model)).network is not None
    for k, v in model.network.state_dict().items():
        assert torch.allclose(back.network.state_dict()[k], v, atol=0)
    mesh = uv_cube(3)
    assert np.allclose(predict(mesh, back), predict(mesh, model), atol=1e-7)


def _random_graph(n: int, m: int, seed: int) -> np.ndarray:
    """``(2, m)`` random edges over ``n`` nodes with repeats and self loops; node ``n - 1`` has no incoming edge."""
    rng = np.random.default_rng(seed)
    edge_index = rng.integers(0, n - 1, size=(2, m))
    edge_index[:, :3] = [[1, 1, 2], [1, 0, 0]]  # a self loop and a repeated edge
    return edge_index


def test_graph_operators_match_torch_geometric_on_any_graph():
    from torch_geometric.nn import GCNConv, SAGEConv
    from torch_geometric.nn.aggr import MaxAggregation, MeanAggregation

    n, width = 12, 5
    edge_index = _random_graph(n, 40, seed=0)
    ops = GraphOperators(edge_index, n)
    h = np.random.default_rng(1).standard_normal((n, width)).astype(np.float32)
    x, ei = torch.from_numpy(h), torch.from_numpy(edge_index)
    src, dst = ei
    mean = MeanAggregation()(x[src], dst, dim_size=n).numpy()
    top = MaxAggregation()(x[src], dst, dim_size=n).numpy()
    assert np.allclose(ops.mean(h), mean, atol=1e-6) and np.allclose(ops.max(h), top, atol=1e-6)
    assert np.allclose(ops.mean(h)[n - 1], 0) and np.allclose(ops.max(h)[n - 1], 0)
    torch.manual_seed(0)
    gcn = GCNConv(width, width)
    with torch.no_grad():
        expected = gcn(x, ei).numpy()
    w = gcn.lin.weight.detach().numpy()
    got = ops.gcn_matrix @ (h @ w.T) + gcn.bias.detach().numpy()
    assert np.allclose(got, expected, atol=1e-5)
    sage = SAGEConv(width, width, aggr="mean")
    with torch.no_grad():
        with_loops = torch.cat([ei, torch.arange(n).repeat(2, 1)], 1)  # what SageGcn feeds its SAGEConv
        expected = sage(x, with_loops).numpy()
    lin = sage.lin_l
    got = ops.mean(h, with_self=True) @ lin.weight.detach().numpy().T + lin.bias.detach().numpy() \
        + h @ sage.lin_r.weight.detach().numpy().T
    assert np.allclose(got, expected, atol=1e-5)


def test_weights_must_fit_the_configuration():
    model = _model("sage-mean")
    state = {k: v.numpy() for k, v in model.network.state_dict().items()}
    NumpySeamNetwork(state, model.config, model.in_dim)
    with pytest.raises(ValueError, match="missing convs.2.lin_r.weight"):
        NumpySeamNetwork({k: v for k, v in state.items() if k != "convs.2.lin_r.weight"}, model.config,
                         model.in_dim)
    with pytest.raises(ValueError, match="unexpected extra"):
        NumpySeamNetwork({**state, "extra": np.zeros(1)}, model.config, model.in_dim)
    with pytest.raises(ValueError, match="shape of input.weight"):
        NumpySeamNetwork(state, model.config, model.in_dim + 1)


@pytest.mark.parametrize("arch", ["gat", "sage-lstm"])
def test_attention_and_lstm_have_no_numpy_network(arch):
    model = _model(arch)
    with pytest.raises(ValueError, match="no numpy forward pass"):
        as_numpy(model)
