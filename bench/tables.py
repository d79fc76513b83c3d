"""What every benchmark script shares: where results go, how a table is written, how a step is timed.

Torch-free, so the geometry benchmarks can use it without importing the learning stack.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
RESULTS = ROOT / "bench" / "results"


def write_table(name: str, text: str, results_dir: Path = RESULTS, echo: bool = True) -> Path:
    """Write ``results_dir/<name>.md`` atomically (and print it when ``echo``)."""
    from core.io.atomic import atomic_write_text

    results_dir = Path(results_dir)
    results_dir.mkdir(parents=True, exist_ok=True)
    path = results_dir / f"{name}.md"
    atomic_write_text(path, text)
    if echo:
        print(text)
    return path


def median_seconds(fn, runs: int = 5, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``runs`` calls after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def machine_line() -> str:
    """What the timings ran on, for every table: processor, cores, Python, and the load average at the end.

    A load average above the core count means other work shared the machine, so the times are pessimistic; the
    benchmark's own processes count too, so on 2 cores a load of about 1-2 is a quiet machine."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    cores = os.cpu_count() or 1
    busy = " (busy: other work shared the cores, times are pessimistic)" if load[0] > cores + 0.5 else ""
    return (f"{platform.processor() or platform.machine()}, {cores} cores, Python {platform.python_version()}; "
            f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1/5/15 min) at the end of the run{busy}")
