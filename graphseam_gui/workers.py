"""Background jobs: functions run on a QThreadPool, results delivered to the UI thread by signal.

A job's function receives ``emit(kind, payload)`` to hand partial results back (e.g. seams before the unwrap is
done); its return value arrives as ``("done", value)``. Callers tag jobs with a generation number and drop results
of stale generations, so a slow job never overwrites a newer one.
"""

from __future__ import annotations

import traceback

from PySide6 import QtCore

from core.errors import GraphSeamError
from core.progress import Cancelled


class JobSignals(QtCore.QObject):
    message = QtCore.Signal(str, object)  # kind, payload
    failed = QtCore.Signal(str)
    cancelled = QtCore.Signal()
    finished = QtCore.Signal()


class Job(QtCore.QRunnable):
    """Runs ``fn(emit, *args)`` off the UI thread."""

    def __init__(self, fn, *args, is_stale=None):
        super().__init__()
        self.is_stale = is_stale
        self.setAutoDelete(False)
        self.fn = fn
        self.args = args
        self.signals = JobSignals()
        self.started = False

    def run(self) -> None:
        self.started = True
        try:
            if self.is_stale is not None and self.is_stale():
                return  # superseded while queued: skip the work
            value = self.fn(self._emit, *self.args)
            self.signals.message.emit("done", value)
        except Cancelled:
            self.signals.cancelled.emit()
        except GraphSeamError as exc:
            self.signals.failed.emit(str(exc))
        except Exception as exc:  # a bug in a stage must not take the window down
            traceback.print_exc()
            self.signals.failed.emit(f"{type(exc).__name__}: {exc}")
        finally:
            self.signals.finished.emit()

    def _emit(self, kind: str, payload) -> None:
        self.signals.message.emit(kind, payload)


class JobRunner(QtCore.QObject):
    """A pool of one or more threads that keeps references to running jobs until they finish."""

    def __init__(self, threads: int = 1, parent=None):
        super().__init__(parent)
        self.pool = QtCore.QThreadPool(self)
        self.pool.setMaxThreadCount(threads)
        self._jobs: set[Job] = set()

    def submit(self, job: Job) -> Job:
        job.signals.finished.connect(lambda j=job: self._jobs.discard(j))
        self._jobs.add(job)
        self.pool.start(job)
        return job

    @property
    def busy(self) -> bool:
        return bool(self._jobs)

    def wait(self, msecs: int = 30000) -> bool:
        return self.pool.waitForDone(msecs)
