import json

import numpy as np
import pytest

from core.cli import main
from core.io import load_mesh
from core.io.obj import write_obj
from tests.core.learning_meshes import uv_cube

QUICK = ["--from-scratch", "--arch", "sage-mean", "--hidden", "8", "--layers", "2", "--epochs", "3", "--lr", "0.01",
         "--seed", "1"]


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("cubes")
    (root / "nested").mkdir()
    for i in range(4):
        folder = root / "nested" if i % 2 else root
        write_obj(folder / f"cube{i}.obj", uv_cube(3, size=1 + 0.2 * i, noise=0.02, seed=i))
    return root


@pytest.fixture(scope="module")
def model_dir(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("model") / "m"
    assert main(["--quiet", "train", str(data), *QUICK, "--out", str(out)]) == 0
    return out


def test_train_holds_out_meshes_and_says_so(data, tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["train", str(data), *QUICK, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "no --val given: holding out 1 of 4 meshes for validation (cube3.obj)" in captured.err
    assert "trained sage-mean on 3 mesh(es)" in captured.out
    doc = json.loads((out / "model.json").read_text())
    assert doc["model"]["hidden"] == 8 and doc["metadata"]["train_config"]["max_epochs"] == 3
    assert len(doc["metadata"]["train_meshes"]) == 3


def test_train_with_explicit_validation_and_config_file(data, tmp_path):
    from core.learn.config import FeatureConfig, ModelConfig, TrainConfig
    cfg = TrainConfig(features=FeatureConfig(vertex=("position",), edge=("dihedral",)),
                      model=ModelConfig(arch="gcn", hidden=4, layers=1), max_epochs=2)
    (tmp_path / "c.json").write_text(cfg.to_json())
    out = tmp_path / "m"
    assert main(["--quiet", "train", str(data / "cube0.obj"), "--val", str(data / "cube2.obj"),
                 "--from-scratch", "--config", str(tmp_path / "c.json"), "--patience", "7", "--out", str(out)]) == 0
    doc = json.loads((out / "model.json").read_text())
    assert doc["model"]["arch"] == "gcn" and doc["features"]["vertex"] == ["position"]
    assert doc["metadata"]["train_config"]["patience"] == 7
    assert doc["metadata"]["val_meshes"] == [str(data / "cube2.obj")]


def test_predict_writes_probabilities_and_edges(data, model_dir, tmp_path, capsys):
    out = tmp_path / "p.npz"
    assert main(["predict", str(data / "cube0.obj"), "--model", str(model_dir), "--out", str(out)]) == 0
    mesh = load_mesh(data / "cube0.obj")
    with np.load(out) as z:
        assert sorted(z.files) == ["edges", "probabilities"]
        assert np.array_equal(z["edges"], mesh.edges)
        assert z["probabilities"].shape == (mesh.n_edges,) and z["probabilities"].dtype == np.float32
    assert f"{mesh.n_edges} edges" in capsys.readouterr().out


def test_eval_json_report(data, model_dir, tmp_path):
    out = tmp_path / "r.json"
    assert main(["--quiet", "eval", "--model", str(model_dir), str(data), "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    for k in ("tpr", "fpr", "accuracy", "precision", "f1"):
        assert 0.0 <= report[k] <= 1.0
    assert len(report["per_mesh"]) == 4 and report["meshes"] == 4
    c = report["counts"]
    assert c["tp"] + c["fn"] == sum(r["seam_edges"] for r in report["per_mesh"]) == 4 * 36
    assert sum(c.values()) == sum(r["edges"] for r in report["per_mesh"])


def test_training_mesh_without_uvs_is_named(tmp_path, capsys):
    bare = tmp_path / "bare.obj"
    write_obj(bare, uv_cube(2).without_uvs())
    assert main(["train", str(bare), *QUICK, "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert f"{bare}: has no UV map and no seam label sidecar" in err
    assert not (tmp_path / "m").exists()


def test_bad_paths_and_models(tmp_path, data, capsys):
    assert main(["train", str(tmp_path / "nothing"), *QUICK, "--out", str(tmp_path / "m")]) == 2
    assert "file not found" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["train", str(tmp_path / "empty"), *QUICK, "--out", str(tmp_path / "m")]) == 2
    assert "no mesh files (training data) found" in capsys.readouterr().err
    assert main(["predict", str(data / "cube0.obj"), "--model", str(tmp_path / "nomodel"),
                 "--out", str(tmp_path / "p.npz")]) == 2
    assert "model folder not found" in capsys.readouterr().err


def test_flags_build_the_train_config():
    from core.cli import build_parser
    from core.cli.train import build_config
    from core.learn import recipes

    parser, _ = build_parser()
    args = parser.parse_args(["train", "x.obj", "--out", "m"])
    assert build_config(args) == recipes.fast()
    args = parser.parse_args(["train", "x.obj", "--arch", "gat", "--out", "m"])
    assert build_config(args) == recipes.paper("gat")
    for name in recipes.RECIPES:
        args = parser.parse_args(["train", "x.obj", "--recipe", name, "--out", "m"])
        assert build_config(args) == recipes.recipe(name)
    args = parser.parse_args(["train", "x.obj", "--recipe", "tuned", "--arch", "gin", "--epochs", "7", "--out", "m"])
    c = build_config(args)
    assert c.model.arch == "gin" and c.max_epochs == 7 and c.features == recipes.tuned().features
    args = parser.parse_args(["train", "x.obj", "--arch", "gin", "--epochs", "9", "--patience", "3", "--lr", "0.1",
                              "--seam-weight", "20", "--dual", "augmented", "--seed", "5", "--out", "m"])
    c = build_config(args)
    assert (c.max_epochs, c.patience, c.lr, c.seam_weight, c.seed) == (9, 3, 0.1, 20.0, 5)
    assert c.model.arch == "gin" and c.model.dual == "augmented" and c.model.hidden == 64
    assert (c.lr_schedule, c.select_by) == ("constant", "val_loss")
    args = parser.parse_args(["train", "x.obj", "--lr-schedule", "cosine", "--select-by", "val_f1", "--out", "m"])
    c = build_config(args)
    assert (c.lr_schedule, c.select_by) == ("cosine", "val_f1")


def test_a_run_stopped_by_its_budget_says_so_and_how_to_go_on(data, tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["train", str(data), "--epochs", "50", "--max-seconds", "0.001", "--device", "cpu",
                 "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "stopped by time_budget" in said and f"--init {out}" in said and "--max-seconds" in said


def test_train_help_shows_the_default_budget_and_the_recipes(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "fast: 120 s" in text and "--recipe" in text and "tuned-deep" in text


def test_train_init_fine_tunes_from_a_model_and_keeps_its_network(data, model_dir, tmp_path, capsys):
    out = tmp_path / "ft"
    assert main(["train", str(data), "--init", str(model_dir), "--epochs", "1", "--lr", "0.001",
                 "--out", str(out)]) == 0
    assert f"from {model_dir}" in capsys.readouterr().out
    doc = json.loads((out / "model.json").read_text())
    base = json.loads((model_dir / "model.json").read_text())
    assert doc["model"] == base["model"] and doc["features"] == base["features"]  # not the fast default's
    assert doc["metadata"]["fine_tuned_from"]["train_config"] == base["metadata"]["train_config"]
    assert doc["metadata"]["train_config"]["lr"] == 0.001


def test_train_init_refuses_to_change_the_network(data, model_dir, tmp_path, capsys):
    assert main(["train", str(data), "--init", str(model_dir), "--hidden", "4", "--out", str(tmp_path / "x")]) == 2
    assert "fine-tuning keeps that model's network; drop --hidden" in capsys.readouterr().err
    from core.learn.config import FeatureConfig, ModelConfig, TrainConfig
    cfg = TrainConfig(features=FeatureConfig(vertex=("position",), edge=("dihedral",)),
                      model=ModelConfig(arch="gcn", hidden=4, layers=1), max_epochs=1)
    (tmp_path / "c.json").write_text(cfg.to_json())
    assert main(["--quiet", "train", str(data), "--init", str(model_dir), "--config", str(tmp_path / "c.json"),
                 "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err
    assert f"--init {model_dir}: cannot fine-tune" in err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_orders_average_the_model_over_both_endpoint_orders(data, model_dir, tmp_path):
    from core.learn.checkpoint import load_model
    from core.learn.predict import predict
    out = tmp_path / "p.npz"
    assert main(["--quiet", "predict", str(data / "cube0.obj"), "--model", str(model_dir), "--orders", "2",
                 "--out", str(out)]) == 0
    mesh, model = load_mesh(data / "cube0.obj"), load_model(model_dir)
    with np.load(out) as z:
        assert np.allclose(z["probabilities"], predict(mesh, model, orders=2), atol=1e-7)
        assert not np.allclose(z["probabilities"], predict(mesh, model), atol=1e-7)
    assert main(["--quiet", "eval", "--model", str(model_dir), str(data), "--orders", "2", "--json",
                 str(tmp_path / "r.json")]) == 0
    assert json.loads((tmp_path / "r.json").read_text())["orders"] == 2
    assert main(["--quiet", "predict", str(data / "cube0.obj"), "--model", str(model_dir), "--orders", "0",
                 "--out", str(out)]) == 2


def test_train_fine_tunes_the_bundled_model_by_default(data, tmp_path, capsys):
    from core.learn import recipes
    from core.resources import bundled_model_dir

    out = tmp_path / "ft"
    assert main(["train", str(data), "--epochs", "1", "--out", str(out)]) == 0
    assert f"from {bundled_model_dir()}" in capsys.readouterr().out
    doc = json.loads((out / "model.json").read_text())
    bundled = json.loads((bundled_model_dir() / "model.json").read_text())
    assert doc["model"] == bundled["model"] and doc["features"] == bundled["features"]
    assert doc["metadata"]["train_config"]["lr"] == recipes.few_shot().lr
    assert doc["metadata"]["fine_tuned_from"]["train_config"] == bundled["metadata"]["train_config"]
    # The same network: it starts from the bundled model's tuned post-processing settings.
    carried = doc["metadata"]["postprocess"]
    assert carried["params"] == bundled["metadata"]["postprocess"]["params"] and carried["inherited"] is True


def test_a_network_flag_without_from_scratch_is_refused(data, tmp_path, capsys):
    assert main(["train", str(data), "--arch", "fast", "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert "--arch names a new network" in err and "--from-scratch" in err and not (tmp_path / "m").exists()
    assert main(["train", str(data), "--from-scratch", "--init", str(data), "--out", str(tmp_path / "m")]) == 2
    assert "give --init or --from-scratch, not both" in capsys.readouterr().err
