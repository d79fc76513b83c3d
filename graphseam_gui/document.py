"""The app's one document: mesh, labels, probabilities, settings, seams, unwrap result, selection, model and undo.

Widgets read its attributes and subscribe to its signals; they never talk to each other. The heavy steps that fill
it (opening files, prediction, post-processing, unwrapping) run in background processes under its
:class:`~graphseam_gui.scheduler.Scheduler` (``doc.scheduler``), which hands the results back through the setters
here. The edit tools' state (tool, brush, show-shells, a stroke in progress) is the
:class:`~graphseam_gui.tools.ToolController`'s, not the document's.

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
from .scheduler import Scheduler


class SeamEditCommand(QtGui.QUndoCommand):
    """One :class:`core.seams.edits.SeamEdit` on the undo stack (one click, path or brush stroke)."""

    def __init__(self, document: "Document", edit: edits.SeamEdit):
        super().__init__(edit.label)
        self.document = document
        self.edit = edit

    def redo(self) -> None:
        self.document.set_labels(edits.apply(self.document.labels, self.edit))

    def undo(self) -> None:
        self.document.set_labels(edits.revert(self.document.labels, self.edit))


class Document(QtCore.QObject):
    """The state every view shows, and its undo history.

    Signals (none carries the new state, except ``selection_changed``: read the attributes):

    - ``mesh_changed()``: :meth:`set_mesh` made a new mesh current (a file opened, the demo, a style-set entry);
      labels, probabilities, seams, shells, unwrap result, selection and the undo stack were reset with it.
      ``labels_changed`` and ``seams_changed`` follow at once.
    - ``labels_changed()``: :attr:`labels` changed: a new mesh, an edit, undo or redo, a brush dab, or switching the
      seam source to labels on a mesh that had none.
    - ``probabilities_changed()``: a prediction of the current mesh arrived (:attr:`probabilities`).
    - ``settings_changed()``: :attr:`settings` or :attr:`seam_source` changed (a control, a model's tuned
      settings, or an edit switching the seams to the labels).
    - ``seams_changed()``: :attr:`seams` and the shells changed: an update's result (first before the Distortion
      Steiner Tree, :attr:`seams_final` False, then after it), or at once after a label edit while the seams come
      from the labels.
    - ``unwrap_changed()``: a new UV map (:attr:`unwrap_result`): the live preview, later replaced by the refined
      map of the same seams (:attr:`unwrap_quality` says which).
    - ``selection_changed(int)``: :meth:`select_shell` chose another shell; the argument is its index, -1 for none.
    - ``model_changed()``: :meth:`set_model` made a model current (its tuned settings, if any, came first).
    - ``status(str)``: a line for the status bar (what is running, what just finished).
    - ``error(str)``: something the user asked for failed (a bad file or model, a failed job); the document keeps
      the state it had.
    - ``opened(str)``: a file loaded by :meth:`open_mesh` became the mesh (after ``mesh_changed``); its path.
    - ``familiarity_changed()``: a new :attr:`familiarity` (how like the model's training meshes this mesh is) and
      :attr:`teaching_regions` (where a correction would teach the model most), or both cleared.
    - ``teach_changed(int)``: :meth:`step_teaching` chose another teaching region (its index, -1 for none).
    """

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
    opened = QtCore.Signal(str)
    familiarity_changed = QtCore.Signal()
    teach_changed = QtCore.Signal(int)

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
        self.familiarity = None  # core.learn.familiarity.Assessment of the current prediction, or None
        self.teaching_regions: list = []
        self.teach_index = -1
        self.undo_stack = QtGui.QUndoStack(self)
        self.timings: dict[str, float] = {}  # seconds of the last job of each stage (the stats panel shows them)
        self.scheduler = Scheduler(self)

    # --- mesh and model ----------------------------------------------------------------------------------------

    def open_mesh(self, path: str | Path, wait: bool = False, msecs: int = 120000) -> bool:
        """Load ``path`` in the worker process and make it the document's mesh (emits :attr:`opened`); on a bad
        file emit :attr:`error` (the message names the file) and keep the current mesh.

        Returns at once (True: loading started) unless ``wait``; then it processes events until the file is open
        and returns whether it opened. A newer open, or any mesh set meanwhile, drops this one's result.
        """
        return self.scheduler.open_mesh(path, wait, msecs)

    def set_mesh(self, mesh: Mesh, path: Path | None = None, labels: np.ndarray | None = None) -> None:
        self.mesh = mesh
        self.mesh_path = path
        self.labels = None if labels is None else np.asarray(labels, dtype=bool).copy()
        self.probabilities = None
        self.seams = np.zeros(mesh.n_edges, dtype=bool)
        self.shell_count, self.shell_of_face = pipeline.shells(mesh, self.seams)
        self.unwrap_result = self.unwrap_seams = None
        self.selected_shell = -1
        self.set_familiarity(None)
        self.undo_stack.clear()
        self.scheduler.send_mesh(mesh)  # also: a file still loading no longer replaces this mesh
        self.seam_source = "prediction" if self.model is not None else ("labels" if labels is not None
                                                                         else "prediction")
        self.mesh_changed.emit()
        self.labels_changed.emit()
        self.seams_changed.emit()
        self.scheduler.request_prediction()

    def set_model(self, model, model_dir: Path | None = None) -> None:
        """Make ``model`` the document's model. A model that carries tuned post-processing settings
        (``graphseam tune``) moves the controls to them; one that carries none leaves them where they are."""
        self.model = model
        self.scheduler.send_model(model)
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
            self.scheduler.request_prediction()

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

    # --- settings and the scheduler's results ------------------------------------------------------------------

    def set_settings(self, **changes) -> None:
        new = dataclasses.replace(self.settings, **changes)
        if new == self.settings:
            return
        self.settings = new
        self.settings_changed.emit()
        self.scheduler.request_update()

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
        self.scheduler.request_update(immediate=True)

    def seam_input(self) -> tuple[str, np.ndarray | None]:
        """What the next update computes the seams from: ``("labels", a copy of the labels)``,
        ``("prediction", the probabilities)``, or ``("none", None)`` while neither exists."""
        if self.seam_source == "labels" and self.labels is not None:
            return "labels", self.labels.copy()
        if self.probabilities is not None:
            return "prediction", self.probabilities
        return "none", None

    def set_familiarity(self, insight: tuple | None) -> None:
        """``(Assessment, [Region])`` of the current prediction (``graphseam_gui.pipeline.predict_with_insight``),
        or None; no teaching region is chosen."""
        self.familiarity, regions = (None, []) if insight is None else insight
        self.teaching_regions = list(regions)
        was = self.teach_index
        self.teach_index = -1
        self.familiarity_changed.emit()
        if was >= 0:  # a region was drawn: clear it (no render otherwise)
            self.teach_changed.emit(-1)

    def step_teaching(self, step: int = 1) -> int:
        """Go to the next (``step`` 1) or previous (-1) teaching region, wrapping around; returns its index."""
        if not self.teaching_regions:
            return -1
        n = len(self.teaching_regions)
        if self.teach_index < 0:
            self.teach_index = 0 if step > 0 else n - 1
        else:
            self.teach_index = (self.teach_index + step) % n
        self.teach_changed.emit(self.teach_index)
        return self.teach_index

    def set_probabilities(self, probabilities: np.ndarray) -> None:
        """A prediction of the current mesh (the scheduler's result)."""
        self.probabilities = probabilities
        self.probabilities_changed.emit()

    def set_seams(self, seams: np.ndarray, shells: tuple[int, np.ndarray], final: bool) -> None:
        """Seams of the current mesh and their ``(count, shell_of_face)`` (an update's result); ``final``: after
        the Distortion Steiner Tree. A selected shell that no longer exists is dropped."""
        self.seams_final = final
        self.seams = seams
        self.shell_count, self.shell_of_face = shells
        if self.selected_shell >= self.shell_count:
            self.selected_shell = -1
        self.seams_changed.emit()

    def set_unwrap(self, result, quality: str, seams: np.ndarray) -> None:
        """A UV map (``"preview"`` or ``"final"`` quality) computed from ``seams`` (the scheduler's result)."""
        self.unwrap_result = result
        self.unwrap_quality = quality
        self.unwrap_seams = seams
        self.unwrap_changed.emit()

    def wait_idle(self, msecs: int = 30000) -> bool:
        """Process events until every result asked for has arrived (tests, screenshots, benchmarks)."""
        return self.scheduler.wait_idle(msecs)

    def shutdown(self) -> None:
        """Stop background work (the window is closing): the worker processes end."""
        self.scheduler.shutdown()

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

    # --- seam edits --------------------------------------------------------------------------------------------

    def editable_labels(self) -> np.ndarray:
        """The labels an edit starts from: all False on a mesh that has none yet (made here; the edit that follows
        emits ``labels_changed``)."""
        if self.labels is None:
            self.labels = np.zeros(self.mesh.n_edges, dtype=bool)
        return self.labels

    def push_edit(self, edit: edits.SeamEdit | None) -> bool:
        """Put ``edit`` on the undo stack (applying it); switches the view to the labels."""
        if edit is None or self.mesh is None:
            return False
        self.editable_labels()
        self._show_labels()
        self.undo_stack.push(SeamEditCommand(self, edit))
        return True

    def add_edges(self, edge_ids, value: bool = True) -> bool:
        return self.push_edit(edits.set_edges(self.mesh, self.editable_labels(), edge_ids, value,
                                              "add seam" if value else "erase seam"))

    def add_path(self, source_vertex: int, target_vertex: int) -> bool:
        try:
            path = edits.shortest_path_edges(self.mesh, source_vertex, target_vertex)
        except GraphSeamError as exc:
            self.error.emit(str(exc))
            return False
        return self.push_edit(edits.set_edges(self.mesh, self.editable_labels(), path, True, "seam path"))

    def accept_prediction(self) -> bool:
        """Make the current (post-processed) seams the labels, as one undo step."""
        if self.mesh is None or self.seams is None:
            return False
        return self.push_edit(edits.replace_labels(self.mesh, self.editable_labels(), self.seams,
                                                   "accept prediction"))

    def apply_dab(self, edit: edits.SeamEdit) -> None:
        """Apply one dab of a brush stroke now, shown at once, with no undo step of its own (:meth:`push_stroke`
        makes the whole stroke one); switches the view to the labels."""
        self._show_labels()
        self.set_labels(edits.apply(self.labels, edit))

    def push_stroke(self, stroke: list[edits.SeamEdit], label: str) -> None:
        """End a brush stroke whose dabs :meth:`apply_dab` applied: they are rolled back, then pushed merged as one
        undo step named ``label`` (so the stack owns exactly one step for the stroke)."""
        merged = edits.merge(stroke, label)
        if stroke:
            labels = self.labels
            for e in reversed(stroke):
                labels = edits.revert(labels, e)
            self.labels = labels
        if merged is not None:
            self.undo_stack.push(SeamEditCommand(self, merged))
        elif stroke:
            self.set_labels(self.labels)

    def set_labels(self, labels: np.ndarray) -> None:
        """Make ``labels`` the labels as they are (undo commands and brush dabs; an edit goes through
        :meth:`push_edit`). While the seams come from the labels they are shown at once, unwrapped in the
        background."""
        self.labels = labels
        self.labels_changed.emit()
        if self.seam_source == "labels":
            self.seams = labels.copy()
            self.shell_count, self.shell_of_face = pipeline.shells(self.mesh, self.seams)
            self.seams_changed.emit()
            self.scheduler.request_update()

    def _show_labels(self) -> None:
        """An edit shows its result: the seams come from the labels from now on."""
        if self.seam_source != "labels":
            self.seam_source = "labels"
            self.settings_changed.emit()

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
