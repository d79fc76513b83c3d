"""Seam networks on dual graphs (torch_geometric layers) and :class:`SeamModel`, a network with its configs."""

from __future__ import annotations

from dataclasses import dataclass, field

from torch import nn

from core.learn.models.network import FAST_ARCH, SeamNetwork, resolve_arch


@dataclass(eq=False)
class SeamModel:
    """A trained (or freshly built) seam model: everything :func:`core.learn.predict.predict` needs.

    Attributes:
        network: the :class:`SeamNetwork` (a ``torch.nn.Module``).
        features: the :class:`~core.learn.config.FeatureConfig` its inputs were made with.
        config: the :class:`~core.learn.config.ModelConfig` it was built from.
        in_dim: input width (checked against the features when loading).
        metadata: free-form JSON-serializable facts (training data, metrics, date).
    """

    network: nn.Module
    features: object
    config: object
    in_dim: int
    metadata: dict = field(default_factory=dict)


def build_model(features, config, metadata: dict | None = None) -> SeamModel:
    """A freshly initialised :class:`SeamModel` for a feature and model configuration.

    ``arch="fast"`` is stored as the concrete architecture it stands for today, so a saved model keeps loading
    the same network even if the fast default changes later.
    """
    from dataclasses import replace

    from core.learn.features import feature_dim

    config = replace(config, arch=resolve_arch(config.arch))
    in_dim = feature_dim(features)
    return SeamModel(SeamNetwork(in_dim, config), features, config, in_dim, dict(metadata or {}))


__all__ = ["FAST_ARCH", "SeamModel", "SeamNetwork", "build_model", "resolve_arch"]
