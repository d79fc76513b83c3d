"""The autosave of seam edits: every unsaved edit is in the recovery file within a second (no Qt here).

The window hands a :class:`Snapshot` (a copy of the labels, taken in the edit itself) to :meth:`Autosaver.note` on
every edit, undo and redo. A writer thread of its own writes the newest one ``QUIET_S`` after the last edit, and
never later than ``MAX_WAIT_S`` after the first edit not yet written: a max-wait, not only a debounce, so an artist
who never pauses for long is saved too. The timing lives on that thread, not in a Qt timer, so a busy event loop
does not delay it, and a slow or hung disk (the write ends with an fsync) never stalls the window.

The recovery file is the session's own once it wrote it (or :meth:`Autosaver.adopt`\\ ed a restored one): only then
does a clean state (labels saved, or every edit undone) remove it. A file another session left is set aside before
the first write (:func:`graphseam_gui.recovery.set_aside`), never overwritten or deleted.
"""

from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from core.mesh import Mesh

from . import recovery

QUIET_S = 0.2
MAX_WAIT_S = 0.5
"""Write at most this long after the first unsaved edit; the rest of the second is slack for the write itself."""


@dataclass(frozen=True)
class Snapshot:
    """The labels of one mesh at one moment; ``dirty``: they differ from what was saved (the undo stack is not
    clean)."""

    mesh_key: str
    mesh: Mesh
    labels: np.ndarray
    dirty: bool


class Autosaver:
    """Writes snapshots to the recovery file on its own thread; ``on_error(message)`` is called from that thread
    when a write fails (the next write tries again)."""

    def __init__(self, on_error: Callable[[str], None] | None = None, quiet_s: float = QUIET_S,
                 max_wait_s: float = MAX_WAIT_S):
        self.on_error = on_error
        self.quiet_s, self.max_wait_s = quiet_s, max_wait_s
        self.writes = 0  # snapshots written (tests and the crash driver read it)
        self._cond = threading.Condition()
        self._tasks: collections.deque = collections.deque()  # ("save", Snapshot) | ("aside", Snapshot)
        self._first = self._last = 0.0  # monotonic times of the first and last edit of the pending save
        self._urgent = False
        self._busy = False
        self._closed = False
        self._mine: Path | None = None  # the recovery file this session wrote
        self._hash: tuple[Mesh | None, str] = (None, "")
        threading.Thread(target=self._run, daemon=True, name="graphseam-autosave").start()

    # --- the window's side ---------------------------------------------------------------------------------------

    def note(self, snapshot: Snapshot) -> None:
        """The labels changed (an edit, undo, redo or save): write ``snapshot`` soon (it replaces a pending one)."""
        now = time.monotonic()
        with self._cond:
            if self._tasks and self._tasks[-1][0] == "save":
                self._tasks[-1] = ("save", snapshot)
            else:
                self._tasks.append(("save", snapshot))
                self._first = now
            self._last = now
            self._cond.notify_all()

    def set_aside(self, snapshot: Snapshot) -> None:
        """Keep ``snapshot`` (unsaved edits of a mesh being replaced or closed) as a kept recovery file, and remove
        the session's recovery file: it held these edits."""
        with self._cond:
            self._tasks = collections.deque(t for t in self._tasks if t[0] != "save")
            self._tasks.append(("aside", snapshot))
            self._cond.notify_all()

    def adopt(self, path: Path | None) -> None:
        """``path`` (a recovery file just restored into the document) is this session's now."""
        with self._cond:
            self._mine = None if path is None else Path(path)

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Write what is pending now and wait for it; False when the disk did not finish within ``timeout_s``."""
        end = time.monotonic() + timeout_s
        with self._cond:
            self._urgent = True
            self._cond.notify_all()
            while self._tasks or self._busy:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            self._urgent = False
        return True

    def close(self, timeout_s: float = 5.0) -> bool:
        """Flush, then end the thread (a write hung on the disk is left to it: it is a daemon)."""
        done = self.flush(timeout_s)
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        return done

    # --- the writer thread ---------------------------------------------------------------------------------------

    def _next_task(self):
        """The next task when it is due (None: closed); call with the condition held."""
        while True:
            if not self._tasks:
                if self._closed:
                    return None
                self._cond.wait()
                continue
            kind = self._tasks[0][0]
            due = min(self._last + self.quiet_s, self._first + self.max_wait_s)
            wait = due - time.monotonic()
            if kind == "save" and wait > 0 and not (self._urgent or self._closed):
                self._cond.wait(wait)
                continue
            self._busy = True
            return self._tasks.popleft()

    def _run(self) -> None:
        while True:
            with self._cond:
                task = self._next_task()
            if task is None:
                return
            try:
                self._write(*task)
            except Exception as exc:  # a full or failing disk: say so; the next edit tries again
                if self.on_error is not None:
                    self.on_error(f"{recovery.recovery_path()}: could not autosave the seam edits "
                                  f"({type(exc).__name__}: {exc})")
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()

    def _write(self, kind: str, snap: Snapshot) -> None:
        path = recovery.recovery_path()
        if kind == "aside":
            if snap.dirty:
                recovery.save_recovery(snap.mesh_key, snap.mesh, snap.labels, recovery.kept_path(path.parent),
                                       self._mesh_hash(snap.mesh))
            self._clear_mine(path)
        elif snap.dirty:
            if path.exists() and path != self._mine:
                recovery.set_aside(path)  # another session's edits: kept, never overwritten
            recovery.save_recovery(snap.mesh_key, snap.mesh, snap.labels, path, self._mesh_hash(snap.mesh))
            self._mine = path
        else:
            self._clear_mine(path)
        self.writes += 1

    def _clear_mine(self, path: Path) -> None:
        if self._mine == path:
            recovery.clear_recovery(path)
            self._mine = None

    def _mesh_hash(self, mesh: Mesh) -> str:
        if self._hash[0] is not mesh:
            self._hash = (mesh, recovery.edges_hash(mesh))
        return self._hash[1]


class Background:
    """``fn()`` on a daemon thread of its own, so that a hung disk cannot hang the window: poll :meth:`done`,
    then :meth:`result` (re-raises what ``fn`` raised)."""

    def __init__(self, fn: Callable[[], object]):
        self._event = threading.Event()
        self._value = self._error = None
        threading.Thread(target=self._run, args=(fn,), daemon=True, name="graphseam-io").start()

    def _run(self, fn) -> None:
        try:
            self._value = fn()
        except BaseException as exc:
            self._error = exc
        finally:
            self._event.set()

    def done(self) -> bool:
        return self._event.is_set()

    def result(self):
        if self._error is not None:
            raise self._error
        return self._value
