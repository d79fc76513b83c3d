"""Class 4: model folders and flags are checked against their schema and ranges before any tensor is built.

Every bad value names the folder's ``model.json`` and the field; nothing allocates the network it describes, nothing
runs long, and the weights refusal never repeats torch's advice to load without ``weights_only``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pickle

import pytest

from core.errors import ModelError
from core.learn.checkpoint import load_model
from core.learn.config import POSTPROCESS_KEY, POSTPROCESS_SCHEMA_VERSION, ModelConfig, TrainConfig
from core.limits import MODEL_RANGES, POSTPROCESS_RANGES, TRAIN_RANGES
from tests.core.hostile import corpus
from tests.core.hostile.harness import assert_clean_error, run_batch


def _set(section, key, value):
    def change(doc):
        doc[section][key] = value
    return change


def _carry(key, value):
    def change(doc):
        params = {"schema_version": 1, "threshold": 0.5}
        params[key] = value
        doc["metadata"][POSTPROCESS_KEY] = {"params": params, "evidence": {}}
    return change


# (case, change to model.json, fragment the one error must hold)
DAMAGE = [
    ("layers_huge", _set("model", "layers", 10 ** 9), "model.layers must be a positive whole number up to 64"),
    ("hidden_huge", _set("model", "hidden", 10 ** 9), "model.hidden must be a positive whole number up to 4096"),
    ("hidden_float", _set("model", "hidden", 32.5), "model.hidden must be a positive whole number"),
    ("hidden_bool", _set("model", "hidden", True), "model.hidden must be a positive whole number"),
    ("hidden_string", _set("model", "hidden", "64"), "model.hidden must be"),
    ("dual_seed_negative", _set("model", "dual_seed", -1), "model.dual_seed must be a whole number in 0..4294967295"),
    ("heads_huge", _set("model", "gat_heads", 10 ** 6), "model.gat_heads must be"),
    ("dropout_one", _set("model", "dropout", 1.0), "model.dropout must be a number in [0, 1)"),
    ("too_many_parameters", lambda doc: doc["model"].update(hidden=4096, layers=64),
     "more than the limit of 50000000"),
    ("features_string", _set("features", "vertex", "position"), "vertex must be a list of feature names"),
    ("in_dim_bool", lambda doc: doc.update(in_dim=True), "in_dim must be a positive whole number"),
    ("metadata_list", lambda doc: doc.update(metadata=[1]), "metadata must be a JSON object"),
    ("schema_true", lambda doc: doc.update(schema_version=True), "schema_version True is not supported"),
    ("deep_json", lambda doc: corpus.deep_json(100_000), "nested deeper than 100 levels"),
    ("long_number", lambda doc: json.dumps(doc).replace('"hidden": 4', '"hidden": ' + "9" * 5000),
     "unreadable model config"),
    ("pp_threshold_text", _carry("threshold", "abc"), "metadata.postprocess.params.threshold must be a number in [0, 1]"),
    ("pp_max_gap_huge", _carry("max_gap", 10 ** 9), "metadata.postprocess.params.max_gap must be a whole number in 0..32"),
    ("pp_max_spur_huge", _carry("max_spur", 10 ** 9), "metadata.postprocess.params.max_spur must be"),
    ("pp_skeleton_huge", _carry("skeleton_distance", 10 ** 9), "metadata.postprocess.params.skeleton_distance"),
    ("pp_dst_text", _carry("dst", "yes"), "metadata.postprocess.params.dst must be true or false"),
    ("pp_unknown", _carry("colour", 1), "metadata.postprocess.params: unknown field(s) colour"),
    ("pp_not_object", lambda doc: doc["metadata"].update(postprocess=[]), "metadata.postprocess.params must be"),
]


@pytest.mark.parametrize("case, change, fragment", DAMAGE, ids=[d[0] for d in DAMAGE])
def test_a_bad_model_json_is_one_error_naming_the_folder_and_the_field(tmp_path, model_dir, case, change, fragment):
    folder = corpus.damaged_model(model_dir, tmp_path / case, change)
    with pytest.raises(ModelError) as err:
        load_model(folder)
    message = str(err.value)
    assert str(folder / "model.json") in message and fragment in message, message
    assert "\n" not in message and len(message) < 600


class _Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


@pytest.mark.filterwarnings("ignore:Detected pickle protocol:UserWarning")
@pytest.mark.parametrize("container", ["pickle", "torch"])
def test_weights_refusal_never_advises_weights_only_false(tmp_path, model_dir, container):
    import torch

    folder = corpus.damaged_model(model_dir, tmp_path / "evil", lambda doc: None)
    if container == "pickle":
        with open(folder / "weights.pt", "wb") as fh:
            pickle.dump({"input.weight": _Evil()}, fh)
    else:
        torch.save({"input.weight": _Evil()}, folder / "weights.pt")
    with pytest.raises(ModelError) as err:
        load_model(folder)
    message = str(err.value)
    assert "cannot load weights safely" in message and "never runs code" in message, message
    assert "weights_only" not in message and "Re-running" not in message and "trust" not in message


def test_weights_that_are_not_regular_files_are_refused(tmp_path, model_dir):
    folder = corpus.damaged_model(model_dir, tmp_path / "dev", lambda doc: None)
    os.remove(folder / "weights.pt")
    (folder / "weights.pt").symlink_to("/dev/zero")
    with pytest.raises(ModelError, match="weights.pt: not a regular file"):
        load_model(folder)
    os.remove(folder / "model.json")
    os.mkfifo(folder / "model.json")
    with pytest.raises(ModelError, match="model.json: not a regular file"):
        load_model(folder)


def test_the_ranges_cover_the_settings_and_admit_the_defaults():
    from core.seams.postprocess import POSTPROCESS_SCHEMA_VERSION as SEAMS_VERSION, PostprocessParams
    from core.seams.tuning import METADATA_KEY

    assert set(POSTPROCESS_RANGES) == {f.name for f in dataclasses.fields(PostprocessParams)}
    assert POSTPROCESS_SCHEMA_VERSION == SEAMS_VERSION and POSTPROCESS_KEY == METADATA_KEY
    assert set(MODEL_RANGES) <= {f.name for f in dataclasses.fields(ModelConfig)}
    assert set(TRAIN_RANGES) <= {f.name for f in dataclasses.fields(TrainConfig)}
    for name, rng in POSTPROCESS_RANGES.items():
        assert rng.accepts(getattr(PostprocessParams(), name)), name
    ModelConfig(), TrainConfig()  # the defaults pass their own checks


def test_the_bundled_model_still_loads():
    from core.resources import bundled_model_dir

    assert load_model(bundled_model_dir()).in_dim > 0


def test_the_command_line(tmp_path, model_dir):
    mesh = corpus.labelled_obj(tmp_path)
    out = tmp_path / "out.obj"
    cases = []
    for case, change, fragment in DAMAGE[:3] + DAMAGE[13:14] + DAMAGE[15:17]:
        folder = corpus.damaged_model(model_dir, tmp_path / case, change)
        cases.append((f"unwrap:{case}", ["unwrap", mesh, "--model", folder, "--out", out]))
    cases.append(("eval:hidden_float", ["eval", "--model", tmp_path / "hidden_float", tmp_path]))
    flags = [("--max-gap", "1000000000"), ("--max-spur", "1000000000"), ("--skeleton-distance", "1000000000"),
             ("--threshold", "nan"), ("--orders", "1000000000"), ("--min-shell-faces", "-5")]
    for flag, value in flags:
        cases.append((f"flag{flag}", ["unwrap", mesh, "--model", model_dir, "--out", out, flag, value]))
    for flag in ("--hidden", "--layers"):
        cases.append((f"train{flag}", ["train", mesh, "--from-scratch", "--out", tmp_path / "new", flag,
                                       "1000000000"]))
    cases.append(("eval--orders", ["eval", "--model", model_dir, mesh, "--orders", "0"]))
    results = run_batch(cases, seconds=60)
    for case, change, fragment in DAMAGE[:3] + DAMAGE[13:14] + DAMAGE[15:17]:
        assert_clean_error(results[f"unwrap:{case}"], str(tmp_path / case / "model.json"), fragment,
                           max_seconds=30)
    assert_clean_error(results["eval:hidden_float"], "model.hidden must be", max_seconds=30)
    for flag, _ in flags:
        assert_clean_error(results[f"flag{flag}"], f"{flag} must be", max_seconds=30)
    assert_clean_error(results["train--hidden"], "--hidden must be a positive whole number up to 4096")
    assert_clean_error(results["train--layers"], "--layers must be")
    assert_clean_error(results["eval--orders"], "--orders must be")
    assert not out.exists() and not (tmp_path / "new").exists()
