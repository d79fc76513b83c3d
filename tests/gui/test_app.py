from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PySide6 import QtCore, QtGui, QtWidgets

from graphseam_gui import pipeline
from tests.gui.conftest import set_threshold_for_some_seams

pytestmark = pytest.mark.gui
ROOT = Path(__file__).resolve().parents[2]


def image_variance(image: QtGui.QImage) -> float:
    image = image.convertToFormat(QtGui.QImage.Format_RGB32)
    arr = np.frombuffer(image.constBits(), np.uint8).reshape(image.height(), image.bytesPerLine())
    return float(arr[:, : image.width() * 4].reshape(image.height(), image.width(), 4)[:, :, :3].var())


def test_window_opens_on_demo_with_prediction_and_seams(window):
    doc = window.doc
    assert doc.mesh.name == pipeline.demo_mesh(0).name and window.mesh_key == "demo:0"
    assert doc.model is not None and doc.probabilities.shape == (doc.mesh.n_edges,)
    set_threshold_for_some_seams(window)
    assert doc.seam_source == "prediction"
    assert doc.seams.any()
    # the thick seam lines are exactly the current seams, one line cell each
    seam_cells = window.view3d.seams_poly.lines.reshape(-1, 3)[:, 1:]
    assert np.array_equal(seam_cells, doc.mesh.edges[doc.seams])
    # the edge actor holds one cell per canonical edge, coloured by probability
    assert window.view3d.edges_poly.n_cells == doc.mesh.n_edges
    assert np.array_equal(window.view3d.edges_poly.cell_data["seam probability"], doc.probabilities)
    assert window.uv_view.poly.n_cells == doc.mesh.n_faces
    assert window.stats.values["shells"].text() == str(doc.shell_count)


def test_threshold_slider_gives_exactly_postprocess_seams(window):
    doc = window.doc
    slider = window.controls.threshold.slider
    seen = []
    for q in (0.92, 0.98):
        t = float(np.quantile(doc.probabilities, q))
        slider.setValue(round(t * slider.maximum()))
        assert window.controls.threshold.spin.value() == pytest.approx(slider.value() / slider.maximum())
        assert doc.wait_idle(60000)
        expected = pipeline.postprocess(doc.mesh, doc.probabilities, doc.settings)
        assert doc.settings.threshold == pytest.approx(slider.value() / slider.maximum())
        assert np.array_equal(doc.seams, expected)
        assert window.view3d.seams_poly.n_cells == int(expected.sum())
        seen.append(int(expected.sum()))
    assert len(set(seen)) > 1  # the slider really moved the seams
    # the number box drives the same setting and the slider follows
    t = round(float(np.quantile(doc.probabilities, 0.96)), 3)
    window.controls.threshold.spin.setValue(t)
    assert doc.wait_idle(60000)
    assert doc.settings.threshold == pytest.approx(t)
    assert slider.value() == round(t * 1000)
    assert np.array_equal(doc.seams, pipeline.postprocess(doc.mesh, doc.probabilities, doc.settings))


def test_stale_updates_are_dropped(window):
    """Many slider moves in a row end with the seams of the last value."""
    doc = window.doc
    slider = window.controls.threshold.slider
    lo, hi = (round(1000 * float(np.quantile(doc.probabilities, q))) for q in (0.9, 0.99))
    for k in range(lo, hi, max((hi - lo) // 12, 1)):
        slider.setValue(k)
        QtWidgets.QApplication.processEvents()
    slider.setValue(hi)
    assert doc.wait_idle(60000)
    assert np.array_equal(doc.seams, pipeline.postprocess(doc.mesh, doc.probabilities, doc.settings))
    assert doc.settings.threshold == pytest.approx(hi / 1000)


def test_shell_selection_shows_in_both_views(window):
    doc = window.doc
    set_threshold_for_some_seams(window, 0.8)
    # pick the shell of a face by clicking its centre in the UV view
    uv = window.uv_view
    face = int(np.argmax(doc.mesh.face_areas))
    centre = np.r_[np.asarray(doc.unwrap_result.corner_uvs[face]).mean(axis=0), 0.0]
    renderer = uv.plotter.renderer
    renderer.SetWorldPoint(*centre, 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    ratio = uv.plotter.interactor.devicePixelRatioF()
    uv.click(x / ratio, uv.plotter.interactor.height() - y / ratio)
    shell = int(doc.shell_of_face[face])
    assert doc.selected_shell == shell
    rgb = window.view3d.surface.cell_data["rgb"]
    highlighted = np.all(rgb == [255, 196, 0], axis=1)
    assert np.array_equal(highlighted, doc.shell_of_face == shell)
    assert "selection" in uv.plotter.actors


def test_bad_file_shows_error_and_window_survives(qtbot, window, tmp_path, monkeypatch):
    shown = []
    monkeypatch.setattr(QtWidgets.QMessageBox, "critical", lambda parent, title, text: shown.append(text))
    window.interactive = True
    bad = tmp_path / "broken.obj"
    bad.write_bytes(b"v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    mesh_before = window.doc.mesh
    assert not window.open_path(bad, wait=True)
    assert len(shown) == 1 and "broken.obj" in shown[0] and "out of range" in shown[0]
    assert window.doc.mesh is mesh_before and window.isVisible()
    assert not window.open_path(tmp_path / "missing.ply", wait=True)
    assert "file not found" in shown[-1]
    # still usable: a good file opens
    good = tmp_path / "tri.obj"
    good.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0.2\nf 1 2 3\nf 2 4 3\n")
    assert window.open_path(good, wait=True)
    assert window.doc.wait_idle(60000)
    assert window.doc.mesh.n_faces == 2 and window.doc.probabilities.shape == (5,)


def test_drop_a_mesh_file_opens_it(window, tmp_path):
    good = tmp_path / "dropped.obj"
    good.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    mime = QtCore.QMimeData()
    mime.setUrls([QtCore.QUrl.fromLocalFile(str(good))])
    event = QtGui.QDropEvent(QtCore.QPointF(10, 10), QtCore.Qt.CopyAction, mime, QtCore.Qt.LeftButton,
                             QtCore.Qt.NoModifier)
    before = window.doc.mesh
    window.dropEvent(event)
    assert window.doc.mesh is before  # read in the worker process: the window is not blocked meanwhile
    assert window.doc.wait_idle(60000)
    assert window.doc.mesh.n_faces == 1 and Path(window.doc.mesh.name).name == "dropped.obj"
    assert window.mesh_key == str(good.resolve())


def test_screenshot_is_not_blank(window, tmp_path):
    set_threshold_for_some_seams(window)
    path = tmp_path / "shot.png"
    assert window.save_screenshot(path)
    image = QtGui.QImage(str(path))
    assert image.width() > 800 and image.height() > 600
    # the 3D view alone (not only the widget chrome) has content
    view = window.view3d.plotter.interactor
    top_left = view.mapTo(window, QtCore.QPoint(0, 0))
    region = image.copy(top_left.x(), top_left.y(), view.width(), view.height())
    assert image_variance(region) > 50.0
    assert image_variance(image) > 50.0


def test_run_app_screenshot(qapp, tmp_path, tiny_model_dir, tiny_settings, monkeypatch):
    """`run_app(..., screenshot=PNG)` (what `main.py --screenshot` calls) renders once and returns 0."""
    from graphseam_gui.app import run_app

    monkeypatch.setattr(pipeline, "default_settings", lambda: tiny_settings)  # a threshold that suits the tiny model
    out = tmp_path / "cli.png"
    assert run_app(None, str(tiny_model_dir), str(out)) == 0
    image = QtGui.QImage(str(out))
    assert not image.isNull() and image_variance(image) > 50.0


def test_export_uv_map_and_report(window, tmp_path):
    import json

    from core.io import load_mesh

    doc = window.doc
    set_threshold_for_some_seams(window)
    out = tmp_path / "map.obj"
    assert window.export_uv(out, wait=True)
    back = load_mesh(out)
    # The export keeps the polygons (the demo creature's quads): the same polygon edges. A quad is read back along
    # its shorter diagonal, which the creature's own triangulation need not have taken.
    def pairs(mesh, mask):
        return {tuple(e) for e in mesh.edges[mask].tolist()}

    assert pairs(back, ~back.diagonal_edges) == pairs(doc.mesh, ~doc.mesh.diagonal_edges)
    # the exported map is split at (at least) the current seams
    assert pairs(doc.mesh, doc.seams) <= pairs(back, back.uv_seams)
    report = tmp_path / "report.json"
    assert window.export_report(report, wait=True)
    data = json.loads(report.read_text())
    assert data["flips"] == 0 and data["shells"] >= 1
    assert {"tpr", "fpr", "f1"} <= set(data["against_labels"]) and data["seams"] == int(doc.seams.sum())
    # exports run in their own process: the call returns at once and the file appears when it is written
    later = tmp_path / "later.glb"
    assert window.export_uv(later) and not later.exists()
    assert window.wait_exports(120000) and later.is_file()
    # a file that cannot be written is an error naming it; the window stays usable
    errors_before = len(window.errors)
    assert not window.export_uv(tmp_path / "map.fbx", wait=True)
    assert not window.export_report(report / "r.json", wait=True)  # its folder is a file
    assert len(window.errors) == errors_before + 2
    assert "map.fbx" in window.errors[-2] and "r.json" in window.errors[-1]


def test_bad_model_folder_keeps_the_current_model(window, tmp_path):
    doc = window.doc
    before = doc.model
    (tmp_path / "empty").mkdir()
    assert not doc.open_model(tmp_path / "empty")
    assert not doc.open_model(tmp_path / "absent")
    assert doc.model is before and len(window.errors) == 2
    assert "absent: model folder not found" in window.errors[1]


def test_a_crashed_worker_process_is_replaced_and_the_window_survives(window):
    """Post-processing and unwrapping run in a child process; if it dies, the next update starts a new one."""
    import os
    import signal

    doc = window.doc
    pid = doc.scheduler.updates_pid
    assert pid is not None and pid != os.getpid()
    os.kill(pid, signal.SIGKILL)
    set_threshold_for_some_seams(window, 0.93)  # an update in flight when, or after, the child died
    set_threshold_for_some_seams(window, 0.91)
    assert doc.scheduler.updates_pid not in (None, pid)
    assert np.array_equal(doc.seams, pipeline.postprocess(doc.mesh, doc.probabilities, doc.settings))
    assert doc.unwrap_result is not None and len(doc.unwrap_result.corner_uvs) == doc.mesh.n_faces


def test_an_idle_window_does_not_render(window):
    """Views render on change only (pyvistaqt's periodic auto-render is off: it cost 25-70 ms five times a second)."""
    import time

    before = (window.view3d.renders, window.uv_view.renders)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        QtWidgets.QApplication.processEvents(QtCore.QEventLoop.AllEvents, 20)
    assert (window.view3d.renders, window.uv_view.renders) == before
    assert not window.view3d.plotter.render_timer.isActive()


def test_multisampling_is_off_on_software_opengl_only(monkeypatch):
    from graphseam_gui.plot_view import msaa_samples

    class Window:
        def __init__(self, renderer):
            self.renderer = renderer

        def ReportCapabilities(self):
            return f"OpenGL vendor string:  Mesa\nOpenGL renderer string:  {self.renderer}\n"

    monkeypatch.delenv("GRAPHSEAM_MSAA", raising=False)
    assert msaa_samples(Window("llvmpipe (LLVM 15.0.6, 256 bits)")) == 0
    assert msaa_samples(Window("NVIDIA GeForce RTX 4090/PCIe/SSE2")) is None  # pyvista's default stays
    monkeypatch.setenv("GRAPHSEAM_MSAA", "4")
    assert msaa_samples(Window("llvmpipe")) == 4


def test_long_lived_objects_are_frozen_out_of_garbage_collection(window):
    """A full collection over the ~580k objects of torch/VTK/Qt took over 300 ms: a stall of the whole window.
    The window freezes them at start, so a collection scans only what the session made since."""
    import gc

    assert gc.get_freeze_count() > 100_000
    assert len(gc.get_objects()) < 100_000


def test_the_live_preview_map_is_replaced_by_the_refined_one(window):
    """The UV view shows the preview map at once, then the refined (export-quality) map of the same seams."""
    doc = window.doc
    shown = []

    def record():
        shown.append((doc.unwrap_quality, doc.unwrap_result.report["area_distortion"],
                      window.stats.values["area_distortion"].text()))

    doc.unwrap_changed.connect(record)
    try:
        set_threshold_for_some_seams(window, 0.93)
    finally:
        doc.unwrap_changed.disconnect(record)  # only this one: the views and the stats stay connected
    qualities = [q for q, _, _ in shown]
    assert qualities[-2:] == ["preview", "final"]
    (_, _, preview_text), (_, refined, _) = shown[-2:]
    assert "(preview)" in preview_text
    # the stats say which map they describe; the refined one is what an export writes
    assert "preview" not in window.stats.values["area_distortion"].text()
    assert window.stats.values["area_distortion"].text() == f"{refined:.4f}"
    final = pipeline.unwrap(doc.mesh, doc.seams, "final")
    assert np.allclose(final.corner_uvs, doc.unwrap_result.corner_uvs) and doc.unwrap_result.report["flips"] == 0
    assert np.array_equal(window.uv_view.poly.points[:, :2].reshape(-1, 3, 2), doc.unwrap_result.corner_uvs)


def test_uv_colours_follow_each_new_map(window):
    """The distortion colours span the shown map's own range (the refined map's, not the preview's)."""
    from graphseam_gui.colors import log2_ratio, symmetric_range

    doc = window.doc
    set_threshold_for_some_seams(window, 0.93)
    limit = symmetric_range(log2_ratio(doc.unwrap_result.face_ratio))
    uv = window.uv_view
    assert uv.actor.mapper.scalar_range == pytest.approx((-limit, limit))
    bar = uv.plotter.scalar_bars["log2 r_f"]
    assert bar.GetLookupTable().GetRange() == pytest.approx((-limit, limit))


def test_seam_ends_check_box_switches_the_stage(window):
    doc = window.doc
    box = window.controls.ends
    assert box.isChecked() == doc.settings.seam_ends is True
    box.setChecked(False)
    assert doc.wait_idle(60000)
    assert doc.settings.seam_ends is False
    params = doc.settings.postprocess_params()
    assert params.max_gap == 0 and params.max_spur == 0
    assert np.array_equal(doc.seams, pipeline.postprocess(doc.mesh, doc.probabilities, doc.settings))
    box.setChecked(True)
    assert doc.wait_idle(60000)
    assert doc.settings.postprocess_params().max_gap > 0
    assert np.array_equal(doc.seams, pipeline.postprocess(doc.mesh, doc.probabilities, doc.settings))


@pytest.mark.parametrize("dst", [True, False])
def test_two_step_update_ends_on_exactly_the_postprocess_seams(dst):
    """The app shows the seams before DST first; its last step is exactly ``core.seams.postprocess.postprocess``."""
    from tests.core.seams.test_postprocess import noisy_probabilities

    mesh = pipeline.demo_mesh(0)
    p = noisy_probabilities(mesh, mesh.uv_seams, seed=2)
    settings = pipeline.SeamSettings(dst=dst)
    emitted = []
    pipeline.update_job(lambda kind, payload: emitted.append((kind, payload)), mesh, ("prediction", p), settings)
    steps = [payload for kind, payload in emitted if kind == "seams"]
    assert len(steps) == (2 if dst else 1) and steps[-1][2] is True
    assert all(not final for _, _, final, _ in steps[:-1])
    assert np.array_equal(steps[-1][0], pipeline.postprocess(mesh, p, settings))
    assert [kind for kind, _ in emitted][-1] == "unwrap"


def test_a_model_with_tuned_settings_moves_the_controls_to_them(window, tiny_model_dir, tmp_path):
    """``graphseam tune`` stores settings in a model; opening it sets the sliders (and the fields without a
    control, such as DST re-routing), and a model without any leaves them where they are."""
    from core.seams import tuning as pp_tuning
    from core.learn.checkpoint import load_model, save_model

    doc, controls = window.doc, window.controls
    model = load_model(tiny_model_dir)
    tuned = replace(pp_tuning.params_from_key("0.7/0/replace/off"), min_shell_faces=40)
    pp_tuning.carry(model, tuned, {"meshes": ["test"]})
    save_model(tmp_path / "tuned", model)
    assert doc.open_model(tmp_path / "tuned")
    assert doc.wait_idle(60000)
    assert doc.settings.postprocess_params() == tuned
    assert controls.threshold.spin.value() == pytest.approx(0.7)
    assert controls.skeleton.spin.value() == 0 and controls.min_shell.spin.value() == 40
    assert not controls.ends.isChecked() and controls.dst.isChecked()
    assert np.array_equal(doc.seams, pipeline.postprocess(doc.mesh, doc.probabilities, doc.settings))
    before = doc.settings
    assert doc.open_model(tiny_model_dir)  # carries no settings: the controls stay
    assert doc.wait_idle(60000)
    assert doc.settings == before


def test_the_controls_say_what_scaled_sizes_mean_on_this_mesh():
    from types import SimpleNamespace

    from core.seams.postprocess import PostprocessParams
    from graphseam_gui.controls import scale_note

    assert scale_note(PostprocessParams(), SimpleNamespace(n_faces=40000)) == ""
    text = scale_note(PostprocessParams(scale_faces=10000, min_shell_faces=25, max_gap=3), SimpleNamespace(n_faces=40000))
    assert "10,000 faces" in text and "min shell 100 faces" in text and "gaps up to 6 edges" in text
