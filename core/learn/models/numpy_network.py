"""The seam network's forward pass in numpy and scipy.sparse, for inference without torch.

:class:`NumpySeamNetwork` computes what :class:`~core.learn.models.network.SeamNetwork` computes in eval mode
(dropout off) from the same ``state_dict``, for the architectures whose layers are a few matrix products:

- ``sage-mean`` (torch_geometric ``SAGEConv(aggr="mean")``): ``lin_l(mean_{u -> v} h_u) + lin_r(h_v)``, the mean
  0 for a node without neighbours;
- ``sage-pool`` (``SAGEConv(aggr="max", project=True)``): the same with ``max_{u -> v} relu(lin(h_u))``;
- ``sage-gcn``: ``lin_l`` of the mean over the neighbours and the node itself;
- ``gcn`` (``GCNConv``): ``D^-1/2 (A + I) D^-1/2 (h W^T) + b``, ``D`` the in-degree with the self loop;
- ``gin`` (``GINConv``, trained ``eps``): ``mlp((1 + eps) h_v + sum_{u -> v} h_u)``.

Each layer is ``h = relu(conv(h)) + h``, between ``h = relu(input(x))`` and the linear output layer, as in
``SeamNetwork``. All in float32 like the torch network; the probabilities agree with it to about 1e-6
(tests/core/learn/test_numpy_network.py checks 1e-5 on several meshes for every architecture here).
GAT and the LSTM aggregator are not here: :mod:`core.learn.infer` loads those with torch.

The graph operators (the sparse aggregation matrices of a dual graph) are built once per graph by
:class:`GraphOperators`, which :mod:`core.learn.predict` caches with the graph.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from core.learn.models import resolve_arch

NUMPY_ARCHS = ("sage-mean", "sage-pool", "sage-gcn", "gcn", "gin")
"""The architectures :class:`NumpySeamNetwork` runs (the shipped models are all ``sage-mean``)."""


class GraphOperators:
    """Aggregation operators of one dual graph (``edge_index`` ``(2, M)`` ``source -> target``), built on demand."""

    def __init__(self, edge_index: np.ndarray, n_nodes: int):
        self.source = np.asarray(edge_index[0], dtype=np.int64)
        self.target = np.asarray(edge_index[1], dtype=np.int64)
        self.n_nodes = int(n_nodes)
        self._cache: dict = {}

    def _once(self, name, build):
        if name not in self._cache:
            self._cache[name] = build()
        return self._cache[name]

    @property
    def in_degree(self) -> np.ndarray:
        """``(N,)`` float32 number of incoming dual edges of each node."""
        return self._once("deg", lambda: np.bincount(self.target, minlength=self.n_nodes).astype(np.float32))

    @property
    def sum_matrix(self) -> sp.csr_matrix:
        """``(N, N)`` float32 ``S`` with ``(S h)_v = sum_{u -> v} h_u`` (repeated edges counted each time)."""
        def build():
            ones = np.ones(len(self.source), dtype=np.float32)
            return sp.csr_matrix((ones, (self.target, self.source)), shape=(self.n_nodes, self.n_nodes))
        return self._once("sum", build)

    @property
    def gcn_matrix(self) -> sp.csr_matrix:
        """``D^-1/2 (A + I) D^-1/2`` as ``GCNConv`` normalizes it (existing self loops replaced by one of weight 1)."""
        def build():
            keep = self.source != self.target
            src = np.concatenate([self.source[keep], np.arange(self.n_nodes)])
            dst = np.concatenate([self.target[keep], np.arange(self.n_nodes)])
            deg = np.bincount(dst, minlength=self.n_nodes).astype(np.float32)
            inv_sqrt = np.where(deg > 0, deg.astype(np.float32) ** np.float32(-0.5), np.float32(0))
            weight = (inv_sqrt[src] * inv_sqrt[dst]).astype(np.float32)
            return sp.csr_matrix((weight, (dst, src)), shape=(self.n_nodes, self.n_nodes))
        return self._once("gcn", build)

    @property
    def max_segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(order, starts, targets)``: the edges sorted by target, where each target's run starts, and its node."""
        def build():
            order = np.argsort(self.target, kind="stable")
            sorted_target = self.target[order]
            starts = np.flatnonzero(np.r_[True, sorted_target[1:] != sorted_target[:-1]]) if len(order) else \
                np.zeros(0, dtype=np.int64)
            return order, starts, sorted_target[starts]
        return self._once("max", build)

    def mean(self, h: np.ndarray, with_self: bool = False) -> np.ndarray:
        """Mean of ``h`` over each node's in-neighbours (and the node itself with ``with_self``); 0 without any."""
        total = self.sum_matrix @ h
        count = self.in_degree
        if with_self:
            total, count = total + h, count + 1
        return total / np.maximum(count, 1)[:, None]

    def max(self, h: np.ndarray) -> np.ndarray:
        """Element-wise max of ``h`` over each node's in-neighbours; 0 for a node without any."""
        order, starts, targets = self.max_segments
        out = np.zeros_like(h)
        if len(starts):
            out[targets] = np.maximum.reduceat(h[self.source[order]], starts, axis=0)
        return out


def _conv_shapes(arch: str, hidden: int, config) -> dict[str, tuple]:
    """``state_dict`` entries (name under ``convs.<i>.``, shape) of one hidden convolution of ``arch``."""
    square, vector = (hidden, hidden), (hidden,)
    if arch == "sage-mean":
        return {"lin_l.weight": square, "lin_l.bias": vector, "lin_r.weight": square}
    if arch == "sage-pool":
        return {"lin.weight": square, "lin.bias": vector, "lin_l.weight": square, "lin_l.bias": vector,
                "lin_r.weight": square}
    if arch == "sage-gcn":
        return {"conv.lin_l.weight": square, "conv.lin_l.bias": vector}
    if arch == "gcn":
        return {"lin.weight": square, "bias": vector}
    if arch == "gin":
        mlp = {}
        for j in range(int(config.gin_mlp_layers)):
            mlp.update({f"nn.{2 * j}.weight": square, f"nn.{2 * j}.bias": vector})
        return {"eps": (1,), **mlp}
    raise ValueError(f"architecture {arch!r} has no numpy forward pass (those: {', '.join(NUMPY_ARCHS)})")


def state_shapes(config, in_dim: int) -> dict[str, tuple]:
    """Every ``state_dict`` entry of the network ``config`` builds for inputs of width ``in_dim``, with its shape.
    Raises ``ValueError`` for an architecture outside :data:`NUMPY_ARCHS`."""
    h = int(config.hidden)
    out = {"input.weight": (h, int(in_dim)), "input.bias": (h,), "output.weight": (2, h), "output.bias": (2,)}
    conv = _conv_shapes(resolve_arch(config.arch), h, config)
    for i in range(int(config.layers)):
        out.update({f"convs.{i}.{k}": shape for k, shape in conv.items()})
    return out


def _linear(h: np.ndarray, p: dict, name: str, add: np.ndarray | None = None) -> np.ndarray:
    """``h W^T + b`` (``+ add``), in place on the product."""
    out = h @ p[f"{name}.weight"]  # stored transposed: (in, out)
    bias = p.get(f"{name}.bias")
    if bias is not None:
        out += bias
    if add is not None:
        out += add
    return out


def _conv(arch: str, h: np.ndarray, p: dict, ops: GraphOperators) -> np.ndarray:
    """One hidden convolution (before its ReLU and residual add) with the parameters ``p`` of that layer."""
    if arch == "sage-mean":
        return _linear(ops.mean(h), p, "lin_l", add=h @ p["lin_r.weight"])
    if arch == "sage-pool":
        return _linear(ops.max(np.maximum(_linear(h, p, "lin"), 0)), p, "lin_l", add=h @ p["lin_r.weight"])
    if arch == "sage-gcn":
        return _linear(ops.mean(h, with_self=True), p, "conv.lin_l")
    if arch == "gcn":
        return ops.gcn_matrix @ _linear(h, p, "lin") + p["bias"]
    z = ops.sum_matrix @ h + (1 + p["eps"]) * h  # gin
    n = sum(1 for k in p if k.endswith(".weight"))
    for j in range(n):
        z = _linear(z, p, f"nn.{2 * j}")
        if j < n - 1:
            z = np.maximum(z, 0)
    return z


class NumpySeamNetwork:
    """``SeamNetwork``'s eval-mode forward pass from its ``state_dict`` (``{name: array}``), without torch.

    Raises ``ValueError`` when ``config.arch`` is not in :data:`NUMPY_ARCHS` or ``state`` does not hold exactly
    the entries and shapes that architecture has.
    """

    training = False

    def __init__(self, state: dict, config, in_dim: int):
        self.arch = resolve_arch(config.arch)
        self.config, self.in_dim = config, int(in_dim)
        expected = state_shapes(config, in_dim)
        missing, unexpected = sorted(set(expected) - set(state)), sorted(set(state) - set(expected))
        wrong = [f"{k} {tuple(np.shape(state[k]))} (expected {s})" for k, s in expected.items()
                 if k in state and tuple(np.shape(state[k])) != s]
        if missing or unexpected or wrong:
            raise ValueError("weights do not fit the configured network: " + "; ".join(
                part for part in (f"missing {', '.join(missing)}" if missing else "",
                                  f"unexpected {', '.join(unexpected)}" if unexpected else "",
                                  f"shape of {', '.join(wrong)}" if wrong else "") if part))
        self._state = {k: np.array(state[k]) for k in expected}
        params = {k: np.array(v.T if k.endswith(".weight") else v, dtype=np.float32, order="C")  # copies
                  for k, v in self._state.items()}
        self.ends = {k: v for k, v in params.items() if k.startswith(("input.", "output."))}
        self.layers = [{k[len(f"convs.{i}."):]: v for k, v in params.items() if k.startswith(f"convs.{i}.")}
                       for i in range(int(config.layers))]

    def state_dict(self) -> dict[str, np.ndarray]:
        """The ``state_dict`` this network was built from (``SeamNetwork.load_state_dict`` takes it as tensors)."""
        return dict(self._state)

    def hidden(self, x: np.ndarray, ops: GraphOperators) -> np.ndarray:
        """``(N, hidden)`` float32 output of the last graph layer (what the output layer reads) of the dual nodes
        with inputs ``x`` ``(N, in_dim)`` on the graph of ``ops``."""
        h = np.maximum(_linear(np.asarray(x, dtype=np.float32), self.ends, "input"), 0)
        for p in self.layers:
            z = _conv(self.arch, h, p, ops)
            np.maximum(z, 0, out=z)
            z += h
            h = z
        return h

    def logits(self, x: np.ndarray, ops: GraphOperators) -> np.ndarray:
        """``(N, 2)`` float32 logits of the dual nodes with inputs ``x`` ``(N, in_dim)`` on the graph of ``ops``."""
        return _linear(self.hidden(x, ops), self.ends, "output")

    def probabilities(self, x: np.ndarray, ops: GraphOperators) -> np.ndarray:
        """``(N,)`` float32 seam probability of each node: the softmax of the two logits, second class."""
        return self.probabilities_from_hidden(self.hidden(x, ops))

    def probabilities_from_hidden(self, h: np.ndarray) -> np.ndarray:
        """:meth:`probabilities` from the output of :meth:`hidden`."""
        logits = _linear(h, self.ends, "output").astype(np.float64)
        # softmax's seam column, 1 / (1 + e^(l0 - l1)), without overflow for confident edges
        return np.exp(-np.logaddexp(0.0, logits[:, 0] - logits[:, 1])).astype(np.float32)

    def __repr__(self) -> str:
        return (f"NumpySeamNetwork({self.arch}, {self.in_dim} -> {self.config.hidden} x {self.config.layers} "
                f"-> 2)")
