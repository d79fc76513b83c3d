import numpy as np
import pytest

from core.mesh import Mesh


def small_labelled_mesh(subdivisions: int = 2) -> tuple[Mesh, np.ndarray]:
    """An icosphere (320 faces at 2 subdivisions) labelled with the edges near its equator and one meridian."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    mesh = Mesh(np.asarray(ico.vertices), np.asarray(ico.faces), name="small_sphere")
    v = mesh.vertices[mesh.edges]
    z_lo, z_hi = v[:, :, 2].min(axis=1), v[:, :, 2].max(axis=1)
    equator = (z_lo <= 0) & (z_hi >= 0) & (np.abs(v[:, :, 2]).max(axis=1) < 0.35)
    meridian = (np.abs(v[:, :, 0]).max(axis=1) < 0.2) & (v[:, :, 1].min(axis=1) > 0)
    return mesh, (equator | meridian) & mesh.topology.interior


@pytest.fixture(scope="session")
def tiny_model_dir(tmp_path_factory):
    """A model trained for one epoch on a small sphere (seconds): enough to drive the app's pipeline."""
    from core.learn.checkpoint import save_model
    from core.learn.config import TrainConfig
    from core.learn.training import train

    mesh, labels = small_labelled_mesh()
    result = train([(mesh, labels)], [], TrainConfig(max_epochs=1, patience=1))
    path = tmp_path_factory.mktemp("models") / "tiny"
    save_model(path, result.model)
    return path


@pytest.fixture(autouse=True)
def app_home(tmp_path, monkeypatch):
    """Keep autosave/recovery and the default style set out of the user's home."""
    monkeypatch.setenv("GRAPHSEAM_HOME", str(tmp_path / "home"))
    return tmp_path / "home"


@pytest.fixture(scope="session")
def tiny_settings(tiny_model_dir):
    """Settings whose threshold lets about 5% of the demo's edges through the (uncalibrated) tiny model."""
    from core.learn.checkpoint import load_model
    from core.learn.predict import predict
    from graphseam_gui import pipeline

    probabilities = predict(pipeline.demo_mesh(0), load_model(tiny_model_dir))
    return pipeline.SeamSettings(threshold=round(float(np.quantile(probabilities, 0.95)), 3))


@pytest.fixture(scope="session")
def shared_window(qapp, tiny_model_dir, tiny_settings, tmp_path_factory):
    """One main window for all GUI tests (a window costs seconds to build on 2 shared cores)."""
    from graphseam_gui.main_window import MainWindow

    w = MainWindow(interactive=False, style_root=tmp_path_factory.mktemp("style"))
    w.doc.settings = tiny_settings
    assert w.doc.open_model(tiny_model_dir)
    w.show()
    w.open_demo()
    assert w.doc.wait_idle(60000)
    yield w
    w.doc.undo_stack.clear()  # the tests' edits are not worth keeping (closing would keep them aside)
    w.close()


@pytest.fixture
def window(shared_window, tiny_model_dir, tiny_settings):
    """The main window on the demo with the tiny model, default settings, no edits, prediction shown."""
    w = reset_window(shared_window, tiny_model_dir)
    doc = w.doc
    if w.mesh_key != "demo:0":
        w.open_demo()
    elif doc.undo_stack.count():  # same mesh and model: drop the edits, keep the prediction
        doc.undo_stack.clear()
        doc.labels = doc.mesh.uv_seams.copy()
        doc.labels_changed.emit()
    w.tools.set_tool("view")
    w.tools.set_show_shells(False)
    doc.select_shell(-1)
    if doc.settings != tiny_settings:
        doc.settings = tiny_settings
        doc.settings_changed.emit()
    doc.set_seam_source("prediction")
    doc.scheduler.request_update(immediate=True)
    assert doc.wait_idle(60000)
    return w


def reset_window(w, tiny_model_dir):
    """Common state: not interactive, no errors, the tiny model, view tool, nothing selected."""
    w.interactive = False
    w.errors.clear()
    doc = w.doc
    if doc.model_dir != tiny_model_dir:
        doc.open_model(tiny_model_dir)
    return w


def set_threshold_for_some_seams(window, quantile: float = 0.9) -> float:
    """Move the threshold slider so that about (1 - quantile) of the edges pass (the tiny model is uncalibrated)."""
    probabilities = window.doc.probabilities
    slider = window.controls.threshold.slider
    target = float(np.quantile(probabilities, quantile))
    slider.setValue(round(target * slider.maximum()))
    assert window.doc.wait_idle(60000)
    return window.doc.settings.threshold
