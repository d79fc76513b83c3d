"""Which parts of the tuned recipe (``core.learn.recipes.tuned``) help: an ablation on MH10000 at one budget.

Variants of GraphSAGE-mean 3 x 64 on the fast default's features (Fourier position, normal, Gaussian curvature,
dihedral angle, edge length ratio), lr 5e-3, seam weight 10:

- ``base``: the long run's recipe (constant learning rate, kept epoch by validation loss);
- ``+direction``: the edge direction feature added;
- ``+cosine``: a cosine learning-rate schedule over the budget and the kept epoch chosen by validation F1;
- ``tuned``: both (``recipes.tuned`` at seam weight 10 and no dropout);
- two variations of ``tuned``: seam weight 2 instead of 10, and dropout 0.2 before each convolution. (The final
  recipe has both: chosen among three 93-body runs by validation F1, where dropout, which slows the first
  minutes shown here, pays off over the hour.)

Each trains on the first ``--train`` MH10000 training bodies for ``--budget`` wall-clock seconds (seed 0, 1 torch
thread, two variants at a time, one per core), selects on the 3 validation bodies and is measured on the 3 test
bodies at threshold 0.5. REDUCED: 20 bodies and a few minutes per variant (the tuned long run is 93 bodies, an hour).

Usage::

    nice -n 10 python -m bench.exp_recipe [--budget 300] [--train 20]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import torch

from bench.common import machine_note, md_table, pct, write_table
from bench.exp_common import MH10000_DIR, detection, load_mh10000, probabilities, train_timed
from core.learn import recipes
from core.learn.config import FeatureConfig

HEADER = ["variant", "direction feature", "schedule / selection", "seam weight", "dropout", "epochs (kept)", "train s",
          "val F1 %", "FPR %", "TPR %", "Acc %", "F1 %"]
BASE_EDGE = ("dihedral", "length_ratio")


def variants() -> dict:
    tuned = recipes.tuned(seam_weight=10.0, dropout=0.0)
    base = replace(tuned, lr_schedule="constant", select_by="val_loss", patience=50,
                   features=FeatureConfig(vertex=tuned.features.vertex, edge=BASE_EDGE))
    return {
        "base": base,
        "+direction": replace(base, features=tuned.features),
        "+cosine": replace(tuned, features=base.features),
        "tuned": tuned,
        "tuned, seam weight 2": replace(tuned, seam_weight=2.0),
        "tuned, dropout 0.2": replace(tuned, model=replace(tuned.model, dropout=0.2)),
    }


def run_variant(name: str, data: str, n_train: int, budget: float | None) -> dict:
    """One variant in a worker process: load MH10000 from ``data``, train, measure."""
    torch.set_num_threads(1)
    return train_variant(name, load_mh10000(data), n_train, budget)


def train_variant(name: str, splits: dict, n_train: int, budget: float | None, max_epochs: int = 1000) -> dict:
    """Train variant ``name`` on the first ``n_train`` training pairs of ``splits``; validation F1 of the kept
    epoch and test detection at threshold 0.5."""
    config = replace(variants()[name], max_seconds=budget, max_epochs=max_epochs)
    model, facts = train_timed(splits["train"][:n_train], splits["val"], config)
    val_f1 = model.metadata["best"].get("val_f1", float("nan"))
    det = detection(splits["test"], probabilities(model, splits["test"]))
    return {"name": name, "facts": facts, "val_f1": val_f1, "detection": det, "config": config.to_dict()}


def rows_for(results: list[dict]) -> list[list]:
    rows = []
    for r in results:
        c, f, d = r["config"], r["facts"], r["detection"]
        rows.append([r["name"], "yes" if "direction" in c["features"]["edge"] else "no",
                     f"{c['lr_schedule']} / {c['select_by']}", c["seam_weight"], c["model"]["dropout"],
                     f"{f['epochs']} ({f['best_epoch']})",
                     f"{f['train_seconds']:.0f}", pct(r["val_f1"]), pct(d["fpr"], 3), pct(d["tpr"]),
                     pct(d["accuracy"]), pct(d["f1"])])
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--budget", type=float, default=300.0, help="training seconds per variant")
    ap.add_argument("--train", type=int, default=20, help="training bodies")
    ap.add_argument("--workers", type=int, default=2, help="variants trained at once (one core each)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    names = list(variants())
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(run_variant, names, [args.data] * len(names), [args.train] * len(names),
                                [args.budget] * len(names)))
    wall = time.perf_counter() - t0
    text = "\n".join([
        "# Ablation of the tuned training recipe on MH10000", "",
        f"Machine: {machine_note()} (per variant: 1 torch thread; {args.workers} variants at a time).", "",
        f"Each variant: GraphSAGE-mean 3 x 64, lr 5e-3, the fast default's features, trained on the "
        f"first {args.train} MH10000 training bodies for {args.budget:.0f} s (seed 0), kept epoch chosen on the 3 "
        "validation bodies, measured on the 3 test bodies at threshold 0.5 (micro). REDUCED: the tuned long run "
        "trains on 93 bodies for an hour (docs/experiments.md).", "",
        md_table(HEADER, rows_for(results)), "",
        f"Whole run: {wall:.0f} s.", ""])
    write_table("exp_recipe", text, {"rows": results, "machine": machine_note(), "wall_seconds": wall,
                                      "budget": args.budget, "train_meshes": args.train})


if __name__ == "__main__":
    main()
