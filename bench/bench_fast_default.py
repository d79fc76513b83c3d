"""Choose the fast default (``--arch fast``) by measurement, and record its quality-versus-training-time curve.

Targets (issue 2, 2 cores): inference <= 50 ms on a 10k-face mesh; TPR >= 99 % at FPR <= 0.1 % on held-out
bodies after at most 2 minutes of training on 20 bodies.

Each candidate recipe trains on the same 20 generated bodies with the same budget of process CPU time (the
machine is shared, so wall time measures the other jobs more than ours; see learning_common.train_with_cpu_budget),
selects its epoch on 2 validation bodies and is scored on 4 test bodies never seen. Usage::

    python -m bench.bench_fast_default [--budget 120] [--candidates NAME,...] [--out fast_default_candidates]
    python -m bench.bench_fast_default --curve 60,120,240 [--out fast_default_curve]

The candidates are variations of the fast recipe; ``fast (chosen)`` is ``core.learn.recipes.recipe("fast")``, what
``--arch fast`` trains. (``bench/results/archive/fast_default.md`` is the curve of an earlier, 64-wide recipe.)
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import torch

from bench.common import machine_note, pct, write_table
from bench.learning_common import body_split, evaluate, inference_ms, ten_k_face_mesh, train_with_cpu_budget
from core.learn import recipes
from core.learn.config import FeatureConfig, ModelConfig, TrainConfig

PAPER_FEATURES = FeatureConfig()
RICH = FeatureConfig(vertex=("position", "normal", "gaussian_curvature"), edge=("dihedral", "length_ratio"))
FOURIER = FeatureConfig(vertex=("position_fourier", "normal", "gaussian_curvature"), edge=("dihedral", "length_ratio"))
RICH_DIRECTION = FeatureConfig(vertex=RICH.vertex, edge=RICH.edge + ("direction",))

CANDIDATES = {
    "paper-sage-mean": TrainConfig(features=PAPER_FEATURES, model=ModelConfig(arch="sage-mean")),
    "sage64-rich-lr5e-3": TrainConfig(features=RICH, model=ModelConfig(arch="sage-mean"), lr=5e-3,
                                      seam_weight=10.0),
    "sage64-fourier-lr5e-3": TrainConfig(features=FOURIER, model=ModelConfig(arch="sage-mean"), lr=5e-3,
                                         seam_weight=10.0),
    "sage32-fourier-lr1e-2": TrainConfig(features=FOURIER, model=ModelConfig(arch="sage-mean", hidden=32),
                                         lr=1e-2, seam_weight=10.0),
    "sage32x4-fourier-lr1e-2-w3": TrainConfig(features=FOURIER, model=ModelConfig(arch="sage-mean", hidden=32,
                                                                                  layers=4),
                                              lr=1e-2, seam_weight=3.0),
    "gin32-fourier-lr5e-3": TrainConfig(features=FOURIER, model=ModelConfig(arch="gin", hidden=32), lr=5e-3,
                                        seam_weight=10.0),
    "sage32-fourier-batch4": TrainConfig(features=FOURIER, model=ModelConfig(arch="sage-mean", hidden=32),
                                         lr=1e-2, seam_weight=10.0, batch_meshes=4),
    "sage32-rich-lr1e-2": TrainConfig(features=RICH, model=ModelConfig(arch="sage-mean", hidden=32), lr=1e-2,
                                      seam_weight=10.0),
    # the edge direction feature of the tuned recipe (bench/results/exp_recipe.md: F1 75 -> 86 % at 64 wide)
    "sage32-rich-direction-lr1e-2": TrainConfig(features=RICH_DIRECTION, model=ModelConfig(arch="sage-mean",
                                                                                           hidden=32),
                                                lr=1e-2, seam_weight=10.0),
    "sage32-rich-direction-valf1": TrainConfig(features=RICH_DIRECTION, model=ModelConfig(arch="sage-mean",
                                                                                          hidden=32),
                                               lr=1e-2, seam_weight=10.0, select_by="val_f1"),
    "fast (chosen)": recipes.recipe("fast"),
}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=120.0, help="training CPU-seconds per candidate")
    ap.add_argument("--candidates", help="comma-separated names (default: all)")
    ap.add_argument("--train", type=int, default=20)
    ap.add_argument("--out", help="results file name (default: fast_default_candidates, or fast_default_curve "
                                    "with --curve)")
    ap.add_argument("--curve", help="comma-separated training budgets in seconds for the chosen recipe, e.g. "
                                    "30,60,120,240: one full training run per budget, scored on the test bodies")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    names = args.candidates.split(",") if args.candidates else list(CANDIDATES)
    if args.curve:
        names = []
    train_set, val_set, test_set = body_split(args.train, 2, 4)
    mesh_10k = ten_k_face_mesh()
    rows, curves = [], {}
    for name in names:
        config = replace(CANDIDATES[name], max_seconds=None, max_epochs=10_000)
        result, cpu, wall = train_with_cpu_budget(train_set, val_set, config, args.budget)
        q = evaluate(result.model, test_set)
        cold, warm = inference_ms(result.model, mesh_10k)
        epochs = len(result.history)
        rows.append((name, config, result, q, cold, warm, cpu, epochs))
        curves[name] = [(h["seconds"], h["val_tpr"], h["val_fpr"], h["val_f1"]) for h in result.history]
        print(name, json.dumps({k: round(v, 5) for k, v in q.items()}), f"epochs {epochs}", flush=True)

    lines = [f"# Fast default: candidates under a {args.budget:.0f} CPU-second training budget",
             "",
             f"Machine: {machine_note()}",
             "",
             f"Data: {args.train} generated MakeHuman bodies (core.data.family, seed 2026) for training, 2 for validation "
             "(epoch selection), 4 held-out test bodies (26756 quads = 40134 edges each, 1133 seams). "
             "Test figures are micro averages at threshold 0.5; 'best TPR @ FPR<=0.1%' is the best ROC point over "
             "all test edges (the threshold that would meet the FPR bound). Inference: median of 5 runs after a "
             f"warm-up on the base body decimated to {mesh_10k.n_faces} faces, cold = features and dual graph "
             "built each call, warm = cached. Training cost is process CPU time (one run per candidate, not a median), "
             "stopped at the first epoch end past the budget; on an idle 2-core machine c CPU-seconds take "
             "between c/2 and c seconds of wall time.",
             "",
             "| candidate | arch | hidden x layers | features | lr | seam w | batch | epochs in budget | "
             "CPU-s/epoch | test TPR % | test FPR % | test F1 % | best TPR % @ FPR<=0.1% | infer cold ms | "
             "infer warm ms | targets |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, c, r, q, cold, warm, cpu, epochs in rows:
        feats = "+".join(c.features.vertex + c.features.edge)
        met_q = q["roc_tpr"] >= 0.99
        met_t = cold <= 50
        verdict = ("both met" if met_q and met_t else
                   f"missed: {'quality' if not met_q else ''}{' and ' if not met_q and not met_t else ''}"
                   f"{'inference' if not met_t else ''}")
        lines.append(f"| {name} | {c.model.arch} | {c.model.hidden}x{c.model.layers} | {feats} | {c.lr:g} | "
                     f"{c.seam_weight:g} | {c.batch_meshes} | {epochs} | {cpu / max(epochs, 1):.1f} | "
                     f"{pct(q['tpr'])} | {pct(q['fpr'])} | {pct(q['f1'])} | {pct(q['roc_tpr'])} | {cold:.0f} | "
                     f"{warm:.0f} | {verdict} |")
    if args.curve:
        lines = curve_lines(args, train_set, val_set, test_set, mesh_10k)
    lines += ["", "## Validation quality during training (validation bodies, threshold 0.5; wall seconds since the start)", ""]
    for name, pts in curves.items():
        lines.append(f"**{name}**: " + "; ".join(f"{s:.0f} s: TPR {pct(tpr)} / FPR {pct(fpr)} / F1 {pct(f1)}"
                                                for s, tpr, fpr, f1 in pts))
        lines.append("")
    write_table(args.out or ("fast_default_curve" if args.curve else "fast_default_candidates"),
                "\n".join(lines) + "\n")


def curve_lines(args, train_set, val_set, test_set, mesh_10k) -> list[str]:
    """One full run of the fast recipe per budget: the quality a user gets for a given training time."""
    chosen = recipes.recipe("fast")
    feats = "+".join(chosen.features.vertex + chosen.features.edge)
    lines = [f"# Fast default: quality versus training cost ({len(train_set)} training bodies)", "",
             f"Machine: {machine_note()}", "",
             f"Recipe (`core.learn.recipes.recipe('fast')`): {chosen.model.arch} -> {chosen.model.hidden}x"
             f"{chosen.model.layers}, features {feats}, lr {chosen.lr:g}, seam weight {chosen.seam_weight:g}, "
             f"{chosen.batch_meshes} mesh(es) per step. Each row is a separate seeded training run stopped at the "
             "first epoch end past its budget of process CPU seconds (the shared machine makes wall time "
             "meaningless; on an idle 2-core machine c CPU-seconds take between c/2 and c seconds), epoch selected "
             "on 2 validation bodies, scored on 4 held-out test bodies; 'best TPR @ FPR<=0.1%' is the best ROC "
             "point over all test edges. Target: TPR >= 99% at FPR <= 0.1% within 120 s (<= 240 CPU-s on 2 "
             "cores) on 20 bodies.", "",
             "| budget CPU-s | CPU-s used | wall s | epochs | best epoch | test TPR % | test FPR % | test F1 % | best TPR % @ FPR<=0.1% "
             "| threshold there | target |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for budget in [float(b) for b in args.curve.split(",")]:
        result, cpu, wall = train_with_cpu_budget(train_set, val_set,
                                                  replace(chosen, max_seconds=None, max_epochs=10_000), budget)
        q = evaluate(result.model, test_set)
        ok = q["roc_tpr"] >= 0.99 and cpu <= 240
        lines.append(f"| {budget:.0f} | {cpu:.0f} | {wall:.0f} | {len(result.history)} | {result.best_epoch} | {pct(q['tpr'])} | "
                     f"{pct(q['fpr'])} | {pct(q['f1'])} | {pct(q['roc_tpr'])} | {q['roc_threshold']:.3f} | "
                     f"{'met' if ok else 'missed'} |")
        print(lines[-1], flush=True)
    cold, warm = inference_ms(result.model, mesh_10k)
    lines += ["", f"Inference of the last model on the base body decimated to {mesh_10k.n_faces} faces "
              f"({mesh_10k.n_edges} edges): {cold:.0f} ms cold (features + dual graph built), {warm:.0f} ms warm "
              f"(cached); median of 5 after a warm-up. Target 50 ms: {'met' if cold <= 50 else 'missed'}."]
    return lines


if __name__ == "__main__":
    main()
