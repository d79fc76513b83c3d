"""The questions the main window asks the artist, each one method, so that tests stub them and a window that is
not ``interactive`` (tests, ``--screenshot``, scripted runs) never blocks on a dialog.

A mixin of :class:`~graphseam_gui.main_window.MainWindow`: ``self`` is the window (``interactive``, ``doc``,
``show_error``).
"""

from __future__ import annotations

from pathlib import Path

from PySide6 import QtWidgets

from . import recovery


class Questions:
    def ask_unsaved_edits(self) -> str:
        """Closing with unsaved edits: ``"save"``, ``"discard"`` (kept aside in File > Recover) or ``"cancel"``.
        Not interactive: ``"discard"``."""
        if not self.interactive:
            return "discard"
        box = QtWidgets.QMessageBox
        answer = box.question(self, "GraphSeam", f"Save the seam labels of {Path(self.doc.mesh.name).name} before "
                              "closing?\n\nDiscarded edits stay available in File > Recover edits.",
                              box.Save | box.Discard | box.Cancel, box.Save)
        return {box.Save: "save", box.Discard: "discard"}.get(answer, "cancel")

    def ask_restore(self, saved: recovery.Recovery, requested: str | None) -> bool:
        """Restore ``saved`` (a crashed session's edits)? It names their mesh; with another ``requested`` mesh
        (the command line), No opens that one. Not interactive: No (the edits are kept aside)."""
        if not self.interactive:
            return False
        box = QtWidgets.QMessageBox
        text = f"GraphSeam did not close cleanly. Unsaved seam edits were found:\n\n{saved.describe()}\n\n"
        if requested is not None and requested != saved.mesh_key:
            text += (f"They belong to another mesh than {recovery.mesh_label(requested)}, which you asked to open. "
                     f"Open {recovery.mesh_label(saved.mesh_key)} with these edits instead?")
            default = box.No
        else:
            text += f"Restore them on {recovery.mesh_label(saved.mesh_key)}?"
            default = box.Yes
        text += "\n\nNo keeps them in File > Recover edits."
        return box.question(self, "GraphSeam", text, box.Yes | box.No, default) == box.Yes

    def choose_recovery(self, kept: list) -> Path | None:
        """One of the kept ``(path, Recovery)`` to restore, or None."""
        if not self.interactive:
            return None
        items = [r.describe() for _p, r in kept]
        item, ok = QtWidgets.QInputDialog.getItem(self, "Recover edits", "Kept unsaved seam edits:", items, 0, False)
        return kept[items.index(item)][0] if ok and item in items else None

    def ask_mesh_path(self) -> str | None:
        """Where to save the mesh (OBJ) whose labels sidecar is written beside it; None: not saved."""
        if not self.interactive:
            self.show_error("this mesh has no file: give a path to save it and its labels (Save labels as)")
            return None
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save mesh and labels", "", "OBJ (*.obj)")
        return path or None
