"""``graphseam tune``: post-processing settings chosen on labelled meshes, stored in the model, used by unwrap."""

import json

import pytest

from core.seams import tuning as pp_tuning
from core.learn.checkpoint import load_model, save_model
from core.cli import main
from core.learn.config import FeatureConfig, ModelConfig, TrainConfig
from core.io.obj import write_obj
from core.learn.training import train
from tests.core.learning_meshes import labelled_cubes


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("cubes")
    pairs = labelled_cubes(6, n=4, noise=0.02, seed=10)
    for i, (mesh, _) in enumerate(pairs[3:]):
        write_obj(root / f"cube{i}.obj", mesh)
    return root, pairs[:3]


@pytest.fixture(scope="module")
def model_dir(data, tmp_path_factory):
    """A small model that has learned the cubes' seams (the 90-degree edges)."""
    config = TrainConfig(features=FeatureConfig(vertex=("position", "normal", "gaussian_curvature"),
                                                edge=("dihedral",)),
                         model=ModelConfig(arch="sage-mean", hidden=16, layers=2), lr=1e-2, seam_weight=5.0,
                         max_epochs=40, patience=40, seed=3)
    result = train(data[1][:2], data[1][2:], config)
    out = tmp_path_factory.mktemp("model") / "m"
    save_model(out, result.model)
    return out


@pytest.fixture
def fresh_model(model_dir, tmp_path):
    """A copy of the trained model that a test may change."""
    out = tmp_path / "m"
    save_model(out, load_model(model_dir))
    return out


def test_tune_stores_the_chosen_settings_and_unwrap_starts_from_them(data, fresh_model, tmp_path, capsys):
    root, _ = data
    assert main(["--quiet", "tune", str(fresh_model), str(root), "--json", str(tmp_path / "t.json")]) == 0
    printed = capsys.readouterr().out
    assert "<- chosen" in printed and f"stored in {fresh_model}" in printed
    report = json.loads((tmp_path / "t.json").read_text())
    assert len(report["grid"]) == 36 and report["grid_points"] == 36
    lab, chosen = report["labelled"], report["grid"][report["chosen"]]
    assert report["figures"] == chosen
    assert chosen["small_shells"] == 0 and abs(chosen["shells"] - lab["shells"]) <= 0.2 * lab["shells"]
    carried = pp_tuning.carried_params(load_model(fresh_model))
    assert pp_tuning.grid_key(carried) == report["chosen"]

    cube = root / "cube0.obj"
    assert main(["--quiet", "unwrap", str(cube), "--model", str(fresh_model), "--out", str(tmp_path / "a.obj"),
                 "--report", str(tmp_path / "a.json")]) == 0
    used = json.loads((tmp_path / "a.json").read_text())
    assert used["postprocess"] == carried.to_dict() and "the model's tuned settings" in capsys.readouterr().out
    # a flag given on the command line wins over the model's setting; the others stay the model's
    assert main(["--quiet", "unwrap", str(cube), "--model", str(fresh_model), "--out", str(tmp_path / "b.obj"),
                 "--threshold", "0.9", "--report", str(tmp_path / "b.json")]) == 0
    over = json.loads((tmp_path / "b.json").read_text())["postprocess"]
    assert over == {**carried.to_dict(), "threshold": 0.9}
    flipped = "keep" if not carried.dst_keep_seams else "replace"
    assert main(["--quiet", "unwrap", str(cube), "--model", str(fresh_model), "--out", str(tmp_path / "c.obj"),
                 "--dst-mode", flipped, "--report", str(tmp_path / "c.json")]) == 0
    mode = json.loads((tmp_path / "c.json").read_text())["postprocess"]
    assert mode == {**carried.to_dict(), "dst_keep_seams": flipped == "keep"}


def test_a_model_without_tuned_settings_unwraps_with_the_defaults(data, model_dir, tmp_path, capsys):
    from core.seams.postprocess import PostprocessParams
    assert main(["--quiet", "unwrap", str(data[0] / "cube1.obj"), "--model", str(model_dir), "--out",
                 str(tmp_path / "a.obj"), "--report", str(tmp_path / "a.json")]) == 0
    used = json.loads((tmp_path / "a.json").read_text())
    assert used["postprocess"] == PostprocessParams().to_dict()
    assert "post-processing: the defaults" in capsys.readouterr().out


def test_dry_run_and_out_leave_the_model_folder_alone(data, fresh_model, tmp_path, capsys):
    before = (fresh_model / "model.json").read_bytes()
    assert main(["--quiet", "tune", str(fresh_model), str(data[0]), "--dry-run"]) == 0
    assert "dry run" in capsys.readouterr().out
    assert main(["--quiet", "tune", str(fresh_model), str(data[0]), "--out", str(tmp_path / "tuned")]) == 0
    assert (fresh_model / "model.json").read_bytes() == before
    assert pp_tuning.carried_params(load_model(tmp_path / "tuned")) is not None


def test_no_qualifying_setting_is_one_clear_error_and_changes_nothing(data, fresh_model, capsys):
    before = (fresh_model / "model.json").read_bytes()
    # every shell of a 4x4-per-side cube is below 10000 faces: no setting can qualify
    assert main(["--quiet", "tune", str(fresh_model), str(data[0]), "--min-shell-faces", "10000"]) == 2
    err = capsys.readouterr().err
    assert "no setting gives shells within 20 %" in err and "the model is unchanged" in err and str(fresh_model) in err
    assert (fresh_model / "model.json").read_bytes() == before


def test_unlabelled_tuning_mesh_is_named(fresh_model, tmp_path, capsys):
    from core.mesh import Mesh
    import numpy as np
    bare = tmp_path / "bare.obj"
    write_obj(bare, Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]),
                         np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]]), name="bare"))
    assert main(["--quiet", "tune", str(fresh_model), str(bare)]) == 2
    assert "bare.obj" in capsys.readouterr().err
