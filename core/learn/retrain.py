"""The one-click retrain on a style set: what the app's *Retrain* and the Blender add-on's run.

:func:`retrain` fine-tunes the active model with ``core.learn.recipes.few_shot_for``. When the style set holds a
validation mesh (three or more entries: the last one is held out), it also trains the fast network from scratch
(``core.learn.recipes.retrain``: at most 60 epochs, a few seconds on a few meshes) and keeps whichever has the
higher validation F1: ``bench/results/few_shot.md`` shows fine-tuning far ahead on a style that shares its
shapes with what the model knows (one garment on new bodies) and behind on styles far from it (the demo
creatures, suits by several artists), where the small network from scratch learns more from three meshes. The
choice is recorded in the kept model's metadata (``retrain_choice``).

:func:`retrain_style_set` is the whole run on a style set's pairs (the hold-out, one core left to the window or to
Blender) and :func:`save_retrained` writes its model with the style set's provenance: the app's trainer process
(``graphseam_gui.pipeline.retrain_job``) and ``graphseam blender retrain`` both call them.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import torch

from core.learn import recipes
from core.learn.training import TrainResult, train


def retrain(train_set, val_set, initial=None, progress=None, cancel=None, **changes) -> TrainResult:
    """Fine-tune ``initial`` (None: train the fast network from scratch) on ``train_set``; with ``val_set``, also
    the fast network from scratch, keeping the better by validation F1. ``changes``: TrainConfig fields for both
    runs (e.g. ``max_epochs``, ``max_seconds``). A cancelled run is returned as it is (``cancelled`` set)."""
    scratch_config = recipes.retrain_for(None, **changes)
    if initial is None:
        return train(train_set, val_set, scratch_config, progress=progress, cancel=cancel)
    tuned = train(train_set, val_set, recipes.retrain_for(initial, **changes), progress=progress, cancel=cancel,
                  initial=initial)
    if tuned.cancelled or not val_set:
        return tuned
    scratch = train(train_set, val_set, scratch_config, progress=progress, cancel=cancel)
    if scratch.cancelled:
        return scratch
    scores = {name: float(run.best.get("val_f1", 0.0)) for name, run in (("finetune", tuned), ("scratch", scratch))}
    kept = scratch if scores["scratch"] > scores["finetune"] else tuned
    kept.model.metadata["retrain_choice"] = {**scores, "kept": "scratch" if kept is scratch else "finetune"}
    return kept


def holdout(pairs: list) -> tuple[list, list]:
    """``(train, validation)`` pairs of a style set: the last entry validates when there are three or more."""
    pairs = list(pairs)
    return (pairs[:-1], pairs[-1:]) if len(pairs) >= 3 else (pairs, [])


@contextlib.contextmanager
def one_core_left():
    """torch's intra-op pool capped at ``cores - 1`` for the block (restored after): a background retrain that
    saturates every core makes the window (or Blender) stutter."""
    previous = torch.get_num_threads()
    torch.set_num_threads(max(1, min(previous, (os.cpu_count() or 2) - 1)))
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def retrain_style_set(pairs, initial=None, progress=None, cancel=None,
                      **changes) -> tuple[TrainResult, list, list]:
    """:func:`retrain` on a style set's ``(Mesh, labels)`` pairs split by :func:`holdout`, with one core left;
    returns ``(result, train pairs, validation pairs)``."""
    train_set, val_set = holdout(pairs)
    with one_core_left():
        result = retrain(train_set, val_set, initial, progress=progress, cancel=cancel, **changes)
    return result, train_set, val_set


def save_retrained(model_dir, result: TrainResult, train_set, val_set, init_dir=None) -> Path:
    """Save a retrained model with the style set's meshes, how its run stopped and the folder it started from."""
    from core.learn.checkpoint import save_model

    extra = {"style_set_meshes": [m.name for m, _ in list(train_set) + list(val_set)],
             "stop_reason": result.stop_reason, "train_seconds": result.seconds}
    if init_dir is not None:
        extra["retrained_from"] = Path(init_dir).name
    return save_model(model_dir, result.model, extra)
