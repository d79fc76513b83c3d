"""Starting the app: ``run_app(mesh_path, model_dir, screenshot) -> exit code``.

Opens the main window on ``mesh_path`` (default: the built-in demo) with the model in ``model_dir`` (default: the
bundled model), and shows the prediction. With ``screenshot`` it waits until the prediction and the UV map are
shown, saves the window to that PNG and exits (0 on success, 2 when the mesh, model or file could not be used).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from PySide6 import QtWidgets

from . import pipeline
from .main_window import MainWindow

SCREENSHOT_TIMEOUT_MS = 120000


def choose_platform(environ=os.environ) -> None:
    """The views are native X11 windows (``graphseam_gui.plot_view``): on a Wayland desktop the app runs through
    XWayland, unless the user chose a Qt platform (``QT_QPA_PLATFORM``)."""
    if environ.get("WAYLAND_DISPLAY") and environ.get("DISPLAY") and not environ.get("QT_QPA_PLATFORM"):
        environ["QT_QPA_PLATFORM"] = "xcb"


def _application() -> QtWidgets.QApplication:
    app = QtWidgets.QApplication.instance()
    if app is None:
        choose_platform()
        os.environ.setdefault("QT_API", "pyside6")
        app = QtWidgets.QApplication(sys.argv[:1])
        app.setApplicationName("GraphSeam")
    return app


def build_window(mesh_path: str | None = None, model_dir: str | None = None, interactive: bool = True,
                 style_root: str | Path | None = None, offer_recovery: bool = True) -> MainWindow:
    """The main window with its model and mesh loaded (prediction scheduled; see ``Document.wait_idle``)."""
    window = MainWindow(interactive=interactive, style_root=style_root)
    model_path = model_dir or pipeline.default_model_dir()
    if model_path is not None:
        window.doc.open_model(model_path)
    elif interactive:
        window.doc.status.emit("no bundled model found: showing the mesh's labels; retrain on a style set")
    window.show()
    restored = offer_recovery and interactive and window.offer_recovery()
    if not restored:
        if mesh_path:
            if not window.open_path(mesh_path, wait=True):
                window.open_first_launch()
        else:
            window.open_first_launch()
    return window


def run_app(mesh_path: str | None = None, model_dir: str | None = None, screenshot: str | None = None) -> int:
    app = _application()
    window = build_window(mesh_path, model_dir, interactive=screenshot is None)
    if screenshot is None:
        return int(app.exec())
    ready = window.doc.wait_idle(SCREENSHOT_TIMEOUT_MS)
    ok = ready and window.save_screenshot(screenshot)
    window.close()
    if not ok:
        print(f"graphseam gui: could not render the window to {screenshot}", file=sys.stderr)
        return 2
    return 2 if window.errors else 0
