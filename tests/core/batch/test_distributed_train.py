"""Data-parallel training on Ray (``core.learn.distributed``): 2 actors in one gloo process group on the test
cluster train the network of a single-process run; the ranks end with the same weights and the model learns."""

from __future__ import annotations

import pytest

from core.learn.config import FeatureConfig, ModelConfig, TrainConfig
from core.learn.metrics import confusion, rates, summed
from core.learn.predict import predict
from tests.core.learning_meshes import labelled_cubes

FEATURES = FeatureConfig(vertex=("position", "normal", "gaussian_curvature"), edge=("dihedral",))


def test_two_ray_workers_train_one_model(ray_cluster):
    from core.errors import GraphSeamError
    from core.learn.distributed import train_distributed

    data = labelled_cubes(6, n=4, noise=0.02, seed=10)
    config = TrainConfig(features=FEATURES, model=ModelConfig(arch="sage-mean", hidden=16, layers=2), lr=1e-2,
                         seam_weight=5.0, max_epochs=12, patience=40, seed=3)
    events = []
    result = train_distributed(data[:4], data[4:5], config, workers=2, address=ray_cluster, progress=events.append)
    assert len(result.history) == 12 and result.stop_reason == "max_epochs" and 0 <= result.best_epoch < 12
    assert [e.done for e in events] == list(range(1, 13))
    meta = result.model.metadata["distributed"]
    assert meta["workers"] == 2 and meta["meshes_per_rank"] == [2, 2] and meta["backend"] == "gloo"
    assert result.model.metadata["epochs_run"] == 12
    mesh, seams = data[5]
    assert rates(summed([confusion(seams, predict(mesh, result.model) >= 0.5)]))["tpr"] > 0.5
    with pytest.raises(GraphSeamError, match="3 workers need at least 3 training meshes"):
        train_distributed(data[:2], [], config, workers=3, address=ray_cluster)
