"""Inference time of ``core.learn.predict.predict`` on a 10k-face mesh (issue 2 target: <= 50 ms on 2 cores).

Measures each network shape of interest with freshly initialised weights (the cost does not depend on the weight
values) on the MakeHuman base body decimated to about 10k faces. Reports the median of 5 runs after a warm-up:
process CPU time with ONE torch thread (the work itself: with two threads on an oversubscribed machine the OpenMP
threads spin while descheduled and inflate CPU time), and wall time with two threads (what a user of this shared
machine saw). Cold = features and dual graph built in the call, warm = cached (``core.learn.predict`` caches them per
mesh object).

    python -m bench.bench_inference
"""

from __future__ import annotations

import argparse

import torch

from bench.common import machine_note, median_s, write_table
from bench.learning_common import ten_k_face_mesh
from core.learn import recipes
from core.learn.config import FeatureConfig, ModelConfig
from core.learn.models import build_model
from core.learn.predict import _GRAPH_CACHE, predict

FAST = recipes.recipe("fast")
SHAPES = {
    "recipe 'fast'": (FAST.features, FAST.model),
    "sage-mean 32x3, the fast recipe's features": (FAST.features, ModelConfig(arch="sage-mean", hidden=32)),
    "sage-mean 64x3, paper features": (FeatureConfig(), ModelConfig(arch="sage-mean")),
    "gcn 64x3, paper features": (FeatureConfig(), ModelConfig(arch="gcn")),
    "gin 64x3, paper features": (FeatureConfig(), ModelConfig(arch="gin")),
}


def timed(fn, runs=5):
    """``(median wall ms, median CPU ms)`` of ``fn()`` over ``runs`` calls after a warm-up."""
    cpu: dict = {}
    wall, _ = median_s(fn, runs, cpu=cpu, name="fn")
    return 1000 * wall, 1000 * cpu["fn"]


def main(argv=None) -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    mesh = ten_k_face_mesh()
    rows = []
    for name, (features, config) in SHAPES.items():
        model = build_model(features, config)

        def cold():
            _GRAPH_CACHE.pop(mesh, None)
            predict(mesh, model)

        torch.set_num_threads(1)
        _, cc = timed(cold)
        _, wc = timed(lambda: predict(mesh, model))
        torch.set_num_threads(2)
        cw, _ = timed(cold)
        ww, _ = timed(lambda: predict(mesh, model))
        rows.append(f"| {name} | {cc:.0f} | {wc:.0f} | {cw:.0f} | {ww:.0f} | {'yes' if cw <= 50 else 'no'} |")
        print(rows[-1], flush=True)
    text = "\n".join([
        f"# Inference on a {mesh.n_faces}-face mesh ({mesh.n_edges} edges)", "", f"Machine: {machine_note()}", "",
        "Median of 5 after a warm-up. CPU ms: process CPU time with 1 torch thread, the load-independent measure "
        "of the work (one idle core would take about that long; two threads can at best halve it). Wall ms: 2 "
        "threads, the target's setting: 'cold wall <= 50 ms' (features and dual graph built inside the timing) is "
        "the target's check, meaningful only when the load average above is low.",
        "",
        "| network | cold CPU ms (1 thread) | warm CPU ms (1 thread) | cold wall ms (2 threads) | "
        "warm wall ms (2 threads) | cold wall <= 50 ms |",
        "|---|---|---|---|---|---|", *rows]) + "\n"
    write_table("inference", text)


if __name__ == "__main__":
    main()
