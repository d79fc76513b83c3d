"""The child side of :class:`graphseam_gui.workers.ProcessWorker`: a process that runs the app's heavy jobs.

Post-processing, unwrapping and retraining are pure Python/numpy work that holds the interpreter lock for long
stretches; on a thread they starve the UI thread (a 0 ms render timer fired 100+ ms late while the Distortion Steiner
Tree ran). In this process they cannot. No Qt here: the child imports only what its jobs import.

Messages from the parent (tuples pickled with the standard pickler over a pipe; not ``Connection.send``, whose
pickler lets torch share tensors through a socket handshake that only ``multiprocessing``'s own children pass):

- ``("put", key, pickled)``: keep the value (e.g. the mesh) so later jobs can name it by :class:`Ref`;
- ``("run", job_id, channel, pickled (fn, args))``: run ``fn(emit, *args)``; :class:`Ref` and :data:`CANCEL`
  arguments are replaced by the stored value and by the job's :class:`~core.progress.CancelToken`. The payload is
  unpickled inside the job, so one that cannot be read here fails that job, with a message, and nothing else;
- ``("cancel", job_id)``; ``("stop",)``: queued jobs are dropped, a running one stops at its next ``emit``.

Messages back: ``("message", job_id, kind, payload)`` for each ``emit`` and ``("message", job_id, "done", value)``
for the return value, ``("failed", job_id, text)``, ``("cancelled", job_id)``, and ``("finished", job_id)`` last
for every job, also a skipped one. A job is skipped (or stopped at its next ``emit``) when a newer job on the same channel (not None) is waiting:
a dragged slider only ever computes its latest value.
"""

from __future__ import annotations

import collections
import os
import pickle
import sys
import threading
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection

from core.errors import GraphSeamError
from core.progress import Cancelled, CancelToken


@dataclass(frozen=True)
class Ref:
    """An argument that stands for the value the parent stored under ``key`` with ``put``."""

    key: str


class _CancelArgument:
    def __repr__(self) -> str:
        return "CANCEL"

    def __reduce__(self):
        return "CANCEL"  # pickles as the module attribute: one instance per process


CANCEL = _CancelArgument()
"""An argument that stands for the job's cancel token (set by the parent's ``cancel(job_id)``)."""


class Superseded(BaseException):
    """A newer job on the same channel is waiting (or the worker is stopping): this one's results would be dropped
    anyway. A BaseException, so a job's own ``except Exception`` cannot swallow it."""


class _Broken:
    """A stored value that could not be unpickled here: jobs that name it fail with ``message``."""

    def __init__(self, message: str):
        self.message = message


class _Inbox:
    """Messages from the parent, read by a thread of their own so a large ``put`` never waits for a job."""

    def __init__(self, conn):
        self.conn = conn
        self.items: collections.deque = collections.deque()
        self.ready = threading.Condition()
        self.cancels: dict[int, CancelToken] = {}
        self.stopping = False
        threading.Thread(target=self._read, daemon=True, name="graphseam-inbox").start()

    def _read(self) -> None:
        while True:
            try:
                msg = pickle.loads(self.conn.recv_bytes())  # plain tuples; job payloads stay bytes until run
            except (EOFError, OSError):
                msg = ("stop",)
            except Exception as exc:  # a message this side cannot read: say so, keep reading
                print(f"graphseam worker: unreadable message ({type(exc).__name__}: {exc})", file=sys.stderr)
                continue
            with self.ready:
                if msg[0] == "cancel":  # also before the job started: it will not run then
                    self.token(msg[1]).cancel()
                elif msg[0] == "stop":  # queued jobs are not run; a running one stops at its next emit
                    self.stopping = True
                    self.items = collections.deque(m for m in self.items if m[0] != "run")
                    self.items.append(msg)
                else:
                    self.items.append(msg)
                self.ready.notify()
            if msg[0] == "stop":
                return

    def token(self, job_id: int) -> CancelToken:
        with self.ready:
            return self.cancels.setdefault(job_id, CancelToken())

    def next(self):
        with self.ready:
            while not self.items:
                self.ready.wait()
            return self.items.popleft()

    def superseded(self, channel: str | None) -> bool:
        """The running job on ``channel`` should stop: a newer one waits there, or the worker is stopping."""
        with self.ready:
            if self.stopping:
                return True
            return channel is not None and any(m[0] == "run" and m[2] == channel for m in self.items)


def _resolve(args, store: dict, token: CancelToken) -> tuple:
    out = []
    for a in args:
        if isinstance(a, Ref):
            value = store.get(a.key)
            if value is None:
                raise GraphSeamError(f"the worker holds no {a.key!r} (it was never sent)")
            if isinstance(value, _Broken):
                raise GraphSeamError(value.message)
            out.append(value)
        else:
            out.append(token if a is CANCEL else a)
    return tuple(out)


def serve(incoming, outgoing) -> None:
    """The child's main loop: jobs from ``incoming``, results to ``outgoing`` (two one-way connections)."""
    inbox = _Inbox(incoming)
    store: dict = {}
    send_lock = threading.Lock()

    def send(msg) -> None:
        data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)  # may raise: the caller reports it
        try:
            with send_lock:
                outgoing.send_bytes(data)
        except OSError:  # the parent is gone: nobody wants the result
            os._exit(0)

    while True:
        msg = inbox.next()
        if msg[0] == "stop":
            return
        if msg[0] == "put":
            try:
                store[msg[1]] = pickle.loads(msg[2])
            except Exception as exc:
                store[msg[1]] = _Broken(f"the worker could not read {msg[1]!r} ({type(exc).__name__}: {exc})")
            continue
        _, job_id, channel, payload = msg
        try:
            if inbox.superseded(channel):
                continue
            token = inbox.token(job_id)
            token.raise_if_cancelled()
            fn, args = pickle.loads(payload)
            args = _resolve(args, store, token)

            def emit(kind, payload, job_id=job_id, channel=channel):
                send(("message", job_id, kind, payload))
                if inbox.superseded(channel):
                    raise Superseded

            value = fn(emit, *args)
            send(("message", job_id, "done", value))
        except Superseded:
            pass
        except Cancelled:
            send(("cancelled", job_id))
        except GraphSeamError as exc:
            send(("failed", job_id, str(exc)))
        except Exception as exc:  # a bug in a job must not end the process; say what happened
            traceback.print_exc(file=sys.stderr)
            send(("failed", job_id, f"{type(exc).__name__}: {exc}"))
        finally:
            with inbox.ready:
                inbox.cancels.pop(job_id, None)
            send(("finished", job_id))


def main() -> None:
    """``python -m graphseam_gui.process_server [NICENESS]``: the protocol runs over stdin/stdout, so ``print``
    goes to stderr."""
    niceness = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    if niceness and hasattr(os, "nice"):
        os.nice(niceness)
    incoming = Connection(os.dup(0), writable=False)
    outgoing = Connection(os.dup(1), readable=False)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    serve(incoming, outgoing)


if __name__ == "__main__":
    # run the imported module, not this __main__ copy: the parent pickles graphseam_gui.process_server.Ref
    from graphseam_gui.process_server import main as _main

    _main()
