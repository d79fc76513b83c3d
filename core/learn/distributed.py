"""Data-parallel training on Ray: ``train_distributed(train_set, val_set, config, workers=N, address=None)``.

N Ray actors (one CPU each) join one ``torch.distributed`` process group over gloo and train the same network
wrapped in ``DistributedDataParallel``: rank ``r`` holds the ``r``-th of N shares of the training meshes, drawn at
random with the run's seed (not every N-th file, whose order may follow a pattern), their graphs built there, in
parallel, and every optimizer step averages the gradients of the N ranks' batches, so a step sees
``N * batch_meshes`` meshes and an epoch takes ``1/N`` of the steps. Each step runs the single-process trainer's
own step (``core.learn.training._train_epoch``: the same loss, learning-rate schedule and batching), with each
rank's loss over the mean of the ranks' weight sums, and each mesh in the endpoint order it has in one process: a
step of N ranks of one mesh each is exactly one process's step over those N meshes joined. After every
epoch the loss sums are all-reduced, rank 0 evaluates the validation meshes (``evaluate_graphs``) and decides, for
all ranks, on the kept weights, early stopping and the time budget exactly as :func:`core.learn.training.train`
does; it returns the best weights, which the driver loads into the :class:`SeamModel` it returns. Ray starts in
this process (``workers`` CPUs) unless ``address`` names a cluster.

Needs the optional ``batch`` extra (Ray); without a cluster, torch's gloo backend on the local loopback.
"""

from __future__ import annotations

import copy
import logging
import os
import socket
import time

import numpy as np

from core.errors import GraphSeamError

_STOP_REASONS = ("", "early_stopping", "time_budget", "max_epochs")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


class _Rank:
    """One rank of the process group (made a Ray actor by :func:`train_distributed`)."""

    def __init__(self, rank: int, world: int, threads: int = 1):
        import torch

        self.rank, self.world = rank, world
        torch.set_num_threads(max(1, threads))

    def address(self) -> tuple[str, int]:
        import ray

        return ray.util.get_node_ip_address(), _free_port()

    def run(self, master: tuple[str, int], config_dict: dict, train_pairs: list, indices: list, val_pairs: list,
            initial_state, start: float) -> dict:
        import torch.distributed as dist

        from core.learn.config import TrainConfig

        dist.init_process_group("gloo", init_method=f"tcp://{master[0]}:{master[1]}", rank=self.rank,
                                world_size=self.world)
        try:
            return _fit(TrainConfig.from_dict(config_dict), train_pairs, indices, val_pairs, initial_state,
                        self.rank, self.world, start)
        finally:
            dist.destroy_process_group()


def _fit(config, train_pairs: list, indices: list, val_pairs: list, initial_state, rank: int, world: int,
         start: float) -> dict:
    """The training loop of one rank; rank 0 returns the history and the best weights. ``indices``: the training
    pairs' indices in the whole training set. ``start``: the run's start (``time.time()`` on the driver), turned
    into this process's ``perf_counter`` clock for the schedule."""
    import torch
    import torch.distributed as dist
    from torch.nn.parallel import DistributedDataParallel

    from core.learn import training as tr
    from core.learn.models import build_model

    start = time.perf_counter() - (time.time() - start)
    tr.seed_everything(config.seed)
    graphs = tr._prepare(train_pairs, config, "training set", seed_base=tr.order_seed_base(config),
                         indices=indices)
    val_graphs = tr._prepare(val_pairs, config, "validation set", seed_base=None) if rank == 0 else []
    tr.seed_everything(config.seed)
    model = build_model(config.features, config.model)
    if initial_state is not None:
        model.network.load_state_dict(initial_state)
    network = model.network
    network.train()
    ddp = DistributedDataParallel(network)  # broadcasts rank 0's weights: every rank starts from the same ones
    optimizer = torch.optim.Adam(ddp.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    weight = torch.tensor([1.0, config.seam_weight], dtype=torch.float32)
    rng = np.random.default_rng(config.seed + rank)

    def mean_weight(weight_sum: float) -> float:
        """The mean over the ranks of this step's weight sums: with DDP's averaging of the gradients, each mesh
        counts by its weight as in one process's joined batch (not each rank's batch equally)."""
        total = torch.tensor([weight_sum], dtype=torch.float64)
        dist.all_reduce(total)
        return float(total) / world

    counts = torch.tensor([len(graphs)], dtype=torch.int64)
    dist.all_reduce(counts, op=dist.ReduceOp.MAX)
    steps = -(-int(counts) // config.batch_meshes)  # every rank takes the same number of steps
    history, best_state, best_score, best_epoch, since_best = [], None, float("inf"), -1, 0
    stop = "max_epochs"
    for epoch in range(config.max_epochs):
        order = rng.permutation(len(graphs))
        epoch_graphs = [graphs[order[i % len(graphs)]] for i in range(steps * config.batch_meshes)]
        loss_sum, weight_sum, _ = tr._train_epoch(ddp, optimizer, epoch_graphs, config, weight, epoch, start, None,
                                                  step_weight=mean_weight)
        sums = torch.tensor([loss_sum, weight_sum], dtype=torch.float64)
        dist.all_reduce(sums)
        decision = torch.zeros(1, dtype=torch.int64)
        if rank == 0:
            entry = {"epoch": epoch, "loss": float(sums[0] / max(float(sums[1]), 1e-12))}
            if val_graphs:
                entry.update(tr.evaluate_graphs(network, val_graphs, weight, config.threshold))
                score = entry["val_loss"] if config.select_by == "val_loss" else -entry["val_f1"]
            else:
                score = entry["loss"]
            entry["seconds"] = time.perf_counter() - start
            history.append(entry)
            if score < best_score:
                best_score, best_epoch, since_best = score, epoch, 0
                best_state = copy.deepcopy(network.state_dict())
            else:
                since_best += 1
            if since_best >= config.patience:
                decision[0] = 1
            elif config.max_seconds is not None and entry["seconds"] >= config.max_seconds:
                decision[0] = 2
        dist.broadcast(decision, src=0)
        if int(decision):
            stop = _STOP_REASONS[int(decision)]
            break
    checksum = float(sum(float(p.detach().double().sum()) for p in network.parameters()))
    if rank != 0:
        return {"rank": rank, "checksum": checksum, "graphs": len(graphs)}
    return {"rank": 0, "checksum": checksum, "graphs": len(graphs), "history": history, "best_epoch": best_epoch,
            "stop_reason": stop, "state": best_state or copy.deepcopy(network.state_dict())}


def _init_ray(workers: int, address: str | None):
    try:
        import ray
    except ImportError:
        raise GraphSeamError("distributed training needs Ray: pip install -e \".[batch]\"") from None
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if ray.is_initialized():
        return ray, False
    common = {"log_to_driver": False, "logging_level": logging.ERROR, "namespace": "graphseam-train"}
    if address:
        try:
            ray.init(address=address, **common)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise GraphSeamError(f"--address {address}: no Ray cluster to connect to ({exc})") from None
    else:
        ray.init(address="local", num_cpus=workers, object_store_memory=200 * 1024 * 1024, include_dashboard=False,
                 **common)
    return ray, True


def train_distributed(train_set, val_set, config, workers: int = 2, address: str | None = None,
                      progress=None, initial=None, threads: int = 1):
    """Train like :func:`core.learn.training.train` on ``workers`` Ray actors (module docstring); returns a
    :class:`~core.learn.training.TrainResult` whose model's metadata also records ``distributed`` (workers,
    backend, the ranks' meshes, the seconds Ray and the actors took to start, which ``seconds`` leaves out: it
    counts from the graphs' preparation on, as ``train`` does). ``progress`` gets one ``train`` event per epoch
    once the run is over."""
    from core.learn import training as tr
    from core.learn.models import build_model
    from core.progress import report

    if workers < 1:
        raise GraphSeamError(f"--workers must be at least 1, got {workers}")
    if len(train_set) < workers:
        raise GraphSeamError(f"{workers} workers need at least {workers} training meshes, got {len(train_set)}")
    if initial is not None:
        tr.check_initial(initial, config)
    t0 = time.perf_counter()
    ray, owned = _init_ray(workers, address)
    try:
        actor = ray.remote(num_cpus=threads)(_Rank)
        ranks = [actor.remote(r, workers, threads) for r in range(workers)]
        master = ray.get(ranks[0].address.remote())
        state = None if initial is None else copy.deepcopy(initial.network.state_dict())
        t_run, start = time.perf_counter(), time.time()
        train_set = list(train_set)
        shares = [sorted(share.tolist()) for share in
                  np.array_split(np.random.default_rng(config.seed).permutation(len(train_set)), workers)]
        outs = ray.get([a.run.remote(master, config.to_dict(), [train_set[i] for i in share], share,
                                     list(val_set) if r == 0 else [], state, start)
                        for r, (a, share) in enumerate(zip(ranks, shares))])
    finally:
        if owned:
            ray.shutdown()
    lead = outs[0]
    if len({round(o["checksum"], 6) for o in outs}) != 1:
        raise GraphSeamError("distributed training: the ranks' weights differ (gradients were not synchronised)")
    model = build_model(config.features, config.model)
    model.network.load_state_dict(lead["state"])
    model.network.eval()
    result = tr.TrainResult(model=model, history=lead["history"], best_epoch=lead["best_epoch"],
                            stop_reason=lead["stop_reason"], seconds=time.perf_counter() - t_run)
    for entry in result.history:
        report(progress, "train", entry["epoch"] + 1, config.max_epochs,
               **{k: entry[k] for k in ("loss", "val_loss", "val_f1") if k in entry})
    tr._record_run(model, result, config, train_set, val_set, initial)
    model.metadata["distributed"] = {"workers": workers, "backend": "gloo", "address": address or "in-process",
                                     "meshes_per_rank": [o["graphs"] for o in outs],
                                     "ray_start_s": round(t_run - t0, 3)}
    return result
