"""The document's background work: which jobs run where, when, and which of their results still count.

Opening files, prediction, post-processing and unwrapping run in a worker process (on a thread they held the
interpreter lock long enough to starve the UI thread); the refined (final-quality) UV map runs in a niced process of
its own, so it never delays the next slider move. Every request bumps a generation number and results of older
generations are dropped, so the views always show the newest settings. Results go into the
:class:`~graphseam_gui.document.Document` through its public setters; the scheduler holds no document state.
"""

from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore

from . import pipeline
from .workers import ProcessWorker, Ref, pickled, process_events_until

DEBOUNCE_MS = 60


class Scheduler(QtCore.QObject):
    """Runs the jobs of one document (``document.scheduler``) and hands their results back to it.

    Signals:

    - ``idle_changed(bool)``: a job was requested, started or finished; the argument is :attr:`idle`.

    Slider drags are throttled (:meth:`request_update`); an open, prediction or update that a newer one replaced is
    dropped when it arrives, and so is a refined map whose seams are no longer the shown map's.
    """

    idle_changed = QtCore.Signal(bool)

    def __init__(self, document):
        super().__init__(document)
        self.doc = document
        self._open_generation = 0
        self._predict_generation = 0
        self._update_generation = 0
        self._closing = False
        self._updates = ProcessWorker(self, name="graphseam-updates")  # post-processing + unwrap, off the UI process
        self._updates.start()
        self._refiner = ProcessWorker(self, name="graphseam-refine", niceness=10)  # started on the first map
        self._debounce = QtCore.QTimer(self)
        self._debounce.setSingleShot(True)
        self._debounce.setInterval(DEBOUNCE_MS)
        self._debounce.timeout.connect(self._end_quiet_interval)
        self._pending_update = False

    # --- what the processes hold -------------------------------------------------------------------------------

    def send_mesh(self, mesh) -> None:
        """The document has a new mesh: a file still loading no longer replaces it, and both processes get it.
        Predictions and updates still running are of the old mesh: their results and failures (the process may
        already hold the new mesh when it runs one) are dropped."""
        self._open_generation += 1
        self._predict_generation += 1
        self._update_generation += 1
        data = pickled(mesh)  # once for both processes (0.2-0.4 s at 1M faces)
        self._updates.put_pickled("mesh", data)
        self._refiner.put_pickled("mesh", data)

    def send_model(self, model) -> None:
        self._updates.put("model", model)

    @property
    def updates_pid(self) -> int | None:
        """The process id of the update worker (None before it started): tests kill it to check it is replaced."""
        return self._updates.pid

    # --- opening files -----------------------------------------------------------------------------------------

    def open_mesh(self, path: str | Path, wait: bool = False, msecs: int = 120000) -> bool:
        """See :meth:`Document.open_mesh <graphseam_gui.document.Document.open_mesh>`."""
        self._open_generation += 1
        gen = self._open_generation
        outcome: list[bool] = []
        job = self._updates.submit(pipeline.open_job, str(path), channel="open")
        job.signals.message.connect(lambda kind, payload, g=gen: outcome.append(self._on_opened(g, path, payload))
                                    if kind == "done" else None)
        job.signals.failed.connect(lambda message, g=gen: (outcome.append(False),
                                                           self._on_open_failed(g, path, message)))
        job.signals.finished.connect(lambda: outcome.append(False))  # superseded: no result (a no-op after one)
        job.signals.finished.connect(self._emit_idle)
        self.doc.status.emit(f"opening {path} ...")
        self._emit_idle()
        if not wait:
            return True
        process_events_until(lambda: bool(outcome), msecs)
        return bool(outcome and outcome[0])

    def _on_opened(self, gen: int, path, payload) -> bool:
        if gen != self._open_generation:
            return False
        mesh, labels = payload
        self.doc.set_mesh(mesh, Path(path), labels)
        self.doc.opened.emit(str(path))
        return True

    def _on_open_failed(self, gen: int, path, message: str) -> None:
        if gen != self._open_generation or self._closing:
            return
        # the reader's errors name the file; a crash of the worker process does not
        self.doc.error.emit(message if str(path) in message else f"{path}: could not be opened ({message})")
        self.doc.status.emit("")

    # --- prediction --------------------------------------------------------------------------------------------

    def request_prediction(self) -> None:
        """Predict the seam probabilities of the document's mesh with its model (without a model: update now)."""
        doc = self.doc
        if doc.mesh is None:
            return
        if doc.model is None:
            self.request_update(immediate=True)
            return
        self._predict_generation += 1
        gen = self._predict_generation
        job = self._updates.submit(pipeline.predict_job, Ref("mesh"), Ref("model"), channel="predict")
        job.signals.message.connect(lambda kind, payload, g=gen: self._on_prediction(g, kind, payload))
        job.signals.failed.connect(lambda message, g=gen: self._on_failed(message) if g == self._predict_generation
                                   else self._emit_idle())
        job.signals.finished.connect(self._emit_idle)
        doc.status.emit("predicting seams...")
        self._emit_idle()

    def _on_prediction(self, gen: int, kind: str, payload) -> None:
        if gen != self._predict_generation or kind != "done":
            return
        probabilities, seconds, insight = payload
        if len(probabilities) != self.doc.mesh.n_edges:
            return  # belongs to a mesh that has been replaced
        self.doc.timings["predict"] = seconds
        self.doc.set_familiarity(insight)
        self.doc.set_probabilities(probabilities)
        self.request_update(immediate=True)

    # --- seams and UV map --------------------------------------------------------------------------------------

    def request_update(self, immediate: bool = False) -> None:
        """Recompute seams and the UV map from the document's current settings.

        Throttled: the first request after a quiet spell starts at once; requests during the next
        ``DEBOUNCE_MS`` are folded into one update when that interval ends, so a dragged slider updates the views
        about every ``DEBOUNCE_MS`` and always ends on its last value.
        """
        if self.doc.mesh is None:
            return
        self._update_generation += 1  # anything already running is now stale
        if immediate or not self._debounce.isActive():
            self._pending_update = False
            self._start_update()
            self._debounce.start()  # the quiet interval
        else:
            self._pending_update = True
        self._emit_idle()

    def _end_quiet_interval(self) -> None:
        if self._pending_update:
            self._pending_update = False
            self._start_update()
            self._debounce.start()
        self._emit_idle()

    def _start_update(self) -> None:
        self._update_generation += 1
        gen = self._update_generation
        job = self._updates.submit(pipeline.update_job, Ref("mesh"), self.doc.seam_input(), self.doc.settings,
                                   channel="update")
        job.signals.message.connect(lambda kind, payload, g=gen: self._on_update(g, kind, payload))
        job.signals.failed.connect(lambda message, g=gen: self._on_update_failed(g, message))
        job.signals.finished.connect(self._emit_idle)

    def _on_update_failed(self, gen: int, message: str) -> None:
        """An update or refine job failed: tell, unless a newer update has replaced it anyway."""
        if gen == self._update_generation:
            self._on_failed(message)

    def _on_update(self, gen: int, kind: str, payload) -> None:
        if gen != self._update_generation:
            return
        if kind == "seams":
            self._on_seams(*payload)
        elif kind == "unwrap":
            self._on_unwrap(gen, *payload)

    def _on_seams(self, seams, shells, final: bool, seconds: float) -> None:
        if len(seams) != self.doc.mesh.n_edges:
            return
        self.doc.timings["postprocess" if final else "before DST"] = seconds
        self.doc.set_seams(seams, shells, final)

    def _on_unwrap(self, gen: int, result, seconds: float) -> None:
        doc = self.doc
        doc.timings["unwrap"] = seconds
        # the final seams of this job arrived just before its unwrap: they are the map's
        doc.set_unwrap(result, doc.settings.quality, doc.seams)
        doc.status.emit(f"{doc.shell_count} shells")
        if doc.unwrap_quality == "preview":
            self._request_refine(gen)

    def _request_refine(self, gen: int) -> None:
        """Replace the live preview map by the refined (final-quality, SLIM) one when it is ready: computed in a
        niced process of its own, so it never delays the next slider move; a newer update supersedes it."""
        seams = self.doc.seams
        job = self._refiner.submit(pipeline.refine_job, Ref("mesh"), seams.copy(), channel="refine")
        job.signals.message.connect(lambda kind, payload, g=gen, s=seams: self._on_refined(g, s, kind, payload))
        job.signals.failed.connect(lambda message, g=gen: self._on_update_failed(g, message))
        job.signals.finished.connect(self._emit_idle)

    def _on_refined(self, gen: int, seams, kind: str, payload) -> None:
        if kind != "done" or gen != self._update_generation or self.doc.unwrap_seams is not seams:
            return  # the seams changed meanwhile: this map is not of them
        result, seconds = payload
        self.doc.timings["refine"] = seconds
        self.doc.set_unwrap(result, "final", seams)

    def _on_failed(self, message: str) -> None:
        if self._closing:
            return  # jobs stopped because the window closes: nothing to tell
        self.doc.error.emit(message)
        self._emit_idle()

    # --- idle and shutdown -------------------------------------------------------------------------------------

    @property
    def idle(self) -> bool:
        """No update is waiting for its quiet interval and no job is running or queued."""
        return not (self._pending_update or self._updates.busy or self._refiner.busy)

    def _emit_idle(self) -> None:
        self.idle_changed.emit(self.idle)

    def wait_idle(self, msecs: int = 30000) -> bool:
        """Process events until no job is pending (for tests, screenshots and benchmarks)."""
        if not process_events_until(lambda: self.idle, msecs):
            return False
        QtCore.QCoreApplication.processEvents()
        return True

    def shutdown(self) -> None:
        """Stop background work (the window is closing): the worker processes end."""
        self._closing = True
        self._update_generation += 1
        self._pending_update = False
        self._debounce.stop()
        self._updates.stop()
        self._refiner.stop()
