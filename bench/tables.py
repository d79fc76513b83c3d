"""What every benchmark script shares: where results go, how a table is written, how a step is timed.

Torch-free, so the geometry benchmarks can use it without importing the learning stack.
"""

from __future__ import annotations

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
