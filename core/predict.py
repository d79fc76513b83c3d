"""Seam probabilities of a mesh from a trained :class:`~core.models.SeamModel`."""

from __future__ import annotations

import weakref

import numpy as np
import torch

from .dual import DualGraph, dual_graph, edge_values
from .features import node_features
from .mesh import Mesh

_GRAPH_CACHE: "weakref.WeakKeyDictionary[Mesh, dict]" = weakref.WeakKeyDictionary()


def prepare_graph(mesh: Mesh, features, model_config, seed: int | None = None,
                  cache: bool = True) -> tuple[torch.Tensor, torch.Tensor, DualGraph]:
    """Network inputs of ``mesh``: ``(x (N, d) float32, edge_index (2, M) int64, DualGraph)``.

    ``seed`` draws the line graph's endpoint orders (default: ``model_config.dual_seed``, what prediction uses).
    With ``cache`` the result is kept while the mesh object lives (meshes are immutable), so predicting the same
    mesh again (e.g. after retraining with the same features) skips feature and graph construction.
    """
    seed = model_config.dual_seed if seed is None else seed
    key = (features, model_config.dual, seed if model_config.dual == "line" else 0)
    per_mesh = _GRAPH_CACHE.get(mesh) if cache else None
    if per_mesh is not None and key in per_mesh:
        return per_mesh[key]
    dual = dual_graph(mesh, model_config.dual, seed)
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


def predict(mesh: Mesh, model, threads: int | None = None) -> np.ndarray:
    """``(E,)`` float32 seam probabilities over ``mesh``'s canonical edges.

    ``threads``: torch intra-op threads for this call (default: leave torch's setting as it is).
    """
    previous = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        x, edge_index, dual = prepare_graph(mesh, model.features, model.config)
        return edge_values(dual, node_probabilities(model.network, x, edge_index))
    finally:
        if threads is not None:
            torch.set_num_threads(previous)
