"""The style-set panel: labelled meshes (add current, open, remove), models (select), retrain with progress."""

from __future__ import annotations

import contextlib

from PySide6 import QtCore, QtWidgets


class StylePanel(QtWidgets.QWidget):
    def __init__(self, style_model, parent=None):
        super().__init__(parent)
        self.sm = style_model
        layout = QtWidgets.QVBoxLayout(self)
        self.folder = QtWidgets.QLabel("no style set open")
        self.folder.setWordWrap(True)
        layout.addWidget(self.folder)
        layout.addWidget(QtWidgets.QLabel("labelled meshes"))
        self.entries = QtWidgets.QListWidget()
        self.entries.setObjectName("style_entries")
        layout.addWidget(self.entries, 1)
        row = QtWidgets.QHBoxLayout()
        self.add_button = QtWidgets.QPushButton("Add current")
        self.open_button = QtWidgets.QPushButton("Open")
        self.remove_button = QtWidgets.QPushButton("Remove")
        for b in (self.add_button, self.open_button, self.remove_button):
            row.addWidget(b)
        layout.addLayout(row)
        layout.addWidget(QtWidgets.QLabel("models (double-click to use)"))
        self.models = QtWidgets.QListWidget()
        self.models.setObjectName("style_models")
        layout.addWidget(self.models, 1)
        self.retrain_button = QtWidgets.QPushButton("Retrain on style set")
        self.cancel_button = QtWidgets.QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        row2 = QtWidgets.QHBoxLayout()
        row2.addWidget(self.retrain_button)
        row2.addWidget(self.cancel_button)
        layout.addLayout(row2)
        self.scratch_box = QtWidgets.QCheckBox("from scratch")
        self.scratch_box.setObjectName("retrain_from_scratch")
        self.scratch_box.setToolTip("Retrain trains the small fast network from random weights instead of "
                                    "fine-tuning the active model (the default)")
        self.scratch_box.toggled.connect(lambda on: setattr(self.sm, "from_scratch", bool(on)))
        layout.addWidget(self.scratch_box)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setTextVisible(True)
        self.progress.setFormat("idle")
        self.progress.setValue(0)
        layout.addWidget(self.progress)
        self.add_button.clicked.connect(lambda: self.sm.add_current())
        self.open_button.clicked.connect(self._open_selected)
        self.entries.itemDoubleClicked.connect(lambda item: self.sm.open_entry(item.data(QtCore.Qt.UserRole)))
        self.remove_button.clicked.connect(self._remove_selected)
        self.models.itemDoubleClicked.connect(lambda item: self.sm.select_model(item.data(QtCore.Qt.UserRole)))
        self.retrain_button.clicked.connect(self.sm.retrain)
        self.cancel_button.clicked.connect(self.sm.cancel)
        style_model.entries_changed.connect(self.refresh_entries)
        style_model.models_changed.connect(self.refresh_models)
        style_model.training_started.connect(self._started)
        style_model.training_progress.connect(self._progress)
        style_model.training_finished.connect(self._finished)
        self.refresh_entries()
        self.refresh_models()

    def _selected(self, widget) -> str | None:
        item = widget.currentItem()
        return None if item is None else item.data(QtCore.Qt.UserRole)

    def _open_selected(self) -> None:
        name = self._selected(self.entries)
        if name:
            self.sm.open_entry(name)

    def _remove_selected(self) -> None:
        name = self._selected(self.entries)
        if name:
            self.sm.remove_entry(name)

    def refresh_entries(self) -> None:
        ss = self.sm.style_set
        self.folder.setText("no style set open" if ss is None else f"style set: {ss.root}")
        self.entries.clear()
        for e in self.sm.entries():
            item = QtWidgets.QListWidgetItem(f"{e.name}  ({e.seam_edges} seams)")
            item.setData(QtCore.Qt.UserRole, e.name)
            self.entries.addItem(item)
        enabled = ss is not None
        for b in (self.add_button, self.open_button, self.remove_button, self.retrain_button):
            b.setEnabled(enabled and not self.sm.training)

    def refresh_models(self) -> None:
        self.models.clear()
        ss = self.sm.style_set
        active = None if ss is None else ss.active_model
        for m in self.sm.models():
            best = m.metadata.get("best", {}) or {}
            f1 = best.get("val_f1")
            text = m.name + ("" if f1 is None else f"  val F1 {f1:.3f}") + ("  (active)" if active and
                                                                          active.name == m.name else "")
            item = QtWidgets.QListWidgetItem(text)
            item.setData(QtCore.Qt.UserRole, m.name)
            self.models.addItem(item)

    def _started(self) -> None:
        self.retrain_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        # A still bar, not Qt's busy animation: an animation frame repaints the bar 20 times a second for nothing
        # (next to QOpenGLWidget views, with pyvistaqt >= 0.13, each recomposed the whole window through OpenGL:
        # 0.1-0.6 s stalls on a software renderer while the trainer started).
        with deferred_repaint(self.progress):
            self.progress.setRange(0, 1)
            self.progress.setValue(0)
            self.progress.setFormat("preparing graphs...")

    def _progress(self, event) -> None:
        total = event.total or 0
        m = event.metrics
        parts = [f"epoch {event.done}" + (f"/{total}" if total else "")]
        if "loss" in m:
            parts.append(f"loss {m['loss']:.4f}")
        if "val_f1" in m:
            parts.append(f"val F1 {m['val_f1']:.3f}")
        with deferred_repaint(self.progress):
            self.progress.setRange(0, max(total, 1))
            self.progress.setValue(event.done)
            self.progress.setFormat("  ".join(parts))

    def _finished(self, outcome: str) -> None:
        self.cancel_button.setEnabled(False)
        self.retrain_button.setEnabled(self.sm.style_set is not None)
        with deferred_repaint(self.progress):
            self.progress.setRange(0, 1)
            self.progress.setValue(1 if outcome == "done" else 0)
            self.progress.setFormat({"done": "trained: new model active",
                                     "cancelled": "cancelled: previous model kept"}.get(
                outcome, "failed: previous model kept"))
        self.refresh_models()


@contextlib.contextmanager
def deferred_repaint(widget):
    """Changes inside repaint once, later. QProgressBar.setValue repaints synchronously: three repaints per epoch
    where one will do (next to QOpenGLWidget views, with pyvistaqt >= 0.13, each made Qt compose the whole window,
    20-45 ms on a software OpenGL, and stalled the window by up to 160 ms during a retrain)."""
    widget.setUpdatesEnabled(False)
    try:
        yield
    finally:
        widget.setUpdatesEnabled(True)  # schedules one ordinary (deferred) update
