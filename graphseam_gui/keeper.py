"""Keeping the artist's seam edits: the autosave, the labels sidecar, the prompt on close, the restore offer and
File > Recover.

- Every edit, undo and redo hands a snapshot of the labels to the :class:`~graphseam_gui.autosave.Autosaver`, which
  has them in ``$GRAPHSEAM_HOME/recovery/recovery.npz`` within half a second of the first unsaved edit.
- File > Save labels (Ctrl+S) writes the labels sidecar beside the mesh file (``core.seams.labels``:
  ``<mesh>.seams.json``, which opening the mesh reads back); a mesh without a file (the demo) is saved as an OBJ
  with its sidecar (Save labels as, Ctrl+Shift+S). Saved labels make the undo stack clean.
- Unsaved edits are never dropped: closing asks Save / Discard / Cancel (the window asks through
  :meth:`MainWindow.ask_unsaved_edits <graphseam_gui.main_window.MainWindow.ask_unsaved_edits>`, which tests stub;
  a window that is not interactive never asks). Discarded edits, edits of a mesh replaced by opening another one, and
  a recovery the artist did not restore are *set aside* as timestamped files that File > Recover lists.
- Disk writes run off the UI thread: a full, failing or hung disk is an error message, never a frozen window.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore

from core.errors import GraphSeamError
from core.seams import edits
from core.seams.labels import save_seam_labels, sidecar_path

from . import recovery
from .autosave import Autosaver, Background, Snapshot
from .workers import process_events_until

SAVE_TIMEOUT_MS = 30000
CLOSE_FLUSH_S = 5.0


class EditKeeper(QtCore.QObject):
    """The :class:`~graphseam_gui.main_window.MainWindow`'s keeper of seam edits (``window.keeper``)."""

    autosave_failed = QtCore.Signal(str)  # emitted from the autosave thread; handled on the UI thread

    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.doc = window.doc
        self.autosaver = Autosaver(on_error=self.autosave_failed.emit)
        self._snapshot: Snapshot | None = None  # the newest labels of the current mesh handed to the autosaver
        self._error_shown = False
        self._shut_down = False
        stack = self.doc.undo_stack
        stack.indexChanged.connect(self._on_stack_changed)  # methods, not lambdas: disconnected with the keeper
        stack.cleanChanged.connect(self._on_stack_changed)
        self.doc.mesh_changed.connect(self._mesh_replaced)
        self.autosave_failed.connect(self._on_autosave_failed)

    # --- autosave ------------------------------------------------------------------------------------------------

    def has_unsaved_edits(self) -> bool:
        return self.doc.mesh is not None and not self.doc.undo_stack.isClean()

    def _on_stack_changed(self, _value=None) -> None:
        self.note()

    def note(self) -> None:
        """The labels changed through the undo stack (an edit, undo, redo, save): hand them to the autosave."""
        doc, key = self.doc, self.window.mesh_key
        self._mesh_replaced()
        if doc.mesh is None or doc.labels is None or not key or self._shut_down:
            return
        snap = Snapshot(key, doc.mesh, doc.labels.copy(), not doc.undo_stack.isClean())
        if snap.dirty or (self._snapshot is not None and self._snapshot.dirty):
            self.autosaver.note(snap)
        self._snapshot = snap

    def _mesh_replaced(self) -> None:
        """A new mesh: unsaved edits of the one it replaced are kept aside (File > Recover), never dropped."""
        prev = self._snapshot
        if prev is None or prev.mesh is self.doc.mesh:
            return
        self._snapshot = None
        if prev.dirty:
            self.autosaver.set_aside(prev)
            self.doc.status.emit(f"the unsaved edits of {recovery.mesh_label(prev.mesh_key)} are kept: "
                                 "File > Recover edits")

    def flush(self, timeout_s: float = CLOSE_FLUSH_S) -> bool:
        """Write the newest edits now (tests, closing); False when the disk did not finish in time."""
        self.note()
        return self.autosaver.flush(timeout_s)

    def _on_autosave_failed(self, message: str) -> None:
        self.doc.status.emit(message)
        if not self._error_shown:  # one dialog a session; the status bar says it again at each failure
            self._error_shown = True
            self.window.show_error(f"{message}. GraphSeam keeps trying; save the labels (Ctrl+S) to keep them.")

    # --- the labels sidecar --------------------------------------------------------------------------------------

    def save_labels(self, mesh_path: str | Path | None = None) -> bool:
        """Write the labels sidecar beside ``mesh_path`` (default: the mesh's file; asked for when the mesh has
        none). A ``mesh_path`` other than the mesh's file gets the mesh too (OBJ). True: saved (the edits are
        then clean)."""
        doc, window = self.doc, self.window
        if doc.mesh is None:
            return False
        target = mesh_path or doc.mesh_path or window.ask_mesh_path()
        if not target:
            return False
        target = Path(target)
        with_mesh = doc.mesh_path is None or target.resolve() != Path(doc.mesh_path).resolve()
        if with_mesh and target.suffix.lower() != ".obj":
            window.show_error(f"{target}: the mesh is saved as OBJ; choose a .obj file")
            return False
        mesh = doc.mesh
        labels = (doc.labels if doc.labels is not None else np.zeros(mesh.n_edges, dtype=bool)).copy()
        index, sidecar = doc.undo_stack.index(), sidecar_path(target)
        if not self._write(lambda: _write_labels(target if with_mesh else None, sidecar, mesh, labels), sidecar):
            return False
        if doc.mesh is not mesh:
            return True  # another mesh was opened meanwhile: these labels are saved, its own are not
        if with_mesh:
            doc.mesh_path = target
            window.mesh_key = str(target.resolve())
        if doc.undo_stack.index() == index:  # no edit came in while it was written
            doc.undo_stack.setClean()
        doc.status.emit(f"saved {int(labels.sum())} seam labels to {sidecar}")
        return True

    def _write(self, fn, target: Path) -> bool:
        job = Background(fn)
        if not process_events_until(job.done, SAVE_TIMEOUT_MS):
            self.window.show_error(f"{target}: the disk did not finish writing within {SAVE_TIMEOUT_MS // 1000} s; "
                                   "the edits stay in the recovery file")
            return False
        try:
            job.result()
        except (GraphSeamError, OSError) as exc:
            self.window.show_error(str(exc) if str(target) in str(exc) else
                                   f"{target}: could not save the seam labels ({exc})")
            return False
        return True

    # --- closing -------------------------------------------------------------------------------------------------

    def confirm_close(self) -> bool:
        """May the window close? Asks Save / Discard / Cancel when there are unsaved edits; discarded edits are
        kept aside (File > Recover)."""
        if self._shut_down or not self.has_unsaved_edits():
            return True
        answer = self.window.ask_unsaved_edits()
        if answer == "save":
            return self.save_labels()
        return answer == "discard"

    def shutdown(self) -> None:
        """The window closes: unsaved edits (discarded, or a window that never asks) are kept aside, the
        session's recovery file is removed, and the autosave thread ends."""
        if self._shut_down:
            return
        self.note()
        if self._snapshot is not None and self._snapshot.dirty:
            self.autosaver.set_aside(self._snapshot)
        elif self._snapshot is not None:
            self.autosaver.note(self._snapshot)  # clean: removes the session's recovery file
        self._shut_down = True
        self.autosaver.close(CLOSE_FLUSH_S)

    # --- restoring -----------------------------------------------------------------------------------------------

    def offer_recovery(self, requested: str | Path | None = None) -> bool:
        """If a previous session left unsaved edits, say whose they are and ask whether to restore them (as one
        undoable step); ``requested``: the mesh named on the command line, which opens unless the artist chooses
        the recovery. Edits not restored are kept aside (File > Recover)."""
        recovery.remove_stale_temporaries()
        path = recovery.recovery_path()
        saved = recovery.load_recovery(path)
        if saved is None:
            recovery.set_aside(path)  # unreadable (a newer version's?): kept, not deleted; None if absent
            return False
        requested_key = None if requested is None else str(Path(requested).resolve())
        if self.window.ask_restore(saved, requested_key):
            self.autosaver.adopt(path)  # its edits are the document's now: the autosave rewrites this file
            if self.restore(saved):
                return True
            self.autosaver.adopt(None)
        kept = recovery.set_aside(path)
        if kept is not None:
            self.doc.status.emit(f"the unsaved edits are kept as {kept.name}: File > Recover edits")
        return False

    def recover(self, path: str | Path) -> bool:
        """Restore a kept recovery file (File > Recover): opens its mesh unless it is the current one. The file
        stays where it is."""
        saved = recovery.load_recovery(Path(path))
        if saved is None:
            self.window.show_error(f"{path}: not a readable recovery file")
            return False
        return self.restore(saved)

    def restore(self, saved: recovery.Recovery) -> bool:
        window, doc = self.window, self.doc
        if not (doc.mesh is not None and window.mesh_key == saved.mesh_key and saved.matches(doc.mesh)):
            if saved.mesh_key.startswith("demo:"):
                window.open_demo()
            elif not window.open_path(saved.mesh_key, wait=True):
                return False
        if doc.mesh is None or not saved.matches(doc.mesh):
            window.show_error(f"{saved.mesh_key}: the mesh changed since the edits were saved; not restored (the "
                              "recovery file is kept)")
            return False
        return doc.push_edit(edits.replace_labels(doc.mesh, doc.editable_labels(), saved.labels,
                                                  "restore unsaved edits"))


def _write_labels(mesh_path: Path | None, sidecar: Path, mesh, labels: np.ndarray) -> None:
    """(Off the UI thread.) The mesh as OBJ when ``mesh_path``, then its labels sidecar."""
    if mesh_path is not None:
        from core.io.obj import write_obj

        write_obj(mesh_path, mesh)
    save_seam_labels(sidecar, mesh, labels)
