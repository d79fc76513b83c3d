"""The style set as the app sees it: entries, models, and the one-click retrain running in the background.

A Qt wrapper over :class:`core.data.style_set.StyleSet` that emits signals when entries or models change and runs
``core.learn.training.train`` in a worker process (:func:`graphseam_gui.pipeline.retrain_job`) with progress events and
cancel. On a thread, training held the interpreter lock long enough to stall the window by 200-700 ms; in its own
process it cannot, and a crash there cannot take the window down. A finished run is saved as a new model folder
and becomes the document's model; a failed, crashed or cancelled run leaves the current model as it was.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore

from core.errors import GraphSeamError
from core.data.style_set import StyleSet

from . import pipeline
from .workers import CANCEL, ProcessWorker


class StyleSetModel(QtCore.QObject):
    entries_changed = QtCore.Signal()
    models_changed = QtCore.Signal()
    training_started = QtCore.Signal()
    training_progress = QtCore.Signal(object)  # core.progress.ProgressEvent
    training_finished = QtCore.Signal(str)  # "done", "cancelled" or "failed: <message>"

    def __init__(self, document, root: str | Path | None = None, parent=None):
        super().__init__(parent)
        self.doc = document
        self.style_set: StyleSet | None = None
        self.train_config_overrides: dict = {}
        self.from_scratch = False
        """Retrain the fast network from random weights instead of fine-tuning the active model."""
        self._runner = ProcessWorker(self, name="graphseam-train", niceness=10)
        self._job = None
        self._closing = False
        self.last_progress = None
        if root is not None:
            self.open(root)

    # --- the folder --------------------------------------------------------------------------------------------

    def open(self, root: str | Path) -> bool:
        try:
            self.style_set = StyleSet(root)
            self.style_set.root.mkdir(parents=True, exist_ok=True)
        except (GraphSeamError, OSError) as exc:
            self.doc.error.emit(str(exc))
            return False
        self.entries_changed.emit()
        self.models_changed.emit()
        return True

    def entries(self):
        return [] if self.style_set is None else self.style_set.entries()

    def models(self):
        return [] if self.style_set is None else self.style_set.models()

    def add_current(self, name: str | None = None):
        """Save the document's mesh with its current seams (the ones shown) as a labelled mesh."""
        doc = self.doc
        if self.style_set is None or doc.mesh is None or doc.seams is None:
            return None
        seams = doc.seams.copy()
        try:
            shown = doc.unwrap_result if doc.unwrap_seams is doc.seams else None  # the UV view's map, if current
            result = shown or pipeline.unwrap(doc.mesh, seams, "preview")
            default = Path(doc.mesh_path).stem if doc.mesh_path else doc.mesh.name
            entry = self.style_set.add(doc.mesh, seams, np.asarray(result.corner_uvs), name or default)
        except GraphSeamError as exc:
            doc.error.emit(str(exc))
            return None
        self.entries_changed.emit()
        doc.status.emit(f"added {entry.name} to the style set ({entry.seam_edges} seam edges)")
        return entry

    def open_entry(self, name: str) -> bool:
        try:
            mesh, labels = self.style_set.load(name)
        except GraphSeamError as exc:
            self.doc.error.emit(str(exc))
            return False
        self.doc.set_mesh(mesh, self.style_set.entry(name).mesh_path, labels)
        return True

    def remove_entry(self, name: str) -> None:
        try:
            self.style_set.remove(name)
        except (GraphSeamError, OSError) as exc:
            self.doc.error.emit(str(exc))
        self.entries_changed.emit()

    def select_model(self, name: str) -> bool:
        model_entry = next((m for m in self.models() if m.name == name), None)
        if model_entry is None:
            return False
        if not self.doc.open_model(model_entry.path):
            return False
        self.style_set.set_active_model(name)
        self.models_changed.emit()
        return True

    # --- retraining --------------------------------------------------------------------------------------------

    @property
    def training(self) -> bool:
        """A retrain is running (until its outcome is reported, not until its process has gone)."""
        return self._job is not None

    def retrain(self) -> bool:
        """Train a new model on every entry (the last one held out for validation when there are three or more):
        the active model fine-tuned (``core.learn.recipes.few_shot``), or with :attr:`from_scratch` or no active
        model folder the fast network from scratch."""
        if self.style_set is None or self.training:
            return False
        if not self.style_set.names():
            self.doc.error.emit(f"{self.style_set.root}: the style set has no labelled meshes to train on; "
                                "add the current mesh first")
            return False
        try:
            pipeline.retrain_config(**self.train_config_overrides)  # bad overrides: said now, not in the trainer
        except (GraphSeamError, TypeError) as exc:
            self.doc.error.emit(str(exc))
            return False
        model_dir = self.style_set.new_model_dir()
        init_dir = None if self.from_scratch or self.doc.model_dir is None else str(self.doc.model_dir)
        self.last_progress = None
        job = self._job = self._runner.submit(pipeline.retrain_job, str(self.style_set.root),
                                              dict(self.train_config_overrides), CANCEL, str(model_dir), init_dir,
                                              channel="train")
        job.signals.message.connect(self._on_message)
        job.signals.failed.connect(lambda msg: self._finish(f"failed: {msg}"))
        job.signals.cancelled.connect(lambda: self._finish("cancelled"))
        job.signals.finished.connect(self._release_trainer)
        self.training_started.emit()
        return True

    def _release_trainer(self) -> None:
        """Free the trainer process's memory (torch) until the next run, unless a new run already uses it."""
        if not self._runner.busy:
            self._runner.stop()

    def cancel(self) -> None:
        if self._job is not None:
            self._runner.cancel(self._job)

    def _on_message(self, kind: str, payload) -> None:
        if kind == "progress":
            self.last_progress = payload
            self.training_progress.emit(payload)
        elif kind == "done":
            outcome, model_dir, model = payload
            if outcome == "done":
                self.doc.set_model(model, Path(model_dir))
                try:
                    self.style_set.set_active_model(Path(model_dir).name)
                except GraphSeamError as exc:
                    self.doc.error.emit(str(exc))
                self.models_changed.emit()
            self._finish(outcome)

    def _finish(self, outcome: str) -> None:
        if self._job is None:
            return  # already reported (a failure after the outcome)
        self._job = None
        if outcome.startswith("failed") and not self._closing:
            self.doc.error.emit(f"retraining failed; the previous model stays active. {outcome[8:]}")
        self.training_finished.emit(outcome)

    def wait(self, msecs: int = 120000) -> bool:
        """Process events until a running retrain has finished (tests, closing the window)."""
        return self._runner.wait(msecs)

    def shutdown(self) -> None:
        """The window is closing: cancel a running retrain (nothing is saved) and end the trainer process."""
        self._closing = True
        self.cancel()
        self.wait(30000)
        self._runner.stop()
