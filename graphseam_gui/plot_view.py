"""What the 3D view and the UV view share: a pyvista interactor, a cell picker, and coalesced rendering.

The views are pyvistaqt's native-window interactor (pyvistaqt < 0.13, pinned in pyproject.toml): VTK renders into
an X11 child window of its own, so a repaint of any other widget (a stats label, the training progress) is a plain
raster repaint. pyvistaqt 0.13 and later draw into a QOpenGLWidget instead, and then every repaint of any widget
makes Qt compose the whole window through OpenGL: on a software OpenGL (Mesa llvmpipe under Xvfb or a remote
desktop) 25 ms for a status line and 38 ms more after each render of a view, measured on the 10k-face body (a render
and its display 64 ms there, 27 ms here). The native window needs X11: on a Wayland desktop the app runs through
XWayland (``graphseam_gui.app``). Grabbing the window does not see native windows: :meth:`PlotView.image` reads
the view's own pixels, and the window's screenshot paints them in.
"""

from __future__ import annotations

import os
import weakref

import vtk
from pyvistaqt import QtInteractor
from PySide6 import QtCore, QtGui, QtWidgets


class PlotView(QtWidgets.QWidget):
    """A widget holding one pyvista plotter bound to the document.

    Subclasses draw into ``self.plotter`` and call :meth:`request_render`; several changes in a row cost one
    render, made when control returns to the event loop. ``renders`` counts them (the benchmarks read it).

    A live result (new seams, a new UV map) is rendered at once with :meth:`render_now` instead, so it shows
    before the panels that describe it repaint. A render restarts the other views' pending renders: their 0 ms
    timers, started before it, would otherwise run right after it, ahead of the input and timers that arrived
    meanwhile, and the window would not answer for both renders at once.
    """

    _views: weakref.WeakSet = weakref.WeakSet()  # every view: a render defers the others' pending renders

    def __init__(self, document, background: str, pick_tolerance: float, parent=None):
        super().__init__(parent)
        PlotView._views.add(self)
        native_window_environment()
        self.doc = document
        layout = QtWidgets.QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.plotter = QtInteractor(self, auto_update=False)  # we render on change; its 5 Hz timer cost 25-70 ms each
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
        self._render_timer.timeout.connect(self._render_due)
        self.renders = 0

    def request_render(self) -> None:
        """Render once when control returns to the event loop (many changes in a row cost one render)."""
        self._render_timer.start()

    def _render_due(self) -> None:
        self.render_now()  # looked up at each render: a wrapper (bench/bench_gui.py's probe) also sees these

    def render_now(self) -> None:
        self._render_timer.stop()
        self.plotter.render()
        self.renders += 1
        for view in PlotView._views:  # the input and timers that came during this render go first
            if view is not self and view._render_timer.isActive():
                view._render_timer.start()
        if self.renders == 1:
            self._choose_multisampling()

    def image(self) -> QtGui.QImage:
        """The view as rendered now (its own pixels: a grab of the window shows native windows blank)."""
        self.render_now()
        rgb = self.plotter.screenshot(None, return_img=True)
        height, width = rgb.shape[:2]
        return QtGui.QImage(rgb.tobytes(), width, height, 3 * width, QtGui.QImage.Format_RGB888).copy()

    def _choose_multisampling(self) -> None:
        """Keep MSAA on a GPU (free there); turn it off on a software OpenGL (Mesa llvmpipe under Xvfb or a remote
        desktop), where 8x MSAA more than doubles every render (62 -> 25 ms for the 10k-face body's 3D view).
        ``GRAPHSEAM_MSAA=N`` forces N samples."""
        samples = msaa_samples(self.plotter.ren_win)
        if samples is not None:
            self.plotter.ren_win.SetMultiSamples(samples)
            self.request_render()


def native_window_environment(environ=os.environ) -> None:
    """An empty ``VTK_DEFAULT_OPENGL_WINDOW`` (e.g. ``export VTK_DEFAULT_OPENGL_WINDOW=${VAR:-}`` in a script) makes
    VTK's render window factory crash the process (a segmentation fault) when a native view is made: it is dropped,
    so VTK picks its default. A named backend is left as the user chose it."""
    if environ.get("VTK_DEFAULT_OPENGL_WINDOW") == "":
        del environ["VTK_DEFAULT_OPENGL_WINDOW"]


SOFTWARE_GL = ("llvmpipe", "softpipe", "swrast", "software rasterizer", "gdi generic")


def msaa_samples(render_window) -> int | None:
    """Multisamples for ``render_window`` (initialized): ``GRAPHSEAM_MSAA`` if set, 0 on a software renderer,
    else None (leave pyvista's default)."""
    forced = os.environ.get("GRAPHSEAM_MSAA")
    if forced:
        return max(0, int(forced))
    try:
        caps = render_window.ReportCapabilities() or ""
    except Exception:  # not an OpenGL window: leave it
        return None
    renderer = next((line for line in caps.splitlines() if "renderer string" in line.lower()), "").lower()
    return 0 if any(name in renderer for name in SOFTWARE_GL) else None
