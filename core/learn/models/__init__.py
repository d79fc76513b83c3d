"""Seam networks on dual graphs and :class:`SeamModel`, a network with its configs.

Two networks compute the same function: :class:`SeamNetwork` (``network.py``, torch and torch_geometric layers:
training, and every architecture) and :class:`~core.learn.models.numpy_network.NumpySeamNetwork` (numpy and
scipy.sparse: inference of the architectures in ``NUMPY_ARCHS``, without importing torch). Importing this package
costs nothing: ``SeamNetwork`` (and with it torch) is imported on first use.
"""

from __future__ import annotations

from dataclasses import dataclass, field

FAST_ARCH = "sage-mean"
"""The convolution behind ``arch="fast"`` (chosen by bench/bench_fast_default.py; see docs/learning.md)."""


def resolve_arch(arch: str) -> str:
    return FAST_ARCH if arch == "fast" else arch


def __getattr__(name: str):
    if name == "SeamNetwork":  # torch and torch_geometric: imported only when asked for
        from core.learn.models.network import SeamNetwork
        return SeamNetwork
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(eq=False)
class SeamModel:
    """A trained (or freshly built) seam model: everything :func:`core.learn.predict.predict` needs.

    Attributes:
        network: the :class:`SeamNetwork` (a ``torch.nn.Module``), or for inference without torch a
            :class:`~core.learn.models.numpy_network.NumpySeamNetwork` (``core.learn.infer.load_inference_model``).
        features: the :class:`~core.learn.config.FeatureConfig` its inputs were made with.
        config: the :class:`~core.learn.config.ModelConfig` it was built from.
        in_dim: input width (checked against the features when loading).
        metadata: free-form JSON-serializable facts (training data, metrics, date).
        familiarity: the :class:`~core.learn.familiarity.Familiarity` reference of its training meshes (saved
            with it), or None.
    """

    network: object
    features: object
    config: object
    in_dim: int
    metadata: dict = field(default_factory=dict)
    familiarity: object = None


def build_model(features, config, metadata: dict | None = None) -> SeamModel:
    """A freshly initialised :class:`SeamModel` for a feature and model configuration.

    ``arch="fast"`` is stored as the concrete architecture it stands for today, so a saved model keeps loading
    the same network even if the fast default changes later.
    """
    from dataclasses import replace

    from core.learn.features import feature_dim
    from core.learn.models.network import SeamNetwork

    config = replace(config, arch=resolve_arch(config.arch))
    in_dim = feature_dim(features)
    return SeamModel(SeamNetwork(in_dim, config), features, config, in_dim, dict(metadata or {}))


__all__ = ["FAST_ARCH", "SeamModel", "SeamNetwork", "build_model", "resolve_arch"]
