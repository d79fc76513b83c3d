"""A display for the GUI benchmarks: without one, the benchmark re-runs itself under ``xvfb-run``."""

from __future__ import annotations

import os
import shutil
import sys


def ensure_display(module: str) -> None:
    """Re-run ``python -m module ARGS`` (this process's arguments, in the same folder) under ``xvfb-run`` when
    there is no display; return at once when there is one, or in the re-run child."""
    if os.environ.get("DISPLAY") or os.environ.get("GRAPHSEAM_BENCH_CHILD"):
        return
    if shutil.which("xvfb-run") is None:
        sys.exit(f"{module.rsplit('.', 1)[-1]} needs a display or xvfb-run")
    os.environ["GRAPHSEAM_BENCH_CHILD"] = "1"
    os.execvp("xvfb-run", ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", sys.executable, "-m", module,
                           *sys.argv[1:]])
