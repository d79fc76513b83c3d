"""The main window: 3D view | UV view, controls and stats on the right, the style set on the left.

It wires the action table to handlers, shows errors in a dialog (the window stays usable), accepts dropped mesh
files, and keeps the artist's seam edits (:mod:`graphseam_gui.keeper`: autosave within a second, File > Save labels,
a Save / Discard / Cancel prompt on close, the restore offer and File > Recover). Every question the window asks goes
through one ``ask_*`` method, which tests stub; a window that is not ``interactive`` never blocks on one.
"""

from __future__ import annotations

import gc
import sys
from pathlib import Path

from PySide6 import QtCore, QtGui, QtWidgets

from core.errors import GraphSeamError
from core.io import MESH_SUFFIXES
from core.resources import first_launch_mesh

from . import pipeline, recovery
from .actions import ACTIONS
from .controls import ControlsPanel, StatsPanel
from .keeper import EditKeeper
from .questions import Questions
from .responsive import AppDocument, smooth_panels
from .style_model import StyleSetModel
from .style_panel import StylePanel
from .teaching_panel import TeachingPanel
from .tools import ToolController
from .uv_view import UVView
from .workers import ProcessWorker, process_events_until
from .view3d import MeshView

DEMO_SEED = 0
_DEMO_CACHE: dict = {}  # the demo is generated (about a second); meshes are never modified in place


class MainWindow(QtWidgets.QMainWindow, Questions):
    def __init__(self, interactive: bool = True, style_root: str | Path | None = None, parent=None):
        super().__init__(parent)
        self.interactive = interactive
        self.errors: list[str] = []
        self.mesh_key = ""
        self.setWindowTitle("GraphSeam[*]")
        self.setAcceptDrops(True)
        self.doc = AppDocument(self)
        self.keeper = EditKeeper(self)
        self.tools = ToolController(self.doc, self)
        self._exports = ProcessWorker(self, name="graphseam-export")  # started on the first export
        self.style = StyleSetModel(self.doc, parent=self)
        self.view3d = MeshView(self.doc, self.tools)
        self.uv_view = UVView(self.doc)
        splitter = QtWidgets.QSplitter(QtCore.Qt.Horizontal)
        splitter.addWidget(self.view3d)
        splitter.addWidget(self.uv_view)
        splitter.setSizes([700, 500])
        self.setCentralWidget(splitter)
        self.controls = ControlsPanel(self.doc, self.tools)
        self.stats = StatsPanel(self.doc)
        right = QtWidgets.QWidget()
        rl = QtWidgets.QVBoxLayout(right)
        box = QtWidgets.QGroupBox("Seams")
        QtWidgets.QVBoxLayout(box).addWidget(self.controls)
        rl.addWidget(box)
        box = QtWidgets.QGroupBox("Stats")
        QtWidgets.QVBoxLayout(box).addWidget(self.stats)
        rl.addWidget(box)
        self.teaching = TeachingPanel(self.doc)
        box = QtWidgets.QGroupBox("Model confidence")
        QtWidgets.QVBoxLayout(box).addWidget(self.teaching)
        rl.addWidget(box)
        rl.addStretch(1)
        self._dock("Controls", right, QtCore.Qt.RightDockWidgetArea)
        self.style_panel = StylePanel(self.style)
        self._dock("Style set", self.style_panel, QtCore.Qt.LeftDockWidgetArea)
        self.actions = self._build_actions()
        self.status_label = QtWidgets.QLabel("")
        self.statusBar().addWidget(self.status_label, 1)
        self.doc.status.connect(self.status_label.setText)
        self.doc.error.connect(self.show_error)
        self.doc.mesh_changed.connect(self._on_mesh)
        self.doc.opened.connect(self._on_opened)
        self.doc.settings_changed.connect(self._sync_checks)
        self.tools.tool_changed.connect(self._sync_checks)
        self.doc.model_changed.connect(self._on_model)
        self.doc.undo_stack.cleanChanged.connect(self._on_clean_changed)  # a method: gone with the window
        self.panels = smooth_panels(self)
        self.style.open(style_root or recovery.app_home() / "style_set")
        self.resize(1600, 1000)
        # ~580k objects (torch, VTK, Qt, numpy modules) exist by now and live as long as the app; a full garbage
        # collection scanning them took 310-330 ms, an occasional stall of the whole window. Frozen, they are
        # skipped (and still freed by reference counting).
        gc.freeze()

    def _dock(self, title: str, widget, area) -> QtWidgets.QDockWidget:
        dock = QtWidgets.QDockWidget(title, self)
        dock.setObjectName(title)
        dock.setWidget(widget)
        dock.setFeatures(QtWidgets.QDockWidget.DockWidgetMovable | QtWidgets.QDockWidget.DockWidgetFloatable)
        self.addDockWidget(area, dock)
        return dock

    def _build_actions(self) -> dict[str, QtGui.QAction]:
        menus: dict[str, QtWidgets.QMenu] = {}
        out = {}
        for spec in ACTIONS:
            menu = menus.get(spec.menu) or menus.setdefault(spec.menu, self.menuBar().addMenu(spec.menu))
            action = QtGui.QAction(spec.text, self)
            action.setObjectName(spec.name)
            if spec.shortcut:
                action.setShortcut(QtGui.QKeySequence(spec.shortcut))
            if spec.tip:
                action.setStatusTip(spec.tip)
            action.setCheckable(spec.checkable)
            handler = getattr(self, spec.handler)
            if spec.checkable:
                action.toggled.connect(handler)
            else:
                action.triggered.connect(lambda _checked=False, h=handler: h())
            menu.addAction(action)
            out[spec.name] = action
        return out

    # --- errors and status -------------------------------------------------------------------------------------

    def show_error(self, message: str) -> None:
        self.errors.append(message)
        if self.interactive:
            QtWidgets.QMessageBox.critical(self, "GraphSeam", message)
        else:
            print(f"graphseam gui: error: {message}", file=sys.stderr)

    # --- files -------------------------------------------------------------------------------------------------

    def open_path(self, path: str | Path, wait: bool = False) -> bool:
        """Open a mesh file in the background (the window stays live); ``wait``: until it is open, returning
        whether it opened. A bad file shows an error and keeps the current mesh."""
        return self.doc.open_mesh(path, wait=wait)

    def _on_opened(self, path: str) -> None:
        self.mesh_key = str(Path(path).resolve())

    def _key_of_current_mesh(self) -> str:
        """The recovery key of the document's mesh: its file, ``demo:<seed>``, or "" (a mesh with neither)."""
        doc = self.doc
        if doc.mesh_path is not None:
            return str(Path(doc.mesh_path).resolve())
        return f"demo:{DEMO_SEED}" if doc.mesh is _DEMO_CACHE.get(DEMO_SEED) else ""

    def open_first_launch(self) -> None:
        """Open the first-launch character (a CC0 MakeHuman body, ``core.resources.first_launch_mesh``) with its
        artist seams as labels; the procedural demo creature when it is missing or does not open."""
        path = first_launch_mesh()
        if not (path.is_file() and self.open_path(path, wait=True)):
            self.open_demo()

    def open_demo(self) -> None:
        try:
            mesh = _DEMO_CACHE.get(DEMO_SEED) or _DEMO_CACHE.setdefault(DEMO_SEED, pipeline.demo_mesh(DEMO_SEED))
        except GraphSeamError as exc:
            self.show_error(str(exc))
            return
        self.mesh_key = f"demo:{DEMO_SEED}"
        self.doc.set_mesh(mesh, None, pipeline.initial_labels(mesh))

    def open_mesh_dialog(self) -> None:
        pattern = " ".join(f"*{s}" for s in MESH_SUFFIXES)
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Open mesh", "", f"Meshes ({pattern})")
        if path:
            self.open_path(path)

    def open_model_dialog(self) -> None:
        path = QtWidgets.QFileDialog.getExistingDirectory(self, "Open model folder")
        if path:
            self.doc.open_model(path)

    def open_style_set_dialog(self) -> None:
        path = QtWidgets.QFileDialog.getExistingDirectory(self, "Open style set folder")
        if path:
            self.style.open(path)

    def export_uv(self, path: str | Path, wait: bool = False) -> bool:
        """Write the current seams' final-quality UV map (OBJ or glTF/GLB) in the background."""
        doc = self.doc
        if doc.mesh is None or doc.seams is None:
            return False
        return self._export(pipeline.export_job, (doc.mesh, doc.seams.copy(), str(path)), path, "UV map", wait)

    def export_report(self, path: str | Path, wait: bool = False) -> bool:
        """Write the JSON report of the current map: what ``graphseam unwrap --report`` writes for the same mesh,
        seams and settings (with the rates against the labels when the seams are the model's)."""
        doc = self.doc
        if doc.mesh is None or doc.seams is None:
            return False
        from_model = doc.seam_source == "prediction" and doc.probabilities is not None
        source = ("prediction", doc.probabilities) if from_model else ("labels", doc.seams.copy())
        labels = doc.labels if from_model else None
        return self._export(pipeline.report_job, (doc.mesh, source, doc.settings, str(path), labels,
                                                  doc.familiarity), path,
                            "report", wait)

    def _export(self, fn, args: tuple, path, what: str, wait: bool) -> bool:
        """Run an export job (final unwrap + atomic write) in the export process: SLIM takes seconds on a big mesh
        and the window must stay live. Returns at once (True: started) unless ``wait``; then whether it was
        written."""
        doc = self.doc
        job = self._exports.submit(fn, *args)
        outcome: list[bool] = []
        job.signals.message.connect(lambda kind, _p: (outcome.append(True), doc.status.emit(
            f"exported {what} to {path}")) if kind == "done" else None)
        job.signals.failed.connect(lambda message: (outcome.append(False), self.show_error(
            message if str(path) in message else f"{path}: cannot export the {what} ({message})")))
        doc.status.emit(f"exporting {what} to {path} ...")
        if not wait:
            return True
        process_events_until(lambda: bool(outcome) or not self._exports.busy, 600000)
        return bool(outcome and outcome[0])

    def wait_exports(self, msecs: int = 600000) -> bool:
        """Process events until every export started has been written or has failed (tests, closing)."""
        return self._exports.wait(msecs)

    def export_uv_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Export UV map", "", "OBJ (*.obj);;glTF (*.glb *.gltf)")
        if path:
            self.export_uv(path)

    def export_report_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Export report", "report.json", "JSON (*.json)")
        if path:
            self.export_report(path)

    def screenshot_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save screenshot", "graphseam.png", "PNG (*.png)")
        if path:
            self.save_screenshot(path)

    def save_screenshot(self, path: str | Path) -> bool:
        """The window as shown, the views' own pixels painted over its grab (which sees native windows blank)."""
        QtWidgets.QApplication.processEvents()
        pixmap = self.grab()
        painter = QtGui.QPainter(pixmap)
        for view in (self.view3d, self.uv_view):
            widget = view.plotter.interactor
            if widget.isVisible():
                painter.drawImage(QtCore.QRect(widget.mapTo(self, QtCore.QPoint(0, 0)), widget.size()), view.image())
        painter.end()
        return pixmap.save(str(path))

    def dragEnterEvent(self, event) -> None:
        if self._dropped_mesh(event.mimeData()) is not None:
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:
        path = self._dropped_mesh(event.mimeData())
        if path is not None:
            event.acceptProposedAction()
            self.open_path(path)

    @staticmethod
    def _dropped_mesh(mime) -> str | None:
        if not mime.hasUrls():
            return None
        for url in mime.urls():
            if url.isLocalFile() and Path(url.toLocalFile()).suffix.lower() in MESH_SUFFIXES:
                return url.toLocalFile()
        return None

    # --- edit, tools, view -------------------------------------------------------------------------------------

    def undo(self) -> None:
        self.doc.undo_stack.undo()

    def redo(self) -> None:
        self.doc.undo_stack.redo()

    def accept_prediction(self) -> None:
        self.doc.accept_prediction()

    def clear_path(self) -> None:
        self.view3d.clear_path()

    def tool_view(self):
        self.tools.set_tool("view")

    def tool_add(self):
        self.tools.set_tool("add")

    def tool_erase(self):
        self.tools.set_tool("erase")

    def tool_path(self):
        self.tools.set_tool("path")

    def tool_brush(self):
        self.tools.set_tool("brush")

    def tool_brush_erase(self):
        self.tools.set_tool("brush_erase")

    def reset_view(self) -> None:
        self.view3d.reset_view()
        self.uv_view.reset_view()

    def toggle_shells(self, on: bool) -> None:
        self.tools.set_show_shells(on)

    def toggle_labels(self, on: bool) -> None:
        self.doc.set_seam_source("labels" if on else "prediction")

    def toggle_wireframe(self, on: bool) -> None:
        self.view3d.set_wireframe(on)

    def _sync_checks(self) -> None:
        checks = (("show_shells", self.tools.show_shells), ("show_labels", self.doc.seam_source == "labels"))
        for name, value in checks:
            action = self.actions[name]
            with QtCore.QSignalBlocker(action):
                action.setChecked(value)

    # --- style set ---------------------------------------------------------------------------------------------

    def add_to_style_set(self) -> None:
        self.style.add_current()

    def retrain(self) -> None:
        self.style.retrain()

    def cancel_training(self) -> None:
        self.style.cancel()

    # --- document events ---------------------------------------------------------------------------------------

    def _on_mesh(self) -> None:
        mesh = self.doc.mesh
        self.mesh_key = self._key_of_current_mesh()
        self.setWindowTitle(f"GraphSeam - {Path(mesh.name).name}[*]")
        self.setWindowModified(False)
        self._sync_checks()

    def _on_clean_changed(self, clean: bool) -> None:
        self.setWindowModified(not clean)  # the title's "*"

    def _on_model(self) -> None:
        d = self.doc.model_dir
        self.doc.status.emit(f"model: {d if d else 'none'}")

    # --- keeping the edits (graphseam_gui.keeper) ----------------------------------------------------------------

    def save_labels(self, mesh_path: str | Path | None = None) -> bool:
        """File > Save labels: the labels sidecar beside the mesh file (asked for when the mesh has none)."""
        return self.keeper.save_labels(mesh_path)

    def save_labels_as_dialog(self) -> bool:
        path = self.ask_mesh_path()
        return bool(path) and self.keeper.save_labels(path)

    def autosave(self) -> bool:
        """Write the newest edits to the recovery file now (the autosave does it within a second anyway)."""
        return self.keeper.flush()

    def offer_recovery(self, requested: str | Path | None = None) -> bool:
        """If a previous session left unsaved edits, say whose they are and offer them back (as one undoable step);
        ``requested``: a mesh named on the command line. Edits not restored are kept (File > Recover)."""
        return self.keeper.offer_recovery(requested)

    def recover(self, path: str | Path) -> bool:
        return self.keeper.recover(path)

    def recover_dialog(self) -> None:
        """File > Recover edits: the kept recovery files, newest first; the chosen one is restored."""
        kept = recovery.kept_recoveries()
        if not kept:
            self.doc.status.emit(f"no kept edits in {recovery.recovery_dir()}")
            return
        path = self.choose_recovery(kept)
        if path is not None:
            self.recover(path)

    def closeEvent(self, event) -> None:
        if not self.keeper.confirm_close():
            event.ignore()
            return
        self.keeper.shutdown()  # unsaved (discarded) edits are kept aside; the session's recovery file goes
        self.style.shutdown()
        self.wait_exports(600000)  # an export in progress is the user's file: let it finish
        self._exports.stop()
        self.doc.shutdown()
        self.view3d.close()
        self.uv_view.close()
        super().closeEvent(event)
