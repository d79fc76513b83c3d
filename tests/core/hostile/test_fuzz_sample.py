"""A small sample of the loader fuzz (``bench.hostile_fuzz``; the 10,000-case run is ``python -m
bench.bench_hostile``): mutated real files from ../shared/data, loaded in workers capped at 2 GiB, never end in a
traceback, a refused allocation or a hang."""

from __future__ import annotations

import pytest

from tests.conftest import require_data


def test_three_hundred_mutated_real_files_load_or_fail_cleanly():
    require_data("godot_demo_projects", "originals")
    from bench.hostile_fuzz import run_fuzz

    summary = run_fuzz(300, workers=2, seed=20240601)
    counts = summary["counts"]
    assert sum(c["cases"] for c in counts.values()) == 300 and all(c["cases"] == 75 for c in counts.values())
    bad = {fmt: {o: c[o] for o in ("memory", "traceback", "hang") if c[o]} for fmt, c in counts.items()}
    assert not any(bad.values()), f"{bad}: {summary['findings']}"
    assert summary["peak_rss_mb"] < 2048
    assert all(c["loaded"] > 0 for c in counts.values()), counts  # the mutations leave some files readable


@pytest.mark.parametrize("fmt", ["obj", "ply", "gltf", "glb"])
def test_every_format_has_real_seeds(fmt, tmp_path):
    require_data("godot_demo_projects", "originals")
    from bench.hostile_fuzz import prepare_seeds

    seeds = [s for s in prepare_seeds(tmp_path) if s["format"] == fmt]
    assert seeds and all(s["path"] for s in seeds)
