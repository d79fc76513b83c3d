"""Shared pieces of the learning benchmarks (bench_models, bench_fast_default, bench_inference,
bench_default_model): generated MakeHuman body splits, evaluation of the network alone, inference timing, training
to a CPU budget."""

from __future__ import annotations

import time

import numpy as np

from bench.common import MAKEHUMAN, median_s
from core.learn.metrics import best_tpr_at_fpr, confusion, rates, summed
from core.learn.predict import predict

DATA = MAKEHUMAN


def body_split(n_train: int, n_val: int, n_test: int, seed: int = 2026):
    """Generated MakeHuman bodies (core.data.family): ``(train, val, test)`` lists of ``(Mesh, seams)``."""
    from core.data.family import sample_bodies

    bodies = sample_bodies(DATA / "base" / "base.obj", DATA / "targets", n_train + n_val + n_test, seed=seed)
    pairs = [(m, m.uv_seams.copy()) for m in bodies]
    return pairs[:n_train], pairs[n_train:n_train + n_val], pairs[n_train + n_val:]


def evaluate(model, pairs, threshold: float = 0.5, max_fpr: float = 0.001) -> dict:
    """Micro figures at ``threshold`` plus the best TPR at FPR <= ``max_fpr`` (all test edges pooled)."""
    counts, probs, truths = [], [], []
    for mesh, seams in pairs:
        p = predict(mesh, model)
        counts.append(confusion(seams, p >= threshold))
        probs.append(p)
        truths.append(seams)
    out = rates(summed(counts))
    roc = best_tpr_at_fpr(np.concatenate(truths), np.concatenate(probs), max_fpr)
    out.update({"roc_tpr": roc["tpr"], "roc_fpr": roc["fpr"], "roc_threshold": roc["threshold"]})
    return out


def inference_ms(model, mesh, runs: int = 5) -> tuple[float, float]:
    """Median ms of ``predict`` on ``mesh``: (cold: graph and features built each time, warm: cached)."""
    from core.learn.predict import _GRAPH_CACHE

    def cold():
        _GRAPH_CACHE.pop(mesh, None)
        predict(mesh, model)

    warm = lambda: predict(mesh, model)  # noqa: E731
    return 1000 * median_s(cold, runs)[0], 1000 * median_s(warm, runs)[0]


def ten_k_face_mesh():
    """The MakeHuman base body decimated to about 10k faces (fast_simplification), for the inference target."""
    import fast_simplification
    from core.io import load_mesh
    from core.mesh import Mesh

    base = load_mesh(DATA / "base" / "base.obj", group="body")
    v, f = fast_simplification.simplify(base.vertices.astype(np.float32), base.faces.astype(np.int32),
                                        target_reduction=1 - 10_000 / base.n_faces)
    return Mesh(vertices=v.astype(np.float64), faces=f.astype(np.int64), name="mh_body_10k")


def train_with_cpu_budget(train_set, val_set, config, cpu_seconds: float):
    """Train until ``cpu_seconds`` of process CPU time are used (checked after each epoch).

    The shared machine makes wall time meaningless (our process gets a fraction of the 2 cores), while the CPU time
    the process consumes is close to what the same work costs on an idle machine. On an idle 2-core machine the
    wall time of ``c`` CPU-seconds lies between ``c / 2`` (both cores busy all along) and ``c``.
    Returns ``(TrainResult, cpu seconds used, wall seconds)``.
    """
    from core.progress import CancelToken
    from core.learn.training import train

    token = CancelToken()
    start_cpu, start_wall = time.process_time(), time.perf_counter()

    def watch(event):
        if time.process_time() - start_cpu >= cpu_seconds:
            token.cancel()

    result = train(train_set, val_set, config, progress=watch, cancel=token)
    return result, time.process_time() - start_cpu, time.perf_counter() - start_wall
