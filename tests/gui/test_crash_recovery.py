"""Edits survive a crash: the real app, edited continuously, killed with SIGKILL at random moments, loses at most
the last second of edits (the autosave writes within a second of the first unsaved edit, not only after a pause)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from graphseam_gui import recovery

pytestmark = pytest.mark.gui
ROOT = Path(__file__).resolve().parents[2]
ROUNDS = 3
LOST_WINDOW_S = 1.0
STARTUP_TIMEOUT_S = 240.0


def read_log(path: Path) -> tuple[float | None, list[dict]]:
    ready, edits = None, []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut by the kill
        if "ready" in record:
            ready = record["ready"]
        else:
            edits.append(record)
    return ready, edits


def start_app(tmp_path: Path, k: int, pace: tuple[float, float]):
    """The app (tests/gui/crash_driver.py) editing the demo at ``pace`` (seconds between edits) in a home of its
    own; ``(process, log, home)``."""
    home, log = tmp_path / f"home{k}", tmp_path / f"edits{k}.jsonl"
    env = dict(os.environ, GRAPHSEAM_HOME=str(home))  # DISPLAY (pytest-xvfb) goes through
    cmd = [sys.executable, "-m", "tests.gui.crash_driver", str(log), "--seed", str(k), "--min-s", str(pace[0]),
           "--max-s", str(pace[1])]
    with open(tmp_path / f"stderr{k}.txt", "wb") as err:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                                stderr=err)
    return proc, log, home


def kill_all(procs) -> None:
    for proc in procs:
        for kill in (os.kill, os.killpg):  # the app, then its worker processes (they would exit on their own)
            try:
                kill(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        proc.wait(30)


def run_rounds(tmp_path: Path, kill_after: list[float], paces: list[tuple[float, float]]) -> list:
    """Start one app per round at once; kill each (-9) ``kill_after[k]`` s after its first edit. Returns
    ``(kill time, edits, home)`` per round."""
    apps = [start_app(tmp_path, k, pace) for k, pace in enumerate(paces)]
    due: dict[int, float] = {}
    killed: dict[int, float] = {}
    end = time.monotonic() + STARTUP_TIMEOUT_S
    try:
        while len(killed) < len(apps):
            assert time.monotonic() < end, f"the apps did not all start and edit within {STARTUP_TIMEOUT_S} s"
            for k, (proc, log, _home) in enumerate(apps):
                if k in killed:
                    continue
                assert proc.poll() is None, f"round {k}: the app exited with code {proc.returncode} before the kill"
                if k not in due and log.is_file() and read_log(log)[1]:
                    due[k] = time.monotonic() + kill_after[k]
                if k in due and time.monotonic() >= due[k]:
                    killed[k] = time.time()
                    os.kill(proc.pid, signal.SIGKILL)
            time.sleep(0.02)
    finally:
        kill_all(proc for proc, _log, _home in apps)
    return [(killed[k], read_log(log)[1], home) for k, (_proc, log, home) in enumerate(apps)]


def test_kill_9_during_continuous_editing_loses_at_most_the_last_second(tmp_path):
    rng = np.random.default_rng(20261217)
    paces = [(0.3, 0.6), (0.5, 0.9), (0.3, 0.9)][:ROUNDS]
    kill_after = [float(x) for x in rng.uniform(1.5, 6.0, ROUNDS)]
    for k, (killed_at, edits, home) in enumerate(run_rounds(tmp_path, kill_after, paces)):
        older = [e for e in edits if e["t"] < killed_at - LOST_WINDOW_S]
        assert older, f"round {k}: no edit older than {LOST_WINDOW_S} s before the kill"
        saved = recovery.load_recovery(home / "recovery" / "recovery.npz")
        assert saved is not None, f"round {k}: no recovery file after {len(edits)} edits"
        assert saved.mesh_key == "demo:0"
        lost = [e for e in older if bool(saved.labels[e["edge"]]) != e["value"]]
        assert not lost, (f"round {k}: {len(lost)} of {len(older)} edits older than {LOST_WINDOW_S} s lost "
                          f"(killed {kill_after[k]:.2f} s after the first edit): {lost}")
