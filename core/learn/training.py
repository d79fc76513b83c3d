"""Training a seam model on labelled meshes (inductive: whole meshes are train, validation or test).

:func:`train` takes ``(Mesh, seams)`` pairs, builds each mesh's dual graph and features once, and optimizes
class-weighted cross-entropy with Adam. Training meshes get their own random endpoint orders (seeded per mesh), so
the network sees both orders of many edges; validation uses the order prediction uses (``ModelConfig.dual_seed``).
Several meshes can share one optimizer step (``TrainConfig.batch_meshes``): their graphs are joined as disjoint
components of one graph.

Model selection: after every epoch the validation loss (the same weighted cross-entropy) and F1 are computed; the
weights of the epoch with the lowest loss (``TrainConfig.select_by="val_loss"``, the paper's) or the highest F1
(``"val_f1"``) are kept and returned; training stops after ``patience`` epochs without improvement,
at ``max_epochs``, at the ``max_seconds`` budget, or when cancelled. Without validation meshes the training loss
selects instead.

Learning rate: constant (the paper's) or a half cosine over the run (``TrainConfig.lr_schedule="cosine"``), set
before every step.

Fine-tuning: ``initial`` (a trained :class:`SeamModel` with the same features and network configuration as
``config``) starts the run from its weights instead of fresh ones, e.g. to continue a long run with a new schedule or
to adapt a studio model to a few new meshes. The optimizer state starts fresh; ``initial`` itself is not changed.

Cancelling: ``cancel`` (a :class:`~core.progress.CancelToken`) is checked between epochs (and between batches);
``train`` then *returns* normally with ``result.cancelled = True`` and the best model so far (the initial weights,
``best_epoch = -1``, if no epoch finished). It never raises :class:`~core.progress.Cancelled`.
"""

from __future__ import annotations

import copy
import math
import random
import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch
from torch.nn import functional as F

from core.learn.config import POSTPROCESS_KEY, TrainConfig
from core.learn.dual import edge_values
from core.errors import GraphSeamError
from core.learn.metrics import confusion, rates, summed
from core.learn.models import SeamModel, build_model, resolve_arch
from core.learn.predict import node_probabilities, prepare_graph
from core.progress import CancelToken, ProgressCallback, report


@dataclass
class TrainResult:
    """What :func:`train` returns.

    Attributes:
        model: the :class:`SeamModel` with the best weights (eval mode).
        history: one dict per finished epoch: ``epoch`` (0-based), ``loss``, ``val_loss``, ``val_tpr``, ``val_fpr``,
            ``val_f1``, ``val_precision``, ``seconds`` (since training started).
        best_epoch: the epoch whose weights were kept (-1 if none finished).
        cancelled: True when stopped by the cancel token.
        stop_reason: ``"early_stopping"``, ``"max_epochs"``, ``"time_budget"`` or ``"cancelled"``.
        seconds: wall time of the whole call, graph preparation included.
    """

    model: SeamModel
    history: list[dict] = field(default_factory=list)
    best_epoch: int = -1
    cancelled: bool = False
    stop_reason: str = ""
    seconds: float = 0.0

    @property
    def best(self) -> dict:
        """The kept epoch's figures (``history[best_epoch]``; empty when no epoch finished)."""
        return self.history[self.best_epoch] if self.best_epoch >= 0 else {}


@dataclass
class _Graph:
    x: torch.Tensor
    edge_index: torch.Tensor
    y: torch.Tensor           # (N,) int64 node labels
    dual: object
    seams: np.ndarray         # (E,) bool edge labels


DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str = "auto") -> torch.device:
    """``"auto"``: the GPU when torch sees one, else the CPU; ``"cuda"`` without a GPU is a clear error."""
    if name not in DEVICES:
        raise GraphSeamError(f"unknown device {name!r}; choose one of {', '.join(DEVICES)}")
    if name == "cuda" and not torch.cuda.is_available():
        raise GraphSeamError("device cuda: torch sees no CUDA GPU here (use --device auto or cpu)")
    return torch.device("cuda" if name != "cpu" and torch.cuda.is_available() else "cpu")


def _to(graphs: list[_Graph], device: torch.device) -> list[_Graph]:
    if device.type == "cpu":
        return graphs
    return [replace(g, x=g.x.to(device), edge_index=g.edge_index.to(device), y=g.y.to(device)) for g in graphs]


def _time_left(config: TrainConfig, epochs_done: int, seconds: float) -> float:
    """Seconds until the run ends at the latest: its budget, or its remaining epochs at the mean epoch time."""
    left = (config.max_epochs - epochs_done) * seconds / max(epochs_done, 1)
    if config.max_seconds is not None:
        left = min(left, max(config.max_seconds - seconds, 0.0))
    return left


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2 ** 32))
    torch.manual_seed(seed)


def order_seed_base(config: TrainConfig) -> int:
    """The endpoint-order seed of training mesh 0 (mesh ``i`` gets this plus ``i``): one process and every
    data-parallel rank (``core.learn.distributed``) draw each mesh's order from it, so they see the same graphs."""
    return config.seed * 100_003 + 1


def _prepare(pairs, config: TrainConfig, what: str, seed_base: int | None,
             indices: list[int] | None = None) -> list[_Graph]:
    """The pairs' graphs; pair ``i`` of a training set gets the endpoint order of seed ``seed_base + indices[i]``
    (default ``i``): a data-parallel rank's share passes the pairs' indices in the whole set, so that every mesh
    is seen in the same order as in one process."""
    graphs = []
    for i, pair in enumerate(pairs):
        try:
            mesh, seams = pair
        except (TypeError, ValueError):
            raise GraphSeamError(f"{what} item {i}: expected a (mesh, seams) pair") from None
        seams = np.asarray(seams)
        if seams.shape != (mesh.n_edges,):
            raise GraphSeamError(f"{mesh.name}: seam labels have shape {seams.shape}, expected ({mesh.n_edges},) "
                                 "(one per canonical edge)")
        seams = seams.astype(bool)
        seed = None if seed_base is None else seed_base + (i if indices is None else int(indices[i]))
        x, edge_index, dual = prepare_graph(mesh, config.features, config.model, seed=seed,
                                            cache=seed_base is None)
        y = torch.from_numpy(seams[dual.node_edge].astype(np.int64))
        graphs.append(_Graph(x, edge_index, y, dual, seams))
    return graphs


def _join(graphs: list[_Graph]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Disjoint union of graphs (edge_index stays grouped by target, as each part is)."""
    if len(graphs) == 1:
        g = graphs[0]
        return g.x, g.edge_index, g.y
    offsets = np.cumsum([0] + [len(g.y) for g in graphs[:-1]])
    x = torch.cat([g.x for g in graphs])
    edge_index = torch.cat([g.edge_index + int(o) for g, o in zip(graphs, offsets)], dim=1)
    y = torch.cat([g.y for g in graphs])
    return x, edge_index, y


def _weighted_loss_sums(logits: torch.Tensor, y: torch.Tensor, weight: torch.Tensor) -> tuple[torch.Tensor, float]:
    """(sum of weighted per-node losses, sum of weights): their ratio is PyTorch's weighted mean."""
    loss = F.cross_entropy(logits, y, weight=weight, reduction="sum")
    return loss, float(weight[y].sum())


def evaluate_graphs(network, graphs: list[_Graph], weight: torch.Tensor, threshold: float) -> dict:
    """Weighted loss and micro metrics of ``network`` over prepared graphs."""
    loss_sum, weight_sum, counts = 0.0, 0.0, []
    was_training = network.training
    network.eval()
    try:
        with torch.inference_mode():
            for g in graphs:
                logits = network(g.x, g.edge_index)
                ls, ws = _weighted_loss_sums(logits, g.y, weight)
                loss_sum += float(ls)
                weight_sum += ws
                prob = torch.softmax(logits, dim=1)[:, 1].cpu().numpy()
                counts.append(confusion(g.seams, edge_values(g.dual, prob) >= threshold))
    finally:
        network.train(was_training)
    r = rates(summed(counts))
    return {"val_loss": loss_sum / max(weight_sum, 1e-12), "val_tpr": r["tpr"], "val_fpr": r["fpr"],
            "val_f1": r["f1"], "val_precision": r["precision"]}


def _cosine_factor(config: TrainConfig, epochs_done: float, seconds: float) -> float:
    """Half-cosine learning-rate factor in [0, 1] at the run's progress (epochs or budget, whichever is further)."""
    progress = epochs_done / config.max_epochs
    if config.max_seconds is not None and config.max_seconds > 0:
        progress = max(progress, seconds / config.max_seconds)
    return 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0)))


def _set_lr(optimizer: torch.optim.Optimizer, lr: float) -> None:
    for group in optimizer.param_groups:
        group["lr"] = lr


def check_initial(initial: SeamModel, config: TrainConfig) -> None:
    """Raise :class:`GraphSeamError` naming what differs when ``initial`` cannot seed the network ``config``
    builds (its features and network configuration, ``arch="fast"`` resolved as :func:`build_model` does)."""
    wanted = replace(config.model, arch=resolve_arch(config.model.arch))
    if initial.features.to_dict() != config.features.to_dict():
        raise GraphSeamError(f"cannot fine-tune: the initial model was trained on features "
                             f"{initial.features.to_dict()}, the config asks for {config.features.to_dict()}")
    if initial.config.to_dict() != wanted.to_dict():
        raise GraphSeamError(f"cannot fine-tune: the initial model's network is {initial.config.to_dict()}, "
                             f"the config asks for {wanted.to_dict()}")


def train(train_set, val_set, config: TrainConfig = TrainConfig(), progress: ProgressCallback | None = None,
          cancel: CancelToken | None = None, initial: SeamModel | None = None, device: str = "cpu") -> TrainResult:
    """Train a seam model on ``train_set``, selecting by ``val_set`` (both sequences of ``(Mesh, (E,) bool)``).

    Progress: one event per epoch, ``stage="train"``, ``done=epoch+1``, ``total=max_epochs``, metrics ``loss``,
    ``val_loss``, ``val_f1``, ``val_tpr``, ``val_fpr`` and ``left_s`` (seconds until the run ends at the latest).
    ``device``: ``"cpu"``, ``"cuda"`` or ``"auto"`` (:func:`resolve_device`); the returned model is on the CPU
    either way. See the module docstring for selection and cancelling.
    """
    start = time.perf_counter()
    if len(train_set) == 0:
        raise GraphSeamError("no training meshes")
    if initial is not None:
        check_initial(initial, config)
    seed_everything(config.seed)
    where = resolve_device(device)
    train_graphs = _to(_prepare(train_set, config, "training set", seed_base=order_seed_base(config)), where)
    val_graphs = _to(_prepare(val_set, config, "validation set", seed_base=None), where)
    if not any(bool(g.seams.any()) for g in train_graphs):
        raise GraphSeamError("the training meshes have no seam edges at all; nothing to learn")

    seed_everything(config.seed)
    model = build_model(config.features, config.model)
    if initial is not None:
        model.network.load_state_dict(copy.deepcopy(initial.network.state_dict()))
    network = model.network.to(where)
    network.train()
    optimizer = torch.optim.Adam(network.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    weight = torch.tensor([1.0, config.seam_weight], dtype=torch.float32, device=where)
    order_rng = np.random.default_rng(config.seed)

    result = TrainResult(model=model)
    best_state = copy.deepcopy(network.state_dict())
    best_score = float("inf")
    since_best = 0
    stop_reason = "max_epochs"
    for epoch in range(config.max_epochs):
        if cancel is not None and cancel.cancelled:
            stop_reason = "cancelled"
            break
        order = order_rng.permutation(len(train_graphs))
        loss_sum, weight_sum, interrupted = _train_epoch(network, optimizer, [train_graphs[i] for i in order],
                                                         config, weight, epoch, start, cancel)
        if interrupted:
            stop_reason = "cancelled"
            break
        entry = {"epoch": epoch, "loss": loss_sum / max(weight_sum, 1e-12)}
        if val_graphs:
            entry.update(evaluate_graphs(network, val_graphs, weight, config.threshold))
            score = entry["val_loss"] if config.select_by == "val_loss" else -entry["val_f1"]
        else:
            score = entry["loss"]
        entry["seconds"] = time.perf_counter() - start
        result.history.append(entry)
        if score < best_score:
            best_score, since_best, result.best_epoch = score, 0, epoch
            best_state = copy.deepcopy(network.state_dict())
        else:
            since_best += 1
        report(progress, "train", epoch + 1, config.max_epochs,
               **{k: entry[k] for k in ("loss", "val_loss", "val_f1", "val_tpr", "val_fpr") if k in entry},
               left_s=round(_time_left(config, epoch + 1, entry["seconds"])))
        if since_best >= config.patience:
            stop_reason = "early_stopping"
            break
        if config.max_seconds is not None and entry["seconds"] >= config.max_seconds:
            stop_reason = "time_budget"
            break

    network.load_state_dict(best_state)
    network.to("cpu").eval()
    result.cancelled = stop_reason == "cancelled"
    result.stop_reason = stop_reason
    result.seconds = time.perf_counter() - start
    _record_run(model, result, config, train_set, val_set, initial)
    return result


def _train_epoch(network, optimizer: torch.optim.Optimizer, graphs: list[_Graph], config: TrainConfig,
                 weight: torch.Tensor, epoch: int, start: float, cancel: CancelToken | None, step_weight=None):
    """One pass over ``graphs`` (already in this epoch's order), ``config.batch_meshes`` joined per optimizer step.
    Returns ``(weighted loss sum, weight sum, interrupted by cancel)``.

    A step's loss is its weighted loss sum over ``step_weight(its weight sum)`` (default: that weight sum, the
    weighted mean). Data-parallel ranks pass the mean of all ranks' weight sums, so that averaging their gradients
    gives exactly the gradient of one process's step over all their meshes joined (``core.learn.distributed``)."""
    loss_sum, weight_sum = 0.0, 0.0
    for b in range(0, len(graphs), config.batch_meshes):
        if cancel is not None and cancel.cancelled:
            return loss_sum, weight_sum, True
        if config.lr_schedule == "cosine":
            _set_lr(optimizer, config.lr * _cosine_factor(config, epoch + b / len(graphs),
                                                          time.perf_counter() - start))
        x, edge_index, y = _join(graphs[b:b + config.batch_meshes])
        logits = network(x, edge_index)
        ls, ws = _weighted_loss_sums(logits, y, weight)
        optimizer.zero_grad(set_to_none=True)
        (ls / (ws if step_weight is None else step_weight(ws))).backward()
        optimizer.step()
        loss_sum += float(ls.detach())
        weight_sum += ws
    return loss_sum, weight_sum, False


def _record_run(model: SeamModel, result: TrainResult, config: TrainConfig, train_set, val_set,
                initial: SeamModel | None) -> None:
    """Write how the model was trained into ``model.metadata`` (saved with it), with the provenance of the model
    it was fine-tuned from."""
    model.metadata.update({
        "train_config": config.to_dict(),
        "best_epoch": result.best_epoch,
        "epochs_run": len(result.history),
        "stop_reason": result.stop_reason,
        "train_meshes": [m.name for m, _ in train_set],
        "val_meshes": [m.name for m, _ in val_set],
        "best": ({k: v for k, v in result.history[result.best_epoch].items()} if result.best_epoch >= 0 else {}),
    })
    if initial is not None:
        model.metadata["fine_tuned_from"] = {k: initial.metadata.get(k) for k in
                                             ("train_config", "best_epoch", "epochs_run", "train_meshes", "best",
                                              "fine_tuned_from") if k in initial.metadata}
        if POSTPROCESS_KEY in initial.metadata:  # the same network: its tuned post-processing is where to start
            model.metadata[POSTPROCESS_KEY] = {**copy.deepcopy(initial.metadata[POSTPROCESS_KEY]),
                                               "inherited": True}
    if result.best_epoch >= 0:
        from core.learn.familiarity import build

        model.familiarity = build([m for m, _ in list(train_set) + list(val_set)], model)


def predicted_seams(mesh, model: SeamModel, threshold: float = 0.5) -> np.ndarray:
    """``(E,)`` bool: edges whose seam probability is at least ``threshold``."""
    from core.learn.predict import predict
    return predict(mesh, model) >= threshold


__all__ = ["DEVICES", "TrainResult", "check_initial", "resolve_device", "evaluate_graphs", "node_probabilities", "predicted_seams", "seed_everything", "train"]
