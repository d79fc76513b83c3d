"""What the 3D view and the UV view share: a pyvista interactor, a cell picker, and coalesced rendering."""

from __future__ import annotations

import vtk
from pyvistaqt import QtInteractor
from PySide6 import QtCore, QtWidgets


class PlotView(QtWidgets.QWidget):
    """A widget holding one pyvista plotter bound to the document.

    Subclasses draw into ``self.plotter`` and call :meth:`request_render`; several changes in a row cost one
    render, made when control returns to the event loop. ``renders`` counts them (the benchmarks read it).
    """

    def __init__(self, document, background: str, pick_tolerance: float, parent=None):
        super().__init__(parent)
        self.doc = document
        layout = QtWidgets.QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.plotter = QtInteractor(self)
        self.plotter.set_background(background)
        layout.addWidget(self.plotter.interactor)
        self.picker = vtk.vtkCellPicker()
        self.picker.SetTolerance(pick_tolerance)
        self.picker.PickFromListOn()
        self._press_pos = None
        self.plotter.interactor.installEventFilter(self)
        self._render_timer = QtCore.QTimer(self)
        self._render_timer.setSingleShot(True)
        self._render_timer.setInterval(0)
        self._render_timer.timeout.connect(self.render_now)
        self.renders = 0

    def request_render(self) -> None:
        """Render once when control returns to the event loop (many changes in a row cost one render)."""
        self._render_timer.start()

    def render_now(self) -> None:
        self._render_timer.stop()
        self.plotter.render()
        self.renders += 1
