"""One way to report progress and to cancel, used by every long stage.

A stage takes ``progress: ProgressCallback | None`` and ``cancel: CancelToken | None``. The CLI turns the events
into a progress bar, the GUI into a progress widget; neither needs to know which stage is running.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable


@dataclass(frozen=True)
class ProgressEvent:
    """``done`` of ``total`` steps of ``stage`` (``total`` None when unknown); ``metrics`` e.g. losses."""

    stage: str
    done: int
    total: int | None = None
    message: str = ""
    metrics: dict = field(default_factory=dict)


ProgressCallback = Callable[[ProgressEvent], None]


class Cancelled(Exception):
    """Raised by a stage that noticed its :class:`CancelToken` was set."""


class CancelToken:
    """Cooperative cancellation: the caller sets it, the stage checks it between steps."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()

    def raise_if_cancelled(self) -> None:
        if self._event.is_set():
            raise Cancelled("cancelled")


def report(progress: ProgressCallback | None, stage: str, done: int, total: int | None = None,
           message: str = "", **metrics) -> None:
    """Send an event if there is a listener."""
    if progress is not None:
        progress(ProgressEvent(stage, done, total, message, metrics))
