"""Seam probabilities of a mesh from a trained :class:`~core.learn.models.SeamModel`.

:func:`predict` is the one entry point, and picks the backend from the model's network: a
:class:`~core.learn.models.numpy_network.NumpySeamNetwork` (what ``core.learn.infer.load_inference_model`` gives
for the shipped architectures) runs in numpy and scipy.sparse and never imports torch; a torch ``SeamNetwork``
(training, ``core.learn.checkpoint.load_model``, GAT and LSTM models) runs in torch. Both give the same
probabilities to about 1e-6. This module imports torch only for a torch network.
"""

from __future__ import annotations

import contextlib
import weakref

import numpy as np

from core.learn.dual import DualGraph, dual_graph, edge_values
from core.errors import GraphSeamError
from core.learn.features import node_features
from core.mesh import Mesh

_GRAPH_CACHE: "weakref.WeakKeyDictionary[Mesh, dict]" = weakref.WeakKeyDictionary()

NUMPY_THREADS = 1
"""numpy's BLAS threads for a numpy network's forward pass unless ``predict(threads=)`` says otherwise: its
products are small, so a second thread saves little on idle cores and, spinning while descheduled, costs 3-4 times
the work on busy ones (``core.learn.blas_threads``; bench/results/startup.md)."""


class PreparedGraph:
    """A mesh's network inputs for one feature set and dual graph: ``x`` ``(N, d)`` float32 and the
    :class:`DualGraph`, with the torch tensors and the numpy aggregation operators made from them on first use."""

    def __init__(self, x: np.ndarray, dual: DualGraph):
        self.x, self.dual = x, dual
        self._torch = self._operators = None

    def torch(self):
        """``(x (N, d) float32, edge_index (2, M) int64, DualGraph)`` as torch tensors (sharing the arrays)."""
        if self._torch is None:
            import torch

            self._torch = (torch.from_numpy(self.x), torch.from_numpy(self.dual.edge_index), self.dual)
        return self._torch

    def operators(self):
        """The dual graph's :class:`~core.learn.models.numpy_network.GraphOperators`."""
        if self._operators is None:
            from core.learn.models.numpy_network import GraphOperators

            self._operators = GraphOperators(self.dual.edge_index, self.dual.n_nodes)
        return self._operators


def prepared_graph(mesh: Mesh, features, model_config, seed: int | None = None, cache: bool = True,
                   reverse: bool = False) -> PreparedGraph:
    """The :class:`PreparedGraph` of ``mesh`` (arguments as :func:`prepare_graph`'s), torch-free."""
    seed = model_config.dual_seed if seed is None else seed
    line = model_config.dual == "line"
    key = (features, model_config.dual, seed if line else 0, bool(reverse) and line)
    per_mesh = _GRAPH_CACHE.get(mesh) if cache else None
    if per_mesh is not None and key in per_mesh:
        return per_mesh[key]
    dual = dual_graph(mesh, model_config.dual, seed, bool(reverse) and line)
    out = PreparedGraph(node_features(mesh, features, dual.endpoints, dual.node_edge), dual)
    if cache:
        _GRAPH_CACHE.setdefault(mesh, {})[key] = out
    return out


def prepare_graph(mesh: Mesh, features, model_config, seed: int | None = None,
                  cache: bool = True, reverse: bool = False) -> tuple:
    """Torch network inputs of ``mesh``: ``(x (N, d) float32, edge_index (2, M) int64, DualGraph)`` tensors.

    ``seed`` draws the line graph's endpoint orders (default: ``model_config.dual_seed``, what prediction uses);
    ``reverse`` swaps them all (``core.learn.dual.line_graph``).
    With ``cache`` the result is kept while the mesh object lives (meshes are immutable), so predicting the same
    mesh again (e.g. after retraining with the same features) skips feature and graph construction.
    """
    return prepared_graph(mesh, features, model_config, seed, cache, reverse).torch()


def node_probabilities(network, x, edge_index) -> np.ndarray:
    """``(N,)`` float32 seam probability of each dual node (softmax of the two logits) of a torch network, in eval
    mode."""
    import torch

    was_training = network.training
    network.eval()
    try:
        with torch.inference_mode():
            logits = network(x, edge_index)
            return torch.softmax(logits, dim=1)[:, 1].numpy().astype(np.float32)
    finally:
        network.train(was_training)


def order_seeds(model_config, orders: int) -> list[tuple[int, bool]]:
    """The ``(seed, reverse)`` endpoint orders :func:`predict` averages over: order ``i`` is seed ``dual_seed + i // 2``,
    reversed when ``i`` is odd, so each pair shows every edge in both orders. One order for the augmented dual,
    which already holds both."""
    if int(orders) < 1:
        raise GraphSeamError(f"orders must be at least 1, got {orders}")
    if model_config.dual != "line":
        return [(model_config.dual_seed, False)]
    return [(model_config.dual_seed + i // 2, bool(i % 2)) for i in range(int(orders))]


def _node_probabilities(model, graph: PreparedGraph, embed: bool = False):
    """``(N,)`` probabilities, and with ``embed`` also the ``(N, hidden)`` last-layer embeddings (None when the
    architecture has no numpy network)."""
    from core.learn.models.numpy_network import NumpySeamNetwork

    if isinstance(model.network, NumpySeamNetwork):
        if not embed:
            return model.network.probabilities(graph.x, graph.operators())
        h = model.network.hidden(graph.x, graph.operators())
        return model.network.probabilities_from_hidden(h), h
    x, edge_index, _ = graph.torch()
    p = node_probabilities(model.network, x, edge_index)
    if not embed:
        return p
    from core.learn.infer import as_numpy

    try:
        return p, as_numpy(model).network.hidden(graph.x, graph.operators())
    except ValueError:
        return p, None


def predict(mesh: Mesh, model, threads: int | None = None, orders: int = 1) -> np.ndarray:
    """``(E,)`` float32 seam probabilities over ``mesh``'s canonical edges (:func:`predict_with_embeddings`
    without the embeddings)."""
    return predict_with_embeddings(mesh, model, threads, orders, embed=False)[0]


def predict_with_embeddings(mesh: Mesh, model, threads: int | None = None, orders: int = 1,
                            embed: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """``(probabilities (E,) float32, embeddings (E, hidden) float32 or None)`` over ``mesh``'s canonical edges: the
    embeddings are the last graph layer's output in the first endpoint order (``core.learn.familiarity``), from
    the same forward pass for a numpy network; None without ``embed`` or for an architecture without one.

    ``threads``: for a torch network, torch's intra-op threads for this call (default: leave torch's setting as it
    is); for a numpy network, numpy's OpenBLAS threads for this call (default :data:`NUMPY_THREADS`). ``orders``:
    average the probabilities over this many endpoint orders of the line graph (:func:`order_seeds`; test-time
    augmentation, ``orders`` times the cost). 1, the default, is the order validation used in training; 2 shows
    every edge in both orders (docs/learning.md has the measured effect).
    """
    from core.learn.blas_threads import blas_threads
    from core.learn.models.numpy_network import NumpySeamNetwork

    seeds = order_seeds(model.config, orders)
    torch = previous = None
    if isinstance(model.network, NumpySeamNetwork):
        limit = blas_threads(NUMPY_THREADS if threads is None else threads)
    else:
        limit = contextlib.nullcontext()
        if threads is not None:
            import torch

            previous = torch.get_num_threads()
            torch.set_num_threads(threads)
    try:
        out = emb = None
        with limit:
            for i, (seed, reverse) in enumerate(seeds):
                graph = prepared_graph(mesh, model.features, model.config, seed=seed, cache=len(seeds) == 1,
                                       reverse=reverse)
                if embed and i == 0:
                    node_p, node_h = _node_probabilities(model, graph, embed=True)
                    emb = None if node_h is None else edge_values(graph.dual, node_h)
                else:
                    node_p = _node_probabilities(model, graph)
                p = edge_values(graph.dual, node_p).astype(np.float64)
                out = p if out is None else out + p
        return (out / len(seeds)).astype(np.float32), emb
    finally:
        if torch is not None:
            torch.set_num_threads(previous)
