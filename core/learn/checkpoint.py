"""Saving and loading trained seam models: a folder with ``model.json`` and ``weights.pt``.

- ``model.json``: ``schema_version``, ``format`` (``"graphseam-model"``), the feature and model configs, the input
  width and free-form metadata (training data, metrics).
- ``weights.pt``: the network's ``state_dict`` written by ``torch.save``; read back with
  ``torch.load(weights_only=True)``, which only rebuilds tensors and plain containers and refuses any other
  pickled object, so loading a model never runs code from the file.

Loading checks everything before it builds a tensor: ``model.json`` against its schema and ranges
(:func:`core.learn.config.read_model_document`: network sizes, seeds, every carried post-processing setting), the
network's parameter count on torch's ``meta`` device (no memory), the size of ``weights.pt``; every problem is one
:class:`~core.errors.ModelError` naming the folder's file and the field.

Saving is atomic at the folder level: the new model is written into a temporary folder beside the target, which
then replaces the target by rename; a failed save leaves the previous model untouched and raises
:class:`~core.io.atomic.WriteError` (one line: the folder and the reason).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from core.errors import ModelError
from core.io.atomic import WriteError, umask, write_error
from core.learn.config import CONFIG_FILE, MODEL_FORMAT, SCHEMA_VERSION, read_model_document
from core.limits import MAX_MODEL_PARAMETERS, MAX_WEIGHTS_BYTES

if TYPE_CHECKING:  # torch is imported only when a model is saved or its weights are read
    from core.learn.models import SeamModel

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
    try:
        _replace_folder(model_dir, model, text)
    except OSError as exc:
        raise write_error(model_dir, exc) from None
    except RuntimeError as exc:  # torch's zip writer reports a failed write (a full disk) as a RuntimeError
        raise WriteError(model_dir, f"writing the weights failed ({str(exc).splitlines()[0][:120]})") from None
    model.metadata = metadata
    return model_dir


def _replace_folder(model_dir: Path, model: SeamModel, text: str) -> None:
    import torch

    model_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{model_dir.name}.new-", dir=model_dir.parent))
    os.chmod(tmp, 0o777 & ~umask())  # mkdtemp makes it private; a model folder is as readable as any other
    old = None
    try:
        state = {k: v.detach().cpu().contiguous() for k, v in model.network.state_dict().items()}
        torch.save(state, tmp / WEIGHTS_FILE)
        (tmp / CONFIG_FILE).write_text(text, encoding="utf-8")
        names = [WEIGHTS_FILE, CONFIG_FILE]
        if model.familiarity is not None:
            from core.learn.familiarity import FILE

            (tmp / FILE).write_bytes(model.familiarity.to_bytes())
            names.append(FILE)
        for name in names:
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


def load_model(model_dir: str | Path) -> SeamModel:
    """Load a model saved by :func:`save_model`. Raises :class:`ModelError` naming the folder and the problem.
    A folder refused for its ``model.json`` is refused before torch is imported."""
    model_dir = Path(model_dir)
    if not model_dir.is_dir():
        raise ModelError(f"{model_dir}: model folder not found")
    weights_path = model_dir / WEIGHTS_FILE
    for p in (model_dir / CONFIG_FILE, weights_path):
        if not p.exists():
            raise ModelError(f"{model_dir}: missing {p.name} (not a GraphSeam model folder?)")
        if not p.is_file():
            raise ModelError(f"{p}: not a regular file")
    features, config, in_dim, metadata = read_model_document(model_dir)
    network = _checked_network(model_dir, in_dim, config)
    state = _load_state(weights_path)
    try:
        network.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise ModelError(f"{weights_path}: weights do not fit the configured network "
                         f"({' '.join(str(exc).split())[:300]})") from None
    network.eval()
    from core.learn.models import SeamModel

    return SeamModel(network, features, config, in_dim, metadata, read_familiarity(model_dir))


def read_familiarity(model_dir: Path):
    """The folder's :class:`~core.learn.familiarity.Familiarity` reference, None when it has none; a file that is
    not one raises :class:`ModelError` naming it."""
    from core.learn.familiarity import FILE, Familiarity

    path = Path(model_dir) / FILE
    if not path.exists():
        return None
    if not path.is_file():
        raise ModelError(f"{path}: not a regular file")
    try:
        return Familiarity.read(path)
    except (ValueError, OSError) as exc:
        raise ModelError(str(exc)) from None


def _checked_network(model_dir: Path, in_dim: int, config):
    """The configured network, once its size was measured on torch's ``meta`` device (nothing allocated)."""
    import torch

    from core.learn.models import SeamNetwork

    with torch.device("meta"):
        probe = SeamNetwork(in_dim, config)
    n = sum(p.numel() for p in probe.parameters()) + sum(b.numel() for b in probe.buffers())
    if n > MAX_MODEL_PARAMETERS:
        raise ModelError(f"{model_dir / CONFIG_FILE}: bad model config (the network would have {n} parameters, "
                         f"more than the limit of {MAX_MODEL_PARAMETERS}; see model.hidden and model.layers)")
    return SeamNetwork(in_dim, config)


def _load_state(weights_path: Path) -> dict:
    """The ``state_dict`` in ``weights.pt``, read with ``weights_only=True``; never torch's advice to lift it."""
    import torch

    size = weights_path.stat().st_size
    if size > MAX_WEIGHTS_BYTES:
        raise ModelError(f"{weights_path}: cannot load weights safely (the file has {size} bytes, more than the "
                         f"limit of {MAX_WEIGHTS_BYTES})")
    try:
        state = torch.load(weights_path, map_location="cpu", weights_only=True)
    except Exception as exc:  # UnpicklingError for foreign objects, RuntimeError/EOFError for damaged files
        if "pickl" in type(exc).__name__.lower() or "weights_only" in str(exc):
            why = "it holds Python objects other than tensors; GraphSeam never runs code from a model file"
        else:
            why = f"damaged, or not a weights file written by GraphSeam ({type(exc).__name__})"
        raise ModelError(f"{weights_path}: cannot load weights safely ({why})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ModelError(f"{weights_path}: expected a dictionary of tensors")
    return state
