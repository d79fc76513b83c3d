"""Recipes for a demo-family model side by side (the bundled default model until 2026-12-17; it is now the
MakeHuman model of ``scripts/train_default_model.py``, measured by ``bench.bench_bundled_model``).

Each recipe is trained by ``scripts/train_demo_model.py``'s own function (fixed epochs, seeded: reproducible),
on the same 24 demo creatures, selected on the same 3 and measured on the same 3 held-out creatures: raw detection at
threshold 0.5, then the seams after post-processing with the core defaults and with the settings ``core.seams.tuning``
chose on the validation creatures, against the creatures' labels (micro TPR / FPR / F1, mean area distortion and
shells through ``quality="final"``, labels' own figures beside them), and the cold inference time on a demo
creature. Usage::

    nice -n 10 python -m bench.bench_default_model [--recipes bundled-2026-12,tuned-32x3]

Every candidate is a variation of a named recipe of ``core.learn.recipes``; ``tuned-32x6`` is ``recipes.demo()``,
what scripts/demo_model_config.json trains. Post-processing goes through ``core.pipeline``.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from dataclasses import replace

import torch

from bench.common import machine_line, write_table
from bench.learning_common import inference_ms
from core.learn import recipes
from core.learn.metrics import confusion, rates, summed
from core.learn.predict import predict
from core.pipeline import seams_from_probabilities
from core.seams import tuning as pp_tuning
from core.seams.postprocess import PostprocessParams
from scripts.train_demo_model import DEFAULT_CONFIG, train_default

DEMO_SPLIT = {"seed": 0, "train": 24, "val": 3, "test": 3}
_FAST = recipes.fast()
BUNDLED_2026_12 = {
    "demo": dict(DEMO_SPLIT),
    "train": replace(_FAST, model=replace(_FAST.model, arch="sage-mean"), lr=5e-3, max_epochs=60, patience=20,
                     max_seconds=None).to_dict(),
}
"""The recipe of the bundled model before the tuned one (its model.json holds the same): the fast recipe's
features and 3 x 32 network as GraphSAGE-mean, lr 5e-3, 60 epochs with patience 20."""


def tuned_recipe(hidden: int = 32, layers: int = 3, epochs: int = 80) -> dict:
    """The MH10000 tuned recipe (``core.learn.recipes.tuned``: Fourier positions, edge direction, cosine schedule
    over a fixed number of epochs, kept epoch by validation F1, seam weight 2, dropout 0.2) at the app's width, on
    the bundled model's demo split, with the post-processing settings tuned on the validation creatures. At 6 x 32
    over 80 epochs it is ``recipes.demo()``."""
    config = replace(recipes.tuned(layers=layers, hidden=hidden), max_epochs=epochs, patience=epochs)
    return {"demo": dict(DEMO_SPLIT), "train": config.to_dict(), "tune": True}


RECIPES = {"bundled-2026-12": BUNDLED_2026_12, "tuned-32x3": tuned_recipe(32, 3), "tuned-32x6": tuned_recipe(32, 6)}


def post_processed(pairs, probs, params: PostprocessParams) -> list:
    """The pipeline's seams from each mesh's probabilities with ``params``."""
    return [seams_from_probabilities(m, p, params)["ends"] for (m, _), p in zip(pairs, probs)]


def seam_figures(pairs, seams_list) -> dict:
    """Micro TPR / FPR / F1 of ``seams_list`` against the pairs' labels, and mean UV figures of their unwraps."""
    det = rates(summed(confusion(s, p) for (_, s), p in zip(pairs, seams_list)))
    uv = pp_tuning.mean_figures([pp_tuning.uv_figures(m, p, PostprocessParams().min_shell_faces)
                                 for (m, _), p in zip(pairs, seams_list)])
    return {**det, **uv}


def measure(name: str, recipe: dict, log=print) -> dict:
    model, meta, (_, _, test) = train_default(copy.deepcopy(recipe), progress=None, log=log)
    probs = [predict(m, model) for m, _ in test]
    carried = pp_tuning.carried_params(model)
    out = {"name": name, "recipe": recipe, "training_seconds": meta["training_seconds"],
           "test_meshes": meta["test_meshes"],
           "epochs": model.metadata["epochs_run"], "best_epoch": model.metadata["best_epoch"],
           "raw": seam_figures(test, [p >= 0.5 for p in probs]),
           "defaults": seam_figures(test, post_processed(test, probs, PostprocessParams())),
           "tuned_key": None if carried is None else pp_tuning.grid_key(carried),
           "labels": pp_tuning.labelled_figures(test)}
    if carried is not None:
        out["tuned"] = seam_figures(test, post_processed(test, probs, carried))
    out["predict_ms"] = inference_ms(model, test[0][0])[0]
    return out


def row(r: dict, which: str) -> list:
    f = r.get(which)
    if f is None:
        return [r["name"], which, "-", "-", "-", "-", "-", "-"]
    return [r["name"], which + (f" ({r['tuned_key']})" if which == "tuned" else ""), f"{100 * f['tpr']:.2f}",
            f"{100 * f['fpr']:.3f}", f"{100 * f['f1']:.2f}", f"{f['area_distortion']:.4f}", f"{f['shells']:.1f}",
            f["min_shell"]]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recipes", help=f"comma-separated (default: all of {', '.join(RECIPES)})")
    ap.add_argument("--out", default="default_model")
    args = ap.parse_args(argv)
    torch.set_num_threads(2)  # what scripts/train_demo_model.py uses
    t0 = time.perf_counter()
    results = [measure(n, RECIPES[n]) for n in (args.recipes.split(",") if args.recipes else RECIPES)]
    lab = results[0]["labels"]
    bundled = json.loads(DEFAULT_CONFIG.read_text())
    chosen = next((r["name"] for r in results if r["recipe"] == bundled), "none of these")
    lines = ["# The bundled default model: recipes side by side on the demo family", "",
             f"Machine: {machine_line()}; torch {torch.__version__}, 2 threads.", "",
             "Data: `core.data.demo.demo_family(30, seed=0)`: creatures 0-23 train, 24-26 select the kept epoch (and tune "
             "the post-processing settings), 27-29 are held out and measured here (micro over their edges; UV "
             "figures are means of `core.uv.unwrap` with quality 'final'). 'raw' = the network at threshold 0.5; "
             "'defaults' = `core.seams.postprocess` with the core defaults; 'tuned' = with the settings `core.seams.tuning` "
             "chose on the validation creatures (grid key threshold/skeleton distance/DST mode/seam ends), which "
             "the model then carries. 'predict ms' = median of 5 cold predictions (features and dual graph built) "
             "on creature 27.",
             "",
             "| recipe | seams | TPR % | FPR % | F1 % | area distortion | shells | min shell |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines += ["| " + " | ".join(str(c) for c in row(r, w)) + " |" for w in ("raw", "defaults", "tuned")]
    lines += [f"| labels | | 100 | 0 | 100 | {lab['area_distortion']:.4f} | {lab['shells']:.1f} | {lab['min_shell']} |",
              "", "| recipe | epochs (kept) | train s | predict ms |", "|---|---|---|---|"]
    lines += [f"| {r['name']} | {r['epochs']} ({r['best_epoch']}) | {r['training_seconds']:.0f} | "
              f"{r['predict_ms']:.0f} |" for r in results]
    lines += ["", f"The demo recipe (scripts/demo_model_config.json) is: **{chosen}**.", "",
              f"Whole run: {time.perf_counter() - t0:.0f} s.", ""]
    write_table(args.out, "\n".join(lines), {"results": results, "machine": machine_line()})


if __name__ == "__main__":
    main()
