"""Seam probabilities of a mesh from a trained :class:`~core.learn.models.SeamModel`."""

from __future__ import annotations

import weakref

import numpy as np
import torch

from core.learn.dual import DualGraph, dual_graph, edge_values
from core.errors import GraphSeamError
from core.learn.features import node_features
from core.mesh import Mesh

_GRAPH_CACHE: "weakref.WeakKeyDictionary[Mesh, dict]" = weakref.WeakKeyDictionary()


def prepare_graph(mesh: Mesh, features, model_config, seed: int | None = None,
                  cache: bool = True, reverse: bool = False) -> tuple[torch.Tensor, torch.Tensor, DualGraph]:
    """Network inputs of ``mesh``: ``(x (N, d) float32, edge_index (2, M) int64, DualGraph)``.

    ``seed`` draws the line graph's endpoint orders (default: ``model_config.dual_seed``, what prediction uses);
    ``reverse`` swaps them all (``core.learn.dual.line_graph``).
    With ``cache`` the result is kept while the mesh object lives (meshes are immutable), so predicting the same
    mesh again (e.g. after retraining with the same features) skips feature and graph construction.
    """
    seed = model_config.dual_seed if seed is None else seed
    line = model_config.dual == "line"
    key = (features, model_config.dual, seed if line else 0, bool(reverse) and line)
    per_mesh = _GRAPH_CACHE.get(mesh) if cache else None
    if per_mesh is not None and key in per_mesh:
        return per_mesh[key]
    dual = dual_graph(mesh, model_config.dual, seed, bool(reverse) and line)
    x = torch.from_numpy(node_features(mesh, features, dual.endpoints, dual.node_edge))
    edge_index = torch.from_numpy(dual.edge_index)
    out = (x, edge_index, dual)
    if cache:
        _GRAPH_CACHE.setdefault(mesh, {})[key] = out
    return out


def node_probabilities(network: torch.nn.Module, x: torch.Tensor, edge_index: torch.Tensor) -> np.ndarray:
    """``(N,)`` float32 seam probability of each dual node (softmax of the two logits), in eval mode."""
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


def predict(mesh: Mesh, model, threads: int | None = None, orders: int = 1) -> np.ndarray:
    """``(E,)`` float32 seam probabilities over ``mesh``'s canonical edges.

    ``threads``: torch intra-op threads for this call (default: leave torch's setting as it is). ``orders``: average
    the probabilities over this many endpoint orders of the line graph (:func:`order_seeds`; test-time
    augmentation, ``orders`` times the cost). 1, the default, is the order validation used in training; 2 shows
    every edge in both orders (docs/learning.md has the measured effect).
    """
    seeds = order_seeds(model.config, orders)
    previous = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        out = None
        for seed, reverse in seeds:
            x, edge_index, dual = prepare_graph(mesh, model.features, model.config, seed=seed,
                                                cache=len(seeds) == 1, reverse=reverse)
            p = edge_values(dual, node_probabilities(model.network, x, edge_index)).astype(np.float64)
            out = p if out is None else out + p
        return (out / len(seeds)).astype(np.float32)
    finally:
        if threads is not None:
            torch.set_num_threads(previous)
