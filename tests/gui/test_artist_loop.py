"""The artist loop on real meshes (issue 18, item 3), scripted with pytest-qt: open a MakeHuman suit, correct its
seams with the edit tools (Accept prediction, erase, the path tool's clicks on the 3D view), Add current for three
suits, Retrain, open a fourth suit of the same style: its seams are closer to its labels than with the bundled
model, and no step blocks the window for long.

The scenario is ``bench.gui.bench_artist_loop``'s (the same functions, run once for the module); the benchmark
writes bench/results/artist_loop.md with each step's time and longest event-loop gap.
"""


import numpy as np
import pytest
from PySide6 import QtCore
from pytestqt.qtbot import QtBot

from tests.conftest import require_data

pytestmark = [pytest.mark.gui, pytest.mark.data, pytest.mark.slow]

RETRAIN: dict = {}
"""The test's retrain: the app's one-click retrain as it is (``core.learn.recipes.retrain()``: at most 60 epochs,
patience 15, 120 s), nothing shortened: on these four ~2000-vertex suits its 60 epochs take 5-30 s on 2 cores."""
F1_MARGIN = 0.20
"""How much closer to its labels the fourth suit's seams must be after the retrain (F1, absolute). Measured: 0.059
with the bundled model, 0.385 after (bench/results/artist_loop.md); training is deterministic (seed 0)."""
BLOCKED_S = 1.0
"""Whatever the load and the target's state, no step may stall the window this long (a synchronous unwrap,
prediction or training step on the UI thread would)."""
SPACING_MS = 250
"""Between two edits of the correction (bench_gui's retrain-while-editing clicks are 250 ms apart too)."""


@pytest.fixture(scope="module")
def loop_result(qapp, tmp_path_factory):
    """The artist loop, run once, in a window of its own with the bundled model and an empty style set (the
    shared window holds the tiny model). Returns ``(window, result)``. The issue's 100 ms target is measured by
    the benchmark (``bench.gui.bench_artist_loop``, ``bench/results/artist_loop.md``), not asserted here: a timed
    unit test would depend on the machine's load."""
    from bench.gui import bench_artist_loop as loop
    from graphseam_gui import pipeline
    from graphseam_gui.main_window import MainWindow

    for name in (*loop.STYLE_MESHES, loop.HELD_OUT):
        require_data("makehuman", "clothes", name, f"{name}.obj")
    if pipeline.default_model_dir() is None:
        pytest.skip("needs the bundled model (resources/models/default)")
    tmp = tmp_path_factory.mktemp("artist_loop")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GRAPHSEAM_HOME", str(tmp / "home"))  # autosave and set-aside edits stay out of the user's home
        window = MainWindow(interactive=False, style_root=tmp / "style")
        window.show()
        assert window.doc.open_model(pipeline.default_model_dir())
        qtbot_clicks = []

        def click(widget, x, y):  # qtbot.mouseClick (the module-scoped fixture cannot take the qtbot fixture)
            QtBot.mouseClick(widget, QtCore.Qt.LeftButton, pos=QtCore.QPoint(x, y))
            qtbot_clicks.append((x, y))

        try:
            result = loop.run_scenario(qapp, window, RETRAIN, SPACING_MS, click=click)
            result["qtbot_clicks"] = len(qtbot_clicks)
            yield window, result
        finally:
            window.doc.undo_stack.clear()  # the scenario's edits are not worth keeping
            window.close()


def test_retraining_on_three_corrected_suits_teaches_their_style(loop_result):
    from bench.gui import bench_artist_loop as loop

    w, result = loop_result
    assert [s.name for s in result["steps"]] == ["app start: first-launch character", "open held-out (bundled model)"] \
        + ["open", "correct seams", "Add current"] * 3 + ["Retrain", "open held-out (retrained model)"]
    # the corrections made each suit's labels its UV seams exactly, some of them with the path tool's clicks
    assert result["labels_exact"]
    clicks = sum(m["path clicks"] for m in result["meshes"].values())
    assert clicks > 0 and result["qtbot_clicks"] == clicks
    # three suits in the style set, a new model trained on them and active
    assert [e.name for e in w.style.entries()] == sorted(loop.STYLE_MESHES)
    assert result["outcome"] == "done"
    assert w.doc.model_dir == w.style.style_set.active_model.path
    assert w.doc.mesh_path.name == f"{loop.HELD_OUT}.obj" and w.doc.seam_source == "prediction"
    assert np.array_equal(w.doc.labels, w.doc.mesh.uv_seams)
    # the fourth suit's seams are closer to its labels than before, by the stated margin
    assert result["f1_after"] >= result["f1_before"] + F1_MARGIN, (result["f1_before"], result["f1_after"])


def slow_steps(result, bound):
    return [(s.name, s.mesh, round(1000 * s.max_gap)) for s in result["steps"] if s.in_loop and s.max_gap > bound]


def test_no_step_blocks_the_window_for_seconds(loop_result):
    _w, result = loop_result
    slow = slow_steps(result, BLOCKED_S)
    assert not slow, f"steps that blocked the window over {1000 * BLOCKED_S:.0f} ms: {slow}"
