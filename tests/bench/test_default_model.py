"""The bundled default model: what scripts/train_default_model.py promises, and the bench that chose its recipe."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bench import bench_default_model
from core.learn.checkpoint import load_model
from core.learn.config import TrainConfig
from core.seams import tuning as pp_tuning
from scripts.train_default_model import DEFAULT_CONFIG, demo_splits

ROOT = Path(__file__).resolve().parents[2]

BUNDLED = ROOT / "resources" / "models" / "default"


def test_the_bundled_model_is_the_one_its_recipe_describes():
    recipe = json.loads(DEFAULT_CONFIG.read_text())
    model = load_model(BUNDLED)
    assert model.metadata["recipe"] == recipe
    assert TrainConfig.from_dict(model.metadata["train_config"]) == TrainConfig.from_dict(recipe["train"])
    _, val, test = demo_splits(recipe["demo"])
    assert model.metadata["test_meshes"] == [m.name for m, _ in test]
    assert model.metadata["val_meshes"] == [m.name for m, _ in val]
    if recipe.get("tune"):  # the settings the app opens on were chosen on the validation creatures
        assert pp_tuning.carried_params(model) is not None
        assert model.metadata[pp_tuning.METADATA_KEY]["evidence"]["meshes"] == [m.name for m, _ in val]


def test_the_bundled_recipe_is_the_named_core_recipe():
    """``core.learn.recipes.bundled()`` is what ``scripts/default_model_config.json`` trains (one recipe, two
    readers: the script and ``graphseam train --recipe bundled``)."""
    from core.learn import recipes

    recipe = json.loads(DEFAULT_CONFIG.read_text())
    assert TrainConfig.from_dict(recipe["train"]) == recipes.recipe("bundled")


def test_a_recipe_trains_tunes_and_measures_end_to_end():
    recipe = bench_default_model.tuned_recipe(hidden=8, layers=1, epochs=2)
    recipe["demo"] = {"seed": 5, "train": 2, "val": 1, "test": 1}
    logs = []
    result = bench_default_model.measure("tiny", recipe, log=logs.append)  # scripts/train_default_model's training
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


def test_the_bundled_models_held_out_figures_come_from_its_weights():
    from core.learn.metrics import confusion, rates, summed
    from core.learn.predict import predict

    recipe = json.loads(DEFAULT_CONFIG.read_text())
    model = load_model(BUNDLED)
    _, _, test = demo_splits(recipe["demo"])
    threshold = TrainConfig.from_dict(recipe["train"]).threshold
    figures = rates(summed(confusion(s, predict(m, model) >= threshold) for m, s in test))
    # Rates over whole edges: another machine's float summation order may move an edge that sits at the threshold
    # across it, so allow a handful of edges (the held-out creatures have about 10^4).
    assert figures == pytest.approx(model.metadata["test_metrics"], abs=2e-3)


def test_retraining_the_recipe_reproduces_the_bundled_models_first_epochs():
    """The first epochs of a re-run match the bundled model's recorded history (the whole run takes minutes; the
    same seeds, data and code give the same numbers epoch by epoch)."""
    import torch

    from core.progress import CancelToken
    from scripts.train_default_model import train_default

    recipe = json.loads(DEFAULT_CONFIG.read_text())
    history = load_model(BUNDLED).metadata["history"]
    token = CancelToken()

    def stop_after_two(event):
        if event.done >= 2:
            token.cancel()

    threads = torch.get_num_threads()
    torch.set_num_threads(2)  # what scripts/train_default_model.py trains with
    try:
        _, meta, _ = train_default(dict(recipe, tune=False), progress=stop_after_two, log=lambda *_: None,
                                   cancel=token)
    finally:
        torch.set_num_threads(threads)
    again = meta["history"]
    assert len(again) == 2
    # Same seeds, data and code give the same numbers up to float summation order, which differs between machines
    # and thread counts (measured: 3e-5 relative on this machine's loaded cores, 2.9e-3 on a fresh machine with the
    # README's install). What must hold anywhere is the recipe (checked bit for bit above) and numbers within 1 %.
    for a, b in zip(again, history[:2]):
        assert set(a) == set(b)
        for key in a:
            assert a[key] == pytest.approx(b[key], rel=1e-2, abs=1e-3), key
