"""The demo-family recipe (scripts/train_demo_model.py, the bundled model until 2026-12-17) and the bench that
compares recipes with it (bench.bench_default_model)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bench import bench_default_model
from core.learn.config import TrainConfig
from scripts.train_demo_model import DEFAULT_CONFIG, demo_splits

ROOT = Path(__file__).resolve().parents[2]


def test_the_demo_recipe_is_the_named_core_recipe():
    """``core.learn.recipes.demo()`` is what ``scripts/demo_model_config.json`` trains (one recipe, two readers: the
    script and ``graphseam train --recipe demo``)."""
    from core.learn import recipes

    recipe = json.loads(DEFAULT_CONFIG.read_text())
    assert TrainConfig.from_dict(recipe["train"]) == recipes.recipe("demo")


def test_a_recipe_trains_tunes_and_measures_end_to_end():
    recipe = bench_default_model.tuned_recipe(hidden=8, layers=1, epochs=2)
    recipe["demo"] = {"seed": 5, "train": 2, "val": 1, "test": 1}
    logs = []
    result = bench_default_model.measure("tiny", recipe, log=logs.append)  # scripts/train_demo_model's training
    assert result["epochs"] == 2 and any(line.startswith("best epoch") for line in logs)
    assert (result["tuned_key"] is None) == any("carries none" in line for line in logs)
    assert [m.name for m, _ in demo_splits(recipe["demo"])[2]] == result["test_meshes"]
    for which in ("raw", "defaults"):
        f = result[which]
        assert 0.0 <= f["tpr"] <= 1.0 and 0.0 <= f["fpr"] <= 1.0 and np.isfinite(f["area_distortion"])
        assert f["shells"] >= 1
    assert result["labels"]["shells"] >= 1 and result["predict_ms"] > 0
    assert ("tuned" in result) == (result["tuned_key"] is not None)
    rows = [bench_default_model.row(result, w) for w in ("raw", "defaults", "tuned")]
    assert all(len(r) == 8 for r in rows)


@pytest.mark.parametrize("name", list(bench_default_model.RECIPES))
def test_every_benchmarked_recipe_is_a_valid_fixed_epoch_config(name):
    recipe = bench_default_model.RECIPES[name]
    config = TrainConfig.from_dict(recipe["train"])
    assert config.max_seconds is None  # fixed epochs: the bundled model must be reproducible
    assert recipe["demo"] == bench_default_model.BUNDLED_2026_12["demo"]


