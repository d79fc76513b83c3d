"""Configuration of seam learning: features, network and training, as small frozen dataclasses.

Each serializes to a JSON object (``to_json`` / ``from_json``) carrying :data:`SCHEMA_VERSION`, so that a saved
model (see :mod:`core.learn.checkpoint`) records exactly how it was built and a newer GraphSeam can refuse, with a clear
message, a file it does not understand.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from core.errors import GraphSeamError
from core.versioned import from_versioned_dict, to_versioned_dict

SCHEMA_VERSION = 1
"""Version of the JSON layout written by ``to_json``; bump it when a field changes meaning."""

CONFIG_FILE = "model.json"
"""The file of a model folder that holds its configs (next to its weights); its presence marks a model folder."""

ARCHITECTURES = ("gcn", "gat", "sage-mean", "sage-pool", "sage-gcn", "sage-lstm", "gin", "fast")
DUAL_KINDS = ("line", "augmented")


class ConfigError(GraphSeamError):
    """A configuration value or JSON document that cannot be used."""


class _JsonMixin:
    """``to_dict`` / ``to_json`` / ``from_dict`` / ``from_json`` through :mod:`core.versioned`, errors as
    :class:`ConfigError` naming the class."""

    def to_dict(self) -> dict:
        return to_versioned_dict(self, SCHEMA_VERSION)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_json(cls, text: str | dict):
        data = json.loads(text) if isinstance(text, str) else text
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: dict):
        return from_versioned_dict(cls, data, SCHEMA_VERSION, cls.__name__, ConfigError)


@dataclass(frozen=True)
class FeatureConfig(_JsonMixin):
    """Which registered features (see :mod:`core.learn.features`) make the input of a dual node.

    ``vertex`` features are taken at both endpoints and concatenated (first endpoint first); ``edge`` features
    are symmetric per-edge values appended after them.
    """

    vertex: tuple[str, ...] = ("position", "normal", "gaussian_curvature")
    edge: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "vertex", tuple(self.vertex))
        object.__setattr__(self, "edge", tuple(self.edge))
        from core.learn.features import check_feature_names
        check_feature_names(self.vertex, self.edge)


@dataclass(frozen=True)
class ModelConfig(_JsonMixin):
    """The seam network: ``layers`` graph convolutions of width ``hidden``, each followed by a residual add.

    ``dual``: which dual graph the network runs on (``line``: one node per edge with a random endpoint order drawn
    from ``dual_seed``; ``augmented``: two nodes per edge, both orders). GAT uses ``gat_heads`` concatenated heads
    in hidden layers, an output layer of ``gat_output_heads`` averaged heads, and ``attention_dropout``. GIN's
    update is an MLP with ``gin_mlp_layers`` linear layers.
    """

    arch: str = "fast"
    hidden: int = 64
    layers: int = 3
    dual: str = "line"
    dual_seed: int = 0
    dropout: float = 0.0
    gat_heads: int = 3
    gat_output_heads: int = 5
    attention_dropout: float = 0.2
    gin_mlp_layers: int = 2

    def __post_init__(self):
        if self.arch not in ARCHITECTURES:
            raise ConfigError(f"unknown architecture {self.arch!r}; choose one of {', '.join(ARCHITECTURES)}")
        if self.dual not in DUAL_KINDS:
            raise ConfigError(f"unknown dual graph {self.dual!r}; choose one of {', '.join(DUAL_KINDS)}")
        if self.hidden < 1 or self.layers < 1:
            raise ConfigError(f"hidden and layers must be positive, got hidden={self.hidden} layers={self.layers}")
        if not 0.0 <= self.dropout < 1.0 or not 0.0 <= self.attention_dropout < 1.0:
            raise ConfigError("dropout and attention_dropout must lie in [0, 1)")


LR_SCHEDULES = ("constant", "cosine")
SELECT_BY = ("val_loss", "val_f1")


@dataclass(frozen=True)
class TrainConfig(_JsonMixin):
    """How to train: the paper's settings by default (Adam, lr 5e-4, seam weight 100, patience 50).

    ``batch_meshes``: meshes whose graphs are joined into one optimizer step. ``max_seconds``: optional
    wall-clock budget (training stops after the epoch that crosses it). ``threshold``: probability above which
    an edge counts as a seam for the validation metrics. ``lr_schedule``: ``constant`` (the paper's) or
    ``cosine``: the learning rate falls from ``lr`` to 0 along a half cosine over the run, the run's progress being
    the larger of epochs over ``max_epochs`` and elapsed time over ``max_seconds``. ``select_by``: which
    validation figure picks the epoch whose weights are kept and counts for ``patience``: ``val_loss`` (the
    paper's, lowest) or ``val_f1`` (highest F1 at ``threshold``: the figure detection is reported in).
    """

    features: FeatureConfig = field(default_factory=FeatureConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    max_epochs: int = 1000
    patience: int = 50
    lr: float = 5e-4
    seam_weight: float = 100.0
    seed: int = 0
    batch_meshes: int = 1
    max_seconds: float | None = None
    threshold: float = 0.5
    weight_decay: float = 0.0
    lr_schedule: str = "constant"
    select_by: str = "val_loss"

    def __post_init__(self):
        if isinstance(self.features, dict):
            object.__setattr__(self, "features", FeatureConfig.from_dict(self.features))
        if isinstance(self.model, dict):
            object.__setattr__(self, "model", ModelConfig.from_dict(self.model))
        if self.max_epochs < 1 or self.patience < 1 or self.batch_meshes < 1:
            raise ConfigError("max_epochs, patience and batch_meshes must be positive")
        if self.lr <= 0 or self.seam_weight <= 0:
            raise ConfigError(f"lr and seam_weight must be positive, got lr={self.lr} seam_weight={self.seam_weight}")
        if not 0.0 < self.threshold < 1.0:
            raise ConfigError(f"threshold must lie in (0, 1), got {self.threshold}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ConfigError(f"unknown lr_schedule {self.lr_schedule!r}; choose one of {', '.join(LR_SCHEDULES)}")
        if self.select_by not in SELECT_BY:
            raise ConfigError(f"unknown select_by {self.select_by!r}; choose one of {', '.join(SELECT_BY)}")
