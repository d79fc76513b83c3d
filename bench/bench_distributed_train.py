"""Training on one process against 2 Ray workers (``core.learn.distributed``) on the same data, side by side.

Run: ``python -m bench.bench_distributed_train [--epochs E] [--seeds S] [--budget S] [--no-time-budget]``.

Data: the demo family (``core.data.demo``, seams labelled by construction), ``--train`` creatures to train on and
``--val`` others to select by and report. Recipe: ``core.learn.recipes.fast``. Two comparisons:

- epoch-matched (the target's: the same validation F1 within 1 point): one process with ``batch_meshes=2`` (2
  meshes' graphs joined per step) against 2 Ray actors with ``batch_meshes=1`` each (DDP: a step averages the
  gradients of both ranks' meshes), so both take the same optimizer steps of the same global batch of 2 meshes;
  ``--epochs`` epochs each (no early stopping, no time budget), over ``--seeds`` seeds (``TrainConfig.seed`` 0,
  1, ...), torch on 1 thread per process. Figures per seed and row, then each row's median validation F1 over
  the seeds, the difference of the medians and each row's spread (max - min), to tell a difference from seed
  noise.
- time-budget (skipped with ``--no-time-budget``): ``max_seconds = --budget``, one mesh per step, seed 0; one
  process with torch on 1 thread, one on all cores (what ``graphseam train`` does), and the 2 Ray actors of 1
  thread each.

Figures: the kept epoch's validation F1, TPR and FPR, the epochs run, and the training seconds (and for the
time-budget rows the wall time, Ray's start apart).
Writes bench/results/distributed_train.md (and .json).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace

from bench.common import machine_note, md_table, num, pct, write_table

ONE, TWO = "1 process, batch_meshes=2", "2 Ray workers x batch_meshes=1 (gloo DDP)"


def demo_data(count: int, offset: int = 0) -> list:
    from core.data.demo import demo_character

    meshes = [demo_character(1000 + offset + i) for i in range(count)]
    return [(m, m.uv_seams.copy()) for m in meshes]


def row(label: str, result, wall: float, extra: str = "") -> dict:
    best = result.best
    return {"label": label, "epochs": len(result.history), "best_epoch": result.best_epoch,
            "val_f1": best.get("val_f1"), "val_tpr": best.get("val_tpr"), "val_fpr": best.get("val_fpr"),
            "train_s": result.seconds, "wall_s": wall, "stop": result.stop_reason, "note": extra}


def _ray_note(result) -> str:
    return f"Ray start and actors {result.model.metadata['distributed']['ray_start_s']:.1f} s"


def time_budget_rows(train_set, val_set, budget: float) -> list[dict]:
    """The time-budget rows: 1 process on 1 thread and on all cores, then 2 Ray workers, ``budget`` s each."""
    import torch

    from core.learn import recipes
    from core.learn.distributed import train_distributed
    from core.learn.training import train

    config = replace(recipes.fast(), max_seconds=budget, max_epochs=100_000, patience=100_000)
    rows = []
    for threads in (1, os.cpu_count() or 1):
        torch.set_num_threads(threads)
        t = time.perf_counter()
        result = train(train_set, val_set, config)
        rows.append(row(f"1 process, {threads} thread(s)", result, time.perf_counter() - t))
        print(rows[-1], file=sys.stderr, flush=True)
    t = time.perf_counter()
    result = train_distributed(train_set, val_set, config, workers=2)
    rows.append(row("2 Ray workers x 1 thread (gloo DDP)", result, time.perf_counter() - t, _ray_note(result)))
    print(rows[-1], file=sys.stderr, flush=True)
    return rows


def epoch_matched_runs(train_set, val_set, epochs: int, seeds: int) -> list[dict]:
    """Per seed: 1 process joining 2 meshes per step, then 2 Ray workers of 1 mesh per step, ``epochs`` each."""
    import torch

    from core.learn import recipes
    from core.learn.distributed import train_distributed
    from core.learn.training import train

    base = replace(recipes.fast(), max_epochs=epochs, patience=100_000, max_seconds=None)
    runs = []
    for seed in range(seeds):
        torch.set_num_threads(1)
        t = time.perf_counter()
        result = train(train_set, val_set, replace(base, seed=seed, batch_meshes=2))
        runs.append({"seed": seed, **row(ONE, result, time.perf_counter() - t)})
        print(runs[-1], file=sys.stderr, flush=True)
        t = time.perf_counter()
        result = train_distributed(train_set, val_set, replace(base, seed=seed, batch_meshes=1), workers=2)
        runs.append({"seed": seed, **row(TWO, result, time.perf_counter() - t, _ray_note(result))})
        print(runs[-1], file=sys.stderr, flush=True)
    return runs


def summarize(runs: list[dict]) -> dict:
    """Each row's median, min, max and spread of the kept epoch's validation F1 over the seeds, and the 2-worker
    median minus the 1-process one (fractions; the text prints points)."""
    out = {}
    for label in (ONE, TWO):
        f1 = [r["val_f1"] for r in runs if r["label"] == label and r["val_f1"] is not None]
        out[label] = ({"seeds": len(f1), "median_f1": statistics.median(f1), "min_f1": min(f1), "max_f1": max(f1),
                       "spread_f1": max(f1) - min(f1)} if f1 else {"seeds": 0})
    if out[ONE]["seeds"] and out[TWO]["seeds"]:
        out["difference_f1"] = out[TWO]["median_f1"] - out[ONE]["median_f1"]
    return out


def _points(x) -> str:
    return "nan" if x is None else f"{100 * x:+.2f}"


def epoch_matched_text(args, runs: list[dict], summary: dict) -> str:
    per_seed = md_table(["seed", "run", "epochs", "kept epoch", "val F1 %", "val TPR %", "val FPR %", "training s"],
                        [[r["seed"], r["label"], r["epochs"], r["best_epoch"], pct(r["val_f1"]), pct(r["val_tpr"]),
                          pct(r["val_fpr"]), num(r["train_s"], 1)] for r in runs])
    stats = md_table(["run", "seeds", "median val F1 %", "min %", "max %", "spread (points)"],
                     [[label, s["seeds"], pct(s.get("median_f1")), pct(s.get("min_f1")), pct(s.get("max_f1")),
                       num(None if "spread_f1" not in s else 100 * s["spread_f1"], 2)]
                      for label, s in ((k, summary[k]) for k in (ONE, TWO))])
    diff = summary.get("difference_f1")
    spreads = [100 * summary[k]["spread_f1"] for k in (ONE, TWO) if "spread_f1" in summary[k]]
    verdict = ("" if diff is None else
               f"Median val F1 of the 2 workers minus that of 1 process: **{_points(diff)} points** "
               f"({'within' if abs(diff) <= 0.01 else 'outside'} the target's +-1 point); the rows' spreads over "
               f"the seeds are {' and '.join(f'{s:.2f}' for s in spreads)} points, so a difference smaller than "
               "them is seed noise.")
    return "\n".join([
        f"## Epoch-matched: {args.epochs} epochs, {args.seeds} seed(s)", "",
        f"Recipe `fast` for {args.epochs} epochs (`max_epochs`; no early stopping, no time budget), seeds "
        f"`TrainConfig.seed` = 0..{args.seeds - 1}, torch on 1 thread per process. The rows are matched so that "
        "only the process layout differs: every optimizer step sees the same global batch of 2 meshes (the "
        "single process joins 2 meshes' graphs into one step, `batch_meshes=2`; each of the 2 DDP ranks takes "
        "1 mesh and the step averages their gradients), so both take the same number of optimizer steps "
        f"({args.train // 2} an epoch) at the same learning rate, and a step is the same computation: each rank "
        "divides its loss by the mean of the ranks' weight sums and gives each mesh the endpoint order it has in "
        "one process, so 2 ranks of one mesh each take exactly one process's step over both meshes joined "
        "(tests/core/batch/test_distributed_train.py checks the weights agree to 1e-5). What still differs: "
        "which meshes share a step (each rank holds a random half of the meshes; one process pairs any two of its "
        "permutation) and float noise. The kept epoch is the one of lowest validation loss.", "",
        per_seed, "", stats, "", verdict, ""])


def time_budget_text(args, rows: list[dict]) -> str:
    table = md_table(["run", "epochs", "best epoch", "val F1 %", "val TPR %", "val FPR %", "training s", "wall s"],
                     [[r["label"], r["epochs"], r["best_epoch"], pct(r["val_f1"]), pct(r["val_tpr"]),
                       pct(r["val_fpr"]), num(r["train_s"], 1), num(r["wall_s"], 1)] for r in rows])
    return "\n".join([
        f"## Time budget: {args.budget:g} s, seed 0", "",
        f"Recipe `fast` with a budget of {args.budget:g} s (`max_seconds`; no early stopping), the same data "
        "for every row; the kept epoch is the one of lowest validation loss. The 2-worker row's training time "
        "starts when the actors start building their graphs (as the budget does); its wall time adds Ray's and the "
        "actors' start. An epoch of the 2 workers is half the optimizer steps of one process's, each step "
        "averaging the gradients of 2 meshes, so this comparison is of throughput, not of equal training.", "",
        table, ""])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=40,
                        help="epochs per run of the epoch-matched comparison (default 40)")
    parser.add_argument("--seeds", type=int, default=3,
                        help="seeds of the epoch-matched comparison, TrainConfig.seed 0..S-1 (default 3; 0 skips it)")
    parser.add_argument("--budget", type=float, default=120.0,
                        help="training seconds per run of the time-budget comparison (default 120)")
    parser.add_argument("--no-time-budget", action="store_true", help="skip the time-budget comparison")
    parser.add_argument("--train", type=int, default=12,
                        help="training creatures (default 12; even, so the epoch-matched rows take the same steps)")
    parser.add_argument("--val", type=int, default=4, help="validation creatures (default 4)")
    parser.add_argument("--name", default="distributed_train",
                        help="results name: bench/results/NAME.md and .json (default distributed_train)")
    args = parser.parse_args(argv)
    if args.seeds < 0 or args.epochs < 1:
        parser.error("--seeds must be at least 0 and --epochs at least 1")
    if args.seeds == 0 and args.no_time_budget:
        parser.error("--seeds 0 with --no-time-budget leaves nothing to run")
    if args.seeds and (args.train < 2 or args.train % 2):
        parser.error("the epoch-matched comparison needs an even --train of at least 2 (the same steps per epoch)")

    train_set, val_set = demo_data(args.train), demo_data(args.val, offset=args.train)
    data, parts = {}, [f"# Training on 1 process against 2 Ray workers: {args.train} demo creatures, {args.val} "
                       "for validation", ""]
    if args.seeds:
        runs = epoch_matched_runs(train_set, val_set, args.epochs, args.seeds)
        summary = summarize(runs)
        data["epoch_matched"] = {"epochs": args.epochs, "seeds": args.seeds, "runs": runs, "summary": summary}
        parts.append(epoch_matched_text(args, runs, summary))
    if not args.no_time_budget:
        rows = time_budget_rows(train_set, val_set, args.budget)
        data.update({"rows": rows, "budget_s": args.budget})
        parts.append(time_budget_text(args, rows))
    parts += [f"Machine: {machine_note()}", ""]
    write_table(args.name, "\n".join(parts), data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
