"""Every architecture with the paper's hyper-parameters on a small split of generated MakeHuman bodies.

Paper settings (section 6): 3 layers x 64 hidden, residual after every layer, GAT 3 hidden heads / 5 output heads /
attention dropout 0.2, GIN with a 2-layer MLP, weighted cross-entropy (seam weight 100), Adam lr 5e-4, early
stopping patience 50; features normalized position + normal + Gaussian curvature; line graph with random endpoint
order. What is reduced to fit 2 shared cores: the data (a few bodies instead of 93 characters) and the training
time (a fixed wall-clock budget per architecture instead of training to early stopping), both printed in the table.

Usage::

    python -m bench.bench_models [--budget 150] [--train 4] [--archs gcn,gat,...]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import torch

from bench.common import machine_note, pct, write_table
from bench.learning_common import body_split, evaluate, inference_ms
from core.learn import recipes
from core.learn.config import ARCHITECTURES
from core.learn.training import train


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=150.0, help="training seconds per architecture")
    ap.add_argument("--train", type=int, default=4, help="training bodies")
    ap.add_argument("--test", type=int, default=2, help="held-out test bodies")
    ap.add_argument("--archs", help="comma-separated (default: all)")
    ap.add_argument("--out", default="models")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    archs = args.archs.split(",") if args.archs else list(ARCHITECTURES)
    train_set, val_set, test_set = body_split(args.train, 1, args.test)
    rows = []
    for arch in archs:
        config = replace(recipes.paper(arch), max_seconds=args.budget, max_epochs=10_000)
        t = time.perf_counter()
        result = train(train_set, val_set, config)
        wall = time.perf_counter() - t
        q = evaluate(result.model, test_set)
        cold, warm = inference_ms(result.model, test_set[0][0])
        rows.append((arch, result, q, cold, warm, wall))
        print(arch, json.dumps({k: round(v, 5) for k, v in q.items()}), f"epochs {len(result.history)}",
              f"cold {cold:.0f} ms", flush=True)
    body = test_set[0][0]
    lines = [f"# Architectures with the paper's hyper-parameters ({args.budget:.0f} s of training each)", "",
             f"Machine: {machine_note()}", "",
             f"Data: {args.train} generated MakeHuman bodies for training, 1 for validation, {args.test} held-out "
             f"test bodies ({body.n_faces} triangles, {body.n_edges} edges, 1133 seams each). REDUCED to fit: "
             f"each architecture trains for a {args.budget:.0f} s wall-clock budget (the paper trains to early "
             "stopping with patience 50, i.e. hundreds of epochs), so slow architectures see far fewer epochs; the "
             "table says how many. Test figures: micro averages at threshold 0.5 over the test bodies; 'best TPR @ "
             "FPR<=0.1%' is the best ROC point. Inference on one body: median of 5 after a warm-up; cold = "
             "features + dual graph built each call, warm = cached.", "",
             "| arch | epochs in budget | best epoch | s/epoch | test TPR % | test FPR % | accuracy % | "
             "precision % | F1 % | best TPR % @ FPR<=0.1% | infer cold ms | infer warm ms |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for arch, r, q, cold, warm, wall in rows:
        n = len(r.history)
        lines.append(f"| {arch} | {n} | {r.best_epoch} | {r.history[-1]['seconds'] / max(n, 1):.1f} | "
                     f"{pct(q['tpr'])} | {pct(q['fpr'])} | {pct(q['accuracy'])} | {pct(q['precision'])} | "
                     f"{pct(q['f1'])} | {pct(q['roc_tpr'])} | {cold:.0f} | {warm:.0f} |")
    lines += ["", "`fast` is the `--arch fast` network with the paper's features and hyper-parameters here (its own "
              "recipe, with other features and learning rate, is benchmarked in fast_default_candidates.md and fast_default_sage32.md)."]
    write_table(args.out, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
