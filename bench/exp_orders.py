"""Averaging a model over endpoint orders at prediction (``core.learn.predict.predict(orders=K)``) on MH10000.

A line-graph node's features list its edge's two endpoints in a random order (fixed per mesh by a seed); training
sees many orders, prediction one. ``orders=K`` averages K orders, each paired with its reverse. This script measures,
for each model and K, the raw detection on the 3 test bodies at threshold 0.5 and at the validation bodies'
best-F1 threshold (computed with the same K), the oracle TPR at the paper's FPR, and the prediction time. Usage::

    nice -n 10 python -m bench.exp_orders --models x48_tuned-deep,x48_tuned [--orders 1,2,4,8] [--name exp_orders_x48]
"""

from __future__ import annotations

import argparse
import time

import torch

from bench.common import machine_note, md_table, pct, write_table
from bench.exp_common import (MH10000_DIR, PAPER_BEST, beats_paper, best_f1_threshold, detection, load_mh10000,
                              model_folder, probabilities)
from core.learn.checkpoint import load_model

HEADER = ["model", "orders", "FPR %", "TPR %", "Acc %", "val thr", "FPR % @val thr", "TPR % @val thr",
          "Acc % @val thr", "TPR % @ FPR<=0.04% (oracle)", "beats paper (@0.5 / @val thr)", "predict s per body"]


def measure(model, splits: dict, orders: int) -> dict:
    t = time.perf_counter()
    test_probs = probabilities(model, splits["test"], orders)
    seconds = (time.perf_counter() - t) / len(splits["test"])
    val = splits["val"]
    thr = best_f1_threshold([s for _, s in val], probabilities(model, val, orders))
    at_half, at_val = detection(splits["test"], test_probs), detection(splits["test"], test_probs, thr)
    return {"orders": orders, "detection": at_half, "val_threshold": thr, "detection_at_val_threshold": at_val,
            "beats_paper": beats_paper(at_half), "beats_paper_at_val_threshold": beats_paper(at_val),
            "predict_seconds_per_body": seconds}


def row(name: str, r: dict) -> list:
    d, v = r["detection"], r["detection_at_val_threshold"]
    yes = lambda b: "yes" if b else "no"  # noqa: E731
    return [name, r["orders"], pct(d["fpr"], 3), pct(d["tpr"]), pct(d["accuracy"]), f"{r['val_threshold']:.3f}",
            pct(v["fpr"], 3), pct(v["tpr"]), pct(v["accuracy"]), pct(d["roc_tpr_at_paper_fpr"]),
            f"{yes(r['beats_paper'])} / {yes(r['beats_paper_at_val_threshold'])}",
            f"{r['predict_seconds_per_body']:.2f}"]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--models", required=True, help="comma-separated model names (bench/data/exp_models, else "
                                                    "bench/models)")
    ap.add_argument("--orders", default="1,2,4,8", help="comma-separated K values")
    ap.add_argument("--name", default="exp_orders")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    splits = load_mh10000(args.data)
    ks = [int(k) for k in args.orders.split(",")]
    rows, data = [], {}
    for name in args.models.split(","):
        model = load_model(model_folder(name))
        data[name] = [measure(model, splits, k) for k in ks]
        rows += [row(name, r) for r in data[name]]
        print("\n".join(" | ".join(str(c) for c in r) for r in rows[-len(ks):]), flush=True)
    wall = time.perf_counter() - t0
    text = "\n".join([
        "# Averaging over endpoint orders at prediction (MH10000 test bodies)", "", f"Machine: {machine_note()}", "",
        f"Data: `{args.data}`, {len(splits['val'])} validation and {len(splits['test'])} test bodies. Each row "
        "averages the model's probabilities over K endpoint orders (`core.learn.predict.predict(orders=K)`: order i is "
        "seed dual_seed + i // 2, reversed for odd i; K = 1 is the single order every other table uses). The "
        "validation threshold is the best-F1 threshold on the validation bodies with the same K, applied to the "
        "test bodies. The oracle column is the best test ROC point with FPR at most the paper's, for reference. "
        f"Paper's best: FPR {pct(PAPER_BEST['fpr'])} %, TPR {pct(PAPER_BEST['tpr'])} %, accuracy "
        f"{pct(PAPER_BEST['accuracy'])} %.", "",
        md_table(HEADER, rows), "", f"Whole run: {wall:.0f} s.", ""])
    write_table(args.name, text, {"models": data, "machine": machine_note(), "wall_seconds": wall})


if __name__ == "__main__":
    main()
