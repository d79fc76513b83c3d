"""Table 1 of the paper on MH10000: seam detection and UV figures before/after post-processing, per architecture.

For every architecture (GCN, GAT, GraphSAGE mean/pool/gcn/lstm, GIN; the paper's hyper-parameters: 3 x 64,
residuals, seam weight 100, Adam lr 5e-4, patience 50) and the fast default (``--arch fast``), train on MH10000's
training split (selection by its validation split), then on the test split report FPR / TPR / accuracy (micro, at
threshold 0.5), F1, average area distortion and shell count before post-processing (BPP: the thresholded seams)
and after (APP: ``core.seams.postprocess.postprocess`` with its defaults), plus the artist's seams through the same
unwrap. REDUCED to fit 2 shared cores: each row has a wall-clock training budget (the paper trains to early
stopping) and GAT / SAGE-LSTM train on fewer meshes; the table states both per row.

Usage::

    nice -n 10 python -m bench.exp_table1 [--budget 150] [--slow-budget 150] [--slow-train 15] [--archs gcn,...]

``--archs`` takes architectures (the paper's setting for each) and the names of ``core.learn.recipes``
(``fast``, ``tuned``, ``tuned-deep``, ``tuned-deep-ft``, ``tuned-deep-ft-w1``, ...).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import torch

from bench import exp_pp_sweep
from bench.common import RESULTS, machine_note, md_table, num, pct, write_table
from bench.exp_common import (MH10000_DIR, MODELS_DIR, PAPER_BEST, Ensemble, artist_figures, beats_paper,
                              best_f1_threshold, bpp_app, cached_model, config_for, detection, load_mh10000,
                              model_folder, probabilities, recipe_name)
from core.learn.checkpoint import load_model
from core.learn.metrics import confusion, rates, summed
from core.seams.postprocess import PostprocessParams, ends_seams, threshold_seams

ALL_ARCHS = ("fast", "sage-mean", "gcn", "sage-gcn", "gin", "sage-pool", "gat", "sage-lstm")
SLOW_ARCHS = ("gat", "sage-lstm")
NAMES = {"gcn": "GCN", "gat": "GAT", "sage-mean": "GraphSAGE mean", "sage-pool": "GraphSAGE pool",
         "sage-gcn": "GraphSAGE gcn", "sage-lstm": "GraphSAGE LSTM", "gin": "GIN", "fast": "fast default",
         "tuned": "tuned (long-run recipe)",
         "tuned-deep": "tuned, 6 layers",
         "tuned-deep-ft": "tuned, 6 layers, continued", "tuned-deep-ft-w1": "tuned, 6 layers, continued, seam weight 1",
         "ensemble": "ensemble of long runs (mean probability)"}
"""How the rows name an ``--archs`` entry (a recipe or architecture without a name here is named as given)."""


def name_of(arch: str) -> str:
    return NAMES.get(arch, arch)
HEADER = ["model", "train meshes", "budget s", "epochs (best)", "train s", "FPR %", "TPR %", "Acc %", "F1 %",
          "TPR % @ FPR<=0.04%", "val thr", "FPR % @val thr", "TPR % @val thr", "Acc % @val thr", "dist BPP",
          "dist APP", "shells BPP", "shells APP", "min shell APP", "flips APP"]


def run_table1(splits: dict, archs=ALL_ARCHS, budget: float = 150.0, slow_budget: float = 150.0,
               slow_train: int = 15, n_train: int | None = None, params: PostprocessParams = PostprocessParams(),
               models_dir=MODELS_DIR, model_prefix: str = "table1",
               max_epochs: int = 1000, retrain: bool = False, eval_only: bool = False,
               val_params: dict | None = None, ensemble: list | None = None, seed: int = 0,
               initial=None, orders: int = 1, log=print) -> tuple[list[list], dict]:
    """Rows of Table 1 (``HEADER`` columns, artist row last) and the raw figures per row. ``val_params`` maps a
    model name (``PREFIX_ARCH``) to post-processing parameters chosen on the validation bodies
    (``exp_pp_sweep.best_params``); those rows also get their test figures with them (``app_val_params``).
    ``ensemble``: trained models (``exp_common.Ensemble`` members) for an extra row, ``ensemble``, that averages
    their probabilities; it is never trained here. ``initial``: a trained model the rows trained here start from
    (``core.learn.training.train``'s fine-tuning; only rows whose recipe has its features and network can use it).
    ``orders``: endpoint orders each model's probabilities are averaged over (``core.learn.predict.predict``), on the
    validation and the test bodies alike."""
    train_all, val, test = splits["train"], splits["val"], splits["test"]
    rows, data = [], {"rows": {}, "params": params.to_dict(), "orders": orders}
    for arch in tuple(archs) + (("ensemble",) if ensemble else ()):
        slow = arch in SLOW_ARCHS
        train_set = train_all[:slow_train] if slow else train_all[:n_train]
        b = slow_budget if slow else budget
        if arch == "ensemble":
            model = Ensemble(ensemble)
            facts, b = model.facts(), None
            train_set = train_all[:facts["train_meshes"]]
        else:
            config = config_for(arch, b, max_epochs=max_epochs, seed=seed)
            model, facts = cached_model(f"{model_prefix}_{arch}", train_set, val, config, retrain=retrain,
                                        models_dir=models_dir, any_config=eval_only, initial=initial)
        t = time.perf_counter()
        probs = probabilities(model, test, orders)
        det = detection(test, probs)
        thr = best_f1_threshold([s for _, s in val], probabilities(model, val, orders))
        det_thr = detection(test, probs, thr)
        bpp, app, _ = bpp_app(test, probs, params)
        det_ends = ends_detection(test, probs, params)
        det_ends_thr = ends_detection(test, probs, replace(params, threshold=thr))
        data["rows"][arch] = {"facts": facts, "detection": det, "bpp": bpp, "app": app, "budget": b,
                              "beats_paper": beats_paper(det), "val_threshold": thr,
                              "features": model.features.to_dict(), "lr": model.metadata["train_config"]["lr"],
                              "seam_weight": model.metadata["train_config"]["seam_weight"],
                              "detection_at_val_threshold": det_thr,
                              "beats_paper_at_val_threshold": beats_paper(det_thr),
                              "detection_with_ends": det_ends, "beats_paper_with_ends": beats_paper(det_ends),
                              "detection_with_ends_at_val_threshold": det_ends_thr,
                              "beats_paper_with_ends_at_val_threshold": beats_paper(det_ends_thr),
                              "eval_seconds": time.perf_counter() - t}
        chosen = (val_params or {}).get(f"{model_prefix}_{arch}")
        if chosen is not None:
            _, app_val, _ = bpp_app(test, probs, chosen)
            data["rows"][arch]["app_val_params"] = {"params": chosen.to_dict(), **app_val}
        budget_text = "none" if b is None else f"{b:.0f}"
        rows.append([name_of(arch), len(train_set), budget_text, f"{facts['epochs']} ({facts['best_epoch']})",
                     f"{facts['train_seconds']:.0f}", pct(det["fpr"], 3), pct(det["tpr"]), pct(det["accuracy"]),
                     pct(det["f1"]), pct(det["roc_tpr_at_paper_fpr"]), num(thr, 3), pct(det_thr["fpr"], 3),
                     pct(det_thr["tpr"]), pct(det_thr["accuracy"]), num(bpp["area_distortion"]),
                     num(app["area_distortion"]), num(bpp["shells"], 1), num(app["shells"], 1), app["min_shell"],
                     app["flips"]])
        log(" | ".join(str(c) for c in rows[-1]))
    art = artist_figures(test, params.min_shell_faces)
    data["artist"] = art
    rows.append(["artist seams (same unwrap)", "", "", "", "", "0", "100", "100", "100", "", "", "", "", "",
                 num(art["area_distortion"]), num(art["area_distortion"]), num(art["shells"], 1),
                 num(art["shells"], 1), art["min_shell"], art["flips"]])
    return rows, data


def ends_detection(test_set, probs, params: PostprocessParams) -> dict:
    """Micro detection figures of the thresholded seams after the seam-ends stage alone (``core.seams.ends``: short
    gaps closed, short stubs pruned; no skeleton, small-shell merge or DST), against the artist's seams."""
    counts = []
    for (mesh, truth), p in zip(test_set, probs):
        seams = ends_seams(mesh, p, threshold_seams(mesh, p, params.threshold), params)
        counts.append(confusion(truth, seams))
    return rates(summed(counts))


def targets_text(data: dict, params: PostprocessParams) -> list[str]:
    """Met/missed lines for the issue's targets."""
    art = data["artist"]
    out = []
    detection_targets = (
        ("beats_paper", f"- Beat the paper's best detection (FPR <= {pct(PAPER_BEST['fpr'], 2)} %, TPR >= "
                        f"{pct(PAPER_BEST['tpr'])} %, accuracy >= {pct(PAPER_BEST['accuracy'])} %) at threshold 0.5: "),
        ("beats_paper_at_val_threshold", "- The same at the threshold of best validation F1 (chosen on the validation "
                                         "bodies, applied unchanged to the test bodies): "),
        ("beats_paper_with_ends", "- The same for the thresholded seams after the seam-ends stage alone (a "
                                  "post-processing rule, not the network: the paper's figures are the network's): "),
        ("beats_paper_with_ends_at_val_threshold", "- The same, thresholded at the validation threshold, then the "
                                                   "seam-ends stage alone: "))
    for key, text in detection_targets:
        met = [name_of(a) for a, r in data["rows"].items() if r[key]]
        out.append(text + (f"MET by {', '.join(met)}." if met else "MISSED by every row."))
    if "fast" in data["rows"]:
        d = data["rows"]["fast"]["detection"]
        out.append(f"- Fast default: FPR {pct(d['fpr'], 3)} %, TPR {pct(d['tpr'])} %, accuracy "
                   f"{pct(d['accuracy'])} % ({'beats' if beats_paper(d) else 'does not beat'} the paper's best).")
    for arch, r in data["rows"].items():
        app = r["app"]
        within = abs(app["shells"] - art["shells"]) <= 0.2 * art["shells"]
        small = app["small_shells"] == 0
        dist = app["area_distortion"] <= art["area_distortion"]
        out.append(f"- {name_of(arch)} after post-processing: shells {app['shells']:.1f} vs artist {art['shells']:.1f} "
                   f"({'within' if within else 'NOT within'} 20 %); shells below {params.min_shell_faces} faces: "
                   f"{app['small_shells']} ({'met' if small else 'missed'}); area distortion "
                   f"{app['area_distortion']:.3f} vs artist {art['area_distortion']:.3f} "
                   f"({'met' if dist else 'missed'}).")
        if "app_val_params" in r:
            v = r["app_val_params"]
            within = abs(v["shells"] - art["shells"]) <= 0.2 * art["shells"]
            out.append(f"- {name_of(arch)} after post-processing with the parameters chosen on the validation bodies "
                       f"(bench.exp_pp_sweep: threshold {v['params']['threshold']}, skeleton distance "
                       f"{v['params']['skeleton_distance']}, seam ends "
                       f"{'on' if v['params'].get('max_gap', 0) or v['params'].get('max_spur', 0) else 'off'}, DST "
                       f"{'keeping' if v['params'].get('dst_keep_seams', True) else 'replacing'} seams): "
                       f"shells {v['shells']:.1f} "
                       f"({'within' if within else 'NOT within'} 20 %); shells below {params.min_shell_faces} faces: "
                       f"{v['small_shells']}; area distortion {v['area_distortion']:.3f} vs artist "
                       f"{art['area_distortion']:.3f} "
                       f"({'met' if v['area_distortion'] <= art['area_distortion'] else 'missed'}).")
    return out


def swept_params(results_dir=RESULTS, names=("exp_pp_sweep",)) -> dict:
    """``{model name: parameters}`` chosen on the validation bodies by the bench.exp_pp_sweep runs written as
    ``bench/results/NAME.json``, for those that have run."""
    out = {}
    for name in names:
        out.update(_swept(results_dir / f"{name}.json"))
    return out


def _swept(path) -> dict:
    if not path.exists():
        return {}
    sweep = json.loads(path.read_text())
    best = exp_pp_sweep.best_params(sweep)
    return {} if best is None or "model" not in sweep else {sweep["model"]: best}


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--budget", type=float, default=150.0, help="training seconds per fast architecture")
    ap.add_argument("--slow-budget", type=float, default=150.0, help="training seconds for GAT / SAGE-LSTM")
    ap.add_argument("--train", type=int, default=None, help="training meshes for the other rows (default: all)")
    ap.add_argument("--slow-train", type=int, default=15, help="training meshes for GAT / SAGE-LSTM")
    ap.add_argument("--archs", help="comma-separated architectures or core.learn.recipes names (default: all "
                                    "architectures and the fast recipe)")
    ap.add_argument("--retrain", action="store_true", help="ignore models cached in bench/data/exp_models")
    ap.add_argument("--eval-only", action="store_true",
                    help="use the cached models even where their training config differs from today's")
    ap.add_argument("--name", default="exp_table1", help="results file name (bench/results/NAME.md)")
    ap.add_argument("--model-prefix", default="table1", help="models are cached as bench/data/exp_models/PREFIX_ARCH")
    ap.add_argument("--ensemble", help="comma-separated model names (bench/data/exp_models/NAME, else "
                                       "bench/models/NAME) for an extra row averaging their probabilities")
    ap.add_argument("--seed", type=int, default=0, help="training seed (TrainConfig.seed) of the rows trained here")
    ap.add_argument("--sweeps", default="exp_pp_sweep",
                    help="comma-separated bench.exp_pp_sweep results (NAME of bench/results/NAME.json) whose "
                         "validation-chosen parameters are applied to their model's row")
    ap.add_argument("--orders", type=int, default=1,
                    help="endpoint orders each model is averaged over at prediction (2 = both orders of every edge)")
    ap.add_argument("--init", help="model name (bench/data/exp_models/NAME, else bench/models/NAME) whose weights the "
                                   "rows trained here start from (the tuned-deep-ft recipes continue a 6-layer run)")
    return ap.parse_args(argv)


def intro_lines(args, splits: dict, params: PostprocessParams) -> list[str]:
    """The table's description: data, settings, what was reduced, how detection and UV figures are measured."""
    test = splits["test"]
    n_tr, n_va, n_te = (len(splits[s]) for s in ("train", "val", "test"))
    return [
        "# Table 1 on MH10000: architectures, seam detection and UV figures before/after post-processing", "",
        f"Machine: {machine_note()}", "",
        f"Data: MH10000 from `{args.data}` (bench/data, git-ignored): {n_tr} train / {n_va} validation / {n_te} test "
        f"bodies, each {test[0][0].n_faces} faces, {test[0][0].n_edges} edges, "
        f"{sum(int(s.sum()) for _, s in test)} seam edges over the test set. Training seed {args.seed} "
        "(TrainConfig.seed), dataset seed 0."
        + (f" The rows trained in this run start from the weights of `{args.init}` (`--init`; its own training is "
           "in its metadata)." if args.init else ""), "",
        "Settings: the paper's (3 layers x 64, residual after every layer, seam weight 100, Adam lr 5e-4, patience "
        "50, features position + normal + Gaussian curvature, line graph); a row named by a recipe uses "
        f"`core.learn.recipes` (the fast default is {recipe_name('fast')}). REDUCED: training stops at the "
        "wall-clock budget in the 'budget s' column "
        f"(checked after each epoch) instead of only by early stopping; the rows train on the first "
        f"{args.train or n_tr} training bodies (column 'train meshes'), GAT and GraphSAGE-LSTM on the first "
        f"{args.slow_train} only (a step costs seconds on 2 shared cores). Torch runs 1 thread (2 threads measured "
        "3-4x slower per step on these loaded cores) under `nice -n 10`. 'epochs (best)' = epochs run "
        "(the epoch whose weights were kept: lowest validation loss, or highest validation F1 for the tuned "
        "recipe).", "",
        "Detection: micro averages over the test bodies at threshold 0.5 (FPR with 3 decimals)"
        + (f", each model's probabilities averaged over {args.orders} endpoint orders (`core.learn.predict.predict`, "
           "`--orders`; validation likewise)" if args.orders > 1 else "") + "; 'TPR @ FPR<=0.04%' "
        "is the best ROC point whose FPR is at most the paper's best FPR (an oracle threshold, for reference); "
        "'val thr' is the threshold of best F1 on the validation bodies, and the '@val thr' columns apply it to the "
        "test bodies (no test information used). UV figures: mean over the test bodies of "
        "`core.uv.unwrap.unwrap(quality='final')` (LSCM + SLIM, per-shell scaled area distortion as in "
        "shared/docs/metrics.md); BPP = the thresholded seams, APP = the post-processing of `core.pipeline` with "
        f"{params.to_dict()}; 'min shell' is the smallest shell in faces over the test bodies.", ""]


def table_lines(rows: list, data: dict, params: PostprocessParams) -> list[str]:
    """The main table, the seams after post-processing, and the seam-ends-only rows."""
    return [
        md_table(HEADER, rows), "",
        "As trained (from each model's metadata): "
        + "; ".join(f"{name_of(a)}: features {r['features']['vertex']} + {r['features']['edge']}, lr {r['lr']}, "
                    f"seam weight {r['seam_weight']}" for a, r in data["rows"].items()) + ".", "",
        "Seams after post-processing against the artist's, edge by edge (micro over the test bodies; the paper "
        "reports detection before post-processing only):", "",
        md_table(["model", "FPR %", "TPR %", "Acc %", "F1 %"],
                 [[name_of(a), pct(r["app"]["detection"]["fpr"], 3), pct(r["app"]["detection"]["tpr"]),
                   pct(r["app"]["detection"]["accuracy"]), pct(r["app"]["detection"]["f1"])]
                  for a, r in data["rows"].items()]), "",
        "The thresholded seams (at 0.5, and at the validation threshold 'val thr') after the seam-ends stage alone "
        f"(`core.seams.ends`: gaps of up to {params.max_gap} edges between open seam ends closed when their "
        f"geometric-mean probability is at least {params.gap_min_probability}, stubs of up to {params.max_spur} "
        f"edges below mean probability {params.spur_max_probability} pruned; no skeleton, merge or DST), against "
        "the artist's:", "",
        md_table(["model", "threshold", "FPR %", "TPR %", "Acc %", "F1 %"],
                 [[name_of(a), label, pct(d["fpr"], 3), pct(d["tpr"]), pct(d["accuracy"]), pct(d["f1"])]
                  for a, r in data["rows"].items()
                  for label, d in (("0.5", r["detection_with_ends"]),
                                   (f"{r['val_threshold']:.3f} (val)", r["detection_with_ends_at_val_threshold"]))]),
        ""]


def main(argv=None) -> None:
    args = parse_args(argv)
    torch.set_num_threads(1)  # measured: 2 threads are 3-4x slower than 1 on these loaded cores
    t0 = time.perf_counter()
    splits = load_mh10000(args.data)
    archs = tuple(args.archs.split(",")) if args.archs else ALL_ARCHS
    params = PostprocessParams()
    rows, data = run_table1(splits, archs, args.budget, args.slow_budget, args.slow_train, args.train, params,
                            retrain=args.retrain, model_prefix=args.model_prefix,
                            eval_only=args.eval_only, val_params=swept_params(names=args.sweeps.split(",")),
                            ensemble=[load_model(model_folder(n)) for n in args.ensemble.split(",")]
                            if args.ensemble else None, seed=args.seed,
                            initial=load_model(model_folder(args.init)) if args.init else None, orders=args.orders)
    wall = time.perf_counter() - t0
    text = "\n".join([
        *intro_lines(args, splits, params), *table_lines(rows, data, params),
        f"Paper's best (GraphSAGE-LSTM on CG10000): FPR {pct(PAPER_BEST['fpr'])} %, TPR {pct(PAPER_BEST['tpr'])} %, "
        f"accuracy {pct(PAPER_BEST['accuracy'])} %.", "",
        "## Targets", "", *targets_text(data, params), "",
        f"Whole run: {wall:.0f} s (models are cached in bench/data/exp_models/{args.model_prefix}_ARCH; a cached "
        "row reports its original train time).", ""])
    data.update({"machine": machine_note(), "wall_seconds": wall,
                 "splits": [len(splits[s]) for s in ("train", "val", "test")], "slow_train": args.slow_train})
    write_table(args.name, text, data)


if __name__ == "__main__":
    main()
