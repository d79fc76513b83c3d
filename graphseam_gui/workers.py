"""Background jobs: functions run in a worker process, results delivered to the UI thread by signal.

A job's function receives ``emit(kind, payload)`` to hand partial results back (e.g. seams before the unwrap is
done); its return value arrives as ``("done", value)``. Callers tag jobs with a generation number and drop results
of stale generations, so a slow job never overwrites a newer one. Why processes and not threads: the app's heavy
steps are Python/numpy code that holds the interpreter lock for tens of milliseconds at a time; on a thread they
delayed the UI thread's 0 ms render timer by 100+ ms and stalled the window for up to 0.7 s during a retrain.
"""

from __future__ import annotations

import os
import pickle
import queue
import subprocess
import sys
import threading
from multiprocessing.connection import Connection
from pathlib import Path

from PySide6 import QtCore

from .process_server import CANCEL, Ref

__all__ = ["CANCEL", "JobSignals", "ProcessJob", "ProcessWorker", "Ref"]

ROOT = Path(__file__).resolve().parents[1]


class JobSignals(QtCore.QObject):
    message = QtCore.Signal(str, object)  # kind, payload
    failed = QtCore.Signal(str)
    cancelled = QtCore.Signal()
    finished = QtCore.Signal()


class ProcessJob(QtCore.QObject):
    """The UI side of one job run by a :class:`ProcessWorker`: its ``signals`` carry what the job emits."""

    def __init__(self, job_id: int, channel: str | None, parent=None):
        super().__init__(parent)
        self.job_id = job_id
        self.channel = channel
        self.proc = None  # the child it was sent to
        self.signals = JobSignals(self)


class ProcessWorker(QtCore.QObject):
    """A long-lived child process that runs ``fn(emit, *args)`` jobs one at a time (see :mod:`.process_server`).

    Heavy pure-Python steps run there so that they never hold the UI process's interpreter lock. ``fn`` must be a
    module-level function of a Qt-free module; arguments and results are pickled. ``put(key, value)`` stores a large
    argument (the mesh) in the child once; jobs name it with ``Ref(key)``. Jobs on one ``channel`` (not None)
    supersede each other: a waiting newer job makes the child skip an older one or stop it at its next ``emit``.

    If the child dies (a crash in a native library), the jobs it held fail with a message, and the next ``submit``
    starts a new child and gives it everything ``put`` so far: the window never goes down with it.
    """

    def __init__(self, parent=None, name: str = "graphseam-worker", niceness: int = 0):
        super().__init__(parent)
        self.name = name
        self.niceness = niceness  # > 0: a background job (a retrain) yields the CPU to the window
        self._proc: subprocess.Popen | None = None
        self._outbox: queue.SimpleQueue | None = None
        self._stored: dict = {}
        self._jobs: dict[int, ProcessJob] = {}
        self._next_id = 0
        self._lock = threading.Lock()

    # --- the child ---------------------------------------------------------------------------------------------

    def start(self) -> None:
        """Start the child now (it takes about half a second to import the core); later calls do nothing.

        The child is ``python -m graphseam_gui.process_server`` talking pickles over its stdin and stdout: unlike
        ``multiprocessing``'s spawn it never re-imports the caller's main script, and it is never a fork of a
        process that runs Qt and OpenGL.
        """
        if self._proc is not None and self._proc.poll() is None:
            return
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
        proc = subprocess.Popen([sys.executable, "-m", "graphseam_gui.process_server", str(self.niceness)],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        outgoing = Connection(os.dup(proc.stdin.fileno()), readable=False)
        incoming = Connection(os.dup(proc.stdout.fileno()), writable=False)
        proc.stdin.close()
        proc.stdout.close()
        self._proc, self._outbox = proc, queue.SimpleQueue()
        for key, value in self._stored.items():
            self._outbox.put(("put", key, value))
        threading.Thread(target=self._write, args=(outgoing, self._outbox), daemon=True,
                         name=f"{self.name}-writer").start()
        threading.Thread(target=self._read, args=(incoming, proc), daemon=True, name=f"{self.name}-reader").start()

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the child to exit (killed if it has not after ``timeout`` s); returns at once, jobs still held
        fail."""
        proc, outbox = self._proc, self._outbox
        self._proc = self._outbox = None
        if proc is None:
            return
        proc.stopping = True  # its reader stays quiet when it exits
        outbox.put(("stop",))
        outbox.put(None)
        threading.Thread(target=_reap, args=(proc, timeout), daemon=True, name=f"{self.name}-reaper").start()
        self._fail_all("the background process was stopped", proc)

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    # --- jobs --------------------------------------------------------------------------------------------------

    def put(self, key: str, value) -> None:
        """Store ``value`` in the child under ``key``. Pickled here and now (1.4 ms for an 8k-face mesh): the
        writer thread must not read an object the UI thread may still be filling (lazily cached topology)."""
        data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        self._stored[key] = data
        if self._proc is not None:
            self._send(("put", key, data))

    def submit(self, fn, *args, channel: str | None = None) -> ProcessJob:
        self.start()
        with self._lock:
            self._next_id += 1
            job = ProcessJob(self._next_id, channel, self)
            job.proc = self._proc
            self._jobs[job.job_id] = job
        # dropped on the UI thread, after the job's earlier messages have been delivered there
        job.signals.finished.connect(lambda j=job.job_id: self._jobs.pop(j, None))
        self._send(("run", job.job_id, channel, fn, args))
        return job

    def cancel(self, job: ProcessJob) -> None:
        self._send(("cancel", job.job_id))

    @property
    def busy(self) -> bool:
        return bool(self._jobs)

    def wait(self, msecs: int = 30000) -> bool:
        """Process events until every job has finished (tests, benchmarks, closing the window)."""
        timer = QtCore.QElapsedTimer()
        timer.start()
        app = QtCore.QCoreApplication.instance()
        while self.busy:
            if timer.elapsed() > msecs:
                return False
            app.processEvents(QtCore.QEventLoop.AllEvents, 20)
            QtCore.QThread.msleep(2)
        return True

    # --- plumbing ----------------------------------------------------------------------------------------------

    def _send(self, msg) -> None:
        outbox = self._outbox
        if outbox is not None:
            outbox.put(msg)  # the writer thread sends it: a large put never blocks the UI thread

    @staticmethod
    def _write(conn, outbox) -> None:
        """Writer thread: queued messages -> the child, in order; ``None`` ends it."""
        while (msg := outbox.get()) is not None:
            try:
                conn.send_bytes(pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL))
            except OSError:
                break  # the child is gone: its reader fails the held jobs, the next submit starts a new one
        conn.close()

    def _read(self, conn, proc) -> None:
        """Reader thread: child messages -> the job's signals (queued to the UI thread)."""
        while True:
            try:
                msg = pickle.loads(conn.recv_bytes())
            except (EOFError, OSError):
                break
            kind, job_id = msg[0], msg[1]
            job = self._jobs.get(job_id)
            if job is None:
                continue
            try:
                if kind == "message":
                    job.signals.message.emit(msg[2], msg[3])
                elif kind == "failed":
                    job.signals.failed.emit(msg[2])
                elif kind == "cancelled":
                    job.signals.cancelled.emit()
                elif kind == "finished":
                    job.signals.finished.emit()
            except RuntimeError:  # the Qt side is gone (the app is exiting): nobody to tell
                proc.stopping = True
                break
        conn.close()
        code = proc.wait()
        if getattr(proc, "stopping", False):
            return
        if self._proc is proc:  # died on its own, not stopped
            outbox, self._proc, self._outbox = self._outbox, None, None
            outbox.put(None)
        # the jobs sent to this child (a newer child may already be running others)
        self._fail_all(f"the background process stopped unexpectedly (exit code {code}); "
                       "it restarts with the next update", proc)

    def _fail_all(self, message: str, proc: subprocess.Popen | None = None) -> None:
        """Fail the jobs held by ``proc`` (all jobs when None); each still gets its ``finished``."""
        with self._lock:
            jobs = [j for j in self._jobs.values() if proc is None or j.proc is proc]
        for job in jobs:
            job.signals.failed.emit(message)
            job.signals.finished.emit()


def _reap(proc: subprocess.Popen, timeout: float) -> None:
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:  # a job that does not reach its next emit: end it
        proc.kill()
        proc.wait()
