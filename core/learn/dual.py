"""Dual graphs of a mesh, on which the seam network classifies edges as nodes.

- ``line``: the line graph. Node ``e`` is canonical edge ``e``; nodes are joined (both directions) when their edges
  share an endpoint. Each node's endpoint order (which endpoint's features come first) is drawn at random from a
  seed, so the network cannot learn anything from the canonical ``i < j`` order.
- ``augmented``: two nodes per edge ``e``: node ``2e`` with order ``(i, j)`` and node ``2e + 1`` with ``(j, i)``.
  Each is joined to both nodes of every edge sharing an endpoint, and the twins to each other.

Dual edges are sorted by destination (then source), which SAGEConv's LSTM aggregator requires.
:func:`edge_values` maps per-node outputs back to canonical edges: the one function for that direction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from core.learn.config import DUAL_KINDS
from core.errors import GraphSeamError
from core.mesh import Mesh, vertex_edge_adjacency


@dataclass(frozen=True, eq=False)
class DualGraph:
    """A dual graph over the edges of a mesh.

    Attributes:
        kind: ``"line"`` or ``"augmented"``.
        edge_index: ``(2, M)`` int64 directed dual edges ``source -> target`` over dual nodes, sorted by target.
        node_edge: ``(N,)`` int64 canonical edge of each dual node.
        endpoints: ``(N, 2)`` int64 vertex ids of each node's edge, in the node's feature order.
        n_edges: canonical edge count ``E`` of the mesh.
    """

    kind: str
    edge_index: np.ndarray
    node_edge: np.ndarray
    endpoints: np.ndarray
    n_edges: int

    @property
    def n_nodes(self) -> int:
        return len(self.node_edge)


def _edge_index(adj: sp.csr_matrix) -> np.ndarray:
    """``(2, M)`` ``source -> target`` pairs of a symmetric adjacency, grouped by target (CSR row order)."""
    adj = adj.tocsr()
    adj.eliminate_zeros()  # kron with a dense block stores its zeros explicitly
    adj.sort_indices()
    target = np.repeat(np.arange(adj.shape[0], dtype=np.int64), np.diff(adj.indptr))
    return np.stack([adj.indices.astype(np.int64), target])


def line_graph_adjacency(mesh: Mesh) -> sp.csr_matrix:
    """``(E, E)`` adjacency of edges sharing an endpoint (no self loops)."""
    inc = vertex_edge_adjacency(mesh)
    adj = (inc.T @ inc).tocsr()
    adj.setdiag(0)
    adj.eliminate_zeros()
    return adj


def line_graph(mesh: Mesh, seed: int = 0, reverse: bool = False) -> DualGraph:
    """The line graph with a random endpoint order per node (seeded); ``reverse`` swaps every node's order, so
    ``seed`` and its reverse together show each edge in both orders."""
    flip = np.random.default_rng(seed).random(mesh.n_edges) < 0.5
    if reverse:
        flip = ~flip
    endpoints = np.where(flip[:, None], mesh.edges[:, ::-1], mesh.edges)
    return DualGraph("line", _edge_index(line_graph_adjacency(mesh)), np.arange(mesh.n_edges, dtype=np.int64),
                     np.ascontiguousarray(endpoints), mesh.n_edges)


def augmented_dual(mesh: Mesh) -> DualGraph:
    """Two nodes per edge (both endpoint orders), joined to all nodes of neighbouring edges and to each other."""
    both = np.ones((2, 2), dtype=np.float32)
    twins = np.array([[0, 1], [1, 0]], dtype=np.float32)
    adj = sp.kron(line_graph_adjacency(mesh), both) + sp.kron(sp.identity(mesh.n_edges, dtype=np.float32), twins)
    endpoints = np.empty((2 * mesh.n_edges, 2), dtype=np.int64)
    endpoints[0::2] = mesh.edges
    endpoints[1::2] = mesh.edges[:, ::-1]
    return DualGraph("augmented", _edge_index(adj), np.repeat(np.arange(mesh.n_edges, dtype=np.int64), 2),
                     endpoints, mesh.n_edges)


def dual_graph(mesh: Mesh, kind: str = "line", seed: int = 0, reverse: bool = False) -> DualGraph:
    """The dual graph of ``kind`` (``"line"`` or ``"augmented"``); ``seed`` (and ``reverse``) fix the line graph's
    orders."""
    if kind == "line":
        return line_graph(mesh, seed, reverse)
    if kind == "augmented":
        return augmented_dual(mesh)
    raise GraphSeamError(f"unknown dual graph {kind!r}; choose one of {', '.join(DUAL_KINDS)}")


def edge_values(dual: DualGraph, node_values: np.ndarray) -> np.ndarray:
    """Per-node values ``(N, ...)`` to per-canonical-edge values ``(E, ...)``: the mean over an edge's nodes."""
    node_values = np.asarray(node_values)
    if len(node_values) != dual.n_nodes:
        raise ValueError(f"expected {dual.n_nodes} dual-node values, got {len(node_values)}")
    if dual.kind == "line":
        out = np.empty_like(node_values)
        out[dual.node_edge] = node_values
        return out
    sums = np.zeros((dual.n_edges,) + node_values.shape[1:], dtype=np.float64)
    np.add.at(sums, dual.node_edge, node_values)
    counts = np.bincount(dual.node_edge, minlength=dual.n_edges).reshape((-1,) + (1,) * (node_values.ndim - 1))
    return (sums / counts).astype(node_values.dtype)
