"""Fixtures of the batch tests: tiny assets (noisy cubes, and the bad ones), the bundled model, the CLI in a
subprocess, and a real local Ray cluster (``ray start --head --block`` on 127.0.0.1 and a free port; the one process
this starts is stopped by its id at the end, which stops the cluster's processes)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
CLI = [sys.executable, "-c", "import sys, main; sys.exit(main.cli())"]
# Ray is the `batch` extra, which scripts/install.sh installs: the tests that need it run always (and fail, saying
# "graphseam batch needs Ray: pip install ...", where it is missing), the others need nothing more.


def run_cli(*args, timeout: float = 300, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env=cli_env(), **kwargs)


def cli_env() -> dict:
    return {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "PYTHONPATH": str(ROOT)}


def write_cube(path: Path, n: int = 5, seed: int = 0) -> Path:
    from core.io.obj import write_obj
    from tests.core.learning_meshes import uv_cube

    write_obj(path, uv_cube(n=n, noise=0.02, seed=seed, name=path.stem))
    return path


def unflattenable_obj(path: Path, scale: float = 1e150) -> Path:
    """A cube in absurd units: it loads, its features are scale-free so it predicts and post-processes, but the
    flattening's sums of squared coordinates overflow ("flattening produced non-finite UVs"), whatever the seams."""
    from tests.core.learning_meshes import uv_cube

    cube = uv_cube(n=3, noise=0.02)
    rows = [f"v {x * scale:.9g} {y * scale:.9g} {z * scale:.9g}" for x, y, z in cube.vertices]
    rows += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in cube.faces]
    path.write_text("\n".join(rows) + "\n")
    return path


def write_bad_assets(folder: Path) -> dict[str, tuple[str, ...]]:
    """``{file name: what its failure message may say}``. The unflattenable cube fails in the flattening, or, where
    the unwrap's xatlas rescue of broken shells hangs on its float32-overflowing coordinates (core/uv/rescue.py,
    being written), at the batch's per-asset timeout: either way it is recorded as failed and the batch goes on."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "garbage.obj").write_bytes(bytes(range(256)) * 8)
    (folder / "no_faces.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    unflattenable_obj(folder / "huge.obj")
    return {"garbage.obj": ("binary",), "no_faces.obj": ("no faces",),
            "huge.obj": ("flattening produced non-finite", "timed out after")}


@pytest.fixture(scope="session")
def model_dir() -> Path:
    from core.resources import bundled_model_dir

    found = bundled_model_dir()
    if not (found / "model.json").is_file():
        pytest.skip(f"needs the bundled model at {found}")
    return found


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def ray_cluster():
    """``127.0.0.1:PORT`` of a 2-CPU Ray head started for these tests."""
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="gsray")  # short: Ray's socket paths live under it
    proc = subprocess.Popen(["ray", "start", "--head", "--block", "--port", str(port), "--node-ip-address",
                             "127.0.0.1", "--num-cpus", "2", "--include-dashboard=false", "--disable-usage-stats",
                             "--object-store-memory", str(200 * 1024 * 1024), "--dashboard-agent-listen-port",
                             str(_free_port()), "--temp-dir", temp], cwd=ROOT, env=cli_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"ray start --head did not come up on port {port}")
                time.sleep(0.3)
        yield f"127.0.0.1:{port}"
    finally:
        proc.send_signal(signal.SIGTERM)  # ray start --block stops the processes it started
        try:
            proc.wait(timeout=90)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # the session this fixture created for it
            proc.wait(timeout=30)
        shutil.rmtree(temp, ignore_errors=True)
