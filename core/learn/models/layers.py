"""One graph convolution per architecture, all from torch_geometric (no hand-written message passing).

torch_geometric 2.8 names the GraphSAGE aggregators of Hamilton et al. as follows:
- mean: ``SAGEConv(aggr="mean")``;
- pool: ``SAGEConv(aggr="max", project=True)`` (a linear + ReLU on each neighbour, then an element-wise max);
- gcn: the mean over the neighbours *and the node itself* with no separate root weight, i.e.
  ``SAGEConv(aggr="mean", root_weight=False)`` on the graph with self loops added (:class:`SageGcn`);
- lstm: ``SAGEConv(aggr="lstm")``, which needs ``edge_index`` sorted by destination (:mod:`core.learn.dual` sorts it).
"""

from __future__ import annotations

import warnings

import torch
from torch import nn

with warnings.catch_warnings():  # torch_geometric's import-time torch.jit.script calls warn on torch >= 2.10
    warnings.simplefilter("ignore", DeprecationWarning)
    from torch_geometric.nn import GATConv, GCNConv, GINConv, SAGEConv
    from torch_geometric.utils import add_self_loops


class SageGcn(nn.Module):
    """GraphSAGE with the GCN aggregator: mean over ``N(v) ∪ {v}``, one weight matrix."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.conv = SAGEConv(in_channels, out_channels, aggr="mean", root_weight=False)

    def reset_parameters(self) -> None:
        self.conv.reset_parameters()

    def forward(self, x: torch.Tensor, edge_index: torch.Tensor) -> torch.Tensor:
        edge_index, _ = add_self_loops(edge_index, num_nodes=x.size(0))
        return self.conv(x, edge_index)

    def __repr__(self) -> str:
        return f"SageGcn({self.conv.in_channels}, {self.conv.out_channels})"


def make_conv(arch: str, in_channels: int, out_channels: int, config) -> tuple[nn.Module, int]:
    """A hidden-layer convolution for ``arch`` and its output width.

    ``config`` is a :class:`~core.learn.config.ModelConfig` (GAT heads and attention dropout, GIN MLP depth).
    """
    if arch == "gcn":
        return GCNConv(in_channels, out_channels), out_channels
    if arch == "gat":
        conv = GATConv(in_channels, out_channels, heads=config.gat_heads, concat=True,
                       dropout=config.attention_dropout)
        return conv, out_channels * config.gat_heads
    if arch == "sage-mean":
        return SAGEConv(in_channels, out_channels, aggr="mean"), out_channels
    if arch == "sage-pool":
        return SAGEConv(in_channels, out_channels, aggr="max", project=True), out_channels
    if arch == "sage-gcn":
        return SageGcn(in_channels, out_channels), out_channels
    if arch == "sage-lstm":
        return SAGEConv(in_channels, out_channels, aggr="lstm"), out_channels
    if arch == "gin":
        layers: list[nn.Module] = [nn.Linear(in_channels, out_channels)]
        for _ in range(config.gin_mlp_layers - 1):
            layers += [nn.ReLU(), nn.Linear(out_channels, out_channels)]
        return GINConv(nn.Sequential(*layers), train_eps=True), out_channels
    raise ValueError(f"no convolution for architecture {arch!r}")
