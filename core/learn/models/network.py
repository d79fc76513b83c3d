"""The seam network: input projection, graph convolutions with a residual add after each, two-class output."""

from __future__ import annotations

import torch
from torch import nn

from core.learn.models import FAST_ARCH, resolve_arch
from core.learn.models.layers import GATConv, make_conv

__all__ = ["FAST_ARCH", "SeamNetwork", "resolve_arch"]


class SeamNetwork(nn.Module):
    """Dual-node classifier: ``forward(x (N, in_dim), edge_index (2, M)) -> logits (N, 2)``.

    Layout: ``h = relu(Linear(x))``; then ``layers`` times ``h = relu(conv(h)) + skip(h)`` (``skip`` is the
    identity, or a bias-free linear map where the width changes, e.g. into GAT's concatenated heads); then the
    output layer: for GAT a ``GATConv`` to 2 classes with ``gat_output_heads`` averaged heads, otherwise a linear
    layer. Dropout (``config.dropout``) is applied before each convolution while training.
    """

    def __init__(self, in_dim: int, config):
        super().__init__()
        self.arch = resolve_arch(config.arch)
        self.dropout = config.dropout
        self.input = nn.Linear(in_dim, config.hidden)
        self.convs = nn.ModuleList()
        self.skips = nn.ModuleList()
        width = config.hidden
        for _ in range(config.layers):
            conv, out = make_conv(self.arch, width, config.hidden, config)
            self.convs.append(conv)
            self.skips.append(nn.Identity() if out == width else nn.Linear(width, out, bias=False))
            width = out
        if self.arch == "gat":
            self.output = GATConv(width, 2, heads=config.gat_output_heads, concat=False,
                                  dropout=config.attention_dropout)
        else:
            self.output = nn.Linear(width, 2)

    def forward(self, x: torch.Tensor, edge_index: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.input(x))
        for conv, skip in zip(self.convs, self.skips):
            z = nn.functional.dropout(h, self.dropout, self.training) if self.dropout else h
            h = torch.relu(conv(z, edge_index)) + skip(h)
        if isinstance(self.output, GATConv):
            return self.output(h, edge_index)
        return self.output(h)
