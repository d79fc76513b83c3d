"""``graphseam blender retrain``: the app's one-click retrain on a style set, for the Blender add-on.

The same run as the app's Style set > Retrain (``graphseam_gui.pipeline.retrain_job``): the style set's active
model (else the bundled one) fine-tuned with ``core.learn.recipes.retrain_for``, on every entry of the style set
(the last one held out for validation when there are three or more), the model saved in the style set's
``models/`` and made its active model. Progress goes to
stdout as JSON lines; SIGTERM or Ctrl-C cancels it, and then nothing is saved.
"""

from __future__ import annotations

import signal

from core.cli.blender_exchange import result_document


def retrain(style_root: str, max_epochs: int | None, max_seconds: float | None, progress) -> tuple[int, dict]:
    """Train on the style set at ``style_root``; ``(exit status, result document)``."""
    from core.data.style_set import StyleSet, StyleSetError
    from core.learn import recipes
    from core.progress import CancelToken, report

    style = StyleSet(style_root)
    names = style.names()
    if not names:
        raise StyleSetError(f"{style.root}: the style set has no labelled meshes to train on; add a mesh first")
    changes = {k: v for k, v in (("max_epochs", max_epochs), ("max_seconds", max_seconds)) if v is not None}
    from core.learn.checkpoint import load_model
    from core.resources import bundled_model_dir

    active = style.active_model
    init_dir = active.path if active is not None else bundled_model_dir()
    initial = load_model(init_dir)
    recipes.retrain_for(initial, **changes)  # bad bounds are said before any mesh is loaded
    pairs = []
    for i, name in enumerate(names):
        report(progress, "load", i, len(names), name)
        pairs.append(style.load(name))
    from core.learn.retrain import retrain_style_set, save_retrained

    cancel = CancelToken()
    previous = {s: signal.signal(s, lambda *_: cancel.cancel()) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        result, train_set, val_set = retrain_style_set(pairs, initial, progress=progress, cancel=cancel, **changes)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if result.cancelled or cancel.cancelled:
        return 130, result_document("retrain", None, outcome="cancelled")
    model_dir = style.new_model_dir()
    save_retrained(model_dir, result, train_set, val_set, init_dir)
    style.set_active_model(model_dir.name)
    return 0, result_document("retrain", None, outcome="done", model=str(model_dir), model_name=model_dir.name,
                              meshes=names, validation=[m.name for m, _ in val_set], epochs=len(result.history),
                              best_epoch=result.best_epoch, stop_reason=result.stop_reason,
                              seconds=round(result.seconds, 3), best=result.best)
