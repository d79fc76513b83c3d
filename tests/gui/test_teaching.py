"""The Model confidence panel: the open mesh's familiarity under the active model, and stepping through the
regions where a correction would teach the model most."""

import numpy as np
import pytest
from PySide6 import QtWidgets

from core.learn import familiarity

pytestmark = pytest.mark.gui


def test_the_panel_shows_the_models_confidence_in_the_open_mesh(window):
    doc = window.doc
    found = doc.familiarity
    # the tiny test model carries the reference of its training sphere; the demo character is not like it
    assert found is not None and found.novelty.shape == (doc.mesh.n_edges,)
    text = window.teaching.summary.text()
    assert f"{found.confidence:.0%}" in text
    assert ("unlike the style set: correct a few seams and retrain" in text) == found.flagged
    assert window.teaching.next_button.isEnabled() == bool(doc.teaching_regions)


def test_next_draws_and_frames_each_region_and_wraps_around(window):
    doc, view = window.doc, window.view3d
    regions = doc.teaching_regions
    assert regions, "the tiny model is uncertain somewhere on the demo"
    scores = [r.score for r in regions]
    assert scores == sorted(scores, reverse=True)
    window.teaching.next_button.click()
    assert doc.teach_index == 0
    drawn = view.teach_poly.lines.reshape(-1, 3)[:, 1:]
    assert np.array_equal(drawn, doc.mesh.edges[regions[0].edges])
    focal = np.array(view.plotter.camera.GetFocalPoint())
    assert np.allclose(focal, regions[0].center, atol=1e-6)
    assert "region 1 of" in window.teaching.where.text()
    for _ in range(len(regions)):
        window.teaching.next_button.click()
    assert doc.teach_index == 0  # wrapped
    window.teaching.previous_button.click()
    assert doc.teach_index == len(regions) - 1
    value = familiarity.teaching_value(doc.familiarity)
    assert (value[regions[doc.teach_index].edges] > 0.5).all()


def test_a_new_mesh_clears_the_regions_until_its_prediction(window):
    doc = window.doc
    window.teaching.next_button.click()
    doc.set_familiarity(None)
    QtWidgets.QApplication.processEvents()  # the panel refreshes on the next turn of the event loop
    assert doc.teach_index == -1 and doc.teaching_regions == []
    assert len(window.view3d.teach_poly.lines) == 0
    assert not window.teaching.next_button.isEnabled()
