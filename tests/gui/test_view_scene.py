"""The views keep one scene and render sparingly: a new mesh replaces the actors' data (adding actors, legends or
colour bars makes pyvista render each time), the screenshot paints the views' own pixels (a grab of the window does
not see their native windows), and the app runs through XWayland on a Wayland desktop (the views need X11)."""

import contextlib

import numpy as np
from PySide6 import QtCore, QtGui

from graphseam_gui.app import choose_platform
from graphseam_gui.plot_view import native_window_environment

from .conftest import small_labelled_mesh


@contextlib.contextmanager
def counting_renders(*views):
    """Lists that grow by one at each render of each view (VTK's EndEvent of its render window)."""
    counts = [[] for _ in views]
    tags = [view.plotter.ren_win.AddObserver("EndEvent", lambda *_, c=c: c.append(1))
            for view, c in zip(views, counts)]
    try:
        yield counts
    finally:
        for view, tag in zip(views, tags):
            view.plotter.ren_win.RemoveObserver(tag)


def test_new_mesh_keeps_the_scene_and_renders_once(window):
    doc, view3d, uv = window.doc, window.view3d, window.uv_view
    kept = (view3d.surface_actor, view3d.seams_actor, view3d.legend, uv.legend, uv.actor,
            *view3d.plotter.scalar_bars.values())
    mesh, labels = small_labelled_mesh()
    with counting_renders(view3d, uv) as (renders_3d, renders_uv):
        doc.set_mesh(mesh, None, labels)
    # the mesh's own data in the same actors; one 3D render (its seams); the UV view waits for the map
    assert (view3d.surface_actor, view3d.seams_actor, view3d.legend, uv.legend, uv.actor,
            *view3d.plotter.scalar_bars.values()) == kept
    assert view3d.surface.n_cells == mesh.n_faces and view3d.edges_poly.n_cells == mesh.n_edges
    assert view3d.surface.point_data["Normals"].shape == (mesh.n_vertices, 3)
    assert view3d.seams_poly.n_cells == int(doc.seams.sum())
    assert len(renders_3d) == 1 and len(renders_uv) == 0
    assert not uv.actor.GetVisibility()  # the previous mesh's map is not shown over the new mesh
    assert doc.wait_idle(60000)
    assert doc.unwrap_result is not None, window.errors
    assert uv.actor.GetVisibility() and all(a.GetVisibility() for a in uv.bar_labels.values())
    assert uv.poly.n_cells == mesh.n_faces  # the map of this mesh, in the kept actor
    window.open_demo()  # back to what the other tests expect
    assert doc.wait_idle(60000)


def test_a_render_lets_waiting_events_in_before_the_other_view_renders(window, qapp):
    view3d, uv = window.view3d, window.uv_view
    with counting_renders(view3d) as (renders_3d,):
        view3d.request_render()
        uv.render_now()
        assert view3d._render_timer.isActive() and not renders_3d  # restarted: not run right after the UV render
        deadline = QtCore.QDeadlineTimer(5000)
        while not renders_3d and not deadline.hasExpired():
            qapp.processEvents(QtCore.QEventLoop.AllEvents, 10)
        assert renders_3d


def test_screenshot_shows_the_views_own_pixels(window, tmp_path):
    path = tmp_path / "shot.png"
    assert window.save_screenshot(path)
    shot = QtGui.QImage(str(path)).convertToFormat(QtGui.QImage.Format_RGB888)
    widget = window.view3d.plotter.interactor
    own = window.view3d.image().scaled(widget.size()).convertToFormat(QtGui.QImage.Format_RGB888)
    at = widget.mapTo(window, QtCore.QPoint(0, 0))
    region = shot.copy(at.x(), at.y(), widget.width(), widget.height())

    def pixels(image):
        data = np.frombuffer(image.constBits(), np.uint8, image.sizeInBytes())
        return data.reshape(image.height(), image.bytesPerLine())[:, :3 * image.width()].astype(int)

    a, b = pixels(region), pixels(own)
    assert a.std() > 10  # not a blank native window
    assert np.mean(np.abs(a - b)) < 3.0  # the view's own render, where it is on the window


def test_wayland_runs_through_xwayland_unless_a_platform_is_chosen():
    env = {"WAYLAND_DISPLAY": "wayland-0", "DISPLAY": ":0"}
    choose_platform(env)
    assert env["QT_QPA_PLATFORM"] == "xcb"
    env = {"WAYLAND_DISPLAY": "wayland-0", "DISPLAY": ":0", "QT_QPA_PLATFORM": "wayland"}
    choose_platform(env)
    assert env["QT_QPA_PLATFORM"] == "wayland"
    for env in ({"DISPLAY": ":0"}, {"WAYLAND_DISPLAY": "wayland-0"}):  # X11 alone; Wayland without XWayland
        choose_platform(env)
        assert "QT_QPA_PLATFORM" not in env


def test_an_empty_vtk_window_backend_is_dropped():
    """``VTK_DEFAULT_OPENGL_WINDOW=""`` crashed the process when a view was made (scripts/test.sh exports it so, so
    the suite runs with it); a named backend stays."""
    env = {"VTK_DEFAULT_OPENGL_WINDOW": ""}
    native_window_environment(env)
    assert "VTK_DEFAULT_OPENGL_WINDOW" not in env
    env = {"VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}
    native_window_environment(env)
    assert env["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkEGLRenderWindow"
