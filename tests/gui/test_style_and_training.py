from pathlib import Path

import numpy as np
import pytest
from PySide6 import QtWidgets

from tests.gui.conftest import reset_window, small_labelled_mesh

pytestmark = pytest.mark.gui


@pytest.fixture
def small_window(shared_window, tiny_model_dir, tmp_path):
    """The shared window showing the small labelled sphere (fast to unwrap and to train on), empty style set."""
    window = reset_window(shared_window, tiny_model_dir)
    assert window.style.open(tmp_path / "style")
    mesh, labels = small_labelled_mesh()
    window.doc.set_mesh(mesh, None, labels)
    window.mesh_key = "small"
    window.doc.set_seam_source("labels")
    assert window.doc.wait_idle(60000)
    return window


def test_style_set_save_and_reload_gives_the_same_labels(small_window):
    w = small_window
    doc, style = w.doc, w.style
    labels = doc.labels.copy()
    entry = style.add_current("sphere")
    assert entry is not None and entry.name == "sphere"
    assert w.style_panel.entries.count() == 1
    assert w.style_panel.entries.item(0).data(0x0100) == "sphere"  # Qt.UserRole
    doc.add_edges(np.flatnonzero(doc.mesh.topology.interior & ~labels)[:4])  # change the document afterwards
    assert style.open_entry("sphere")
    assert np.array_equal(doc.labels, labels)
    assert np.array_equal(doc.mesh.edges, small_labelled_mesh()[0].edges)
    style.remove_entry("sphere")
    assert w.style_panel.entries.count() == 0


def test_retrain_reports_progress_and_activates_the_new_model(qtbot, small_window, tiny_model_dir):
    w = small_window
    doc, style = w.doc, w.style
    style.add_current("sphere")
    style.train_config_overrides = {"max_epochs": 3, "patience": 3, "max_seconds": None}
    events, shown = [], []
    style.training_progress.connect(events.append)
    style.training_progress.connect(lambda _e: shown.append(w.style_panel.progress.format()))
    with qtbot.waitSignal(style.training_finished, timeout=120000) as finished:
        assert style.retrain()
        assert w.style_panel.cancel_button.isEnabled()
    assert finished.args == ["done"]
    assert [e.done for e in events] == [1, 2, 3] and all("loss" in e.metrics for e in events)
    assert shown[-1].startswith("epoch 3/3  loss ")
    assert w.style_panel.progress.format() == "trained: new model active"
    models = style.models()
    assert len(models) == 1 and doc.model_dir == models[0].path
    # It fine-tuned the model that was active (the few-shot recipe), keeping its network.
    meta = models[0].metadata
    assert meta["retrained_from"] == Path(tiny_model_dir).name and "fine_tuned_from" in meta
    assert style.style_set.active_model.name == models[0].name
    assert doc.wait_idle(60000)
    assert doc.probabilities.shape == (doc.mesh.n_edges,)
    # an earlier model stays listed and selectable
    assert w.style_panel.models.count() == 1
    assert style.select_model(models[0].name)


def test_cancelled_or_failed_retrain_keeps_the_previous_model(qtbot, small_window, tiny_model_dir):
    w = small_window
    doc, style = w.doc, w.style
    style.add_current("sphere")
    model_before, dir_before = doc.model, doc.model_dir
    listed_before = [m.name for m in style.models()]
    style.train_config_overrides = {"max_epochs": 1000, "patience": 1000, "max_seconds": None}
    with qtbot.waitSignal(style.training_finished, timeout=120000) as finished:
        assert style.retrain()
        style.cancel()
    assert finished.args == ["cancelled"]
    assert doc.model is model_before and doc.model_dir == dir_before
    assert [m.name for m in style.models()] == listed_before
    assert "previous model kept" in w.style_panel.progress.format()
    # a failing run (an invalid configuration) also keeps it, with an error shown
    style.train_config_overrides = {"max_epochs": 0}
    assert not style.retrain()
    assert any("max_epochs" in e for e in w.errors)
    assert doc.model is model_before


def test_event_loop_stays_responsive_while_training(qtbot, small_window):
    """A QTimer keeps firing while a retrain runs on its worker thread."""
    from PySide6 import QtCore

    style = small_window.style
    style.add_current("sphere")
    style.train_config_overrides = {"max_epochs": 25, "patience": 25, "max_seconds": None}
    ticks = []
    timer = QtCore.QTimer()
    timer.setInterval(10)
    timer.timeout.connect(lambda: ticks.append(1))
    timer.start()
    start = QtCore.QElapsedTimer()
    start.start()
    with qtbot.waitSignal(style.training_finished, timeout=120000):
        style.retrain()
    timer.stop()
    seconds = start.elapsed() / 1000
    # a blocked UI thread would give no ticks at all until the end; a live one ticks throughout
    assert len(ticks) >= 3 and len(ticks) >= seconds * 2
    QtWidgets.QApplication.processEvents()


def test_from_scratch_trains_the_fast_network_instead_of_fine_tuning(qtbot, small_window):
    w = small_window
    style = w.style
    style.add_current("sphere")
    w.style_panel.scratch_box.setChecked(True)
    try:
        assert style.from_scratch
        style.train_config_overrides = {"max_epochs": 1, "patience": 1, "max_seconds": None}
        with qtbot.waitSignal(style.training_finished, timeout=120000) as finished:
            assert style.retrain()
        assert finished.args == ["done"]
        meta = style.models()[-1].metadata
        assert "fine_tuned_from" not in meta and "retrained_from" not in meta
        assert meta["train_config"]["model"]["hidden"] == 32  # the fast network
    finally:
        w.style_panel.scratch_box.setChecked(False)
    assert not style.from_scratch
