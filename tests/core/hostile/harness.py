"""Running the ``graphseam`` command line on hostile inputs in a subprocess, bounded in memory and time.

:func:`run_batch` starts one interpreter (under ``RLIMIT_AS``, optionally as another user) that runs many command
lines through ``main.cli`` one after the other, each under an alarm, and reports for each its exit status, what it
printed on stderr, its wall time and whether a traceback escaped. One interpreter for many cases keeps the suite
fast on a 2-core machine (starting Python with numpy, scipy and torch costs seconds); a case that escapes as an
exception or outlives its alarm is reported, never hidden. :func:`assert_clean_error` is the property every
hostile case must have: exit status 2, one line on stderr that names the problem, no traceback.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
MEMORY_LIMIT = 2 << 30
"""Address space of every command-line subprocess (``RLIMIT_AS``): 2 GiB."""
CASE_SECONDS = 20
"""Alarm per command line."""

DRIVER = r"""
import io, json, resource, signal, sys, time, traceback, contextlib
sys.path.insert(0, sys.argv[1])
import main

class Alarm(BaseException):
    pass

def on_alarm(*_):
    raise Alarm()

signal.signal(signal.SIGALRM, on_alarm)
cases = json.loads(sys.stdin.read())
out = []
for case in cases:
    drop = case.get("drop")
    if drop:  # from here on: another user and a file-size limit (the modules the cases need are loaded)
        import os
        if drop.get("file_size"):
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
            resource.setrlimit(resource.RLIMIT_FSIZE, (drop["file_size"], drop["file_size"]))
        if drop.get("uid") is not None:
            os.setgroups([])
            os.setgid(drop["uid"])
            os.setuid(drop["uid"])
    err, std = io.StringIO(), io.StringIO()
    t = time.perf_counter()
    result = {"name": case["name"], "traceback": None, "timed_out": False, "rc": None}
    signal.alarm(int(case["seconds"]))
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
            result["rc"] = main.cli(case["argv"])
    except Alarm:
        result["timed_out"] = True
    except SystemExit as exc:
        result["rc"] = exc.code
    except BaseException:
        result["traceback"] = traceback.format_exc()
    finally:
        signal.alarm(0)
    result.update(seconds=time.perf_counter() - t, stderr=err.getvalue(), stdout=std.getvalue()[-2000:],
                  max_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    out.append(result)
print("\n" + json.dumps(out))
"""


def limits(memory: int = MEMORY_LIMIT):
    """A ``preexec_fn``: cap the address space, no core files."""
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    return apply


def child_env() -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PYTHONDONTWRITEBYTECODE="1")
    env.pop("PYTHONPATH", None)
    return env


def run_batch(cases: list[tuple[str, list[str]]], seconds: int = CASE_SECONDS, memory: int = MEMORY_LIMIT,
              drop_before: str | None = None, user: int | None = None, file_size: int | None = None,
              cwd: Path = ROOT) -> dict[str, dict]:
    """``{name: result}`` of running every ``(name, argv)`` command line in one bounded subprocess. From the case
    named ``drop_before`` on, the subprocess runs as ``user`` (a uid; the interpreter and its modules, loaded by
    the cases before, stay usable) and under a ``file_size`` limit (``RLIMIT_FSIZE``)."""
    payload = json.dumps([{"name": n, "argv": [str(a) for a in argv], "seconds": seconds,
                           **({"drop": {"uid": user, "file_size": file_size}} if n == drop_before else {})}
                          for n, argv in cases])
    proc = subprocess.run([sys.executable, "-c", DRIVER, str(ROOT)], input=payload, capture_output=True, text=True,
                          cwd=cwd, env=child_env(), timeout=seconds * len(cases) + 120, preexec_fn=limits(memory))
    lines = proc.stdout.strip().splitlines()
    assert proc.returncode == 0 and lines, f"the driver failed (rc {proc.returncode}): {proc.stderr[-3000:]}"
    return {r["name"]: r for r in json.loads(lines[-1])}


def assert_clean_error(result: dict, *fragments: str, max_seconds: float = CASE_SECONDS) -> str:
    """Exit status 2, exactly one line on stderr (``graphseam <cmd>: error: ...``) holding every fragment, no
    traceback, no timeout, within ``max_seconds``. Returns the line."""
    assert result["traceback"] is None, f"{result['name']}: traceback\n{result['traceback']}"
    assert not result["timed_out"], f"{result['name']}: still running after its alarm"
    lines = [line for line in result["stderr"].splitlines() if not line.startswith("warning: ")]
    assert result["rc"] == 2, f"{result['name']}: exit status {result['rc']}, stderr {result['stderr'][-2000:]!r}"
    assert len(lines) == 1, f"{result['name']}: {len(lines)} lines on stderr: {result['stderr'][-2000:]!r}"
    line = lines[0]
    assert line.startswith("graphseam ") and ": error: " in line, line
    assert "Traceback" not in result["stderr"] and "out of memory" not in line, line
    for fragment in fragments:
        assert fragment in line, f"{result['name']}: {fragment!r} not in {line!r}"
    assert result["seconds"] <= max_seconds, f"{result['name']}: took {result['seconds']:.1f} s"
    return line
