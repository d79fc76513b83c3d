"""``graphseam batch`` in its default mode (Ray started in-process, 2 workers) on tiny assets with bad ones among
them: each bad one recorded as failed with its message, the rest done, the summary written, nothing partial left;
a rerun finds nothing to do and writes nothing."""

from __future__ import annotations

import json

from core.batch.assets import partial_files
from core.batch.manifest import read_manifest
from tests.core.batch.conftest import run_cli, write_bad_assets, write_cube
from tests.core.batch.test_units import read_png


def test_in_process_batch_with_bad_assets_then_a_rerun(tmp_path, model_dir):
    assets = tmp_path / "assets"
    for i in range(4):
        write_cube(assets / f"cube_{i}.obj", n=4, seed=i)
    bad = write_bad_assets(assets / "bad")
    out = tmp_path / "out"
    proc = run_cli("batch", assets, "--model", model_dir, "--out", out, "--workers", "2", "--timeout", "30",
                   timeout=600)
    assert proc.returncode == 1, proc.stderr[-3000:]  # 1: some assets failed
    assert "7 assets: 4 done, 3 failed" in proc.stdout and "Traceback" not in proc.stderr
    rows = {r["name"]: r for r in read_manifest(out / "manifest.sqlite")}
    assert sorted(rows) == sorted([f"cube_{i}" for i in range(4)] + [f[:-4] for f in bad])
    for name, expected in bad.items():
        row = rows[name[:-4]]
        assert row["status"] == "failed" and row["attempts"] == 2, row
        assert str(assets / "bad" / name) in row["error"] and any(e in row["error"] for e in expected), row["error"]
        assert not (out / "maps" / f"{name[:-4]}.obj").exists()
    for i in range(4):
        row = rows[f"cube_{i}"]
        assert row["status"] == "done" and row["writes"] == 1 and row["error"] is None
        assert {"load", "predict", "postprocess", "unwrap", "export", "task"} <= set(row["seconds"])
        report = json.loads((out / row["outputs"]["report"]).read_text())
        assert report["shells"] >= 1 and report["flips"] == 0 and "against_labels" in report
        assert (out / row["outputs"]["map"]).read_text().count("\nvt ") > 0
        assert read_png((out / row["outputs"]["thumbnail"]).read_bytes()).shape == (256, 256, 3)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["batch"]["done"] == 4 and summary["batch"]["failed"] == 3 and summary["batch"]["retried"] == 3
    assert summary["batch"]["ray"]["address"] == "in-process" and len(summary["workers"]) >= 2
    assert len((out / "summary.csv").read_text().splitlines()) == 8
    page = (out / "summary.html").read_text()
    assert all(f'thumbs/cube_{i}.png' in page for i in range(4)) and "huge" in page
    assert partial_files(out) == []

    stamps = {p: p.stat().st_mtime_ns for p in (out / "maps").iterdir()}
    again = run_cli("batch", assets, "--model", model_dir, "--out", out, "--workers", "2", "--timeout", "30",
                    timeout=200)
    assert "7 assets: 0 done, 0 failed, 7 skipped" in again.stdout, again.stdout + again.stderr[-2000:]
    assert {p: p.stat().st_mtime_ns for p in (out / "maps").iterdir()} == stamps
    assert all(r["writes"] == 1 for r in read_manifest(out / "manifest.sqlite") if r["status"] == "done")
    assert partial_files(out) == []
