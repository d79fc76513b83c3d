"""Configuration of seam learning: features, network and training, as small frozen dataclasses.

Each serializes to a JSON object (``to_json`` / ``from_json``) carrying :data:`SCHEMA_VERSION`, so that a saved
model (see :mod:`core.learn.checkpoint`) records exactly how it was built and a newer GraphSeam can refuse, with a clear
message, a file it does not understand.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from core.jsonsafe import JsonProblem, parse as parse_json

from core.errors import GraphSeamError
from core.limits import MODEL_RANGES, TRAIN_RANGES, brief, brief_text, check_fields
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
        if isinstance(text, str):
            try:
                text = parse_json(text)
            except JsonProblem as exc:
                raise ConfigError(f"{cls.__name__}: {exc}") from None
        return cls.from_dict(text)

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
        for name in ("vertex", "edge"):
            value = getattr(self, name)
            if not isinstance(value, (list, tuple)) or len(value) > 64 or \
                    not all(isinstance(n, str) and len(n) <= 64 for n in value):
                raise ConfigError(f"{name} must be a list of feature names, got {brief(value)}")
            object.__setattr__(self, name, tuple(value))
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
        check_fields(self.__dict__, MODEL_RANGES, error=ConfigError)
        if not isinstance(self.arch, str) or self.arch not in ARCHITECTURES:
            raise ConfigError(f"unknown architecture {brief(self.arch)}; choose one of {', '.join(ARCHITECTURES)}")
        if not isinstance(self.dual, str) or self.dual not in DUAL_KINDS:
            raise ConfigError(f"unknown dual graph {brief(self.dual)}; choose one of {', '.join(DUAL_KINDS)}")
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
        if not isinstance(self.features, FeatureConfig) or not isinstance(self.model, ModelConfig):
            raise ConfigError("features and model must be JSON objects")
        check_fields(self.__dict__, TRAIN_RANGES, error=ConfigError)
        if self.max_epochs < 1 or self.patience < 1 or self.batch_meshes < 1:
            raise ConfigError("max_epochs, patience and batch_meshes must be positive")
        if self.lr <= 0 or self.seam_weight <= 0:
            raise ConfigError(f"lr and seam_weight must be positive, got lr={self.lr} seam_weight={self.seam_weight}")
        if not 0.0 < self.threshold < 1.0:
            raise ConfigError(f"threshold must lie in (0, 1), got {self.threshold}")
        if not isinstance(self.lr_schedule, str) or self.lr_schedule not in LR_SCHEDULES:
            raise ConfigError(f"unknown lr_schedule {brief(self.lr_schedule)}; choose one of "
                              f"{', '.join(LR_SCHEDULES)}")
        if not isinstance(self.select_by, str) or self.select_by not in SELECT_BY:
            raise ConfigError(f"unknown select_by {brief(self.select_by)}; choose one of {', '.join(SELECT_BY)}")


MODEL_FORMAT = "graphseam-model"
"""``model.json``'s ``format``."""
POSTPROCESS_KEY = "postprocess"
"""Where a model's metadata carries its post-processing settings (``core.seams.tuning.METADATA_KEY``)."""
POSTPROCESS_SCHEMA_VERSION = 1
"""The version of those settings (``core.seams.postprocess.POSTPROCESS_SCHEMA_VERSION``; learn does not import
seams, tests/core/hostile/test_model_folders.py checks they agree)."""
MAX_MODEL_JSON_BYTES = 64 << 20


def read_model_document(model_dir) -> tuple[FeatureConfig, ModelConfig, int, dict]:
    """``(features, model config, input width, metadata)`` of a model folder's ``model.json``, checked against the
    schema before anything is built from it: the format and version, every setting of the network within its
    range (:data:`core.limits.MODEL_RANGES`), the input width against the features, and the post-processing
    settings the metadata may carry (:data:`core.limits.POSTPROCESS_RANGES`). Raises
    :class:`~core.errors.ModelError` naming ``model.json`` (so the folder) and the field. Torch-free."""
    from pathlib import Path

    from core.errors import ModelError
    from core.jsonsafe import read_json

    config_path = Path(model_dir) / CONFIG_FILE
    try:
        document = read_json(config_path, max_bytes=MAX_MODEL_JSON_BYTES)
    except OSError as exc:
        raise ModelError(f"{config_path}: unreadable model config ({exc.strerror or type(exc).__name__})") from None
    except JsonProblem as exc:
        raise ModelError(f"{config_path}: unreadable model config ({exc})") from None
    if not isinstance(document, dict) or document.get("format") != MODEL_FORMAT:
        raise ModelError(f"{config_path}: not a GraphSeam model config (format must be {MODEL_FORMAT!r})")
    version = document.get("schema_version")
    if version != SCHEMA_VERSION or isinstance(version, bool):
        raise ModelError(f"{config_path}: schema_version {brief(version)} is not supported (this GraphSeam reads "
                         f"{SCHEMA_VERSION})")
    try:
        sections = {}
        for key, cls, ranges in (("features", FeatureConfig, {}), ("model", ModelConfig, MODEL_RANGES)):
            section = document.get(key)
            if not isinstance(section, dict):
                raise ConfigError(f"{key} must be a JSON object, got {brief(section)}")
            check_fields(section, ranges, prefix=f"{key}.", error=ConfigError)
            sections[key] = cls.from_dict(section)
        in_dim = document.get("in_dim")
        if not isinstance(in_dim, int) or isinstance(in_dim, bool) or not 1 <= in_dim <= 100_000:
            raise ConfigError(f"in_dim must be a positive whole number up to 100000, got {brief(in_dim)}")
        metadata = document.get("metadata") or {}
        if not isinstance(metadata, dict):
            raise ConfigError(f"metadata must be a JSON object, got {brief(metadata)}")
        _check_carried_postprocess(metadata)
    except GraphSeamError as exc:
        raise ModelError(f"{config_path}: bad model config ({exc})") from None
    from core.learn.features import feature_dim
    if feature_dim(sections["features"]) != in_dim:
        raise ModelError(f"{config_path}: in_dim {in_dim} does not match the features "
                         f"({feature_dim(sections['features'])})")
    return sections["features"], sections["model"], in_dim, dict(metadata)


def _check_carried_postprocess(metadata: dict) -> None:
    """The post-processing settings a model carries (``core.seams.tuning.carry``), when it carries any."""
    if POSTPROCESS_KEY not in metadata:
        return
    entry = metadata[POSTPROCESS_KEY]
    where = f"metadata.{POSTPROCESS_KEY}.params"
    params = entry.get("params") if isinstance(entry, dict) else None
    if not isinstance(params, dict):
        raise ConfigError(f"{where} must be a JSON object, got {brief(params)}")
    from core.limits import POSTPROCESS_RANGES

    unknown = sorted(set(params) - set(POSTPROCESS_RANGES) - {"schema_version"})
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {brief_text(', '.join(unknown), 120)}")
    if params.get("schema_version", POSTPROCESS_SCHEMA_VERSION) != POSTPROCESS_SCHEMA_VERSION:
        raise ConfigError(f"{where}.schema_version {brief(params.get('schema_version'))} is not supported (this "
                          f"GraphSeam reads {POSTPROCESS_SCHEMA_VERSION})")
    check_fields(params, POSTPROCESS_RANGES, prefix=f"{where}.", error=ConfigError)
