"""The one-click retrain (``core.learn.retrain``): fine-tuning the active model, and with a validation mesh the fast
network from scratch too, keeping the better by validation F1."""

from __future__ import annotations

import pytest

from core.learn.config import FeatureConfig, ModelConfig, TrainConfig
from core.learn.retrain import retrain
from core.learn.training import train
from tests.core.learning_meshes import uv_cube

SCRATCH_NETWORK = (32, 3)  # the fast network (its arch name resolves to sage-mean)


@pytest.fixture(scope="module")
def pairs():
    meshes = [uv_cube(3, size=1 + 0.2 * i, noise=0.02, seed=i) for i in range(3)]
    return [(m, m.uv_seams.copy()) for m in meshes]


@pytest.fixture(scope="module")
def initial(pairs):
    config = TrainConfig(features=FeatureConfig(vertex=("position",), edge=("dihedral",)),
                         model=ModelConfig(arch="sage-mean", hidden=8, layers=2), max_epochs=2)
    model = train(pairs[:2], pairs[2:], config).model
    model.metadata["postprocess"] = {"params": {"schema_version": 1, "threshold": 0.4}}
    return model


def test_with_a_validation_mesh_the_better_run_is_kept_and_recorded(pairs, initial):
    result = retrain(pairs[:2], pairs[2:], initial, max_epochs=2, max_seconds=None)
    choice = result.model.metadata["retrain_choice"]
    kept, other = choice["kept"], {"finetune": "scratch", "scratch": "finetune"}[choice["kept"]]
    assert choice[kept] >= choice[other] if kept == "finetune" else choice[kept] > choice[other]
    network = (result.model.config.hidden, result.model.config.layers)
    assert network == ((8, 2) if kept == "finetune" else SCRATCH_NETWORK) and result.history and not result.cancelled


def test_without_validation_it_fine_tunes_and_keeps_the_network_and_settings(pairs, initial):
    result = retrain(pairs[:2], [], initial, max_epochs=1, max_seconds=None)
    meta = result.model.metadata
    assert "retrain_choice" not in meta and result.model.config == initial.config
    assert meta["fine_tuned_from"]["train_config"] == initial.metadata["train_config"]
    carried = meta["postprocess"]
    assert carried["params"] == initial.metadata["postprocess"]["params"] and carried["inherited"]


def test_with_no_active_model_it_trains_the_fast_network(pairs):
    result = retrain(pairs[:2], pairs[2:], None, max_epochs=1, max_seconds=None)
    network = (result.model.config.hidden, result.model.config.layers)
    assert network == SCRATCH_NETWORK and "fine_tuned_from" not in result.model.metadata
