"""core.seams.tuning: the post-processing grid, the choice on labelled meshes, and the settings a model carries."""

import numpy as np
import pytest

from core.seams import tuning as pp_tuning
from core.learn.checkpoint import load_model, save_model
from core.learn.config import FeatureConfig, ModelConfig
from core.data.demo import demo_character
from core.errors import GraphSeamError
from core.learn.models import build_model
from core.seams.postprocess import PostprocessParams

GRID = {"thresholds": (0.3, 0.6), "distances": (0, 3)}


@pytest.fixture(scope="module")
def labelled():
    mesh = demo_character(0)
    return [(mesh, np.asarray(mesh.uv_seams, dtype=bool))]


@pytest.fixture(scope="module")
def noisy_probabilities(labelled):
    """The labels at 0.9, a ring of edges beside them at 0.45 (a blurry band that thinning must remove) and
    everything else low."""
    mesh, seams = labelled[0]
    rng = np.random.default_rng(0)
    probs = np.where(seams, 0.9, 0.02 + 0.05 * rng.random(mesh.n_edges))
    seam_vertices = np.unique(mesh.edges[seams])
    beside = np.isin(mesh.edges, seam_vertices).any(axis=1) & ~seams
    probs[beside & (rng.random(mesh.n_edges) < 0.5)] = 0.45
    return [probs.astype(np.float32)]


@pytest.fixture(scope="module")
def result(labelled, noisy_probabilities):
    return pp_tuning.tune(labelled, noisy_probabilities, **GRID)


def test_grid_keys_round_trip():
    for t in (0.3, 0.5):
        for d in (0, 2):
            for mode in pp_tuning.DST_MODES:
                for ends in pp_tuning.ENDS_MODES:
                    p = pp_tuning.grid_params(t, d, mode, ends)
                    key = pp_tuning.grid_key(p)
                    assert key == f"{t}/{d}/{mode}/{ends}"
                    assert pp_tuning.params_from_key(key) == p
    assert pp_tuning.params_from_key("0.5/3").dst_keep_seams is True  # older sweeps: keep, seam ends off
    assert pp_tuning.params_from_key("0.5/3").max_gap == 0
    # the fields the grid does not vary come from the base settings
    base = PostprocessParams(min_shell_faces=60, max_gap=0, max_spur=0)
    p = pp_tuning.grid_params(0.5, 0, "keep", "on", base)
    assert p.min_shell_faces == 60 and p.max_gap == PostprocessParams().max_gap > 0
    with pytest.raises(GraphSeamError, match="unknown grid point"):
        pp_tuning.grid_params(0.5, 0, "drop", "on")


def test_the_choice_is_the_least_distorted_setting_that_meets_the_shell_targets(result):
    assert len(result.figures) == 2 * 2 * 2 * 2
    lab = result.labelled
    ok = {k: f for k, f in result.figures.items()
          if f["small_shells"] == 0 and abs(f["shells"] - lab["shells"]) <= 0.2 * lab["shells"]}
    assert ok, "the labels' seams at 0.9 must give some setting with the labels' shells"
    assert result.params is not None
    key = pp_tuning.grid_key(result.params)
    assert key in ok
    assert ok[key]["area_distortion"] == min(f["area_distortion"] for f in ok.values())
    assert result.evidence()["chosen"] == key


def test_evidence_names_the_meshes_and_the_chosen_figures(result, labelled):
    ev = result.evidence()
    assert ev["meshes"] == [labelled[0][0].name]
    assert ev["figures"] == result.figures[ev["chosen"]] and ev["grid_points"] == 16


def test_nothing_qualifies_when_no_setting_reaches_the_labels_shells(result):
    shifted = dict(result.labelled, shells=result.labelled["shells"] * 10)
    assert pp_tuning.choose(result.figures, shifted) is None


def test_bad_tuning_input_is_one_clear_error(labelled, noisy_probabilities):
    mesh, seams = labelled[0]
    with pytest.raises(GraphSeamError, match="at least one labelled mesh"):
        pp_tuning.tune([], [])
    with pytest.raises(GraphSeamError, match=f"{mesh.name}: has no seam labels"):
        pp_tuning.tune([(mesh, np.zeros_like(seams))], noisy_probabilities)
    with pytest.raises(GraphSeamError, match="probabilities for"):
        pp_tuning.tune(labelled, [noisy_probabilities[0][:-1]])


def test_carried_settings_travel_with_the_saved_model(tmp_path):
    model = build_model(FeatureConfig(vertex=("position",), edge=()), ModelConfig(arch="sage-mean", hidden=8))
    assert pp_tuning.carried_params(model) is None
    assert pp_tuning.params_for(model) == PostprocessParams()
    chosen = pp_tuning.params_from_key("0.7/0/replace/off")
    pp_tuning.carry(model, chosen, {"meshes": ["a"]})
    save_model(tmp_path / "m", model)
    loaded = load_model(tmp_path / "m")
    assert pp_tuning.carried_params(loaded) == chosen == pp_tuning.params_for(loaded)
    assert loaded.metadata[pp_tuning.METADATA_KEY]["evidence"] == {"meshes": ["a"]}
    loaded.metadata[pp_tuning.METADATA_KEY] = {"params": {"threshold": 2.0}}
    with pytest.raises(GraphSeamError, match="threshold"):
        pp_tuning.carried_params(loaded)


def test_choose_prefers_the_setting_within_tolerance_on_the_most_meshes():
    labelled = {"shells": 9.0, "small_shells": 1, "area_distortion": 0.09}
    figures = {"a": {"shells": 8.6, "small_shells": 1, "area_distortion": 0.080, "meshes_within": 5},
               "b": {"shells": 8.6, "small_shells": 0, "area_distortion": 0.085, "meshes_within": 8},
               "c": {"shells": 8.6, "small_shells": 2, "area_distortion": 0.070, "meshes_within": 9},  # too many small
               "d": {"shells": 6.0, "small_shells": 0, "area_distortion": 0.060, "meshes_within": 9}}  # mean off
    assert pp_tuning.choose(figures, labelled) == "b"
    figures["a"]["meshes_within"] = 8
    assert pp_tuning.choose(figures, labelled) == "a"  # a tie: the lower distortion
