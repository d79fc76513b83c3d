"""The bundled default model (``resources/models/default``): what scripts/train_default_model.py promises.

It is MakeHuman's seam style learned from MH10000 and MHMIX in the stages of ``core.learn.recipes.BUNDLED_STAGES``;
the stages run on wall-clock budgets, so what a re-run must reproduce is the recipe (checked exactly here), and what the
model's metadata claims about its test bodies must come from its weights (checked on freshly built bodies)."""

from __future__ import annotations

import json
import re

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
    assert meta["recipe"] == {"dataset": "mh10000+mhmix", "stages": [
        {"recipe": n, "max_seconds": s, "data": w} for n, s, w in recipes.BUNDLED_STAGES]}
    mh10000 = [m for m in meta["train_meshes"] if m.startswith("mh10000/")]
    assert len(mh10000) == 93 and len(meta["train_meshes"]) > 93 and len(meta["test_meshes"]) == 3
    assert {m.split("/")[0] for m in meta["train_meshes"] + meta["val_meshes"]} == {"mh10000", "mhmix"}
    assert not set(meta["test_meshes"]) & set(meta["train_meshes"] + meta["val_meshes"])
    # MHMIX follows MH10000's assignment: no body of a held-out split is in the training meshes.
    body = lambda path: re.search(r"_(\d{3})(?:_\d+k)?\.obj$", path).group(1)  # noqa: E731
    held_out = {body(m) for m in meta["test_meshes"] + meta["val_meshes"]}
    assert not [m for m in meta["train_meshes"] if body(m) in held_out]
    # The settings the app and the CLI open on were chosen on the validation bodies.
    assert pp_tuning.carried_params(model) is not None
    chosen_on = meta[pp_tuning.METADATA_KEY]["evidence"]["meshes"]
    assert set(chosen_on) <= set(meta["val_meshes"]) and {m for m in chosen_on if m.startswith("mh10000/")} == {
        m for m in meta["val_meshes"] if m.startswith("mh10000/")}
    # A shipped model names no machine's paths.
    text = json.dumps(meta)
    assert "/work/" not in text and '"/' not in text


def test_a_model_of_another_recipe_is_refused():
    from pathlib import Path

    models = Path(__file__).resolve().parents[2] / "bench" / "models"
    with pytest.raises(GraphSeamError, match="stops before the recipe's stage 'tuned-deep-ft-w1'"):
        check_recipe(load_model(models / "x48_tuned-deep"))
    with pytest.raises(GraphSeamError, match="is not the recipe's stage"):
        check_recipe(load_model(models / "x48_tuned"))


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
    """What a new user sees first: the bundled model's seams on the first-launch MakeHuman character are close to
    the artist's. It is the ``female_generic`` proxy at its own shape, decimated to 10k faces (seed 0): MHMIX trains
    on that proxy fitted to other bodies, never on this shape or this decimation."""
    from core import pipeline
    from core.io import load_mesh
    from core.mesh import shell_labels
    from core.uv.unwrap import UnwrapOptions

    mesh = load_mesh(first_launch_mesh())
    result = pipeline.run(mesh, model=model, options=UnwrapOptions(quality="preview"))
    report = result.report(labels=mesh.uv_seams)
    artist_shells = shell_labels(mesh, mesh.uv_seams)[0]
    assert report["against_labels"]["f1"] >= 0.8  # measured 0.87 (bench/results/bundled_model.md)
    assert abs(report["shells"] - artist_shells) <= 0.3 * artist_shells
    assert np.isfinite(report["area_distortion"]) and report["flips"] == 0
