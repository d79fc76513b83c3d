"""Data-parallel training on Ray (``core.learn.distributed``): 2 actors in one gloo process group on the test
cluster train the network of a single-process run; the ranks end with the same weights and the model learns."""

from __future__ import annotations

from dataclasses import replace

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


def test_two_ranks_of_one_mesh_take_one_process_step_over_both(ray_cluster):
    """Each rank's loss over the mean weight sum, each mesh in its single-process endpoint order: 2 ranks of one
    mesh per step train exactly what one process does with both meshes joined per step (float noise apart)."""
    import numpy as np
    import torch

    from core.learn.distributed import train_distributed
    from core.learn.training import train

    data = labelled_cubes(1, n=4, seed=11) + labelled_cubes(1, n=6, seed=12)  # unequal weights: both count by theirs
    config = TrainConfig(features=FEATURES, model=ModelConfig(arch="sage-mean", hidden=16, layers=2, dropout=0.0),
                         lr=1e-2, seam_weight=5.0, max_epochs=6, patience=40, seed=5)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as each rank
    try:
        one = train(data, [], replace(config, batch_meshes=2))
    finally:
        torch.set_num_threads(threads)
    two = train_distributed(data, [], config, workers=2, address=ray_cluster)
    assert [round(h["loss"], 5) for h in two.history] == pytest.approx([round(h["loss"], 5) for h in one.history],
                                                                        abs=2e-5)
    for (name, a), b in zip(one.model.network.state_dict().items(), two.model.network.state_dict().values()):
        assert np.allclose(a.numpy(), b.numpy(), atol=1e-5), name


def test_graphseam_train_workers_on_the_cluster(ray_cluster, tmp_path):
    """``graphseam train DATA --workers 2 --address ADDR``: a model trained by 2 ranks, saved, loadable; --device
    cuda is refused with --workers."""
    from core.learn.checkpoint import load_model
    from tests.core.batch.conftest import run_cli, write_cube

    data = tmp_path / "data"
    data.mkdir()
    for i in range(5):
        write_cube(data / f"cube{i}.obj", n=4, seed=20 + i)
    out = tmp_path / "model"
    done = run_cli("--quiet", "train", data, "--from-scratch", "--arch", "fast", "--epochs", "3", "--workers", "2",
                   "--address", ray_cluster, "--out", out)
    assert done.returncode == 0, done.stderr
    model = load_model(out)
    assert model.metadata["distributed"]["workers"] == 2 and model.metadata["epochs_run"] == 3
    refused = run_cli("train", data, "--workers", "2", "--device", "cuda", "--out", tmp_path / "m2")
    assert refused.returncode == 2 and "--workers trains on CPU workers" in refused.stderr
    assert "Traceback" not in refused.stderr and not (tmp_path / "m2").exists()
