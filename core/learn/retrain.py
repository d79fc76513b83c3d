"""The one-click retrain on a style set: what the app's *Retrain* and the Blender add-on's run.

:func:`retrain` fine-tunes the active model with ``core.learn.recipes.few_shot_for``. When the style set holds a
validation mesh (three or more entries: the last one is held out), it also trains the fast network from scratch
(``core.learn.recipes.retrain``: at most 60 epochs, a few seconds on a few meshes) and keeps whichever has the
higher validation F1: ``bench/results/few_shot.md`` shows fine-tuning far ahead on a style that shares its
shapes with what the model knows (one garment on new bodies) and behind on styles far from it (the demo
creatures, suits by several artists), where the small network from scratch learns more from three meshes. The
choice is recorded in the kept model's metadata (``retrain_choice``).
"""

from __future__ import annotations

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
    scores = {"finetune": _val_f1(tuned), "scratch": _val_f1(scratch)}
    kept = scratch if scores["scratch"] > scores["finetune"] else tuned
    kept.model.metadata["retrain_choice"] = {**scores, "kept": "scratch" if kept is scratch else "finetune"}
    return kept


def _val_f1(result: TrainResult) -> float:
    best = result.history[result.best_epoch] if result.best_epoch >= 0 else {}
    return float(best.get("val_f1", 0.0))
