"""The app's one document: mesh, labels, probabilities, settings, seams, unwrap result, model and undo history.

Widgets read its attributes and subscribe to its signals; they never talk to each other. Heavy steps run off the
UI thread, in a worker process: opening files, prediction, post-processing and unwrapping (on a thread they held the
interpreter lock long enough to starve the UI thread). Every request bumps a generation number and results of older
generations are dropped, so the views always show the newest settings.

Seams shown and unwrapped ("current seams") come from ``seam_source``: ``"prediction"`` (the post-processed model
output) or ``"labels"`` (the artist's labels, which the edit tools change).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui

from core.seams import edits
from core.errors import GraphSeamError
from core.mesh import Mesh

from . import pipeline
from .workers import ProcessWorker, Ref, pickled, process_events_until

DEBOUNCE_MS = 60
TOOLS = ("view", "add", "erase", "path", "brush", "brush_erase")


class SeamEditCommand(QtGui.QUndoCommand):
    """One :class:`core.seams.edits.SeamEdit` on the undo stack (one click, path or brush stroke)."""

    def __init__(self, document: "Document", edit: edits.SeamEdit):
        super().__init__(edit.label)
        self.document = document
        self.edit = edit

    def redo(self) -> None:
        self.document._set_labels(edits.apply(self.document.labels, self.edit))

    def undo(self) -> None:
        self.document._set_labels(edits.revert(self.document.labels, self.edit))


class Document(QtCore.QObject):
    mesh_changed = QtCore.Signal()
    labels_changed = QtCore.Signal()
    probabilities_changed = QtCore.Signal()
    settings_changed = QtCore.Signal()
    seams_changed = QtCore.Signal()
    unwrap_changed = QtCore.Signal()
    selection_changed = QtCore.Signal(int)
    model_changed = QtCore.Signal()
    status = QtCore.Signal(str)
    error = QtCore.Signal(str)
    idle_changed = QtCore.Signal(bool)
    opened = QtCore.Signal(str)  # the path of a file that became the document's mesh
    tool_changed = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self.mesh: Mesh | None = None
        self.mesh_path: Path | None = None
        self.labels: np.ndarray | None = None
        self.probabilities: np.ndarray | None = None
        self.settings = pipeline.default_settings()
        self.seam_source = "prediction"
        self.seams: np.ndarray | None = None
        self.seams_final = True  # False while the shown seams still wait for the Distortion Steiner Tree
        self.shell_count = 0
        self.shell_of_face: np.ndarray | None = None
        self.unwrap_result = None
        self.unwrap_seams: np.ndarray | None = None  # the seams unwrap_result was computed from
        self.unwrap_quality = "preview"  # of unwrap_result: the live preview, or refined ("final")
        self.selected_shell = -1
        self.model = None
        self.model_dir: Path | None = None
        self.undo_stack = QtGui.QUndoStack(self)
        self.tool = "view"  # one of TOOLS
        self.brush_radius = 2.0  # in mean edge lengths
        self.brush_metric = "geodesic"
        self.show_shells = False
        self.timings: dict[str, float] = {}
        self._stroke: list[edits.SeamEdit] = []
        self._stroke_base: np.ndarray | None = None
        self._update_generation = 0
        self._open_generation = 0
        self._closing = False
        self._predict_generation = 0
        self._updates = ProcessWorker(self, name="graphseam-updates")  # post-processing + unwrap, off the UI process
        self._updates.start()
        self._refiner = ProcessWorker(self, name="graphseam-refine", niceness=10)  # started on the first map
        self._debounce = QtCore.QTimer(self)
        self._debounce.setSingleShot(True)
        self._debounce.setInterval(DEBOUNCE_MS)
        self._debounce.timeout.connect(self._end_quiet_interval)
        self._pending_update = False

    # --- mesh and model ----------------------------------------------------------------------------------------

    def open_mesh(self, path: str | Path, wait: bool = False, msecs: int = 120000) -> bool:
        """Load ``path`` in the worker process and make it the document's mesh (emits :attr:`opened`); on a bad
        file emit :attr:`error` (the message names the file) and keep the current mesh.

        Returns at once (True: loading started) unless ``wait``; then it processes events until the file is open
        and returns whether it opened. A newer open, or any mesh set meanwhile, drops this one's result.
        """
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
        self.status.emit(f"opening {path} ...")
        self._emit_idle()
        if not wait:
            return True
        process_events_until(lambda: bool(outcome), msecs)
        return bool(outcome and outcome[0])

    def _on_opened(self, gen: int, path, payload) -> bool:
        if gen != self._open_generation:
            return False
        mesh, labels = payload
        self.set_mesh(mesh, Path(path), labels)
        self.opened.emit(str(path))
        return True

    def _on_open_failed(self, gen: int, path, message: str) -> None:
        if gen != self._open_generation or self._closing:
            return
        # the reader's errors name the file; a crash of the worker process does not
        self.error.emit(message if str(path) in message else f"{path}: could not be opened ({message})")
        self.status.emit("")

    def set_mesh(self, mesh: Mesh, path: Path | None = None, labels: np.ndarray | None = None) -> None:
        self._open_generation += 1  # a file still loading no longer replaces this mesh
        self.mesh = mesh
        self.mesh_path = path
        self.labels = None if labels is None else np.asarray(labels, dtype=bool).copy()
        self.probabilities = None
        self.seams = np.zeros(mesh.n_edges, dtype=bool)
        self.shell_count, self.shell_of_face = pipeline.shells(mesh, self.seams)
        self.unwrap_result = self.unwrap_seams = None
        self.selected_shell = -1
        self.undo_stack.clear()
        data = pickled(mesh)  # once for both processes (0.2-0.4 s at 1M faces)
        self._updates.put_pickled("mesh", data)
        self._refiner.put_pickled("mesh", data)
        self.seam_source = "prediction" if self.model is not None else ("labels" if labels is not None
                                                                         else "prediction")
        self.mesh_changed.emit()
        self.labels_changed.emit()
        self.seams_changed.emit()
        self.request_prediction()

    def set_model(self, model, model_dir: Path | None = None) -> None:
        """Make ``model`` the document's model. A model that carries tuned post-processing settings
        (``graphseam tune``) moves the controls to them; one that carries none leaves them where they are."""
        self.model = model
        self._updates.put("model", model)
        self.model_dir = None if model_dir is None else Path(model_dir)
        tuned = pipeline.model_settings(model)
        moved = None if tuned is None else dataclasses.replace(self.settings, **tuned)
        if moved is not None and moved != self.settings:
            self.settings = moved
            self.settings_changed.emit()
            self.status.emit(f"the model's tuned settings: threshold {tuned['threshold']:g}, skeleton distance "
                             f"{tuned['skeleton_distance']}, min shell {tuned['min_shell_faces']} faces")
        self.model_changed.emit()
        if self.mesh is not None:
            if self.seam_source == "labels" and self.labels is not None and not self.undo_stack.count():
                self.seam_source = "prediction"
            self.request_prediction()

    def open_model(self, model_dir: str | Path) -> bool:
        try:
            model = pipeline.load_model(model_dir)
        except GraphSeamError as exc:
            self.error.emit(str(exc))
            return False
        except Exception as exc:
            self.error.emit(f"{model_dir}: could not load the model ({type(exc).__name__}: {exc})")
            return False
        self.set_model(model, Path(model_dir))
        return True

    # --- prediction and updates --------------------------------------------------------------------------------

    def request_prediction(self) -> None:
        if self.mesh is None:
            return
        if self.model is None:
            self.request_update(immediate=True)
            return
        self._predict_generation += 1
        gen = self._predict_generation
        job = self._updates.submit(pipeline.predict_job, Ref("mesh"), Ref("model"), channel="predict")
        job.signals.message.connect(lambda kind, payload, g=gen: self._on_prediction(g, kind, payload))
        job.signals.failed.connect(self._on_failed)
        job.signals.finished.connect(self._emit_idle)
        self.status.emit("predicting seams...")
        self._emit_idle()

    def _on_prediction(self, gen: int, kind: str, payload) -> None:
        if gen != self._predict_generation or kind != "done":
            return
        probabilities, seconds = payload
        if len(probabilities) != self.mesh.n_edges:
            return  # belongs to a mesh that has been replaced
        self.timings["predict"] = seconds
        self.probabilities = probabilities
        self.probabilities_changed.emit()
        self.request_update(immediate=True)

    def set_settings(self, **changes) -> None:
        new = dataclasses.replace(self.settings, **changes)
        if new == self.settings:
            return
        self.settings = new
        self.settings_changed.emit()
        self.request_update()

    def set_seam_source(self, source: str) -> None:
        if source not in ("prediction", "labels"):
            raise ValueError(f"seam source must be 'prediction' or 'labels', got {source!r}")
        if source == self.seam_source:
            return
        if source == "labels" and self.labels is None and self.mesh is not None:
            self.labels = np.zeros(self.mesh.n_edges, dtype=bool)
            self.labels_changed.emit()
        self.seam_source = source
        self.settings_changed.emit()
        self.request_update(immediate=True)

    def request_update(self, immediate: bool = False) -> None:
        """Recompute seams and the UV map from the current settings.

        Throttled: the first request after a quiet spell starts at once; requests during the next
        ``DEBOUNCE_MS`` are folded into one update when that interval ends, so a dragged slider updates the views
        about every ``DEBOUNCE_MS`` and always ends on its last value.
        """
        if self.mesh is None:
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
        if self.seam_source == "labels" and self.labels is not None:
            source = ("labels", self.labels.copy())
        elif self.probabilities is not None:
            source = ("prediction", self.probabilities)
        else:
            source = ("none", None)
        job = self._updates.submit(pipeline.update_job, Ref("mesh"), source, self.settings, channel="update")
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
            seams, (count, shell_of_face), final, seconds = payload
            if len(seams) != self.mesh.n_edges:
                return
            self.timings["postprocess" if final else "before DST"] = seconds
            self.seams_final = final
            self.seams = seams
            self.shell_count, self.shell_of_face = count, shell_of_face
            if self.selected_shell >= count:
                self.selected_shell = -1
            self.seams_changed.emit()
        elif kind == "unwrap":
            result, seconds = payload
            self.timings["unwrap"] = seconds
            self.unwrap_result = result
            self.unwrap_quality = self.settings.quality
            self.unwrap_seams = self.seams  # the final seams of this job arrived just before its unwrap
            self.unwrap_changed.emit()
            self.status.emit(f"{self.shell_count} shells")
            if self.unwrap_quality == "preview":
                self._request_refine(gen)

    def _request_refine(self, gen: int) -> None:
        """Replace the live preview map by the refined (final-quality, SLIM) one when it is ready: computed in a
        niced process of its own, so it never delays the next slider move; a newer update supersedes it."""
        seams = self.seams
        job = self._refiner.submit(pipeline.refine_job, Ref("mesh"), seams.copy(), channel="refine")
        job.signals.message.connect(lambda kind, payload, g=gen, s=seams: self._on_refined(g, s, kind, payload))
        job.signals.failed.connect(lambda message, g=gen: self._on_update_failed(g, message))
        job.signals.finished.connect(self._emit_idle)

    def _on_refined(self, gen: int, seams, kind: str, payload) -> None:
        if kind != "done" or gen != self._update_generation or self.unwrap_seams is not seams:
            return  # the seams changed meanwhile: this map is not of them
        result, seconds = payload
        self.timings["refine"] = seconds
        self.unwrap_result = result
        self.unwrap_quality = "final"
        self.unwrap_changed.emit()

    def _on_failed(self, message: str) -> None:
        if self._closing:
            return  # jobs stopped because the window closes: nothing to tell
        self.error.emit(message)
        self._emit_idle()

    @property
    def idle(self) -> bool:
        return not (self._pending_update or self._updates.busy or self._refiner.busy)

    def _emit_idle(self) -> None:
        self.idle_changed.emit(self.idle)

    def shutdown(self) -> None:
        """Stop background work (the window is closing): the worker process ends."""
        self._closing = True
        self._update_generation += 1
        self._pending_update = False
        self._debounce.stop()
        self._updates.stop()
        self._refiner.stop()

    def wait_idle(self, msecs: int = 30000) -> bool:
        """Process events until no job is pending (for tests, screenshots and benchmarks)."""
        if not process_events_until(lambda: self.idle, msecs):
            return False
        QtCore.QCoreApplication.processEvents()
        return True

    # --- selection ---------------------------------------------------------------------------------------------

    def select_shell(self, shell: int) -> None:
        shell = int(shell)
        if shell == self.selected_shell:
            return
        self.selected_shell = shell
        self.selection_changed.emit(shell)

    def select_shell_of_face(self, face: int) -> None:
        if self.shell_of_face is not None and 0 <= face < len(self.shell_of_face):
            self.select_shell(int(self.shell_of_face[face]))

    # --- tools ---------------------------------------------------------------------------------------------------

    def set_tool(self, tool: str) -> None:
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r} (one of {', '.join(TOOLS)})")
        self.tool = tool
        self.tool_changed.emit()

    def set_brush(self, radius: float | None = None, metric: str | None = None) -> None:
        if radius is not None:
            self.brush_radius = float(radius)
        if metric is not None:
            self.brush_metric = metric
        self.tool_changed.emit()

    def set_show_shells(self, on: bool) -> None:
        self.show_shells = bool(on)
        self.tool_changed.emit()

    def brush_edges(self, vertex: int) -> np.ndarray:
        radius = self.brush_radius * self.mesh.mean_edge_length
        return edits.brush_edges(self.mesh, vertex, radius, self.brush_metric)

    # --- seam edits --------------------------------------------------------------------------------------------

    def _editable_labels(self) -> np.ndarray:
        if self.labels is None:
            self.labels = np.zeros(self.mesh.n_edges, dtype=bool)
        return self.labels

    def push_edit(self, edit: edits.SeamEdit | None) -> bool:
        """Put ``edit`` on the undo stack (applying it); switches the view to the labels."""
        if edit is None or self.mesh is None:
            return False
        self._editable_labels()
        if self.seam_source != "labels":
            self.seam_source = "labels"
            self.settings_changed.emit()
        self.undo_stack.push(SeamEditCommand(self, edit))
        return True

    def add_edges(self, edge_ids, value: bool = True) -> bool:
        return self.push_edit(edits.set_edges(self.mesh, self._editable_labels(), edge_ids, value,
                                              "add seam" if value else "erase seam"))

    def add_path(self, source_vertex: int, target_vertex: int) -> bool:
        try:
            path = edits.shortest_path_edges(self.mesh, source_vertex, target_vertex)
        except GraphSeamError as exc:
            self.error.emit(str(exc))
            return False
        return self.push_edit(edits.set_edges(self.mesh, self._editable_labels(), path, True, "seam path"))

    def accept_prediction(self) -> bool:
        """Make the current (post-processed) seams the labels, as one undo step."""
        if self.mesh is None or self.seams is None:
            return False
        return self.push_edit(edits.replace_labels(self.mesh, self._editable_labels(), self.seams,
                                                   "accept prediction"))

    def begin_stroke(self) -> None:
        self._stroke = []

    def stroke_dab(self, edge_ids, value: bool) -> None:
        """Apply part of a brush stroke now (shown at once); the whole stroke becomes one undo step."""
        if self.mesh is None:
            return
        edit = edits.set_edges(self.mesh, self._editable_labels(), edge_ids, value)
        if edit is None:
            return
        if self.seam_source != "labels":
            self.seam_source = "labels"
            self.settings_changed.emit()
        self._stroke.append(edit)
        self._set_labels(edits.apply(self.labels, edit))

    def end_stroke(self, erase: bool) -> None:
        stroke, self._stroke = self._stroke, []
        merged = edits.merge(stroke, "brush erase" if erase else "brush")
        if stroke:
            # Roll the dabs back, then push the stroke so the stack owns exactly one step for it.
            labels = self.labels
            for e in reversed(stroke):
                labels = edits.revert(labels, e)
            self.labels = labels
        if merged is not None:
            self.undo_stack.push(SeamEditCommand(self, merged))
        elif stroke:
            self._set_labels(self.labels)

    def _set_labels(self, labels: np.ndarray) -> None:
        self.labels = labels
        self.labels_changed.emit()
        if self.seam_source == "labels":
            # Labels are the seams as they are: show them at once, unwrap in the background.
            self.seams = labels.copy()
            self.shell_count, self.shell_of_face = pipeline.shells(self.mesh, self.seams)
            self.seams_changed.emit()
            self.request_update()

    # --- figures -----------------------------------------------------------------------------------------------

    def stats(self) -> dict:
        """Figures for the stats panel: shells, seam length, distortion, flips, and TPR/FPR/F1 vs labels."""
        out: dict = {}
        if self.mesh is None:
            return out
        out["shells"] = self.shell_count
        out["seam_edges"] = int(self.seams.sum()) if self.seams is not None else 0
        if self.unwrap_result is not None:
            report = self.unwrap_result.report
            for key in ("seam_length", "area_distortion", "flips"):
                if key in report:
                    out[key] = report[key]
        if self.labels is not None and self.seams is not None and self.seam_source == "prediction":
            try:
                m = pipeline.seam_metrics(self.seams, self.labels)
                out.update({k: m[k] for k in ("tpr", "fpr", "f1") if k in m})
            except GraphSeamError:
                pass
        return out
