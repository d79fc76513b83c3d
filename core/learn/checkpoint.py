"""Saving and loading trained seam models: a folder with ``model.json`` and ``weights.pt``.

- ``model.json``: ``schema_version``, ``format`` (``"graphseam-model"``), the feature and model configs, the input
  width and free-form metadata (training data, metrics).
- ``weights.pt``: the network's ``state_dict`` written by ``torch.save``; read back with
  ``torch.load(weights_only=True)``, which only rebuilds tensors and plain containers and refuses any other
  pickled object, so loading a model never runs code from the file.

Saving is atomic at the folder level: the new model is written into a temporary folder beside the target, which
then replaces the target by rename; a failed save leaves the previous model untouched.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import torch

from core.learn.config import CONFIG_FILE, SCHEMA_VERSION, ConfigError, FeatureConfig, ModelConfig
from core.errors import ModelError
from core.learn.models import SeamModel, SeamNetwork

MODEL_FORMAT = "graphseam-model"
WEIGHTS_FILE = "weights.pt"


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


def save_model(model_dir: str | Path, model: SeamModel, extra_metadata: dict | None = None) -> Path:
    """Write ``model`` into ``model_dir`` (replacing a model already there). Returns the folder.

    Raises :class:`ModelError` if ``model_dir`` exists but holds something other than a GraphSeam model, so a
    mistyped path cannot wipe an unrelated folder.
    """
    model_dir = Path(model_dir)
    if model_dir.exists():
        if not model_dir.is_dir():
            raise ModelError(f"{model_dir}: exists and is not a folder")
        if any(model_dir.iterdir()) and not (model_dir / CONFIG_FILE).is_file():
            raise ModelError(f"{model_dir}: folder is not empty and holds no {CONFIG_FILE}; refusing to replace it")
    metadata = {**model.metadata, **(extra_metadata or {})}
    document = {
        "schema_version": SCHEMA_VERSION,
        "format": MODEL_FORMAT,
        "features": model.features.to_dict(),
        "model": model.config.to_dict(),
        "in_dim": int(model.in_dim),
        "metadata": metadata,
    }
    text = json.dumps(document, indent=2) + "\n"  # fails here (before touching disk) if metadata is not JSON
    model_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{model_dir.name}.new-", dir=model_dir.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; a model folder is as readable as any other
    old = None
    try:
        state = {k: v.detach().cpu().contiguous() for k, v in model.network.state_dict().items()}
        torch.save(state, tmp / WEIGHTS_FILE)
        (tmp / CONFIG_FILE).write_text(text, encoding="utf-8")
        for name in (WEIGHTS_FILE, CONFIG_FILE):
            _fsync_file(tmp / name)
        if model_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{model_dir.name}.old-", dir=model_dir.parent))
            os.rmdir(old)
            os.replace(model_dir, old)
        os.replace(tmp, model_dir)
    except BaseException:
        if old is not None and not model_dir.exists():
            os.replace(old, model_dir)
            old = None
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    model.metadata = metadata
    return model_dir


def load_model(model_dir: str | Path) -> SeamModel:
    """Load a model saved by :func:`save_model`. Raises :class:`ModelError` naming the folder and the problem."""
    model_dir = Path(model_dir)
    if not model_dir.is_dir():
        raise ModelError(f"{model_dir}: model folder not found")
    config_path = model_dir / CONFIG_FILE
    weights_path = model_dir / WEIGHTS_FILE
    for p in (config_path, weights_path):
        if not p.is_file():
            raise ModelError(f"{model_dir}: missing {p.name} (not a GraphSeam model folder?)")
    try:
        document = json.loads(config_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{config_path}: unreadable model config ({exc})") from None
    if not isinstance(document, dict) or document.get("format") != MODEL_FORMAT:
        raise ModelError(f"{config_path}: not a GraphSeam model config (format must be {MODEL_FORMAT!r})")
    if document.get("schema_version") != SCHEMA_VERSION:
        raise ModelError(f"{config_path}: schema_version {document.get('schema_version')!r} is not supported "
                         f"(this GraphSeam reads {SCHEMA_VERSION})")
    try:
        features = FeatureConfig.from_dict(document["features"])
        config = ModelConfig.from_dict(document["model"])
        in_dim = int(document["in_dim"])
    except (KeyError, TypeError, ValueError, ConfigError) as exc:
        raise ModelError(f"{config_path}: bad model config ({exc})") from None
    from core.learn.features import feature_dim
    if feature_dim(features) != in_dim:
        raise ModelError(f"{config_path}: in_dim {in_dim} does not match the features ({feature_dim(features)})")
    try:
        state = torch.load(weights_path, map_location="cpu", weights_only=True)
    except Exception as exc:  # UnpicklingError for foreign objects, RuntimeError/EOFError for damaged files
        raise ModelError(f"{weights_path}: cannot load weights safely ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ModelError(f"{weights_path}: expected a dictionary of tensors")
    network = SeamNetwork(in_dim, config)
    try:
        network.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise ModelError(f"{weights_path}: weights do not fit the configured network ({exc})") from None
    network.eval()
    return SeamModel(network, features, config, in_dim, dict(document.get("metadata") or {}))
