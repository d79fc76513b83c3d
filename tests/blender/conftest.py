"""The Blender-as-a-module venv (scripts/blender_env.sh) and the add-on zip, built once per test session."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VENV = Path(os.environ.get("GRAPHSEAM_BLENDER_VENV", ROOT / ".venv-blender"))


def graphseam_argv() -> list:
    """The ``graphseam`` command line of this checkout, in this interpreter: the console script's own code, with
    the checkout first on the path (the Blender process itself must not have it there, so that it imports the
    add-on from the installed zip)."""
    code = f"import sys; sys.path.insert(0, {str(ROOT)!r}); import main; sys.exit(main.cli())"
    return [sys.executable, "-c", code]


@pytest.fixture(scope="session")
def blender_python() -> Path:
    """The venv's python that imports bpy, created by scripts/blender_env.sh when missing (about a minute). Where
    bpy cannot be installed at all (no package index), the Blender tests skip saying so; in CI they fail."""
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "blender_env.sh"), str(VENV)], capture_output=True,
                          text=True, timeout=1200)
    if proc.returncode != 0:
        why = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        message = "the bpy venv could not be created (scripts/blender_env.sh): " + " | ".join(why)
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    python = Path(proc.stdout.strip().splitlines()[-1])  # not resolved: the venv is the symlink, not its target
    return python if python.is_absolute() else ROOT / python


@pytest.fixture(scope="session")
def addon_zip(tmp_path_factory) -> Path:
    """The add-on zip, built by the one command ``graphseam blender-addon --out ...``."""
    out = tmp_path_factory.mktemp("addon") / "graphseam.zip"
    subprocess.run(graphseam_argv() + ["blender-addon", "--out", str(out)], cwd=ROOT, check=True,
                   capture_output=True, timeout=120)
    return out
