"""The worker process the app runs its heavy steps in: results, supersession, cancel, failures, crash recovery."""

import numpy as np
import pytest
from PySide6 import QtWidgets

from graphseam_gui.workers import CANCEL, ProcessWorker, Ref
from tests.gui import worker_jobs as jobs

pytestmark = pytest.mark.gui


@pytest.fixture
def worker(qapp):
    w = ProcessWorker()
    yield w
    w.stop()


def collect(job):
    out = {"messages": [], "failed": [], "cancelled": 0, "finished": 0}
    job.signals.message.connect(lambda kind, payload: out["messages"].append((kind, payload)))
    job.signals.failed.connect(out["failed"].append)
    job.signals.cancelled.connect(lambda: out.__setitem__("cancelled", out["cancelled"] + 1))
    job.signals.finished.connect(lambda: out.__setitem__("finished", out["finished"] + 1))
    return out


def test_messages_then_result_then_finished_in_order(worker):
    job = collect(worker.submit(jobs.echo, "x", 3))
    assert worker.busy
    assert worker.wait(60000)
    assert job["messages"] == [("step", (0, "x")), ("step", (1, "x")), ("step", (2, "x")), ("done", "x")]
    assert job["finished"] == 1 and not job["failed"] and not worker.busy


def test_stored_values_are_sent_once_and_survive_a_restart(worker):
    big = np.arange(2_000_000, dtype=np.float64)  # 16 MB: sent by the writer thread, never blocking the caller
    worker.put("big", big)
    first = collect(worker.submit(jobs.length_of, Ref("big")))
    assert worker.wait(60000)
    assert first["messages"] == [("done", len(big))]
    # a crash in the child fails its job with a clear message ...
    crashed = collect(worker.submit(jobs.crash))
    assert worker.wait(60000)
    assert crashed["finished"] == 1 and "stopped unexpectedly (exit code 3)" in crashed["failed"][0]
    # ... and the next job runs in a new child that got the stored value again
    again = collect(worker.submit(jobs.length_of, Ref("big")))
    assert worker.wait(60000)
    assert again["messages"] == [("done", len(big))]


def test_a_newer_job_on_the_same_channel_supersedes_the_older(worker):
    old = collect(worker.submit(jobs.slow_steps, "old", channel="update"))
    for _ in range(5):
        QtWidgets.QApplication.processEvents()
    queued = collect(worker.submit(jobs.echo, "queued", channel="update"))
    newest = collect(worker.submit(jobs.echo, "newest", channel="update"))
    assert worker.wait(60000)
    # the running one stops at its next emit, the queued one never completes (it may start and emit once when
    # the child takes it before the newest job's message has arrived: it then stops at that emit); all three finish
    assert ("done", "old") not in old["messages"] and len(old["messages"]) < 50
    assert queued["messages"] in ([], [("step", (0, "queued"))])
    assert newest["messages"][-1] == ("done", "newest")
    assert old["finished"] == queued["finished"] == newest["finished"] == 1
    assert not (old["failed"] or queued["failed"] or newest["failed"])


def test_other_channels_are_not_superseded(worker):
    a = collect(worker.submit(jobs.echo, "a", channel="one"))
    b = collect(worker.submit(jobs.echo, "b", channel="two"))
    assert worker.wait(60000)
    assert a["messages"][-1] == ("done", "a") and b["messages"][-1] == ("done", "b")


def test_cancel_reaches_the_job(worker):
    job_handle = worker.submit(jobs.wait_for_cancel, CANCEL)
    job = collect(job_handle)
    worker.cancel(job_handle)
    assert worker.wait(60000)
    assert job["cancelled"] == 1 and job["finished"] == 1 and ("done", "not cancelled") not in job["messages"]


def test_a_failing_job_reports_and_the_child_keeps_serving(worker):
    bad = collect(worker.submit(jobs.fail))
    good = collect(worker.submit(jobs.echo, 7))
    assert worker.wait(60000)
    assert bad["failed"] == ["ValueError: a bug in a job"]
    assert good["messages"][-1] == ("done", 7)
    assert worker.pid is not None


def test_stop_fails_held_jobs_and_returns_at_once(worker):
    job = collect(worker.submit(jobs.slow_steps, "x", 500, 0.02))
    worker.stop()
    assert worker.wait(1000)
    assert job["finished"] == 1 and job["failed"] == ["the background process was stopped"]


def test_an_argument_that_cannot_be_pickled_raises_at_submit(worker):
    with pytest.raises(Exception):
        worker.submit(jobs.identity, lambda: 1)
    assert not worker.busy
    ok = collect(worker.submit(jobs.echo, "still fine"))
    assert worker.wait(60000) and ok["messages"][-1] == ("done", "still fine")


def test_an_argument_the_child_cannot_read_fails_only_that_job(worker):
    import sys
    import types

    module = types.ModuleType("graphseam_parent_only")  # exists in this process only

    class Thing:
        pass

    Thing.__module__, Thing.__qualname__ = module.__name__, "Thing"
    module.Thing = Thing
    sys.modules[module.__name__] = module
    try:
        bad = collect(worker.submit(jobs.identity, Thing()))
        good = collect(worker.submit(jobs.echo, 1))
        assert worker.wait(60000)
    finally:
        del sys.modules[module.__name__]
    assert len(bad["failed"]) == 1 and "graphseam_parent_only" in bad["failed"][0] and bad["finished"] == 1
    assert good["messages"][-1] == ("done", 1)


def test_a_finished_job_is_not_failed_by_a_later_crash(worker):
    first = collect(worker.submit(jobs.echo, "first"))
    crashed = collect(worker.submit(jobs.crash))
    assert worker.wait(60000)
    assert first["messages"][-1] == ("done", "first") and not first["failed"] and first["finished"] == 1
    assert len(crashed["failed"]) == 1 and crashed["finished"] == 1


def test_stop_drops_queued_jobs(worker, tmp_path):
    import time

    marker = tmp_path / "ran"
    collect(worker.submit(jobs.slow_steps, "x", 100, 0.02))
    queued = collect(worker.submit(jobs.touch, str(marker)))
    worker.wait(200)  # both sent
    child = worker.process
    worker.stop()
    end = time.monotonic() + 20
    while child.poll() is None and time.monotonic() < end:
        time.sleep(0.05)
    assert child.poll() is not None and not marker.exists()
    assert queued["failed"] == ["the background process was stopped"] and queued["finished"] == 1
