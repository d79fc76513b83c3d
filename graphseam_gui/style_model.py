"""The style set as the app sees it: entries, models, and the one-click retrain running in the background.

A Qt wrapper over :class:`core.style_set.StyleSet` that emits signals when entries or models change and runs
``core.training.train`` on a worker thread with progress events and a cancel token. A finished run is saved as a
new model folder and becomes the document's model; a failed or cancelled run leaves the current model as it was.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore

from core.errors import GraphSeamError
from core.progress import CancelToken
from core.style_set import StyleSet

from . import pipeline
from .workers import Job, JobRunner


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
        self._runner = JobRunner(1, self)
        self._cancel: CancelToken | None = None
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
            result = pipeline.unwrap(doc.mesh, seams, "preview")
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
        return self._runner.busy

    def retrain(self) -> bool:
        """Train a new model on every entry (the last one held out for validation when there are three or more)."""
        if self.style_set is None or self.training:
            return False
        if not self.style_set.names():
            self.doc.error.emit(f"{self.style_set.root}: the style set has no labelled meshes to train on; "
                                "add the current mesh first")
            return False
        try:
            config = pipeline.retrain_config(**self.train_config_overrides)
        except GraphSeamError as exc:
            self.doc.error.emit(str(exc))
            return False
        self._cancel = CancelToken()
        model_dir = self.style_set.new_model_dir()
        job = Job(_train_job, self.style_set, config, self._cancel, model_dir)
        job.signals.message.connect(self._on_message)
        job.signals.failed.connect(lambda msg: self._finish(f"failed: {msg}"))
        self.last_progress = None
        self.training_started.emit()
        self._runner.submit(job)
        return True

    def cancel(self) -> None:
        if self._cancel is not None:
            self._cancel.cancel()

    def _on_message(self, kind: str, payload) -> None:
        if kind == "progress":
            self.last_progress = payload
            self.training_progress.emit(payload)
        elif kind == "done":
            outcome, model, model_dir = payload
            if outcome == "done":
                self.doc.set_model(model, model_dir)
                try:
                    self.style_set.set_active_model(Path(model_dir).name)
                except GraphSeamError as exc:
                    self.doc.error.emit(str(exc))
                self.models_changed.emit()
            self._finish(outcome)

    def _finish(self, outcome: str) -> None:
        self._cancel = None
        if outcome.startswith("failed"):
            self.doc.error.emit(f"retraining failed; the previous model stays active. {outcome[8:]}")
        self.training_finished.emit(outcome)

    def wait(self, msecs: int = 120000) -> bool:
        return self._runner.wait(msecs)


def _train_job(emit, style_set, config, cancel, model_dir):
    pairs = style_set.training_pairs()  # loaded here, off the UI thread
    train_set, val_set = (pairs[:-1], pairs[-1:]) if len(pairs) >= 3 else (pairs, [])
    result = pipeline.train(train_set, val_set, config, progress=lambda event: emit("progress", event),
                            cancel=cancel)
    if result.cancelled or cancel.cancelled:
        return "cancelled", None, None
    pipeline.save_model(model_dir, result.model, {"style_set_meshes": [m.name for m, _ in train_set + val_set],
                                                  "stop_reason": result.stop_reason,
                                                  "train_seconds": result.seconds})
    return "done", result.model, model_dir
