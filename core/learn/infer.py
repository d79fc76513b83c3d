"""Loading a model folder for inference without torch, when its architecture allows.

:func:`load_inference_model` checks the folder as :func:`core.learn.checkpoint.load_model` does before torch
(``model.json`` through :func:`core.learn.config.read_model_document`, the parameter count and the size of
``weights.pt`` against :mod:`core.limits`), reads ``weights.pt`` with the torch-free :mod:`core.learn.weights_file`
and returns a :class:`~core.learn.models.SeamModel` whose network is a
:class:`~core.learn.models.numpy_network.NumpySeamNetwork`, for the architectures in ``NUMPY_ARCHS`` (every shipped
model). Any other folder (GAT, the LSTM aggregator, a file the torch-free reader does not handle, or any problem at
all) goes to ``load_model``, which loads it with torch or raises its :class:`~core.errors.ModelError`: this module
never accepts a folder that one refuses, and never words a refusal of its own. The two return models that predict
the same probabilities (to about 1e-6; tests/core/learn/test_infer.py).

:func:`core.learn.predict.predict` takes either kind of model and picks the backend from its network.
:func:`as_numpy` and :func:`as_torch` convert a loaded model between the two (tests and benchmarks compare them).
A model meant to seed training (``train(initial=)``) needs the torch network: load it with ``load_model`` or
convert it with :func:`as_torch`.
"""

from __future__ import annotations

import math
from pathlib import Path

from core.errors import ModelError
from core.learn.checkpoint import WEIGHTS_FILE, load_model, read_familiarity
from core.learn.config import CONFIG_FILE, read_model_document
from core.learn.models import SeamModel, resolve_arch
from core.learn.models.numpy_network import NUMPY_ARCHS, NumpySeamNetwork, state_shapes
from core.limits import MAX_MODEL_PARAMETERS, MAX_WEIGHTS_BYTES


def load_numpy_model(model_dir: str | Path) -> SeamModel | None:
    """The folder's model with a numpy network, or None when that is not possible for any reason (then
    :func:`load_inference_model` asks ``core.learn.checkpoint.load_model``, which loads the folder with torch or
    says what is wrong with it)."""
    from core.learn.weights_file import WeightsFormatError, read_state_dict

    model_dir = Path(model_dir)
    weights = model_dir / WEIGHTS_FILE
    try:
        if not ((model_dir / CONFIG_FILE).is_file() and weights.is_file()):
            return None
        features, config, in_dim, metadata = read_model_document(model_dir)
        if resolve_arch(config.arch) not in NUMPY_ARCHS:
            return None
        n_parameters = sum(math.prod(shape) for shape in state_shapes(config, in_dim).values())
        if n_parameters > MAX_MODEL_PARAMETERS or weights.stat().st_size > MAX_WEIGHTS_BYTES:
            return None
        network = NumpySeamNetwork(read_state_dict(weights), config, in_dim)
        familiarity = read_familiarity(model_dir)
    except (ModelError, WeightsFormatError, ValueError, OSError):
        return None
    return SeamModel(network, features, config, in_dim, metadata, familiarity)


def load_inference_model(model_dir: str | Path, backend: str = "auto") -> SeamModel:
    """A model folder loaded for prediction: with ``backend="auto"`` a numpy network when the architecture has one
    (torch is not imported), else the torch network of :func:`core.learn.checkpoint.load_model`; ``"torch"``
    always the latter. Raises :class:`~core.errors.ModelError` as ``load_model`` does."""
    if backend not in ("auto", "torch"):
        raise ValueError(f"backend must be 'auto' or 'torch', got {backend!r}")
    if backend == "auto":
        model = load_numpy_model(model_dir)
        if model is not None:
            return model
    return load_model(model_dir)


def is_numpy_model(model) -> bool:
    """Whether ``model``'s network is a :class:`NumpySeamNetwork` (predicted without torch)."""
    return isinstance(getattr(model, "network", None), NumpySeamNetwork)


def as_numpy(model: SeamModel) -> SeamModel:
    """``model`` with a numpy network computing the same function (the same object if it has one already).
    Raises ``ValueError`` for an architecture outside ``NUMPY_ARCHS``."""
    if is_numpy_model(model):
        return model
    state = {k: v.detach().cpu().numpy().copy() for k, v in model.network.state_dict().items()}
    return SeamModel(NumpySeamNetwork(state, model.config, model.in_dim), model.features, model.config,
                     model.in_dim, dict(model.metadata), model.familiarity)


def as_torch(model: SeamModel) -> SeamModel:
    """``model`` with a torch :class:`~core.learn.models.SeamNetwork` (in eval mode) holding the same weights (the
    same object if it has one already)."""
    if not is_numpy_model(model):
        return model
    import torch

    from core.learn.models import SeamNetwork

    state = {k: torch.from_numpy(v.copy()) for k, v in model.network.state_dict().items()}
    network = SeamNetwork(model.in_dim, model.config)
    network.load_state_dict(state, strict=True)
    network.eval()
    return SeamModel(network, model.features, model.config, model.in_dim, dict(model.metadata), model.familiarity)


__all__ = ["as_numpy", "as_torch", "is_numpy_model", "load_inference_model", "load_numpy_model"]
