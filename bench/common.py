"""What every bench script shares: paths, the machine line, number formats, timing, and the one writer of results
tables.

Every table a script writes goes through :func:`write_table`, which starts the ``.md`` (and the ``.json`` beside it)
with the run's provenance: the command line, the git commit, the date, and the machine with its load average at the
end of the run. Run the scripts from the repository root as modules, ``python -m bench.NAME`` (bench/README.md maps
each script to its tables); nothing here edits ``sys.path``.

Torch-free, so the geometry benchmarks use it without importing the learning stack: :func:`machine_note` names
torch's version and threads only when torch is already imported.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import platform
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
RESULTS = BENCH / "results"
ARCHIVE = RESULTS / "archive"
"""Superseded tables, kept for the record (bench/results/archive/README.md says what replaced each)."""
BENCH_DATA = BENCH / "data"
"""Git-ignored: the built MH10000 and the experiment models the scripts train."""
DATA = ROOT.parent / "shared" / "data"
"""The shared artist meshes (absent on some machines: the scripts that need them say so and stop)."""
MAKEHUMAN = DATA / "makehuman"
PROVENANCE_MARK = "> **Provenance**"
"""The first line of every results table (tests/bench check it)."""


# --- the machine -------------------------------------------------------------------------------------------------

def machine_line() -> str:
    """What the timings ran on, for every table: processor, cores, Python, and the load average at the end.

    A load average above the core count means other work shared the machine, so the times are pessimistic; the
    benchmark's own processes count too, so on 2 cores a load of about 1-2 is a quiet machine."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    cores = os.cpu_count() or 1
    busy = " (busy: other work shared the cores, times are pessimistic)" if load[0] > cores + 0.5 else ""
    return (f"{platform.processor() or platform.machine()}, {cores} cores, Python {platform.python_version()}; "
            f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1/5/15 min) at the end of the run{busy}")


def machine_note() -> str:
    """:func:`machine_line` plus torch's version and thread count when torch is loaded, as a sentence."""
    torch = sys.modules.get("torch")
    extra = f"; torch {torch.__version__} with {torch.get_num_threads()} threads" if torch is not None else ""
    return f"{machine_line()}{extra}."


# --- numbers and tables ------------------------------------------------------------------------------------------

def pct(x, digits: int = 2) -> str:
    """``x`` (a fraction) in percent; ``"nan"`` for None, NaN or infinity."""
    return "nan" if x is None or not math.isfinite(float(x)) else f"{100 * float(x):.{digits}f}"


def num(x, digits: int = 3) -> str:
    """``x`` with ``digits`` decimals; ``"nan"`` for None, NaN or infinity."""
    return "nan" if x is None or not math.isfinite(float(x)) else f"{float(x):.{digits}f}"


def md_table(header: list, rows: list) -> str:
    """A markdown table (cells as ``str``)."""
    lines = ["| " + " | ".join(str(c) for c in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def median_s(fn, runs: int = 5, warmup: int = 1, cpu: dict | None = None, name: str | None = None):
    """``(median wall seconds, the last call's result)`` of ``fn()`` over ``runs`` timed calls after ``warmup``
    untimed ones. With ``cpu`` (a dict) and ``name``, the median process CPU seconds are stored as ``cpu[name]``:
    on shared cores CPU time is the fairer speed figure."""
    out = None
    for _ in range(warmup):
        out = fn()
    wall, used = [], []
    for _ in range(max(runs, 1)):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t)
        used.append(time.process_time() - c)
    if cpu is not None and name is not None:
        cpu[name] = statistics.median(used)
    return statistics.median(wall), out


# --- provenance and the results writer ---------------------------------------------------------------------------

def command_line(argv: list[str] | None = None) -> str:
    """How this process was started, as a shell command (``python -m bench.NAME ARGS`` for a module run)."""
    argv = list(sys.argv if argv is None else argv)
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    head = ["python", "-m", spec.name] if spec is not None and spec.name else ["python", argv[0] if argv else "?"]
    return shlex.join(head + argv[1:])


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def git_commit() -> str:
    """The short hash of HEAD, noting uncommitted changes to tracked files; ``"unknown"`` without git."""
    head = _git("rev-parse", "--short", "HEAD")
    if head is None:
        return "unknown"
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return f"{head} (with uncommitted changes)" if dirty else head


def provenance(command: str | None = None, commit: str | None = None, date: str | None = None,
               machine: str | None = None, note: str | None = None) -> dict:
    """What :func:`write_table` records: this run's command line, commit, UTC date and machine (with its load at
    the end of the run) unless given; ``note`` is printed last."""
    out = {"command": command or command_line(), "commit": commit or git_commit(),
           "date": date or datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
           "machine": machine or machine_line()}
    if note:
        out["note"] = note
    return out


def provenance_header(prov: dict) -> str:
    """The markdown block every results table starts with."""
    lines = [PROVENANCE_MARK, f"> - command: `{prov['command']}`", f"> - commit: {prov['commit']}",
             f"> - date: {prov['date']}", f"> - machine: {prov['machine']}"]
    if prov.get("note"):
        lines.append(f"> - note: {prov['note']}")
    return "\n".join(lines) + "\n"


def write_table(name: str, markdown: str, data: dict | None = None, results_dir: Path = RESULTS,
                echo: bool = True, prov: dict | None = None) -> Path:
    """Write ``results_dir/NAME.md`` (and ``NAME.json`` with the raw figures when ``data``), atomically, each
    starting with the provenance of this run (:func:`provenance`; ``prov`` to give it). A superseded table's name
    (one in bench/results/archive/) is refused: pick another ``--name``/``--out``."""
    from core.io.atomic import atomic_write_text

    results_dir = Path(results_dir)
    if (ARCHIVE / f"{name}.md").exists() and results_dir.resolve() == RESULTS.resolve():
        raise ValueError(f"bench/results/archive/{name}.md is a superseded table (bench/results/archive/README.md); "
                         f"write this run under another name")
    prov = prov or provenance()
    results_dir.mkdir(parents=True, exist_ok=True)
    path = results_dir / f"{name}.md"
    atomic_write_text(path, provenance_header(prov) + "\n" + markdown.lstrip("\n"))
    if data is not None:
        atomic_write_text(results_dir / f"{name}.json",
                          json.dumps({"provenance": prov, **data}, indent=1, default=float))
    if echo:
        print(markdown, flush=True)
    return path
