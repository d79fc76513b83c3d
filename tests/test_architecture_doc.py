"""docs/architecture.md's package diagram is the one the code draws today (scripts/architecture.py)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_architecture_diagram_is_current():
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "architecture.py"), "--check"], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
