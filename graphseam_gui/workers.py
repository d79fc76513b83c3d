"""Background jobs: functions run in a worker process, results delivered to the UI thread by signal.

A job's function receives ``emit(kind, payload)`` to hand partial results back (e.g. seams before the unwrap is
done); its return value arrives as ``("done", value)``. Callers tag jobs with a generation number and drop results
of stale generations, so a slow job never overwrites a newer one. Why processes and not threads: the app's heavy
steps are Python/numpy code that holds the interpreter lock for tens of milliseconds at a time; on a thread they
delayed the UI thread's 0 ms render timer by 100+ ms and stalled the window for up to 0.7 s during a retrain.
"""

from __future__ import annotations

import atexit
import functools
import os
import pickle
import queue
import subprocess
import sys
import threading
import weakref
from multiprocessing.connection import Connection
from pathlib import Path

from PySide6 import QtCore

from .process_server import CANCEL, Ref

__all__ = ["CANCEL", "JobSignals", "ProcessJob", "ProcessWorker", "Ref", "pickled", "process_events_until"]

ROOT = Path(__file__).resolve().parents[1]


class JobSignals(QtCore.QObject):
    message = QtCore.Signal(str, object)  # kind, payload
    failed = QtCore.Signal(str)
    cancelled = QtCore.Signal()
    finished = QtCore.Signal()


class ProcessJob(QtCore.QObject):
    """The UI side of one job run by a :class:`ProcessWorker`: its ``signals`` carry what the job emits, then
    ``finished`` exactly once. Deleted (``deleteLater``) after ``finished``."""

    def __init__(self, job_id: int, channel: str | None, parent=None):
        super().__init__(parent)
        self.job_id = job_id
        self.channel = channel
        self.child: _Child | None = None  # the child it was sent to
        self.done = False  # set (under the worker's lock) when its finished is on its way: nothing follows it
        self.cancel_requested = False
        self.signals = JobSignals(self)


class _Child:
    """One child process with its outbox (what the writer thread sends it)."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.outbox: queue.SimpleQueue = queue.SimpleQueue()
        self.dead = False  # exited, or being stopped: no new job goes to it
        self.stopping = False  # stopped on purpose: its exit is not reported


_LIVE: "weakref.WeakSet[subprocess.Popen]" = weakref.WeakSet()


@atexit.register
def _kill_children() -> None:
    """No child outlives the app, even one busy with a long job when the app exits."""
    for proc in list(_LIVE):
        if proc.poll() is None:
            proc.kill()


class ProcessWorker(QtCore.QObject):
    """A long-lived child process that runs ``fn(emit, *args)`` jobs one at a time (see :mod:`.process_server`).

    Heavy pure-Python steps run there so that they never hold the UI process's interpreter lock. ``fn`` must be a
    module-level function of a Qt-free module; arguments and results are pickled (arguments at ``submit``, on the
    calling thread: an argument that cannot be pickled raises there). ``put(key, value)`` stores a large argument
    (the mesh) in the child once; jobs name it with ``Ref(key)``. Jobs on one ``channel`` (not None) supersede each
    other: a waiting newer job makes the child skip an older one or stop it at its next ``emit``.

    If the child dies (a crash in a native library), the jobs it held fail with a message, and the next ``submit``
    starts a new child and gives it everything ``put`` so far: the window never goes down with it.
    """

    def __init__(self, parent=None, name: str = "graphseam-worker", niceness: int = 0):
        super().__init__(parent)
        self.name = name
        self.niceness = niceness  # > 0: a background job (a retrain) yields the CPU to the window
        self._child: _Child | None = None
        self._stored: dict[str, bytes] = {}
        self._jobs: dict[int, ProcessJob] = {}
        self._next_id = 0
        self._lock = threading.RLock()

    # --- the child ---------------------------------------------------------------------------------------------

    def start(self) -> None:
        """Start the child now (it takes about half a second to import the core); later calls do nothing.

        The child is ``python -m graphseam_gui.process_server`` talking pickles over its stdin and stdout: unlike
        ``multiprocessing``'s spawn it never re-imports the caller's main script, and it is never a fork of a
        process that runs Qt and OpenGL.
        """
        with self._lock:
            self._live_child()

    def _live_child(self) -> _Child:
        """The running child, started if there is none (call with the lock held)."""
        child = self._child
        if child is not None and not child.dead and child.proc.poll() is None:
            return child
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
        proc = subprocess.Popen([sys.executable, "-m", "graphseam_gui.process_server", str(self.niceness)],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        _LIVE.add(proc)
        outgoing = Connection(os.dup(proc.stdin.fileno()), readable=False)
        incoming = Connection(os.dup(proc.stdout.fileno()), writable=False)
        proc.stdin.close()
        proc.stdout.close()
        child = self._child = _Child(proc)
        for key, data in self._stored.items():
            child.outbox.put(pickled(("put", key, data)))
        threading.Thread(target=_write, args=(outgoing, child.outbox), daemon=True,
                         name=f"{self.name}-writer").start()
        threading.Thread(target=self._read, args=(incoming, child), daemon=True, name=f"{self.name}-reader").start()
        return child

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the child to exit: queued jobs are dropped, a running one stops at its next step (killed if it has
        not exited after ``timeout`` s). Returns at once; the jobs it held, and those not sent yet, fail."""
        with self._lock:
            child, self._child = self._child, None
            if child is not None:
                child.dead = child.stopping = True
                child.outbox.put(pickled(("stop",)))
                child.outbox.put(None)
        if child is not None:
            threading.Thread(target=_reap, args=(child.proc, timeout), daemon=True,
                             name=f"{self.name}-reaper").start()
        self._fail_jobs_of(child, "the background process was stopped", unsent=True)

    @property
    def pid(self) -> int | None:
        child = self._child
        return None if child is None else child.proc.pid

    @property
    def process(self) -> subprocess.Popen | None:
        """The current child process (None before the first job or after ``stop``): tests watch it exit."""
        child = self._child
        return None if child is None else child.proc

    # --- jobs --------------------------------------------------------------------------------------------------

    def put(self, key: str, value) -> None:
        """Store ``value`` in the child under ``key``. Pickled here and now (1.4 ms for an 8k-face mesh): the
        writer thread must not read an object the UI thread may still be filling (lazily cached topology)."""
        self.put_pickled(key, pickled(value))

    def put_pickled(self, key: str, data: bytes) -> None:
        """:meth:`put` of a value already pickled with :func:`pickled` (one pickling for several workers)."""
        with self._lock:
            self._stored[key] = data
            if self._child is not None and not self._child.dead:
                self._child.outbox.put(pickled(("put", key, data)))

    def submit(self, fn, *args, channel: str | None = None) -> ProcessJob:
        """Queue ``fn(emit, *args)``. The job is sent when control returns to the event loop, so the caller's
        connections to ``job.signals`` exist before anything can arrive (a signal nobody is connected to yet is
        lost)."""
        frame_payload = pickled((fn, args))  # raises here if it cannot go
        with self._lock:
            self._next_id += 1
            job = ProcessJob(self._next_id, channel, self)
            self._jobs[job.job_id] = job
        # dropped on the UI thread, after the job's earlier messages have been delivered there
        job.signals.finished.connect(lambda j=job: self._forget(j))
        QtCore.QTimer.singleShot(0, functools.partial(self._dispatch, job, frame_payload))
        return job

    def _dispatch(self, job: ProcessJob, payload: bytes) -> None:
        with self._lock:
            if job.done:
                return  # stopped before it was sent
            child = job.child = self._live_child()
            child.outbox.put(pickled(("run", job.job_id, job.channel, payload)))
            if job.cancel_requested:  # cancelled before it was sent
                child.outbox.put(pickled(("cancel", job.job_id)))

    def cancel(self, job: ProcessJob) -> None:
        """Ask the job to stop: at its next cancel check (it gets ``cancelled``), or before it starts."""
        with self._lock:
            job.cancel_requested = True
            if job.child is not None and not job.child.dead and not job.done:
                job.child.outbox.put(pickled(("cancel", job.job_id)))

    @property
    def busy(self) -> bool:
        return bool(self._jobs)

    def wait(self, msecs: int = 30000) -> bool:
        """Process events until every job has finished (tests, benchmarks, closing the window)."""
        return process_events_until(lambda: not self.busy, msecs)

    # --- plumbing ----------------------------------------------------------------------------------------------

    def _forget(self, job: ProcessJob) -> None:
        self._jobs.pop(job.job_id, None)
        job.deleteLater()

    def _read(self, conn, child: _Child) -> None:
        """Reader thread: child messages -> the job's signals (queued to the UI thread)."""
        unreadable = None
        while True:
            try:
                msg = pickle.loads(conn.recv_bytes())
            except (EOFError, OSError):
                break
            except Exception as exc:  # a result this side cannot read: its job (the one running) fails
                unreadable = f"a result of the background process could not be read ({type(exc).__name__}: {exc})"
                continue
            kind, job_id = msg[0], msg[1]
            if unreadable is not None and kind == "finished":
                msg, unreadable = ("failed", job_id, unreadable), None
                self._emit(msg)
            self._emit(msg)
        conn.close()
        code = child.proc.wait()
        with self._lock:
            child.dead = True
            if self._child is child:
                self._child = None
            child.outbox.put(None)  # ends this child's writer (never a newer child's)
        if not child.stopping:
            self._fail_jobs_of(child, f"the background process stopped unexpectedly (exit code {code}); a new one "
                                      "starts with the next job")

    def _emit(self, msg) -> None:
        """One child message as the job's signal (from the reader thread; queued to the UI thread)."""
        kind, job_id = msg[0], msg[1]
        with self._lock:
            job = self._jobs.get(job_id)
            if job is None or job.done:
                return  # failed or stopped already: what it still sends is dropped
            if kind == "finished":
                job.done = True
        try:
            if kind == "message":
                job.signals.message.emit(msg[2], msg[3])
            elif kind == "failed":
                job.signals.failed.emit(msg[2])
            elif kind == "cancelled":
                job.signals.cancelled.emit()
            elif kind == "finished":
                job.signals.finished.emit()
        except RuntimeError:  # the Qt side of this job is gone (the app is exiting): drop the message
            pass

    def _fail_jobs_of(self, child: _Child, message: str, unsent: bool = False) -> None:
        """Fail the jobs ``child`` held and has not finished (and, with ``unsent``, those not sent yet); each gets
        ``failed`` then its one ``finished``."""
        with self._lock:
            jobs = [j for j in self._jobs.values()
                    if not j.done and (j.child is child or (unsent and j.child is None))]
            for job in jobs:
                job.done = True
        for job in jobs:
            try:
                job.signals.failed.emit(message)
                job.signals.finished.emit()
            except RuntimeError:
                pass


def pickled(value) -> bytes:
    """``value`` pickled on the caller's thread with the standard pickler (see process_server), as every message
    to a child is."""
    return pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)


def process_events_until(done, msecs: int) -> bool:
    """Keep the event loop running until ``done()`` is true (False after ``msecs`` ms): the one way the app, its
    tests and its benchmarks wait for background work without blocking the window."""
    timer = QtCore.QElapsedTimer()
    timer.start()
    app = QtCore.QCoreApplication.instance()
    while not done():
        if timer.elapsed() > msecs:
            return False
        app.processEvents(QtCore.QEventLoop.AllEvents, 20)
        QtCore.QThread.msleep(2)
    return True


def _write(conn, outbox) -> None:
    """Writer thread: queued frames -> the child, in order; ``None`` ends it."""
    while (data := outbox.get()) is not None:
        try:
            conn.send_bytes(data)
        except OSError:
            break  # the child is gone: its reader fails the held jobs, the next submit starts a new one
    conn.close()


def _reap(proc: subprocess.Popen, timeout: float) -> None:
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:  # a job that does not reach its next emit: end it
        proc.kill()
        proc.wait()
