"""Smoke test of the experiment scripts' core functions (bench.exp_*) on tiny labelled cubes.

Checks the shape of every table (rows and columns) and that its numbers are finite; the real runs on MH10000 are
in bench/results/exp_*.md.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bench import (exp_common, exp_generalization, exp_pp_sweep, exp_recipe, exp_robustness, exp_seam_ends,
                   exp_table1, exp_table2)
from core.errors import GraphSeamError
from core.learn import recipes
from core.seams.postprocess import PostprocessParams
from tests.core.learning_meshes import uv_cube


def _finite_cells(rows, skip_first: int = 1) -> list[float]:
    """Every numeric value in the rows (cells like '1.0 +- 0.2' or '12 (3)' give each number)."""
    values = []
    for row in rows:
        for cell in row[skip_first:]:
            for token in str(cell).replace("(", " ").replace(")", " ").replace("/", " ").split():
                try:
                    values.append(float(token))
                except ValueError:
                    continue
    return values


@pytest.fixture(scope="module")
def cubes():
    return exp_common.pairs([uv_cube(3, noise=0.03, seed=i, name=f"cube{i}") for i in range(4)])


@pytest.fixture(scope="module")
def tiny_model(cubes):
    model, facts = exp_common.train_timed(cubes[:2], cubes[2:3], exp_common.config_for("fast", None, max_epochs=1))
    assert facts["epochs"] == 1 and facts["train_meshes"] == 2
    return model


def test_table1_rows_and_columns(cubes):
    splits = {"train": cubes[:2], "val": cubes[2:3], "test": cubes[3:]}
    rows, data = exp_table1.run_table1(splits, ("gcn", "gat"), budget=None, slow_budget=None, slow_train=1,
                                       models_dir=None, max_epochs=1, log=lambda *_: None)
    assert [r[0] for r in rows] == ["GCN", "GAT", "artist seams (same unwrap)"]
    assert all(len(r) == len(exp_table1.HEADER) for r in rows)
    assert rows[0][1] == 2 and rows[1][1] == 1  # GAT trains on slow_train meshes
    values = _finite_cells(rows)
    assert values and all(math.isfinite(v) for v in values)
    for arch in ("gcn", "gat"):
        det = data["rows"][arch]["detection"]
        assert 0.0 <= det["fpr"] <= 1.0 and 0.0 <= det["tpr"] <= 1.0
        assert data["rows"][arch]["app"]["flips"] == 0
        for key in ("detection_with_ends", "detection_with_ends_at_val_threshold"):
            ends = data["rows"][arch][key]
            assert 0.0 <= ends["fpr"] <= 1.0 and 0.0 <= ends["tpr"] <= 1.0
    # The artist's cube seams: 6 square charts, no distortion to speak of.
    assert data["artist"]["shells"] == 6.0 and data["artist"]["area_distortion"] < 1e-3
    lines = exp_table1.targets_text(data, exp_table1.PostprocessParams())
    assert len(lines) == 6 and all("MISSED" in x or "MET" in x for x in lines[:4])


def test_ensemble_row_averages_its_members(cubes, tiny_model):
    from core.learn.predict import predict
    splits = {"train": cubes[:2], "val": cubes[2:3], "test": cubes[3:]}
    ens = exp_common.Ensemble([tiny_model, tiny_model])
    mesh = cubes[3][0]
    assert np.allclose(ens.predict(mesh), predict(mesh, tiny_model))
    rows, data = exp_table1.run_table1(splits, (), models_dir=None, ensemble=[tiny_model, tiny_model],
                                       log=lambda *_: None)
    assert [r[0] for r in rows] == [exp_table1.NAMES["ensemble"], "artist seams (same unwrap)"]
    assert len(rows[0]) == len(exp_table1.HEADER) and rows[0][3] == "1+1 (0+0)"
    single = exp_common.detection(splits["test"], exp_common.probabilities(tiny_model, splits["test"]))
    assert data["rows"]["ensemble"]["detection"]["f1"] == pytest.approx(single["f1"])


def test_table1_continues_a_run_from_the_initial_model(cubes):
    """``--init``: the continuation rows start from the given model's weights (core.learn.training's fine-tuning)."""
    splits = {"train": cubes[:2], "val": cubes[2:3], "test": cubes[3:]}
    first = exp_common.train_timed(splits["train"], splits["val"], exp_common.config_for("tuned-deep", None,
                                                                                         max_epochs=1))[0]
    rows, data = exp_table1.run_table1(splits, ("tuned-deep-ft",), budget=None, models_dir=None, max_epochs=1,
                                       initial=first, orders=2, log=lambda *_: None)
    assert rows[0][0] == exp_table1.NAMES["tuned-deep-ft"] and data["rows"]["tuned-deep-ft"]["lr"] == 2e-3
    assert data["orders"] == 2
    with pytest.raises(GraphSeamError, match="initial model.s network"):  # a 3-layer model cannot seed 6 layers
        exp_table1.run_table1(splits, ("tuned-deep-ft",), budget=None, models_dir=None, max_epochs=1,
                              initial=exp_common.train_timed(splits["train"], splits["val"],
                                                             exp_common.config_for("tuned", None, max_epochs=1))[0],
                              log=lambda *_: None)


def test_table2_variants(cubes):
    rng = np.random.default_rng(0)
    test = cubes[3:]
    probs = [np.clip(0.8 * s + 0.4 * rng.random(len(s)), 0, 1) for _, s in test]
    rows, data = exp_table2.run_table2(test, probs, log=lambda *_: None)
    assert len(rows) == 13 and all(len(r) == len(exp_table2.HEADER) for r in rows)
    assert rows[0][0] == "thresholded (BPP)" and rows[-1][0] == "artist seams, SLIM 60 iterations"
    assert all(math.isfinite(v) for v in _finite_cells(rows))
    assert all(f["flips"] == 0 for f in data["variants"]["skeleton + DST + seam ends (default)"])
    assert all(f["flips"] == 0 for f in data["variants"]["paper's thinning + merge (nested off) + DST"])


def test_robustness_tables(cubes):
    rows, data = exp_robustness.random_splits(cubes, 1, 1, "fast", None, n_splits=2, max_epochs=1,
                                              log=lambda *_: None)
    assert len(rows) == 3 and rows[-1][0].startswith("mean +- std over 2")
    assert all(len(r) == len(exp_robustness.HEADER) for r in rows)
    assert all(math.isfinite(v) for v in _finite_cells(rows))
    grown = exp_robustness.grown(cubes[:2], 5, seed=0)
    assert [m.name for m, _ in grown] == ["cube0", "cube1", "cube0#aug0", "cube1#aug0", "cube0#aug1"]
    assert all(np.array_equal(s, m.uv_seams) for m, s in grown)
    assert not np.allclose(grown[2][0].vertices, cubes[0][0].vertices)


def test_generalization_rows(tiny_model, cubes):
    rows, data = exp_generalization.run_generalization(tiny_model, {"cubes": [m for m, _ in cubes[2:]]},
                                                       log=lambda *_: None)
    assert len(rows) == 3 and rows[-1][0] == "**mean of 2**"
    assert all(len(r) == len(exp_generalization.HEADER) for r in rows)
    assert all(math.isfinite(v) for v in _finite_cells(rows))
    f1 = data["cubes"]["mean_tolerant_f1"]
    assert 0.0 <= f1 <= 1.0
    # Tolerant F1 of the truth against itself is exactly 1.
    m = cubes[2][0]
    assert exp_generalization.tolerant_f1(m, m.uv_seams, m, m.uv_seams)["f1"] == 1.0


def test_pp_sweep_choice_respects_shells_and_small_shells():
    fig = lambda d, shells, small=0: {"area_distortion": d, "shells": shells, "min_shell": 30,  # noqa: E731
                                      "small_shells": small, "flips": 0}
    data = {"artist": fig(0.1, 10.0), "0.3/2": fig(0.05, 20.0), "0.5/2": fig(0.06, 9.0, small=1),
            "0.5/3": fig(0.08, 9.0), "0.7/4": fig(0.09, 11.0)}
    best = exp_pp_sweep.best_params(data)
    assert (best.threshold, best.skeleton_distance) == (0.5, 3)
    assert exp_pp_sweep.best_params({"artist": fig(0.1, 10.0), "0.3/2": fig(0.05, 20.0)}) is None
    # The DST mode is part of the choice; keys without one (older sweeps) mean the default, keep.
    best = exp_pp_sweep.best_params({"artist": fig(0.1, 10.0), "0.5/3/keep": fig(0.08, 9.0),
                                     "0.5/3/replace": fig(0.07, 9.0), "0.3/2/replace": fig(0.05, 9.0, small=2)})
    assert (best.threshold, best.skeleton_distance, best.dst_keep_seams) == (0.5, 3, False)
    assert exp_pp_sweep.best_params(data).dst_keep_seams is True
    # So is the seam-ends stage; keys without it (older sweeps) mean the stage off, as it then was.
    assert exp_pp_sweep.best_params(data).max_gap == 0
    best = exp_pp_sweep.best_params({"artist": fig(0.1, 10.0), "0.5/0/keep/on": fig(0.07, 9.0),
                                     "0.5/0/keep/off": fig(0.075, 9.0)})
    assert best.skeleton_distance == 0 and best.max_gap == PostprocessParams().max_gap > 0
    assert best.max_spur == PostprocessParams().max_spur > 0


def test_table1_takes_the_validation_choice_of_each_sweep(tmp_path):
    import json
    fig = lambda d, shells: {"area_distortion": d, "shells": shells, "min_shell": 30,  # noqa: E731
                             "small_shells": 0, "flips": 0}
    (tmp_path / "a.json").write_text(json.dumps({"model": "m1", "artist": fig(0.1, 9.0),
                                                 "0.3/0/keep/on": fig(0.08, 9.0), "0.5/3/keep/on": fig(0.09, 9.0)}))
    (tmp_path / "b.json").write_text(json.dumps({"model": "m2", "artist": fig(0.1, 9.0), "0.7/2/replace/off":
                                                 fig(0.05, 9.0), "0.5/3/keep/on": fig(0.06, 9.0)}))
    chosen = exp_table1.swept_params(tmp_path, names=("a", "b", "missing"))
    assert sorted(chosen) == ["m1", "m2"]
    assert (chosen["m1"].threshold, chosen["m1"].skeleton_distance) == (0.3, 0)
    assert (chosen["m2"].threshold, chosen["m2"].dst_keep_seams, chosen["m2"].max_gap) == (0.7, False, 0)


def test_recipe_ablation_variants_differ_in_one_thing_each(cubes):
    v = exp_recipe.variants()
    assert list(v)[:4] == ["base", "+direction", "+cosine", "tuned"]
    assert v["tuned, seam weight 2"].seam_weight == 2.0 and v["tuned, dropout 0.2"].model.dropout == 0.2
    assert v["tuned"] == recipes.tuned(seam_weight=10.0, dropout=0.0)
    # One table of named recipes: config_for builds them, recipe_name names them (never as the paper's settings).
    assert exp_common.config_for("tuned", 60.0).lr_schedule == "cosine"
    deep = exp_common.config_for("tuned-deep", 60.0)
    assert deep.model.layers == 6 and replace(deep, model=replace(deep.model, layers=3)) == \
        exp_common.config_for("tuned", 60.0)
    # the continuation recipes can start from a tuned-deep model: same features and network, only lr (and weight)
    for name, weight in (("tuned-deep-ft", 2.0), ("tuned-deep-ft-w1", 1.0)):
        ft = exp_common.config_for(name, 60.0)
        assert (ft.features, ft.model, ft.lr, ft.seam_weight) == (deep.features, deep.model, 2e-3, weight)
        assert replace(ft, lr=deep.lr, seam_weight=deep.seam_weight) == deep
    assert [exp_common.recipe_name(a) for a in ("fast", "tuned", "gin")] == [
        "core.learn.recipes.recipe('fast')", "core.learn.recipes.recipe('tuned')", "the paper settings"]
    # the bench's recipe names are core.learn.recipes' names: --archs tuned trains recipes.recipe("tuned")
    for name in ("fast", "tuned", "tuned-deep", "tuned-deep-ft", "tuned-deep-ft-w1"):
        assert exp_common.config_for(name, 60.0) == replace(recipes.recipe(name), max_seconds=60.0, max_epochs=1000,
                                                            seed=0)
    assert exp_common.config_for("gin", 60.0) == replace(recipes.paper("gin"), max_seconds=60.0, max_epochs=1000)
    assert "direction" not in v["base"].features.edge and "direction" in v["+direction"].features.edge
    assert (v["+cosine"].lr_schedule, v["+cosine"].select_by) == ("cosine", "val_f1")
    assert v["+direction"].model == v["base"].model == v["tuned"].model
    splits = {"train": cubes[:2], "val": cubes[2:3], "test": cubes[3:]}
    results = [exp_recipe.train_variant(n, splits, 2, None, max_epochs=1) for n in ("base", "tuned")]
    rows = exp_recipe.rows_for(results)
    assert [r[0] for r in rows] == ["base", "tuned"] and [r[1] for r in rows] == ["no", "yes"]
    assert all(len(r) == len(exp_recipe.HEADER) for r in rows)
    assert all(math.isfinite(x) for x in _finite_cells(rows))


def test_seam_ends_error_structure_counts_a_known_gap_and_stub(cubes, tiny_model):
    mesh, truth = cubes[0]
    deg = exp_seam_ends.seam_degree(mesh, truth)
    e = mesh.edges
    gap = np.flatnonzero(truth & (deg[e[:, 0]] == 2) & (deg[e[:, 1]] == 2))[0]
    stub = next(i for i in np.flatnonzero(~truth & mesh.topology.interior)
                if sorted(deg[e[i]].tolist()) == [0, 2] and not set(e[i].tolist()) & set(e[gap].tolist()))
    p = np.where(truth, 0.9, 0.0)
    p[gap], p[stub] = 0.2, 0.7
    s = exp_seam_ends.error_structure([(mesh, truth)], [p])
    assert (s["fn"], s["fn_touch"], s["fn_between"]) == (1, 1, 1)
    assert (s["fp"], s["fp_dead_end"], s["fp_stub"]) == (1, 1, 1)
    assert s["median_p_between"] == pytest.approx(0.2)
    structure, variant_rows, data = exp_seam_ends.run({"val": cubes[2:3], "test": cubes[3:]}, tiny_model,
                                                     log=lambda *_: None)
    assert len(structure) == 2 and all(len(r) == len(exp_seam_ends.STRUCTURE_HEADER) for r in structure)
    assert all(len(r) == len(exp_seam_ends.VARIANT_HEADER) for r in variant_rows)
    for split in ("val", "test"):
        st = data[split]["structure"]
        assert st["fn_between"] <= st["fn_touch"] <= st["fn"] and st["fp_stub"] <= st["fp_dead_end"] <= st["fp"]
        assert all(v.get("flips", 0) == 0 for v in data[split]["variants"].values())


def test_kept_experiment_models_are_found_after_the_cache_and_load(tmp_path):
    from core.learn.checkpoint import load_model
    # An empty cache falls back to the committed models; a model in the cache wins over them.
    folder = exp_common.model_folder("x48_tuned-deep", tmp_path)
    assert folder == exp_common.KEPT_MODELS_DIR / "x48_tuned-deep"
    model = load_model(folder)
    assert (model.config.layers, model.config.arch) == (6, "sage-mean")
    assert "direction" in model.features.edge
    assert exp_common.model_folder("no-such-model", tmp_path) == tmp_path / "no-such-model"
    (tmp_path / "x48_tuned").mkdir()
    (tmp_path / "x48_tuned" / "model.json").write_text("{}")
    assert exp_common.model_folder("x48_tuned", tmp_path) == tmp_path / "x48_tuned"


def test_cached_model_trains_once_then_loads_until_retrain(cubes, tmp_path):
    config = exp_common.config_for("gcn", None, max_epochs=1)
    train_set, val_set = cubes[:2], cubes[2:3]
    _, first = exp_common.cached_model("m", train_set, val_set, config, models_dir=tmp_path)
    assert first["cached"] is False and (tmp_path / "m" / "model.json").is_file()
    _, again = exp_common.cached_model("m", train_set, val_set, config, models_dir=tmp_path)
    assert again["cached"] is True and again["epochs"] == first["epochs"]
    _, forced = exp_common.cached_model("m", train_set, val_set, config, models_dir=tmp_path, retrain=True)
    assert forced["cached"] is False
    # Another config is trained afresh, unless any_config asks for the cached model as it is.
    other = exp_common.config_for("gin", None, max_epochs=1)
    assert exp_common.cached_model("m", train_set, val_set, other, models_dir=tmp_path, any_config=True)[1]["cached"]
    assert exp_common.cached_model("m", train_set, val_set, other, models_dir=tmp_path)[1]["cached"] is False


def test_orders_rows_measure_each_k_on_the_same_bodies(cubes, tiny_model):
    from bench import exp_orders
    splits = {"train": cubes[:2], "val": cubes[2:3], "test": cubes[3:]}
    one, two = (exp_orders.measure(tiny_model, splits, k) for k in (1, 2))
    assert one["orders"] == 1 and two["orders"] == 2
    single = exp_common.detection(splits["test"], exp_common.probabilities(tiny_model, splits["test"]))
    assert one["detection"]["f1"] == pytest.approx(single["f1"])
    rows = [exp_orders.row("tiny", r) for r in (one, two)]
    assert all(len(r) == len(exp_orders.HEADER) for r in rows) and rows[1][1] == 2
