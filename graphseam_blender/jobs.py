"""The one background retrain of a Blender session (bpy): started by ``graphseam.retrain``, shown in the status bar
and the sidebar while it runs."""

from __future__ import annotations

from . import runner

_run = None


def current():
    """The retrain that has not been finished yet (running, or ended and not yet reported), or None."""
    return _run


def start(executable: str, style_set: str, max_epochs: int | None, max_seconds: float | None):
    global _run
    _run = runner.BackgroundRun(executable, "retrain", {"style_set": style_set, "max_epochs": max_epochs,
                                                        "max_seconds": max_seconds})
    return _run


def _status(context, text) -> None:
    workspace = getattr(context, "workspace", None)
    if workspace is not None:
        try:
            workspace.status_text_set(text)
        except (AttributeError, RuntimeError, TypeError):
            pass


def _redraw(context) -> None:
    for window in getattr(context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type in ("VIEW_3D", "IMAGE_EDITOR"):
                area.tag_redraw()


def tick(context, echo: bool = False) -> str:
    """Poll the run; while it runs, its progress line goes to the status bar (and to stdout with ``echo``)."""
    state = _run.poll()
    if state == "running":
        text = runner.status_text(_run)
        _status(context, text)
        if echo:
            print(text, flush=True)
    _redraw(context)
    return state


def finish(context) -> tuple:
    """Forget the ended run; ``(report level, message)`` saying how it ended."""
    global _run
    run, _run = _run, None
    _status(context, None)
    _redraw(context)
    if run.state == "done":
        r = run.result
        return "INFO", (f"GraphSeam: retrained {r['model_name']} on {len(r['meshes'])} labelled mesh(es) in "
                        f"{r['seconds']:.0f} s ({r['epochs']} epochs, stopped by {r['stop_reason']}); it is now "
                        "the style set's active model")
    if run.state == "cancelled":
        return "WARNING", "GraphSeam: retrain cancelled; the active model stays"
    return "ERROR", f"GraphSeam retrain failed: {run.error}"
