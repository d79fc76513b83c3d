import numpy as np
import pytest
import torch

from core.learn.config import FeatureConfig, ModelConfig, TrainConfig
from core.errors import GraphSeamError
from core.learn.metrics import confusion, rates, summed
from core.learn.predict import predict
from core.progress import CancelToken
from core.learn.training import train
from tests.core.learning_meshes import labelled_cubes

FEATURES = FeatureConfig(vertex=("position", "normal", "gaussian_curvature"), edge=("dihedral",))


def quick(**kw) -> TrainConfig:
    base = dict(features=FEATURES, model=ModelConfig(arch="sage-mean", hidden=16, layers=2), lr=1e-2,
                seam_weight=5.0, max_epochs=40, patience=40, seed=3)
    base.update(kw)
    return TrainConfig(**base)


@pytest.fixture(scope="module")
def cubes():
    data = labelled_cubes(6, n=4, noise=0.02, seed=10)
    return data[:3], data[3:4], data[4:]


@pytest.fixture(scope="module")
def trained(cubes):
    tr, va, _ = cubes
    events = []
    result = train(tr, va, quick(), progress=events.append)
    return result, events


def test_learns_cube_seams_inductively(cubes, trained):
    result, _ = trained
    counts = [confusion(s, predict(m, result.model) >= 0.5) for m, s in cubes[2]]
    r = rates(summed(counts))
    assert r["tpr"] == 1.0 and r["fpr"] == 0.0  # unseen cubes: the 90-degree edges, nothing else


def test_progress_events_report_every_epoch(trained):
    result, events = trained
    assert [e.done for e in events] == list(range(1, len(result.history) + 1))
    assert all(e.stage == "train" and e.total == 40 for e in events)
    assert set(events[0].metrics) == {"loss", "val_loss", "val_f1", "val_tpr", "val_fpr", "left_s"}
    assert all(e.metrics["left_s"] >= 0 for e in events)


def test_time_left_is_the_budget_or_the_remaining_epochs_whichever_ends_first():
    from dataclasses import replace

    from core.learn.training import _time_left

    config = replace(quick(), max_epochs=10, max_seconds=None)
    assert _time_left(config, 2, 4.0) == pytest.approx(16.0)  # 8 epochs at 2 s
    assert _time_left(replace(config, max_seconds=5.0), 2, 4.0) == pytest.approx(1.0)
    assert _time_left(replace(config, max_seconds=3.0), 2, 4.0) == 0.0


def test_devices_resolve_to_the_cpu_here_and_cuda_without_a_gpu_is_a_clear_error():
    from core.errors import GraphSeamError
    from core.learn.training import resolve_device

    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(GraphSeamError, match="no CUDA GPU"):
            resolve_device("cuda")
    with pytest.raises(GraphSeamError, match="unknown device"):
        resolve_device("tpu")


def test_best_epoch_is_the_lowest_validation_loss_and_its_weights_are_kept(cubes, trained):
    result, _ = trained
    losses = [h["val_loss"] for h in result.history]
    assert result.best_epoch == int(np.argmin(losses))
    from core.learn.training import _prepare, evaluate_graphs
    graphs = _prepare(cubes[1], quick(), "validation set", seed_base=None)
    again = evaluate_graphs(result.model.network, graphs, torch.tensor([1.0, 5.0]), 0.5)
    assert again["val_loss"] == pytest.approx(losses[result.best_epoch], rel=1e-5)
    assert result.model.metadata["best_epoch"] == result.best_epoch


def test_fixed_seed_gives_identical_runs(cubes):
    tr, va, _ = cubes
    a = train(tr, va, quick(max_epochs=3))
    b = train(tr, va, quick(max_epochs=3))
    assert [h["loss"] for h in a.history] == [h["loss"] for h in b.history]
    for (ka, va_), (kb, vb) in zip(a.model.network.state_dict().items(), b.model.network.state_dict().items()):
        assert ka == kb and torch.equal(va_, vb)
    c = train(tr, va, quick(max_epochs=3, seed=4))
    assert [h["loss"] for h in c.history] != [h["loss"] for h in a.history]


def test_cancel_between_epochs_returns_the_best_so_far(cubes):
    tr, va, _ = cubes
    token = CancelToken()

    def progress(event):
        if event.done == 2:
            token.cancel()

    result = train(tr, va, quick(), progress=progress, cancel=token)
    assert result.cancelled and result.stop_reason == "cancelled"
    assert len(result.history) == 2 and result.best_epoch in (0, 1)


def test_cancel_before_start_returns_untrained_model(cubes):
    token = CancelToken()
    token.cancel()
    result = train(cubes[0], cubes[1], quick(), cancel=token)
    assert result.cancelled and result.history == [] and result.best_epoch == -1


def test_early_stopping_and_time_budget(cubes):
    tr, va, _ = cubes
    r = train(tr, va, quick(lr=3e-2, patience=2, max_epochs=200))
    assert r.stop_reason == "early_stopping"
    assert len(r.history) == r.best_epoch + 3 < 200
    t = train(tr, va, quick(max_seconds=1e-9))
    assert t.stop_reason == "time_budget" and len(t.history) == 1


def test_batched_steps_and_augmented_dual_train(cubes):
    tr, va, te = cubes
    cfg = quick(batch_meshes=3, max_epochs=30,
                model=ModelConfig(arch="sage-mean", hidden=16, layers=2, dual="augmented"))
    result = train(tr, va, cfg)
    p = predict(te[0][0], result.model)
    assert p.shape == (te[0][0].n_edges,)
    assert rates(confusion(te[0][1], p >= 0.5))["f1"] > 0.9


def test_training_without_validation_selects_by_training_loss(cubes):
    result = train(cubes[0], [], quick(max_epochs=4))
    assert "val_loss" not in result.history[0]
    assert result.best_epoch == int(np.argmin([h["loss"] for h in result.history]))


def test_bad_training_data_is_named(cubes):
    mesh, seams = cubes[0][0]
    with pytest.raises(GraphSeamError, match=f"{mesh.name}: seam labels have shape"):
        train([(mesh, seams[:-1])], [], quick())
    with pytest.raises(GraphSeamError, match="no seam edges"):
        train([(mesh, np.zeros_like(seams))], [], quick())
    with pytest.raises(GraphSeamError, match="no training meshes"):
        train([], [], quick())


def test_cosine_schedule_falls_from_lr_to_zero_by_epochs_or_budget():
    from core.learn.training import _cosine_factor
    cfg = quick(lr_schedule="cosine", max_epochs=10)
    assert _cosine_factor(cfg, 0, 0.0) == pytest.approx(1.0)
    assert _cosine_factor(cfg, 5, 0.0) == pytest.approx(0.5)
    assert _cosine_factor(cfg, 10, 0.0) == pytest.approx(0.0)
    timed = quick(lr_schedule="cosine", max_epochs=1000, max_seconds=100.0)
    assert _cosine_factor(timed, 1, 50.0) == pytest.approx(0.5)  # the budget is further along than the epochs
    assert _cosine_factor(timed, 1, 500.0) == pytest.approx(0.0)


def test_cosine_run_sets_the_learning_rate_and_still_learns(cubes):
    tr, va, te = cubes
    result = train(tr, va, quick(lr_schedule="cosine", max_epochs=30))
    r = rates(summed([confusion(s, predict(m, result.model) >= 0.5) for m, s in te]))
    assert r["tpr"] == 1.0 and r["fpr"] == 0.0
    assert result.model.metadata["train_config"]["lr_schedule"] == "cosine"


def test_select_by_val_f1_keeps_the_epoch_with_the_best_f1(cubes):
    tr, va, _ = cubes
    result = train(tr, va, quick(select_by="val_f1", max_epochs=15, patience=15))
    f1 = [h["val_f1"] for h in result.history]
    assert result.best_epoch == int(np.argmax(f1))  # first of the ties, like argmin for the loss


def test_unknown_schedule_or_selection_is_one_clear_error():
    with pytest.raises(GraphSeamError, match="lr_schedule 'step'"):
        quick(lr_schedule="step")
    with pytest.raises(GraphSeamError, match="select_by 'accuracy'"):
        quick(select_by="accuracy")


def test_fine_tuning_starts_from_the_initial_weights_and_leaves_them_alone(cubes, trained):
    tr, va, _ = cubes
    initial = trained[0].model
    before = {k: v.clone() for k, v in initial.network.state_dict().items()}
    from core.learn.training import _prepare, evaluate_graphs
    graphs = _prepare(va, quick(), "validation set", seed_base=None)
    start_loss = evaluate_graphs(initial.network, graphs, torch.tensor([1.0, 5.0]), 0.5)["val_loss"]
    fresh = train(tr, va, quick(max_epochs=1, lr=1e-5))
    tuned = train(tr, va, quick(max_epochs=1, lr=1e-5), initial=initial)
    # one step at a tiny learning rate: the fine-tuned run is where the initial model was, the fresh one is not
    assert tuned.history[0]["val_loss"] == pytest.approx(start_loss, rel=0.05)
    assert fresh.history[0]["val_loss"] > 2 * tuned.history[0]["val_loss"]
    for k, v in initial.network.state_dict().items():
        assert torch.equal(v, before[k])
    assert tuned.model.network is not initial.network
    assert tuned.model.metadata["fine_tuned_from"]["best_epoch"] == initial.metadata["best_epoch"]
    assert "fine_tuned_from" not in fresh.model.metadata


def test_fine_tuning_a_model_of_another_shape_is_one_clear_error(cubes, trained):
    tr, va, _ = cubes
    with pytest.raises(GraphSeamError, match="initial model's network"):
        train(tr, va, quick(model=ModelConfig(arch="sage-mean", hidden=8, layers=2)), initial=trained[0].model)
    with pytest.raises(GraphSeamError, match="initial model was trained on features"):
        train(tr, va, quick(features=FeatureConfig(vertex=("position",), edge=("dihedral",))),
              initial=trained[0].model)
