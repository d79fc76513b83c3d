import json
import os
import pickle

import numpy as np
import pytest
import torch

from core.learn.checkpoint import CONFIG_FILE, WEIGHTS_FILE, load_model, save_model
from core.learn.config import FeatureConfig, ModelConfig
from core.errors import ModelError
from core.learn.models import build_model
from core.learn.predict import predict
from tests.core.learning_meshes import uv_cube

FEATURES = FeatureConfig(vertex=("position", "normal"), edge=("dihedral",))


@pytest.fixture
def model():
    torch.manual_seed(0)
    return build_model(FEATURES, ModelConfig(arch="gat", hidden=8), metadata={"note": "test"})


def test_round_trip_keeps_predictions_and_configs(tmp_path, model):
    mesh = uv_cube(3)
    before = predict(mesh, model)
    save_model(tmp_path / "m", model, {"extra": [1, 2]})
    loaded = load_model(tmp_path / "m")
    assert loaded.features == model.features and loaded.config == model.config
    assert loaded.metadata == {"note": "test", "extra": [1, 2]}
    assert np.array_equal(predict(mesh, loaded), before)
    doc = json.loads((tmp_path / "m" / CONFIG_FILE).read_text())
    assert doc["schema_version"] == 1 and doc["format"] == "graphseam-model"


class _Evil:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


@pytest.mark.filterwarnings("ignore:Detected pickle protocol:UserWarning")
def test_malicious_pickle_cannot_run_code(tmp_path, model):
    save_model(tmp_path / "m", model)
    marker = tmp_path / "pwned"
    with open(tmp_path / "m" / WEIGHTS_FILE, "wb") as fh:
        pickle.dump({"input.weight": _Evil(str(marker))}, fh)
    with pytest.raises(ModelError, match="cannot load weights safely"):
        load_model(tmp_path / "m")
    assert not marker.exists()
    # The same file through torch's zip container.
    torch.save({"input.weight": _Evil(str(marker))}, tmp_path / "m" / WEIGHTS_FILE)
    assert not marker.exists()  # saving pickles, it does not call the reduce target
    with pytest.raises(ModelError, match="cannot load weights safely"):
        load_model(tmp_path / "m")
    assert not marker.exists()


def test_failed_save_leaves_the_previous_model(tmp_path, model, monkeypatch):
    save_model(tmp_path / "m", model, {"version": 1})
    other = build_model(FEATURES, ModelConfig(arch="gcn", hidden=4))

    def broken_save(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        save_model(tmp_path / "m", other)
    monkeypatch.undo()
    kept = load_model(tmp_path / "m")
    assert kept.config.arch == "gat" and kept.metadata["version"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m"]  # no temporary folders left behind


def test_save_replaces_a_model_but_never_an_unrelated_folder(tmp_path, model):
    save_model(tmp_path / "m", model)
    save_model(tmp_path / "m", build_model(FEATURES, ModelConfig(arch="gcn", hidden=4)))
    assert load_model(tmp_path / "m").config.arch == "gcn"
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "thesis.txt").write_text("precious")
    with pytest.raises(ModelError, match="not empty and holds no model.json"):
        save_model(tmp_path / "docs", model)
    assert (tmp_path / "docs" / "thesis.txt").read_text() == "precious"


@pytest.mark.parametrize("damage, message", [
    ("no_dir", "model folder not found"),
    ("no_weights", "missing weights.pt"),
    ("bad_json", "unreadable model config"),
    ("schema", "schema_version 7 is not supported"),
    ("arch", "bad model config"),
    ("garbage_weights", "cannot load weights safely"),
    ("wrong_shape", "weights do not fit"),
])
def test_damaged_model_folders_give_one_clear_error(tmp_path, model, damage, message):
    d = tmp_path / "m"
    save_model(d, model)
    cfg = d / CONFIG_FILE
    doc = json.loads(cfg.read_text())
    if damage == "no_dir":
        d = tmp_path / "absent"
    elif damage == "no_weights":
        os.remove(d / WEIGHTS_FILE)
    elif damage == "bad_json":
        cfg.write_text("{not json")
    elif damage == "schema":
        doc["schema_version"] = 7
        cfg.write_text(json.dumps(doc))
    elif damage == "arch":
        doc["model"]["arch"] = "transformer"
        cfg.write_text(json.dumps(doc))
    elif damage == "garbage_weights":
        (d / WEIGHTS_FILE).write_bytes(b"\x00garbage" * 10)
    elif damage == "wrong_shape":
        doc["model"]["hidden"] = 16
        cfg.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match=message):
        load_model(d)
