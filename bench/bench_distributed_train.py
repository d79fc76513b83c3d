"""Training on one process against 2 Ray workers (``core.learn.distributed``), the same data and time budget, side
by side in one run: ``python -m bench.bench_distributed_train [--budget S]``.

Data: the demo family (``core.data.demo``, seams labelled by construction), ``--train`` creatures to train on and
``--val`` others to select by and report. Recipe: ``core.learn.recipes.fast`` with ``max_seconds = --budget``.
Rows: one process with torch on 1 thread, one process on all cores (what ``graphseam train`` does), and 2 Ray
actors of 1 thread each in one gloo process group (DDP: a step averages the gradients of both ranks' meshes).
Figures: the kept epoch's validation F1, TPR and FPR, the epochs run, and the wall time (Ray's start apart).
Writes bench/results/distributed_train.md (and .json).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

from bench.common import machine_note, md_table, num, pct, write_table


def demo_data(count: int, offset: int = 0) -> list:
    from core.data.demo import demo_character

    meshes = [demo_character(1000 + offset + i) for i in range(count)]
    return [(m, m.uv_seams.copy()) for m in meshes]


def row(label: str, result, wall: float, extra: str = "") -> dict:
    best = result.history[result.best_epoch] if result.best_epoch >= 0 else {}
    return {"label": label, "epochs": len(result.history), "best_epoch": result.best_epoch,
            "val_f1": best.get("val_f1"), "val_tpr": best.get("val_tpr"), "val_fpr": best.get("val_fpr"),
            "train_s": result.seconds, "wall_s": wall, "stop": result.stop_reason, "note": extra}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=float, default=120.0, help="training seconds per run (default 120)")
    parser.add_argument("--train", type=int, default=12, help="training creatures (default 12)")
    parser.add_argument("--val", type=int, default=4, help="validation creatures (default 4)")
    parser.add_argument("--name", default="distributed_train")
    args = parser.parse_args(argv)
    import torch

    from core.learn import recipes
    from core.learn.distributed import train_distributed
    from core.learn.training import train

    train_set, val_set = demo_data(args.train), demo_data(args.val, offset=args.train)
    config = replace(recipes.fast(), max_seconds=args.budget, max_epochs=100_000, patience=100_000)
    rows = []
    for threads in (1, os.cpu_count() or 1):
        torch.set_num_threads(threads)
        t = time.perf_counter()
        result = train(train_set, val_set, config)
        rows.append(row(f"1 process, {threads} thread(s)", result, time.perf_counter() - t))
        print(rows[-1], file=sys.stderr, flush=True)
    t = time.perf_counter()
    result = train_distributed(train_set, val_set, config, workers=2)
    wall = time.perf_counter() - t
    rows.append(row("2 Ray workers x 1 thread (gloo DDP)", result, wall,
                    f"Ray start and actors {result.model.metadata['distributed']['ray_start_s']:.1f} s"))
    print(rows[-1], file=sys.stderr, flush=True)
    table = md_table(["run", "epochs", "best epoch", "val F1 %", "val TPR %", "val FPR %", "training s", "wall s"],
                     [[r["label"], r["epochs"], r["best_epoch"], pct(r["val_f1"]), pct(r["val_tpr"]),
                       pct(r["val_fpr"]), num(r["train_s"], 1), num(r["wall_s"], 1)] for r in rows])
    text = "\n".join([
        f"# Training on 1 process against 2 Ray workers: {args.train} demo creatures, {args.val} for validation",
        "", f"Recipe `fast` with a budget of {args.budget:g} s (`max_seconds`; no early stopping), the same data "
        "for every row; the kept epoch is the one of lowest validation loss. The 2-worker row's training time "
        "starts when the actors start building their graphs (as the budget does); its wall time adds Ray's and the "
        "actors' start. An epoch of the 2 workers is half the optimizer steps of one process's, each step "
        "averaging the gradients of 2 meshes.", "", table, "",
        f"Machine: {machine_note()}", ""])
    write_table(args.name, text, {"rows": rows, "budget_s": args.budget})
    return 0


if __name__ == "__main__":
    sys.exit(main())
