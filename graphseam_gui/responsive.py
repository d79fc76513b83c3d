"""Keeping the window live while a retrain runs and the artist edits: fewer renders and window compositions.

Measured with ``python -m bench.gui.bench_gui`` (its retrain-while-editing rows) and a per-event profile of the UI
thread: on a software OpenGL every render of a view costs 15-30 ms, and (while the views were QOpenGLWidgets, before
``graphseam_gui.plot_view`` moved to native windows) every repaint of any widget made Qt compose the whole window
through OpenGL, 30-45 ms. While a retrain ran and the artist
clicked, each edit cost a render and a composition (needed: the edit shows at once), then the same again when the
update's seams came back although they were the very labels already shown, and each training epoch (14 a second on
the 10k-face body) recomposed the window for its progress bar. On 2 cores shared with the trainer and the update
worker, those added up to stalls of 107-157 ms.

- :class:`AppDocument` drops an update's seams when they are exactly the final seams already shown (the result of
  a label edit), so no signal, render or composition follows; anything new is shown as before.
- :class:`Throttle` shows the training progress at most every ``PROGRESS_MS`` (the first and the last epoch at
  once), so the progress bar no longer recomposes the window at every epoch.
- ``AppDocument.wait_idle`` also waits for a progress display still pending (tests, screenshots, benchmarks).

:func:`set_smoothing` turns both off and on again: the benchmark measures the window without them in the same run.
"""

from __future__ import annotations

import time

import numpy as np
from PySide6 import QtCore

from .document import Document
from .workers import process_events_until

PROGRESS_MS = 250


class AppDocument(Document):
    """The window's document: :class:`~graphseam_gui.document.Document` without the no-op seam results.

    ``seams_changed`` is not emitted for final seams equal to the shown final seams with the same shell count
    (their shells are then the same partition too: shells are the connected components after cutting the seams).
    """

    def __init__(self, parent=None):
        super().__init__(parent)
        self.pending_display = []  # callables: True while a throttled display is still to come (wait_idle)
        self.dropped_seams = 0  # results dropped as no-ops (tests, benchmarks)
        self.drop_unchanged_seams = True

    def set_seams(self, seams: np.ndarray, shells: tuple[int, np.ndarray], final: bool) -> None:
        if (self.drop_unchanged_seams and final and self.seams_final and self.seams is not None
                and shells[0] == self.shell_count and len(seams) == len(self.seams)
                and np.array_equal(seams, self.seams)):
            self.dropped_seams += 1
            return
        super().set_seams(seams, shells, final)

    def wait_idle(self, msecs: int = 30000) -> bool:
        start = time.monotonic()
        if not super().wait_idle(msecs):
            return False
        left = max(0, msecs - int(1000 * (time.monotonic() - start)))
        return process_events_until(lambda: not any(pending() for pending in self.pending_display), left)


class Throttle(QtCore.QObject):
    """Calls ``fn(value)`` with the newest value at most every ``interval_ms``: at once when the last call is
    that long ago (or ``now(value)`` says so), else when the interval ends."""

    def __init__(self, fn, interval_ms: int, now=None, parent=None):
        super().__init__(parent)
        self.fn, self.interval_s, self.now = fn, interval_ms / 1000.0, now  # interval 0: every call at once
        self.calls = 0
        self._value = None
        self._last = -1e9
        self._timer = QtCore.QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._fire)

    @property
    def pending(self) -> bool:
        return self._timer.isActive()

    def __call__(self, value) -> None:
        self._value = value
        wait = self._last + self.interval_s - time.monotonic()
        if wait <= 0 or (self.now is not None and self.now(value)):
            self._fire()
        elif not self._timer.isActive():
            self._timer.start(max(1, round(1000 * wait)))

    def cancel(self) -> None:
        self._timer.stop()

    def _fire(self) -> None:
        self._timer.stop()
        self._last = time.monotonic()
        self.calls += 1
        self.fn(self._value)


def _last_epoch(event) -> bool:
    return bool(event.total) and event.done >= event.total


def smooth_panels(window) -> dict:
    """Route the window's training progress through a :class:`Throttle`; returns the throttles by name."""
    style, panel = window.style, window.style_panel
    progress = Throttle(panel._progress, PROGRESS_MS, now=_last_epoch, parent=window)
    style.training_progress.disconnect(panel._progress)
    style.training_progress.connect(progress)
    style.training_started.connect(progress.cancel)
    style.training_finished.connect(lambda _outcome: progress.cancel())  # the outcome is what stays shown
    window.doc.pending_display.append(lambda: progress.pending)
    return {"progress": progress}


def set_smoothing(window, on: bool) -> None:
    """Both measures on (the default) or off (each update's seams shown, each epoch's progress at once)."""
    window.doc.drop_unchanged_seams = on
    window.panels["progress"].interval_s = PROGRESS_MS / 1000.0 if on else 0.0
