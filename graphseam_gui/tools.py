"""The edit tools' state: the active tool, the brush, whether shells are coloured, and a brush stroke in progress.

Kept apart from the :class:`~graphseam_gui.document.Document`: none of it is part of the seams or of the undo
history. The controller edits the document only through its public edit API, so a stroke of many dabs is shown dab
by dab and still ends as one undo step.
"""

from __future__ import annotations

import numpy as np
from PySide6 import QtCore

from core.seams import edits

TOOLS = ("view", "add", "erase", "path", "brush", "brush_erase")


class ToolController(QtCore.QObject):
    """Which tool the 3D view's left button uses, how the brush reaches, and the stroke it is painting.

    Signals:

    - ``tool_changed()``: :attr:`tool`, :attr:`brush_radius`, :attr:`brush_metric` or :attr:`show_shells` was set
      (the controls, the menu and the 3D view follow it).
    """

    tool_changed = QtCore.Signal()

    def __init__(self, document, parent=None):
        super().__init__(parent)
        self.doc = document
        self.tool = "view"  # one of TOOLS
        self.brush_radius = 2.0  # in mean edge lengths
        self.brush_metric = "geodesic"
        self.show_shells = False
        self.stroking = False  # between begin_stroke and end_stroke (the left button is down in a brush tool)
        self._stroke: list[edits.SeamEdit] = []  # the dabs of the stroke so far, already applied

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
        """The edges a dab centred on ``vertex`` touches (radius in mean edge lengths, so it suits any mesh size)."""
        mesh = self.doc.mesh
        return edits.brush_edges(mesh, vertex, self.brush_radius * mesh.mean_edge_length, self.brush_metric)

    # --- brush strokes -----------------------------------------------------------------------------------------

    def begin_stroke(self) -> None:
        self._stroke = []
        self.stroking = True

    def stroke_dab(self, edge_ids, value: bool) -> None:
        """Apply part of a brush stroke now (shown at once); the whole stroke becomes one undo step."""
        doc = self.doc
        if doc.mesh is None:
            return
        edit = edits.set_edges(doc.mesh, doc.editable_labels(), edge_ids, value)
        if edit is None:
            return
        self._stroke.append(edit)
        doc.apply_dab(edit)

    def end_stroke(self, erase: bool) -> None:
        stroke, self._stroke = self._stroke, []
        self.stroking = False
        self.doc.push_stroke(stroke, "brush erase" if erase else "brush")
