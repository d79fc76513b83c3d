import numpy as np
import pytest
from PySide6 import QtCore, QtWidgets

from core.seams import edits
from graphseam_gui import recovery

pytestmark = pytest.mark.gui


def display_point(view, world):
    """Widget pixel (x, y) of a world point in a pyvista view."""
    renderer = view.plotter.renderer
    renderer.SetWorldPoint(*world, 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    ratio = view.plotter.interactor.devicePixelRatioF()
    return x / ratio, view.plotter.interactor.height() - y / ratio


def front_face(window):
    """A large face turned towards the camera, near the middle of the 3D view."""
    mesh = window.doc.mesh
    cam = np.array(window.view3d.plotter.camera.position)
    tri = mesh.vertices[mesh.faces]
    centre = tri.mean(axis=1)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    facing = (normal * (cam - centre)).sum(1) / np.linalg.norm(normal, axis=1) / np.linalg.norm(cam - centre, axis=1)
    dist_to_axis = np.linalg.norm(np.cross(centre - mesh.vertices.mean(0), cam - mesh.vertices.mean(0)), axis=1)
    score = facing - 0.5 * dist_to_axis / dist_to_axis.max()
    return int(np.argmax(score))


def test_click_edit_then_undo_redo_restores_labels_bit_for_bit(window):
    doc = window.doc
    labels0 = doc.labels.copy()
    face = front_face(window)
    a, b = doc.mesh.faces[face][:2]
    x, y = display_point(window.view3d, doc.mesh.vertices[[a, b]].mean(axis=0))
    window.tools.set_tool("add")
    window.view3d.click(x, y)
    added = np.flatnonzero(doc.labels != labels0)
    assert len(added) == 1 and doc.labels[added[0]]
    # the picked edge is the clicked one or shares a face with it (edges are thin)
    picked = doc.mesh.edges[added[0]]
    assert len(set(picked.tolist()) & set(doc.mesh.faces[face].tolist())) >= 1
    assert doc.seam_source == "labels"
    assert window.view3d.seams_poly.n_cells == int(doc.labels.sum())
    after_click = doc.labels.copy()
    # a path between two vertices: one undo step
    window.tools.set_tool("path")
    doc.add_path(int(doc.mesh.faces[face][0]), int(doc.mesh.faces[face_far(doc, face)][0]))
    after_path = doc.labels.copy()
    assert after_path.sum() > after_click.sum()
    window.actions["undo"].trigger()
    assert np.array_equal(doc.labels, after_click)
    window.actions["undo"].trigger()
    assert np.array_equal(doc.labels, labels0)
    window.actions["redo"].trigger()
    window.actions["redo"].trigger()
    assert np.array_equal(doc.labels, after_path)


def face_far(doc, face):
    d = np.linalg.norm(doc.mesh.vertices[doc.mesh.faces[:, 0]] - doc.mesh.vertices[doc.mesh.faces[face, 0]], axis=1)
    return int(np.argsort(d)[len(d) // 20])  # a face some distance away


def test_brush_stroke_with_the_mouse_is_one_undo_step(qtbot, window):
    doc, tools = window.doc, window.tools
    labels0 = doc.labels.copy()
    tools.set_tool("brush")
    tools.set_brush(radius=3.0)
    face = front_face(window)
    widget = window.view3d.plotter.interactor
    x, y = display_point(window.view3d, doc.mesh.vertices[doc.mesh.faces[face]].mean(axis=0))
    start = QtCore.QPoint(round(x), round(y))
    count = doc.undo_stack.count()
    qtbot.mousePress(widget, QtCore.Qt.LeftButton, pos=start)
    for dx in range(0, 30, 6):
        qtbot.mouseMove(widget, start + QtCore.QPoint(dx, 0))
        QtWidgets.QApplication.processEvents()
    qtbot.mouseRelease(widget, QtCore.Qt.LeftButton, pos=start + QtCore.QPoint(30, 0))
    assert doc.undo_stack.count() == count + 1
    assert doc.undo_stack.undoText() == "brush"
    stroked = doc.labels.copy()
    assert stroked.sum() > labels0.sum()
    assert not (labels0 & ~stroked).any()  # a brush only adds
    doc.undo_stack.undo()
    assert np.array_equal(doc.labels, labels0)
    doc.undo_stack.redo()
    assert np.array_equal(doc.labels, stroked)
    # erasing the same area brings back the original labels there
    tools.set_tool("brush_erase")
    qtbot.mousePress(widget, QtCore.Qt.LeftButton, pos=start)
    qtbot.mouseRelease(widget, QtCore.Qt.LeftButton, pos=start)
    assert doc.undo_stack.undoText() == "brush erase"
    assert doc.labels.sum() < stroked.sum()


def test_long_random_edit_sequence_through_the_undo_stack(window):
    doc = window.doc
    rng = np.random.default_rng(7)
    labels0 = doc.labels.copy()
    states = [labels0.copy()]  # states[i] = labels after i steps on the stack
    stack = doc.undo_stack
    for _ in range(60):
        op = rng.integers(6)
        if op == 0 and stack.index() > 0:
            stack.undo()
        elif op == 1 and stack.canRedo():
            stack.redo()
        else:
            before = stack.index()
            if op == 2:
                doc.add_edges(rng.choice(doc.mesh.n_edges, 3), bool(rng.integers(2)))
            elif op == 3:
                a, b = rng.choice(doc.mesh.n_vertices, 2, replace=False)
                doc.add_path(int(a), int(b))
            elif op == 4:
                tools = window.tools
                tools.begin_stroke()
                for v in rng.choice(doc.mesh.n_vertices, 3):
                    tools.stroke_dab(tools.brush_edges(int(v)), bool(rng.integers(2)))
                tools.end_stroke(erase=False)
            else:
                doc.accept_prediction()
            if stack.index() != before:
                del states[before + 1:]
                states.append(doc.labels.copy())
        assert np.array_equal(doc.labels, states[stack.index()])
    while stack.canUndo():
        stack.undo()
        assert np.array_equal(doc.labels, states[stack.index()])
    assert np.array_equal(doc.labels, labels0)
    while stack.canRedo():
        stack.redo()
    assert np.array_equal(doc.labels, states[-1])


def test_accept_prediction_makes_labels_of_current_seams(window):
    doc = window.doc
    seams = doc.seams.copy()
    assert doc.seam_source == "prediction"
    doc.accept_prediction()
    assert np.array_equal(doc.labels, seams & doc.mesh.topology.interior)
    assert doc.undo_stack.undoText() == "accept prediction"


def test_autosave_and_restore_after_a_crash(window, app_home, monkeypatch, tiny_model_dir, tiny_settings):
    doc = window.doc
    doc.add_edges(np.flatnonzero(doc.mesh.topology.interior & ~doc.labels)[:5])
    edited = doc.labels.copy()
    window.autosave()
    assert recovery.recovery_path().is_file()
    saved = recovery.load_recovery()
    assert saved.mesh_key == "demo:0" and saved.matches(doc.mesh) and np.array_equal(saved.labels, edited)
    # a new session (the old one "crashed": no clean close) offers the edits back
    from graphseam_gui.main_window import MainWindow

    second = MainWindow(interactive=False, style_root=app_home / "style2")
    try:
        second.doc.settings = tiny_settings
        asked = []
        monkeypatch.setattr(second, "ask_restore", lambda saved, requested: asked.append(saved.mesh_key) or True)
        assert second.offer_recovery()
        assert asked == ["demo:0"]
        assert np.array_equal(second.doc.labels, edited)
        assert second.doc.undo_stack.undoText() == "restore unsaved edits"
        assert second.doc.wait_idle(60000)
    finally:
        second.close()
    # closing with the restored edits unsaved (not interactive: nothing asked) keeps them aside, never deletes them
    assert not recovery.recovery_path().exists()
    assert any(np.array_equal(r.labels, edited) for _p, r in recovery.kept_recoveries())


def test_recovery_is_not_applied_to_another_mesh(tmp_path):
    from tests.gui.conftest import small_labelled_mesh

    mesh, labels = small_labelled_mesh(2)
    other, _ = small_labelled_mesh(1)
    path = recovery.save_recovery("x.obj", mesh, labels, tmp_path / "r.npz")
    saved = recovery.load_recovery(path)
    assert saved.matches(mesh) and not saved.matches(other)
    path.write_bytes(b"broken")
    assert recovery.load_recovery(path) is None


def test_edits_core_and_gui_agree(window):
    """The GUI's undo command applies exactly the core edit record."""
    doc = window.doc
    before = doc.labels.copy()
    ids = np.flatnonzero(doc.mesh.topology.interior)[:10]
    expected = edits.apply(before, edits.set_edges(doc.mesh, before, ids, True))
    doc.add_edges(ids, True)
    assert np.array_equal(doc.labels, expected)
