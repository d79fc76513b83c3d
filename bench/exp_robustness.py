"""The paper's supplement on MH10000: five random splits, the augmented dataset, and 19 originals grown to 93.

1. Five random splits: all MH10000 bodies pooled and re-split 93/3/3 (for the full 99) with five seeds; one model
   per split (same architecture and budget); mean +- std (population std over the 5) of test FPR/TPR/accuracy/F1.
2. Augmented dataset: ``core.data.augment`` applied to each split separately (train, validation and test bodies each
   get their own noisy copies, so no copy of a test body is ever trained on); trained on originals + copies,
   tested on the augmented test split and on the original test split.
3. 19 originals grown to 93: the first 19 training bodies plus noisy copies of them (74 copies, about 4 per body),
   tested on the original test split, beside a model trained on the 19 originals alone.

Noise (core.data.augment): a fraction 0.3 of the vertices get N(0, 0.1^2) x mean edge length on each coordinate.

Usage::

    nice -n 10 python -m bench.exp_robustness [--arch fast] [--budget 60] [--splits 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from bench.common import machine_note, md_table, pct, write_table
from bench.exp_common import (MH10000_DIR, config_for, detection, load_mh10000, pairs, probabilities, recipe_name,
                              train_timed)

from core.data.augment import augment

NOISE = {"fraction": 0.3, "mean": 0.0, "std": 0.1}
HEADER = ["experiment", "train meshes", "test meshes", "epochs", "train s", "FPR %", "TPR %", "Acc %", "F1 %"]


def augmented(pairs_in, copies: int, seed: int, keep_originals: bool = True) -> list:
    """Originals (optionally) plus ``copies`` noisy copies of each, labels carried unchanged."""
    out = list(pairs_in) if keep_originals else []
    for i, (mesh, _) in enumerate(pairs_in):
        out += pairs(augment(mesh, copies, NOISE["fraction"], NOISE["mean"], NOISE["std"], seed=seed * 1000 + i))
    return out


def grown(pairs_in, target: int, seed: int) -> list:
    """``pairs_in`` plus copies cycling over them until ``target`` meshes in all."""
    need = target - len(pairs_in)
    per = -(-need // len(pairs_in)) if need > 0 else 0
    copies = augmented(pairs_in, per, seed, keep_originals=False) if per else []
    # Take copies round-robin so every original gets about the same number.
    order = sorted(range(len(copies)), key=lambda j: (j % per, j // per)) if per else []
    return list(pairs_in) + [copies[j] for j in order[:max(need, 0)]]


def _fmt(det: dict) -> list[str]:
    return [pct(det["fpr"], 3), pct(det["tpr"]), pct(det["accuracy"]), pct(det["f1"])]


def _row(name, model_facts, test_set, det) -> list:
    return [name, model_facts["train_meshes"], len(test_set), model_facts["epochs"],
            f"{model_facts['train_seconds']:.0f}", *_fmt(det)]


def random_splits(pool: list, n_val: int, n_test: int, arch: str, budget: float, n_splits: int = 5,
                  max_epochs: int = 1000, n_train: int | None = None, log=print) -> tuple[list, dict]:
    """One model per seeded re-split of ``pool``; rows per split plus the mean +- std row."""
    rows, dets, facts_all = [], [], []
    for s in range(n_splits):
        order = np.random.default_rng([2026, s]).permutation(len(pool))
        val = [pool[i] for i in order[:n_val]]
        test = [pool[i] for i in order[n_val:n_val + n_test]]
        train = [pool[i] for i in order[n_val + n_test:]][:n_train]
        model, facts = train_timed(train, val, config_for(arch, budget, max_epochs=max_epochs, seed=s))
        det = detection(test, probabilities(model, test))
        dets.append(det)
        facts_all.append(facts)
        rows.append(_row(f"split {s} (seed {s})", facts, test, det))
        log(" | ".join(str(c) for c in rows[-1]))
    keys = ("fpr", "tpr", "accuracy", "f1")
    mean = {k: float(np.mean([d[k] for d in dets])) for k in keys}
    std = {k: float(np.std([d[k] for d in dets])) for k in keys}
    digits = {"fpr": 3, "tpr": 2, "accuracy": 2, "f1": 2}
    rows.append([f"mean +- std over {n_splits} splits", facts_all[0]["train_meshes"], n_test,
                 f"{np.mean([f['epochs'] for f in facts_all]):.0f}",
                 f"{np.mean([f['train_seconds'] for f in facts_all]):.0f}",
                 *[f"{pct(mean[k], digits[k])} +- {pct(std[k], digits[k])}" for k in keys]])
    return rows, {"per_split": dets, "mean": mean, "std": std, "facts": facts_all}


def augmentation_runs(splits: dict, arch: str, budget: float, copies: int = 1, grow_from: int = 19,
                      grow_to: int = 93, max_epochs: int = 1000, n_train: int | None = None,
                      log=print) -> tuple[list, dict]:
    """Rows for the augmented dataset and for ``grow_from`` originals grown to ``grow_to``."""
    train, val, test = splits["train"][:n_train], splits["val"], splits["test"]
    rows, data = [], {}
    cfg = config_for(arch, budget, max_epochs=max_epochs)
    aug_train, aug_val = augmented(train, copies, seed=1), augmented(val, copies, seed=2)
    aug_test = augmented(test, copies, seed=3)
    model, facts = train_timed(aug_train, aug_val, cfg)
    for name, ts in ((f"augmented dataset (+{copies} copy per body), augmented test", aug_test),
                     ("augmented dataset, original test", test)):
        det = detection(ts, probabilities(model, ts))
        rows.append(_row(name, facts, ts, det))
        data[name] = {"detection": det, "facts": facts}
        log(" | ".join(str(c) for c in rows[-1]))
    few = train[:grow_from]
    for name, tr in ((f"{len(few)} originals only", few),
                     (f"{len(few)} originals grown to {grow_to} by augmentation", grown(few, grow_to, seed=4))):
        model, facts = train_timed(tr, val, cfg)
        det = detection(test, probabilities(model, test))
        rows.append(_row(name, facts, test, det))
        data[name] = {"detection": det, "facts": facts}
        log(" | ".join(str(c) for c in rows[-1]))
    return rows, data


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--arch", default="fast")
    ap.add_argument("--budget", type=float, default=60.0, help="training seconds per model")
    ap.add_argument("--splits", type=int, default=5)
    ap.add_argument("--skip-splits", action="store_true")
    ap.add_argument("--train", type=int, default=None,
                    help="training bodies per split and for the augmented run (default: all)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)  # measured: 2 threads are 3-4x slower than 1 on these loaded cores
    t0 = time.perf_counter()
    splits = load_mh10000(args.data)
    pool = splits["train"] + splits["val"] + splits["test"]
    n_val, n_test = len(splits["val"]), len(splits["test"])
    sections, data = [], {"noise": NOISE, "arch": args.arch, "budget": args.budget}
    if not args.skip_splits:
        rows, data["random_splits"] = random_splits(pool, n_val, n_test, args.arch, args.budget, args.splits,
                                                      n_train=args.train)
        sections += ["## Five random splits", "", md_table(HEADER, rows), ""]
    rows, data["augmentation"] = augmentation_runs(splits, args.arch, args.budget, n_train=args.train)
    sections += ["## Augmentation", "", md_table(HEADER, rows), ""]
    wall = time.perf_counter() - t0
    text = "\n".join([
        "# Supplement on MH10000: random splits and augmentation", "",
        f"Machine: {machine_note()}", "",
        f"Data: MH10000 (`{args.data}`), {len(pool)} bodies of {pool[0][0].n_faces} faces. Model: `{args.arch}` "
        f"({recipe_name(args.arch)}) with a "
        f"{args.budget:.0f} s wall-clock training budget per model (REDUCED: the paper trains each to early "
        "stopping); training seed = split seed. "
        f"Training bodies per split and for the augmented-dataset run: {args.train or 'all'} (REDUCED when not all: "
        "the first ones of the split). Torch 1 thread under `nice -n 10`. Split seeds: permutation "
        "`default_rng([2026, s])` of the pooled "
        f"bodies, {n_val} validation, {n_test} test, the rest training. Augmentation noise: {NOISE} (std in mean "
        "edge lengths, core.data.augment), seeds per split and body. Detection: micro figures at threshold 0.5.", "",
        *sections, f"Whole run: {wall:.0f} s.", ""])
    data.update({"machine": machine_note(), "wall_seconds": wall})
    write_table("exp_robustness", text, data)


if __name__ == "__main__":
    main()
