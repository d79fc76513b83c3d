"""``graphseam batch --address`` on a real local Ray cluster (``ray start --head`` on 127.0.0.1): kill -9 a worker
mid-batch and the batch still completes, no asset lost, none written twice, nothing partial left; a rerun finds
nothing to do and a changed input is redone alone; the per-asset timeout and memory limit record the asset as
failed with their message."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest

from core.batch.assets import partial_files
from core.batch.manifest import read_manifest
from tests.core.batch.conftest import CLI, ROOT, cli_env, run_cli, write_cube


def _ray_worker_pid(out) -> int | None:
    """The pid of a worker that is on an asset now, once some asset is done (from the manifest)."""
    try:
        rows = read_manifest(out / "manifest.sqlite")
    except Exception:  # not created yet, or being written
        return None
    if not any(r["status"] == "done" for r in rows):
        return None
    for row in rows:
        if row["status"] == "running" and row["worker"]:
            pid = int(row["worker"].rsplit(":", 1)[1])
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as fh:
                    if fh.read().startswith(b"ray::"):  # a Ray worker process, never anything else
                        return pid
            except OSError:
                pass
    return None


def test_kill_a_worker_mid_batch_then_rerun(tmp_path, model_dir, ray_cluster):
    assets = tmp_path / "assets"
    for i in range(8):
        write_cube(assets / f"cube_{i}.obj", n=6, seed=i)
    out = tmp_path / "out"
    args = ["batch", str(assets), "--model", str(model_dir), "--out", str(out), "--address", ray_cluster,
            "--workers", "2"]
    proc = subprocess.Popen([*CLI, *args], cwd=ROOT, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    killed, deadline = None, time.monotonic() + 300
    while killed is None and proc.poll() is None and time.monotonic() < deadline:
        pid = _ray_worker_pid(out)
        if pid is not None:
            os.kill(pid, signal.SIGKILL)
            killed = pid
        time.sleep(0.05)
    stdout, stderr = proc.communicate(timeout=400)
    assert killed is not None, "no worker was seen on an asset: " + stdout + stderr[-2000:]
    assert proc.returncode == 0, stdout + stderr[-3000:]
    assert "8 assets: 8 done, 0 failed" in stdout, stdout
    rows = read_manifest(out / "manifest.sqlite")
    assert len(rows) == 8 and all(r["status"] == "done" and r["writes"] == 1 for r in rows), rows
    summary = json.loads((out / "summary.json").read_text())["batch"]
    assert summary["workers_lost"] >= 1 and summary["retried"] >= 1 and summary["ray"]["address"] == ray_cluster
    assert any(r["attempts"] == 2 for r in rows)
    assert sorted(p.name for p in (out / "maps").iterdir()) == [f"cube_{i}.obj" for i in range(8)]
    assert partial_files(out) == []

    again = run_cli(*args, timeout=200)
    assert again.returncode == 0 and "8 assets: 0 done, 0 failed, 8 skipped" in again.stdout, again.stdout
    write_cube(assets / "cube_3.obj", n=6, seed=99)  # changed: redone, alone
    changed = run_cli(*args, timeout=300)
    assert changed.returncode == 0 and "8 assets: 1 done, 0 failed, 7 skipped" in changed.stdout, changed.stdout
    rows = {r["name"]: r for r in read_manifest(out / "manifest.sqlite")}
    assert all(r["writes"] == 1 and r["status"] == "done" for r in rows.values())
    assert rows["cube_3"]["run_id"] != rows["cube_0"]["run_id"]
    assert partial_files(out) == []


@pytest.mark.parametrize("limit, message", [(["--timeout", "0.001"], "timed out after 0.001 s"),
                                            (["--memory-limit", "50"], "exceeded the memory limit of 50 MB")])
def test_timeout_and_memory_limit(tmp_path, model_dir, ray_cluster, limit, message):
    cube = write_cube(tmp_path / "cube.obj", n=3)
    out = tmp_path / "out"
    proc = run_cli("batch", cube, "--model", model_dir, "--out", out, "--address", ray_cluster, "--retries", "0",
                   *limit, timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr[-3000:]
    (row,) = read_manifest(out / "manifest.sqlite")
    assert row["status"] == "failed" and str(cube) in row["error"] and message in row["error"], row["error"]
    assert partial_files(out) == [] and not any((out / "maps").iterdir())
