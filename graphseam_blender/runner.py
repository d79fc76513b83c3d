"""Running the installed ``graphseam`` from Blender: pure standard library.

Every call is ``EXECUTABLE blender ACTION ...`` in a subprocess: :func:`run_action` waits for it (predict, unwrap,
add), :class:`BackgroundRun` does not (retrain) and collects its JSON progress lines on a thread, so Blender's
interface keeps running. A failing run raises :class:`~graphseam_blender.protocol.GraphSeamCallError` with the
one line graphseam printed (``graphseam blender: error: ...``).
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import tempfile
import threading
import time

from . import protocol
from .protocol import GraphSeamCallError

HINT = "set it in Edit > Preferences > Add-ons > GraphSeam"


def command_argv(executable: str) -> list:
    """The argv prefix of the ``graphseam`` command line ``executable`` (a program on PATH, a path, or a command
    line such as ``/venv/bin/python -m ...``)."""
    try:
        argv = shlex.split(executable or "")
    except ValueError as exc:
        raise GraphSeamCallError(f"the graphseam executable {executable!r} is not a valid command line ({exc})")
    if not argv:
        raise GraphSeamCallError(f"no graphseam executable is set: {HINT}")
    program = os.path.expanduser(argv[0])
    found = shutil.which(program)
    if found is None:
        raise GraphSeamCallError(f"graphseam executable {argv[0]!r} not found: {HINT} (e.g. the path of "
                                 "`which graphseam` in the environment GraphSeam is installed in)")
    return [found] + argv[1:]


def _child_env() -> dict:
    env = dict(os.environ)
    env.pop("PYTHONHOME", None)  # Blender's own Python home must not leak into graphseam's interpreter
    return env


def _popen_flags() -> dict:
    return {"creationflags": subprocess.CREATE_NO_WINDOW} if os.name == "nt" else {}


def error_line(stderr: str, returncode: int) -> str:
    """The line that says what went wrong: graphseam's ``error:`` line, else the last line it printed."""
    lines = [line.strip() for line in (stderr or "").splitlines() if line.strip()]
    for line in reversed(lines):
        if ": error: " in line or line.startswith("error:"):
            return line
    if lines:
        return lines[-1]
    return f"graphseam exited with status {returncode} and printed nothing"


def run_action(executable: str, action: str, options: dict, mesh_doc: dict | None = None,
               timeout: float | None = None) -> dict:
    """Run ``graphseam blender ACTION`` on ``mesh_doc`` (written to a temporary exchange file) with ``options``
    as flags; returns its result document (with ``warnings``)."""
    argv = command_argv(executable)
    with tempfile.TemporaryDirectory(prefix="graphseam-blender-") as tmp:
        out = os.path.join(tmp, "result.json")
        extra = {}
        if mesh_doc is not None:
            extra["mesh"] = os.path.join(tmp, "mesh.json")
            protocol.write_json(extra["mesh"], mesh_doc)
        cmd = argv + ["blender", action] + protocol.options_argv(**extra, **options, json=out)
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=_child_env(),
                                  cwd=tmp, **_popen_flags())
        except subprocess.TimeoutExpired:
            raise GraphSeamCallError(f"graphseam blender {action} took longer than {timeout:g} s; stopped") from None
        except OSError as exc:
            raise GraphSeamCallError(f"cannot run {argv[0]} ({exc.strerror or exc}): {HINT}") from None
        if proc.returncode != 0:
            raise GraphSeamCallError(error_line(proc.stderr, proc.returncode))
        return protocol.read_result(out, action)


def version(executable: str, timeout: float = 120.0) -> dict:
    """``graphseam blender version``: the protocol version and the bundled model of the installed graphseam."""
    import json

    cmd = command_argv(executable) + ["blender", "version"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=_child_env(),
                              **_popen_flags())
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise GraphSeamCallError(f"cannot run {cmd[0]} ({exc}): {HINT}") from None
    if proc.returncode != 0:
        raise GraphSeamCallError(error_line(proc.stderr, proc.returncode))
    try:
        doc = json.loads(proc.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        raise GraphSeamCallError(f"{cmd[0]} does not speak the {protocol.PROTOCOL} protocol: {HINT}") from None
    return protocol.check_header(doc, "version", cmd[0])


class BackgroundRun:
    """``graphseam blender ACTION`` running in the background: :meth:`poll` says how it stands.

    ``progress`` is the latest progress event (a dict: ``stage``, ``done``, ``total``, ``metrics``), ``events`` all
    of them; once finished, ``state`` is ``"done"`` (``result`` holds the result document), ``"failed"``
    (``error`` holds the line to show) or ``"cancelled"``.
    """

    def __init__(self, executable: str, action: str, options: dict):
        self.action = action
        self.tmp = tempfile.mkdtemp(prefix="graphseam-blender-")
        self.out = os.path.join(self.tmp, "result.json")
        cmd = command_argv(executable) + ["blender", action] + protocol.options_argv(**options, json=self.out)
        self.started = time.monotonic()
        self.state, self.result, self.error, self.progress = "running", None, None, None
        self.events: list = []
        self._stderr: list = []
        self._cancelled = False
        try:
            self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                         env=_child_env(), cwd=self.tmp, **_popen_flags())
        except OSError as exc:
            shutil.rmtree(self.tmp, ignore_errors=True)
            raise GraphSeamCallError(f"cannot run {cmd[0]} ({exc.strerror or exc}): {HINT}") from None
        self._readers = [threading.Thread(target=self._read_stdout, daemon=True),
                         threading.Thread(target=self._read_stderr, daemon=True)]
        for t in self._readers:
            t.start()

    def _read_stdout(self) -> None:
        for line in self.proc.stdout:
            event = protocol.progress_event(line)
            if event is not None:
                self.events.append(event)
                self.progress = event

    def _read_stderr(self) -> None:
        for line in self.proc.stderr:
            self._stderr.append(line)
            del self._stderr[:-50]

    @property
    def seconds(self) -> float:
        return time.monotonic() - self.started

    def poll(self) -> str:
        """``"running"`` or the final state (see the class)."""
        if self.state != "running" or self.proc.poll() is None:
            return self.state
        for t in self._readers:
            t.join(timeout=5)
        code = self.proc.returncode
        if self._cancelled or code == 130:
            self.state = "cancelled"
        elif code != 0:
            self.state, self.error = "failed", error_line("".join(self._stderr), code)
        else:
            try:
                self.result, self.state = protocol.read_result(self.out, self.action), "done"
            except GraphSeamCallError as exc:
                self.state, self.error = "failed", str(exc)
        shutil.rmtree(self.tmp, ignore_errors=True)
        return self.state

    def wait(self, interval: float = 0.2, on_progress=None) -> str:
        """Poll until finished, calling ``on_progress(self)`` on every new event."""
        seen = 0
        while self.poll() == "running":
            if on_progress is not None and len(self.events) != seen:
                seen = len(self.events)
                on_progress(self)
            time.sleep(interval)
        return self.state

    def cancel(self) -> None:
        """Ask the run to stop (graphseam stops after the current epoch and saves nothing)."""
        if self.proc.poll() is None:
            self._cancelled = True
            self.proc.terminate()


def status_text(run: BackgroundRun, width: int = 20) -> str:
    """One status-bar line for a background retrain: a bar, the epoch, the latest losses and the time left."""
    event = run.progress or {}
    metrics = event.get("metrics") or {}
    done, total = event.get("done") or 0, event.get("total")
    if event.get("stage") != "train":
        what = "loading the style set" if event.get("stage") == "load" else "starting"
        return f"GraphSeam retrain: {what}... ({run.seconds:.0f} s)"
    fraction = done / total if total else 0.0
    left = metrics.get("left_s")
    if left is not None:
        fraction = max(fraction, run.seconds / max(run.seconds + float(left), 1e-9))
    filled = int(round(min(fraction, 1.0) * width))
    parts = [f"GraphSeam retrain [{'#' * filled}{'-' * (width - filled)}] epoch {done}" + (f"/{total}" if total else "")]
    for key, label in (("loss", "loss"), ("val_loss", "val loss"), ("val_f1", "val F1")):
        if metrics.get(key) is not None:
            parts.append(f"{label} {float(metrics[key]):.3f}")
    if left is not None:
        parts.append(f"at most {float(left):.0f} s left")
    return " | ".join(parts)
