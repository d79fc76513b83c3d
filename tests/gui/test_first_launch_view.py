"""The first launch shows the product: the MakeHuman body upright, from the front, filling the 3D view, without a
dense wireframe (View > Show wireframe brings it back), every colour of both views named in a legend."""

from pathlib import Path

import numpy as np
import pytest

from graphseam_gui import framing



def tall_box(up: int) -> np.ndarray:
    """The 8 corners of a box 1 wide (X), 0.4 deep and 3 tall along axis ``up`` (1: Y-up, 2: Z-up)."""
    extent = np.array([1.0, 0.4, 0.4])
    extent[up] = 3.0
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    return corners * extent + np.array([5.0, -2.0, 1.0])


@pytest.mark.parametrize("up, toward", [(1, (0, 0, 1)), (2, (0, -1, 0))])
def test_up_axis_and_front_view_of_a_tall_box(up, toward):
    points = tall_box(up)
    assert framing.up_axis(points) == up
    assert framing.up_axis(points[:, [0, 2, 1]]) == 3 - up  # the same box with Y and Z swapped
    v_up, right, v_toward = framing.front_axes(points)
    assert np.array_equal(v_up, np.eye(3)[up]) and np.array_equal(right, [1, 0, 0])
    assert np.array_equal(v_toward, toward)  # Y-up seen from +Z, Z-up from -Y (both tools' front)
    frame = framing.front_frame(points, view_angle=30.0, aspect=1.0, fill=0.9)
    assert np.allclose(frame.center, points.mean(0))
    # the nearest face of the box spans exactly 90% of the view's height at that distance
    near = frame.distance - 0.2
    assert 1.5 / near == pytest.approx(np.tan(np.radians(15)) * 0.9)


def test_up_axis_ties_and_degenerate_input():
    assert framing.up_axis(np.zeros((0, 3))) == 1
    assert framing.up_axis(np.ones((4, 3))) == 1
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1.02)], dtype=float)
    assert framing.up_axis(cube) == 1  # extents within 5%: Y-up by convention
    wide = framing.front_frame(tall_box(1), aspect=0.25)  # a narrow view: the width binds, the camera backs off
    assert wide.distance > framing.front_frame(tall_box(1), aspect=1.0).distance


@pytest.fixture(scope="module")
def first_window(qapp, tmp_path_factory):
    """One window as the app opens it without a mesh: the first-launch character with the bundled model."""
    from graphseam_gui import pipeline
    from graphseam_gui.app import build_window

    model_dir = pipeline.default_model_dir()
    if model_dir is None:
        pytest.skip("no bundled model")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GRAPHSEAM_HOME", str(tmp_path_factory.mktemp("home")))
        w = build_window(None, model_dir, interactive=False, style_root=tmp_path_factory.mktemp("style"))
        assert w.doc.wait_idle(120000)
        yield w
        w.doc.undo_stack.clear()
        w.close()


def display_points(view, points: np.ndarray) -> np.ndarray:
    """Display pixels ``(N, 2)`` of world points in a pyvista view (VTK's origin: bottom left)."""
    renderer = view.plotter.renderer
    out = []
    for p in points:
        renderer.SetWorldPoint(*p, 1.0)
        renderer.WorldToDisplay()
        out.append(renderer.GetDisplayPoint()[:2])
    return np.array(out)


@pytest.mark.gui
def test_first_launch_is_framed_upright_and_fills_the_view(first_window):
    from core.resources import first_launch_mesh

    w = first_window
    doc = w.doc
    assert not w.errors
    assert Path(doc.mesh_path).resolve() == first_launch_mesh().resolve()
    assert doc.mesh.n_faces == 10000 and doc.seams.any() and doc.unwrap_result is not None
    view = w.view3d
    up = framing.up_axis(doc.mesh.vertices)
    assert up == 1  # MakeHuman is Y-up
    camera = view.plotter.camera
    assert np.allclose(camera.up, np.eye(3)[up], atol=1e-6)
    direction = np.subtract(camera.position, camera.focal_point)
    assert np.allclose(direction / np.linalg.norm(direction), [0, 0, 1], atol=1e-6)  # from the front (+Z)
    # the whole body is in view and fills most of its height or width, centred
    pixels = display_points(view, doc.mesh.vertices[:: max(1, doc.mesh.n_vertices // 2000)])
    width, height = view.plotter.renderer.GetSize()
    assert pixels.min() >= 0 and (pixels[:, 0] <= width).all() and (pixels[:, 1] <= height).all()
    span = np.ptp(pixels, axis=0) / (width, height)
    assert span.max() >= 0.8
    centre = (pixels.min(0) + pixels.max(0)) / 2 / (width, height)
    assert np.allclose(centre, 0.5, atol=0.05)
    # View > Reset view frames it the same way after an orbit
    view.plotter.camera.Azimuth(60)
    w.actions["reset_view"].trigger()
    assert np.allclose(view.plotter.camera.up, np.eye(3)[up], atol=1e-6)


@pytest.mark.gui
def test_wireframe_is_off_by_default_and_the_toggle_shows_it(first_window):
    w = first_window
    view = w.view3d
    action = w.actions["show_wireframe"]
    assert action.isCheckable() and not action.isChecked() and action.shortcut().toString() == "W"
    view_menu = next(a.menu() for a in w.menuBar().actions() if a.text() == "&View")
    assert action in view_menu.actions()
    assert not view.edges_actor.GetVisibility()  # not every edge of the 10k-face body
    assert view.candidates_actor.GetVisibility()  # the likely seams keep their probability colours
    likely = view.candidates_poly.cell_data["seam probability"]
    assert 0 < view.candidates_poly.n_cells < w.doc.mesh.n_edges // 4 and likely.min() >= 0.1
    assert view.seams_actor.GetVisibility() and view.seams_poly.n_cells == int(w.doc.seams.sum())
    # picking still gives an edge: the hit face's nearest (the body fills the view's centre)
    widget = view.plotter.interactor
    edge, face, _point = view.pick(widget.width() / 2, widget.height() / 2)
    assert face >= 0 and edge in w.doc.mesh.topology.face_edges[face]
    action.trigger()
    try:
        assert view.wireframe and view.edges_actor.GetVisibility() and not view.candidates_actor.GetVisibility()
        assert view.edges_poly.n_cells == w.doc.mesh.n_edges
    finally:
        action.trigger()
    assert not view.wireframe and not view.edges_actor.GetVisibility()


@pytest.mark.gui
def test_every_colour_is_named_in_a_legend(first_window):
    from graphseam_gui.colors import CUT_RGB, FLIP_RGB, HIGHLIGHT_RGB, SEAM_RGB

    w = first_window

    def entries(legend):
        return {legend.GetEntryString(i): tuple(np.round(np.array(legend.GetEntryColor(i)) * 255))
                for i in range(legend.GetNumberOfEntries())}

    legend3d = entries(w.view3d.legend)
    assert legend3d["seams"] == tuple(SEAM_RGB) and legend3d["added cuts"] == tuple(CUT_RGB)
    assert legend3d["selected shell"] == tuple(HIGHLIGHT_RGB) and "likely seams: P(seam)" in legend3d
    assert w.view3d.legend.GetVisibility() and "P(seam)" in w.view3d.plotter.scalar_bars.keys()
    legend_uv = entries(w.uv_view.legend)
    assert legend_uv["flipped faces"] == tuple(FLIP_RGB) and legend_uv["selected shell"] == tuple(HIGHLIGHT_RGB)
    assert "log2 r_f" in w.uv_view.plotter.scalar_bars.keys()
    ends = {text: actor.GetInput() for text, actor in w.uv_view.bar_labels.items()}
    assert ends == {"compressed": "compressed", "stretched": "stretched"}
    assert all(actor.GetVisibility() for actor in w.uv_view.bar_labels.values())
    # the added cuts are drawn in their own colour: exactly the shown map's
    cuts = np.asarray(w.doc.unwrap_result.added_cut_edges)
    assert w.view3d.cuts_poly.n_cells == len(cuts)
    assert np.allclose(w.view3d.cuts_actor.GetProperty().GetColor(), CUT_RGB / 255.0)
