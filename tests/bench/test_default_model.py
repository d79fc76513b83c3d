"""The bundled default model (``resources/models/default``): what scripts/train_default_model.py promises.

It is MakeHuman's seam style learned from MH10000 in the stages of ``core.learn.recipes.BUNDLED_STAGES``; the
stages run on wall-clock budgets, so what a re-run must reproduce is the recipe (checked exactly here), and what the
model's metadata claims about its test bodies must come from its weights (checked on freshly built bodies)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.errors import GraphSeamError
from core.learn.checkpoint import load_model
from core.resources import bundled_model_dir, first_launch_mesh
from core.seams import tuning as pp_tuning
from scripts.train_default_model import check_recipe


@pytest.fixture(scope="module")
def model():
    return load_model(bundled_model_dir())


def test_the_bundled_model_was_trained_by_the_recipe_it_records(model):
    from core.learn import recipes

    check_recipe(model)
    meta = model.metadata
    assert meta["recipe"] == {"dataset": "mh10000", "stages": [
        {"recipe": n, "max_seconds": s} for n, s in recipes.BUNDLED_STAGES]}
    assert len(meta["train_meshes"]) == 93 and len(meta["val_meshes"]) == len(meta["test_meshes"]) == 3
    assert not set(meta["test_meshes"]) & set(meta["train_meshes"] + meta["val_meshes"])
    # The settings the app and the CLI open on were chosen on the validation bodies.
    assert pp_tuning.carried_params(model) is not None
    assert meta[pp_tuning.METADATA_KEY]["evidence"]["meshes"] == meta["val_meshes"]
    # A shipped model names no machine's paths.
    text = json.dumps(meta)
    assert "/work/" not in text and '"/' not in text


def test_a_model_of_another_recipe_is_refused():
    from pathlib import Path

    first_stage_only = Path(__file__).resolve().parents[2] / "bench" / "models" / "x48_tuned-deep"
    with pytest.raises(GraphSeamError, match="stage"):
        check_recipe(load_model(first_stage_only))


@pytest.mark.slow
@pytest.mark.data
def test_the_recorded_test_figures_come_from_the_weights(model, tmp_path):
    from core.data.datasets import build_split
    from core.learn.metrics import confusion, rates, summed
    from core.learn.predict import predict
    from tests.conftest import require_data

    require_data("makehuman", "base", "base.obj")
    records = build_split(tmp_path, "test")
    assert [f"mh10000/{r['file']}" for r in records] == model.metadata["test_meshes"]
    from core.io import load_mesh

    meshes = [load_mesh(tmp_path / r["file"]) for r in records]
    figures = rates(summed(confusion(m.uv_seams, predict(m, model) >= 0.5) for m in meshes))
    # Rates over whole edges: another machine's float order may move an edge at the threshold across it.
    assert figures == pytest.approx(model.metadata["test_metrics"], abs=2e-3)


def test_the_first_launch_character_comes_out_in_the_artists_style(model):
    """What a new user sees first: the bundled model's seams on the first-launch MakeHuman character (not part of
    the training data: a proxy mesh, another tessellation) are close to the artist's."""
    from core import pipeline
    from core.io import load_mesh
    from core.mesh import shell_labels
    from core.uv.unwrap import UnwrapOptions

    mesh = load_mesh(first_launch_mesh())
    result = pipeline.run(mesh, model=model, options=UnwrapOptions(quality="preview"))
    report = result.report(labels=mesh.uv_seams)
    artist_shells = shell_labels(mesh, mesh.uv_seams)[0]
    assert report["against_labels"]["f1"] >= 0.8  # measured 0.90 (bench/results/bundled_model.md)
    assert abs(report["shells"] - artist_shells) <= 0.3 * artist_shells
    assert np.isfinite(report["area_distortion"]) and report["flips"] == 0
