"""Loading model folders without torch: the shipped models predict what torch predicts (to 1e-5), other
architectures and every bad folder go to ``core.learn.checkpoint`` (same models, same errors), and the torch-free
weights reader accepts tensor dictionaries only."""

import collections
import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from core.errors import ModelError
from core.learn.checkpoint import WEIGHTS_FILE, load_model, save_model
from core.learn.config import FeatureConfig, ModelConfig
from core.learn.infer import is_numpy_model, load_inference_model, load_numpy_model
from core.learn.models import build_model
from core.learn.predict import predict
from core.learn.weights_file import WeightsFormatError, read_state_dict
from tests.core.learning_meshes import uv_cube

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = [ROOT / "resources" / "models" / "default"] + sorted(p.parent for p in (ROOT / "bench" / "models").glob(
    "*/model.json"))
FEATURES = FeatureConfig(vertex=("position", "normal"), edge=("dihedral",))


def _meshes():
    from core.data.demo import demo_character

    out = [uv_cube(4, noise=0.02, seed=2), demo_character(3)]
    proxy = ROOT.parent / "shared" / "data" / "makehuman" / "proxymeshes" / "female1605.obj"
    if proxy.is_file():
        from core.io import load_mesh

        out.append(load_mesh(proxy))
    return out


@pytest.fixture(scope="module")
def meshes():
    return _meshes()


def test_every_shipped_model_loads_without_torch_and_predicts_as_torch_does(meshes):
    assert len(SHIPPED) >= 6
    for folder in SHIPPED:
        fast, slow = load_inference_model(folder), load_model(folder)
        assert is_numpy_model(fast) and not is_numpy_model(slow), folder
        assert fast.config == slow.config and fast.features == slow.features and fast.metadata == slow.metadata
        for mesh in meshes:
            for orders in (1, 2) if folder == SHIPPED[0] else (1,):  # orders=2 is the same forward pass twice
                diff = np.abs(predict(mesh, fast, orders=orders) - predict(mesh, slow, orders=orders)).max()
                assert diff < 1e-5, (folder.name, mesh.name, orders, diff)


@pytest.mark.parametrize("arch", ["gcn", "gin", "sage-pool", "sage-gcn", "fast"])
def test_saved_models_of_every_numpy_architecture_round_trip(tmp_path, arch):
    torch.manual_seed(0)
    model = build_model(FEATURES, ModelConfig(arch=arch, hidden=8, layers=2))
    save_model(tmp_path / "m", model, {"note": arch})
    loaded = load_inference_model(tmp_path / "m")
    assert is_numpy_model(loaded) and loaded.metadata["note"] == arch
    mesh = uv_cube(3)
    assert np.abs(predict(mesh, loaded) - predict(mesh, model)).max() < 1e-5


@pytest.mark.parametrize("arch", ["gat", "sage-lstm"])
def test_other_architectures_load_with_torch(tmp_path, arch):
    torch.manual_seed(0)
    model = build_model(FEATURES, ModelConfig(arch=arch, hidden=8, layers=2))
    save_model(tmp_path / "m", model)
    assert load_numpy_model(tmp_path / "m") is None
    loaded = load_inference_model(tmp_path / "m")
    assert not is_numpy_model(loaded)
    assert np.allclose(predict(uv_cube(2), loaded), predict(uv_cube(2), model), atol=1e-6)
    assert not is_numpy_model(load_inference_model(SHIPPED[0], backend="torch"))


def _errors(folder) -> tuple[str, str]:
    messages = []
    for load in (load_model, load_inference_model):
        with pytest.raises(ModelError) as info:
            load(folder)
        messages.append(str(info.value))
    return tuple(messages)


def test_bad_folders_fail_with_the_checkpoint_loaders_message(tmp_path):
    torch.manual_seed(0)
    save_model(tmp_path / "m", build_model(FEATURES, ModelConfig(arch="sage-mean", hidden=8, layers=2)))
    folder = tmp_path / "m"
    a, b = _errors(tmp_path / "nowhere")
    assert a == b and "not found" in a
    config = (folder / "model.json").read_text()
    document = json.loads(config)
    (folder / "model.json").write_text(json.dumps({**document, "in_dim": document["in_dim"] + 1}))
    a, b = _errors(folder)
    assert a == b and "in_dim" in a
    (folder / "model.json").write_text(config)
    state = torch.load(folder / WEIGHTS_FILE, weights_only=True)
    torch.save({k: v for k, v in state.items() if k != "output.bias"}, folder / WEIGHTS_FILE)
    a, b = _errors(folder)
    assert a == b and "do not fit" in a
    (folder / WEIGHTS_FILE).write_bytes(b"not a zip")
    a, b = _errors(folder)
    assert a == b and "cannot load weights safely" in a
    (folder / WEIGHTS_FILE).unlink()
    a, b = _errors(folder)
    assert a == b and "missing weights.pt" in a


def test_the_checkpoint_limits_hold_for_numpy_loading(tmp_path, monkeypatch):
    import core.learn.checkpoint as checkpoint
    import core.learn.infer as infer

    torch.manual_seed(0)
    save_model(tmp_path / "m", build_model(FEATURES, ModelConfig(arch="sage-mean", hidden=8, layers=2)))
    assert is_numpy_model(load_inference_model(tmp_path / "m"))
    for module in (checkpoint, infer):
        monkeypatch.setattr(module, "MAX_WEIGHTS_BYTES", 100)
    assert load_numpy_model(tmp_path / "m") is None
    a, b = _errors(tmp_path / "m")
    assert a == b and "more than the limit" in a
    monkeypatch.undo()
    for module in (checkpoint, infer):
        monkeypatch.setattr(module, "MAX_MODEL_PARAMETERS", 100)
    assert load_numpy_model(tmp_path / "m") is None
    a, b = _errors(tmp_path / "m")
    assert a == b and "parameters" in a


class _Evil:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_weights_with_foreign_objects_are_refused_without_running_them(tmp_path):
    marker = tmp_path / "pwned"
    torch.save({"input.weight": _Evil(str(marker))}, tmp_path / "w.pt")
    with pytest.raises(WeightsFormatError, match="refusing"):
        read_state_dict(tmp_path / "w.pt")
    assert not marker.exists()


def test_the_reader_rebuilds_every_tensor_layout(tmp_path):
    x = torch.arange(24, dtype=torch.float64).reshape(4, 6)
    saved = {"t": x.t(), "slice": x[1:3, ::2], "long": torch.arange(5), "bool": torch.tensor([True, False]),
             "half": torch.ones(3, dtype=torch.float16), "param": torch.nn.Parameter(torch.randn(3)),
             "empty": torch.zeros(0, 3), "scalar": torch.tensor(2.5), "shared": x[2]}
    torch.save(saved, tmp_path / "w.pt")
    read = read_state_dict(tmp_path / "w.pt")
    assert list(read) == list(saved)
    for k, v in saved.items():
        assert read[k].shape == tuple(v.shape) and np.array_equal(read[k], v.detach().numpy()), k
    torch.save(torch.nn.Linear(3, 2).state_dict(), tmp_path / "sd.pt")  # an OrderedDict with _metadata
    assert sorted(read_state_dict(tmp_path / "sd.pt")) == ["bias", "weight"]


class _Storage:
    pass


class _Tensor:
    def __init__(self, size, stride):
        self.size, self.stride = size, stride

    def __reduce__(self):
        return (torch._utils._rebuild_tensor_v2, (_Storage(), 0, self.size, self.stride, False,
                                                  collections.OrderedDict()))


class _Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        return ("storage", torch.FloatStorage, "0", "cpu", 4) if isinstance(obj, _Storage) else None


def _archive(path: Path, size, stride) -> Path:
    """A torch-style zip whose one tensor views a 4-float storage with ``size`` and ``stride``."""
    import io

    buf = io.BytesIO()
    _Pickler(buf, protocol=2).dump({"w": _Tensor(size, stride)})
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("archive/data.pkl", buf.getvalue())
        z.writestr("archive/byteorder", "little")
        z.writestr("archive/data/0", np.arange(4, dtype="<f4").tobytes())
    return path


def test_tensor_views_outside_their_storage_are_refused(tmp_path):
    assert np.array_equal(read_state_dict(_archive(tmp_path / "ok.pt", (2, 2), (1, 2)))["w"], [[0, 2], [1, 3]])
    with pytest.raises(WeightsFormatError, match="reaches element"):
        read_state_dict(_archive(tmp_path / "far.pt", (1000,), (1,)))
    with pytest.raises(WeightsFormatError, match="bad tensor layout"):
        read_state_dict(_archive(tmp_path / "neg.pt", (2,), (-1,)))
