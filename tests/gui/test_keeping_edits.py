"""Edits are never lost: the autosave's max-wait, the labels sidecar (File > Save labels), the prompt on close, the
restore offer that says whose edits they are, kept recovery files (File > Recover), a failing disk."""

import time

import numpy as np
import pytest
from PySide6 import QtGui, QtWidgets

from core.seams.labels import sidecar_path
from graphseam_gui import recovery
from graphseam_gui.autosave import MAX_WAIT_S, QUIET_S, Autosaver, Snapshot
from graphseam_gui.workers import process_events_until
from tests.gui.conftest import small_labelled_mesh

pytestmark = pytest.mark.gui


def sphere_file(tmp_path, name="sphere.obj"):
    from core.io.obj import write_obj

    path = tmp_path / name
    write_obj(path, small_labelled_mesh()[0])
    return path


def kept_with(labels):
    """The kept recovery files holding exactly ``labels``."""
    return [(p, r) for p, r in recovery.kept_recoveries() if np.array_equal(r.labels, labels)]


def some_edges(doc, n=5, offset=0):
    return np.flatnonzero(doc.mesh.topology.interior & ~doc.editable_labels())[offset:offset + n]


# --- the autosave ----------------------------------------------------------------------------------------------

def test_autosave_writes_within_its_max_wait_while_the_edits_never_pause():
    mesh, labels = small_labelled_mesh()
    saver = Autosaver()
    path, first_seen = recovery.recovery_path(), None
    start = time.monotonic()
    try:
        for i in range(30):  # an edit every 0.1 s for 3 s: never the quiet interval
            edited = labels.copy()
            edited[np.flatnonzero(mesh.topology.interior)[: i + 1]] = True
            saver.note(Snapshot("x.obj", mesh, edited, True))
            if first_seen is None and path.exists():
                first_seen = time.monotonic() - start
            time.sleep(0.1)
        assert QUIET_S > 0.1 and first_seen is not None and first_seen < 1.0
        assert saver.writes >= 3  # every max-wait again, not once at the end
        assert saver.flush()
        assert np.array_equal(recovery.load_recovery().labels, edited)
    finally:
        saver.close()
    assert MAX_WAIT_S <= 0.5


def test_autosave_never_overwrites_or_deletes_another_sessions_recovery():
    mesh, labels = small_labelled_mesh()
    recovery.save_recovery("other.obj", mesh, labels)
    saver = Autosaver()
    try:
        saver.note(Snapshot("x.obj", mesh, labels, False))  # clean: nothing of this session to remove
        assert saver.flush() and recovery.load_recovery().mesh_key == "other.obj"
        mine = labels.copy()
        mine[np.flatnonzero(mesh.topology.interior)[:3]] ^= True
        saver.note(Snapshot("x.obj", mesh, mine, True))
        assert saver.flush() and recovery.load_recovery().mesh_key == "x.obj"
        assert [r.mesh_key for _p, r in recovery.kept_recoveries()] == ["other.obj"]
        saver.note(Snapshot("x.obj", mesh, labels, False))  # saved or undone: the session's own file goes
        assert saver.flush() and not recovery.recovery_path().exists()
        assert len(recovery.kept_recoveries()) == 1
    finally:
        saver.close()


def test_a_failing_disk_is_reported_and_the_autosave_keeps_trying(app_home):
    mesh, labels = small_labelled_mesh()
    errors = []
    saver = Autosaver(on_error=errors.append)
    app_home.mkdir(parents=True)
    (app_home / "recovery").write_text("a file where the folder should be")
    try:
        saver.note(Snapshot("x.obj", mesh, labels, True))
        assert saver.flush() and errors and "could not autosave" in errors[0] and "recovery" in errors[0]
        (app_home / "recovery").unlink()
        saver.note(Snapshot("x.obj", mesh, labels, True))
        assert saver.flush() and recovery.load_recovery().mesh_key == "x.obj"
    finally:
        saver.close()


def test_a_recovery_file_unlike_the_apps_is_ignored_without_decompressing_it(tmp_path):
    import io

    header = '{"schema_version": 1, "mesh_key": "x.obj", "n_edges": 10, "edges_hash": "h", "saved_at": 0}'
    bomb = io.BytesIO()
    np.savez_compressed(bomb, labels=np.zeros(50_000_000, bool), header=np.array(header))
    path = tmp_path / "recovery.npz"
    path.write_bytes(bomb.getvalue())
    assert path.stat().st_size < 200_000 and recovery.load_recovery(path) is None
    path.write_bytes(b"PK\x03\x04 not a zip")
    assert recovery.load_recovery(path) is None


# --- the labels sidecar ----------------------------------------------------------------------------------------

def test_save_labels_writes_the_sidecar_that_opening_the_mesh_reads(window, tmp_path):
    path = sphere_file(tmp_path)
    assert window.open_path(path, wait=True)
    doc = window.doc
    doc.add_edges(some_edges(doc, 6))
    edited = doc.labels.copy()
    assert window.keeper.has_unsaved_edits() and window.isWindowModified()
    assert window.actions["save_labels"].shortcut().toString() == "Ctrl+S"
    window.actions["save_labels"].trigger()
    assert sidecar_path(path).is_file() and doc.undo_stack.isClean() and not window.isWindowModified()
    assert window.open_path(path, wait=True)  # a later session: the sidecar is read back
    assert np.array_equal(window.doc.labels, edited)


def test_a_mesh_without_a_file_is_saved_as_obj_with_its_sidecar(window, tmp_path, monkeypatch):
    doc = window.doc
    doc.add_edges(some_edges(doc))
    edited = doc.labels.copy()
    assert not window.save_labels()  # no file, not interactive: an error, nothing written
    assert window.errors and doc.undo_stack.isClean() is False
    assert not window.save_labels(tmp_path / "demo.ply")  # the mesh is written as OBJ only
    monkeypatch.setattr(window, "ask_mesh_path", lambda: str(tmp_path / "demo.obj"))
    assert window.save_labels_as_dialog()
    assert (tmp_path / "demo.obj").is_file() and sidecar_path(tmp_path / "demo.obj").is_file()
    assert window.mesh_key == str((tmp_path / "demo.obj").resolve()) and doc.undo_stack.isClean()
    assert window.open_path(tmp_path / "demo.obj", wait=True)
    assert np.array_equal(window.doc.labels, edited)


def test_a_labels_file_that_cannot_be_written_is_an_error_and_the_edits_stay_unsaved(window, tmp_path):
    (tmp_path / "folder").write_text("a file, not a folder")
    doc = window.doc
    doc.add_edges(some_edges(doc))
    assert not window.save_labels(tmp_path / "folder" / "demo.obj")
    assert "demo.obj" in window.errors[-1] and window.keeper.has_unsaved_edits()


# --- closing ---------------------------------------------------------------------------------------------------

def test_closing_with_unsaved_edits_asks_and_cancel_keeps_the_window(window, tmp_path, monkeypatch):
    doc = window.doc
    asked = []
    monkeypatch.setattr(window, "ask_unsaved_edits", lambda: asked.append(1) or "cancel")
    assert window.keeper.confirm_close() and not asked  # no edits: nothing to ask
    doc.add_edges(some_edges(doc))
    event = QtGui.QCloseEvent()
    window.closeEvent(event)
    assert asked and not event.isAccepted() and window.isVisible() and window.keeper.has_unsaved_edits()
    monkeypatch.setattr(window, "ask_unsaved_edits", lambda: "save")
    monkeypatch.setattr(window, "ask_mesh_path", lambda: str(tmp_path / "demo.obj"))
    assert window.keeper.confirm_close() and sidecar_path(tmp_path / "demo.obj").is_file()
    assert not window.keeper.has_unsaved_edits()


def test_the_close_question_offers_save_discard_and_cancel(window, monkeypatch):
    box = QtWidgets.QMessageBox
    asked = []
    monkeypatch.setattr(box, "question", lambda parent, title, text, buttons, default: asked.append(
        (text, buttons)) or box.Discard)
    window.interactive = True
    assert window.ask_unsaved_edits() == "discard"
    text, buttons = asked[0]
    assert "Save the seam labels" in text and buttons == box.Save | box.Discard | box.Cancel
    window.interactive = False
    assert window.ask_unsaved_edits() == "discard" and len(asked) == 1  # never blocks when not interactive


# --- restoring and kept recovery files -------------------------------------------------------------------------

def test_no_to_the_restore_offer_keeps_the_edits_for_file_recover(window, monkeypatch):
    doc = window.doc
    doc.add_edges(some_edges(doc))
    edited = doc.labels.copy()
    assert window.autosave() and recovery.recovery_path().is_file()
    monkeypatch.setattr(window, "ask_restore", lambda saved, requested: False)
    assert not window.offer_recovery()
    assert not recovery.recovery_path().exists()
    (path, kept), = kept_with(edited)
    assert kept.mesh_key == "demo:0" and "demo character" in kept.describe()
    while doc.undo_stack.canUndo():
        doc.undo_stack.undo()
    monkeypatch.setattr(window, "choose_recovery", lambda choices: next(p for p, r in choices if r.labels is not None
                                                                         and np.array_equal(r.labels, edited)))
    window.actions["recover"].trigger()
    assert np.array_equal(doc.labels, edited) and doc.undo_stack.undoText() == "restore unsaved edits"
    assert path.is_file()  # restoring never deletes it


def test_a_recovery_of_another_mesh_names_it_and_the_requested_mesh_opens(window, tmp_path, monkeypatch):
    doc = window.doc
    theirs = doc.labels | doc.mesh.topology.interior
    recovery.save_recovery("demo:0", doc.mesh, theirs)  # a crashed session's
    requested = sphere_file(tmp_path, "asked_for.obj")
    box = QtWidgets.QMessageBox
    asked = []
    monkeypatch.setattr(box, "question", lambda parent, title, text, buttons, default: asked.append(
        (text, default)) or box.No)
    window.interactive = True
    assert not window.offer_recovery(requested=requested)
    (text, default), = asked
    assert "demo character" in text and "asked_for.obj" in text and default == box.No
    assert not recovery.recovery_path().exists() and len(kept_with(theirs)) == 1


def test_opening_another_mesh_keeps_the_unsaved_edits_of_the_current_one(window, tmp_path):
    doc = window.doc
    errors = len(window.errors)
    doc.add_edges(some_edges(doc, 7))
    edited = doc.labels.copy()
    said = []
    doc.status.connect(said.append)
    try:
        assert window.open_path(sphere_file(tmp_path), wait=True)
    finally:
        doc.status.disconnect(said.append)
    assert window.keeper.flush()
    (_path, kept), = kept_with(edited)
    assert kept.mesh_key == "demo:0"
    assert any("unsaved edits of the demo character" in line and "kept" in line for line in said)
    # the edit's update, still running for the demo when the sphere opened, is dropped without an error
    assert doc.wait_idle(60000) and window.errors[errors:] == []


def test_jobs_of_a_replaced_mesh_neither_show_results_nor_fail_aloud(window):
    """A prediction or update still running when another mesh opens may run in a process that already holds the
    new mesh (and fail there): both its results and its failure are dropped."""
    doc, scheduler = window.doc, window.doc.scheduler
    assert doc.wait_idle(60000)
    errors = len(window.errors)
    update, predict = scheduler._update_generation, scheduler._predict_generation
    scheduler.send_mesh(doc.mesh)  # what Document.set_mesh does for a new mesh
    scheduler._on_update_failed(update, "seams must have shape (480,), got (11712,)")
    scheduler._on_update(update, "seams", None)  # would fail if it were not dropped
    scheduler._on_prediction(predict, "done", None)
    assert window.errors[errors:] == []


# --- the window stays live ---------------------------------------------------------------------------------------

def test_a_label_edit_renders_the_3d_view_once(window):
    """The update's seams of a label edit are the labels already shown: dropped, not rendered again. (The edit's
    UV maps, preview then refined, may each bring other added cuts, which the 3D view draws: a render each.)"""
    doc, view = window.doc, window.view3d
    doc.set_seam_source("labels")
    assert doc.wait_idle(60000)
    cut_renders, shown = [], [view._cut_edges]

    def track():  # connected after the view's own slot: did that slot draw new cuts?
        cut_renders.append(view._cut_edges is not shown[0])
        shown[0] = view._cut_edges

    doc.unwrap_changed.connect(track)
    try:
        renders, dropped = view.renders, doc.dropped_seams
        doc.add_edges(some_edges(doc, 3))
        assert doc.wait_idle(60000)
    finally:
        doc.unwrap_changed.disconnect(track)
    assert doc.dropped_seams == dropped + 1 and view.renders == renders + 1 + sum(cut_renders)
    assert np.array_equal(doc.seams, doc.labels) and doc.unwrap_seams is doc.seams


def test_throttle_calls_at_once_then_at_most_once_an_interval_with_the_newest_value(qapp):
    from graphseam_gui.responsive import Throttle

    seen = []
    throttle = Throttle(seen.append, 150, now=lambda v: v == "last")
    throttle(1)
    throttle(2)
    throttle(3)
    assert seen == [1] and throttle.pending
    assert process_events_until(lambda: not throttle.pending, 5000) and seen == [1, 3]
    throttle(4)
    throttle("last")  # shown at once
    assert seen == [1, 3, "last"] and not throttle.pending
