"""Few-shot style learning: how well a new seam style is learned from K labelled meshes in B seconds.

Learning curves for K labelled meshes and B seconds of training (wall clock, one torch thread: what the app's
one-click retrain gets while the window keeps the other core), per style family, per method:

- ``scratch``: the fast recipe (GraphSAGE-mean 3 x 32) from random weights, as the one-click retrain did before
  2026-12-18 (``core.learn.recipes.retrain``);
- ``finetune``: the bundled model fine-tuned with ``core.learn.recipes.few_shot`` (what ``graphseam train`` does
  by default);
- ``oneclick``: the one-click retrain of the app and the Blender add-on (``core.learn.retrain``): ``finetune``,
  and with a validation mesh (K >= 3) also ``scratch``, keeping the better by validation F1.

Families (none is in the bundled model's pretraining, which saw MakeHuman bodies and their proxies only):

- ``creatures``: the procedural demo creatures (``core.data.demo``: root loops, inside lines, a back line);
- ``suits``: the ten real MakeHuman suits (several artists, one garment each);
- ``garment``: one garment (``male_casualsuit03``, 11 shells) fitted to generated bodies through its ``.mhclo``
  (``core.data.proxy``) and decimated with each body's own seed.

The first K meshes of a family train (the last of them held out for validation when K >= 3, as the app does), and
the family's test meshes (the same for every K and B) are measured after post-processing with the model's settings
(``core.seams.tuning.params_for``), against their own labels: exact F1, tolerant F1 (k = 2) beside the all-seams
baseline, shells against the artist's (within 20 %) and area distortion (shared/docs/metrics.md).

``--select`` runs the settings search instead (fine-tuning learning rates, on the ``garment`` family built from
other bodies: validation meshes, never the reported ones). Usage::

    python -m bench.bench_few_shot [--k 1,3] [--budgets 15,30,60,120] [--families creatures,suits,garment]
                                   [--methods scratch,finetune] [--name few_shot] [--select]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from bench.bench_bundled_model import measure
from bench.common import MAKEHUMAN, md_table, num, pct, write_table
from core.errors import GraphSeamError

SUITS = ("female_casualsuit01", "male_casualsuit02", "female_sportsuit01", "male_casualsuit04", "male_casualsuit05",
         "female_elegantsuit01", "male_casualsuit03", "male_casualsuit06", "male_casualsuit01", "male_elegantsuit01")
"""The suits in their fixed order: the first K train, the last five are the test meshes."""
GARMENT = "male_casualsuit03"
TEST_COUNT = {"creatures": 4, "suits": 5, "garment": 4}
POOL = 5
"""Meshes a family keeps for training: K is at most this."""
HEADER = ["family", "method", "K", "budget s", "trained s", "epochs", "exact F1 %", "tolerant F1 %",
          "all-seams tolerant F1 %", "shells within 20 %", "shells / artist's", "area distortion"]


def creatures(seed: int = 100) -> list:
    from core.data.demo import demo_family

    return demo_family(POOL + TEST_COUNT["creatures"], seed=seed)


def suits() -> list:
    from core.io import load_mesh

    return [load_mesh(MAKEHUMAN / "clothes" / name / f"{name}.obj") for name in SUITS]


def garment(seed: int = 0, faces: int = 3500) -> list:
    """``GARMENT`` on generated bodies ``0..`` of a family seeded ``seed``, decimated to ``faces`` (seeds: the
    bodies')."""
    from core.data.decimate import decimate
    from core.data.family import BodyFamily
    from core.data.proxy import fitted_meshes

    base, targets = MAKEHUMAN / "base" / "base.obj", MAKEHUMAN / "targets"
    family, whole = BodyFamily(base, targets), BodyFamily(base, targets, group=None)
    bodies = [family.body(seed, i) for i in range(POOL + TEST_COUNT["garment"])]
    fitted = fitted_meshes(MAKEHUMAN / "clothes" / GARMENT / f"{GARMENT}.obj", bodies, whole)
    return [decimate(m, faces, seed=1000 * seed + i) for i, m in enumerate(fitted)]


FAMILIES = {"creatures": creatures, "suits": suits, "garment": garment}


def split(family: str, meshes: list, k: int) -> tuple[list, list, list]:
    """``(train, val, test)`` pairs: the first ``k`` meshes (the last of them validates when k >= 3) and the
    family's test meshes."""
    pairs = [(m, m.uv_seams.copy()) for m in meshes]
    test = pairs[-TEST_COUNT[family]:]
    from core.learn.retrain import holdout

    return (*holdout(pairs[:k]), test)


def fit(method: str, train_set, val_set, seconds: float, initial=None, lr: float | None = None,
        changes: dict | None = None):
    """Train with ``method`` for ``seconds`` (fine-tuning: with ``lr`` and the TrainConfig ``changes``); returns
    ``(model, TrainResult)``."""
    import torch

    from core.learn import recipes
    from core.learn.training import train

    torch.set_num_threads(1)
    if method == "scratch":
        config = replace(recipes.retrain(), max_seconds=float(seconds))
        result = train(train_set, val_set, config)
    elif method == "finetune":
        config = recipes.few_shot_for(initial, max_seconds=float(seconds))
        if lr is not None:
            config = replace(config, lr=float(lr))
        changes = dict(changes or {})
        inherit = changes.pop("pp", "inherit") == "inherit"
        result = train(train_set, val_set, replace(config, **changes), initial=initial)
        if not inherit:  # start from the core defaults instead of the initial model's tuned settings
            result.model.metadata.pop("postprocess", None)
    elif method == "oneclick":
        from core.learn.retrain import retrain

        result = retrain(train_set, val_set, initial, max_seconds=float(seconds))
    else:
        raise GraphSeamError(f"unknown method {method!r}")
    return result.model, result


def evaluate(model, test) -> dict:
    rows = [measure(model, mesh) for mesh, _ in test]
    mean = lambda key: float(np.mean([r[key] for r in rows if r[key] is not None]))  # noqa: E731
    return {"f1": mean("f1"), "tolerant_f1": mean("tolerant_f1"),
            "all_seams_tolerant_f1": mean("all_seams_tolerant_f1"),
            "shells_ok": sum(r["shells_ok"] for r in rows), "tests": len(rows),
            "shell_ratio": float(np.mean([r["shells"] / r["artist_shells"] for r in rows])),
            "area_distortion": mean("area_distortion")}


VALIDATION = {"garment": lambda: garment(seed=1), "creatures": lambda: creatures(seed=200)}
"""The families' validation builds (other bodies, other creatures): ``--select`` chooses settings on these."""


def run(families, methods, ks, budgets, lrs=(None,), select: bool = False, log=print,
        variants: tuple = ({},)) -> list[dict]:
    from core.learn.checkpoint import load_model
    from core.resources import bundled_model_dir

    initial = load_model(bundled_model_dir())
    rows = []
    for family in families:
        t = time.perf_counter()
        meshes = VALIDATION[family]() if select else FAMILIES[family]()
        log(f"{family}: {len(meshes)} meshes ({', '.join(str(m.n_faces) for m in meshes)} faces) in "
            f"{time.perf_counter() - t:.0f} s")
        for k in ks:
            train_set, val_set, test = split(family, meshes, k)
            for budget in budgets:
                for method in methods:
                    settings = [(lr, v) for lr in lrs for v in variants] if method == "finetune" else [(None, {})]
                    for lr, changes in settings:
                        model, result = fit(method, train_set, val_set, budget, initial, lr, changes)
                        label = " ".join([method] + ([f"lr {lr:g}"] if lr is not None else []) +
                                         [f"{k} {v}" for k, v in changes.items()])
                        kept = result.model.metadata.get("retrain_choice", {}).get("kept")
                        label += f" (kept {kept})" if kept else ""
                        row = {"family": family, "method": label,
                               "k": k, "budget_s": budget, "trained_s": result.seconds,
                               "epochs": len(result.history), **evaluate(model, test)}
                        rows.append(row)
                        log(f"  {row['method']} K={k} {budget:g} s: exact F1 {pct(row['f1'])} %, tolerant "
                            f"{pct(row['tolerant_f1'])} %, shells ok {row['shells_ok']}/{row['tests']} (ratio "
                            f"{row['shell_ratio']:.2f}), {row['epochs']} epochs")
    return rows


def table(rows: list[dict]) -> str:
    return md_table(HEADER, [[r["family"], r["method"], r["k"], f"{r['budget_s']:g}", num(r["trained_s"], 1),
                              r["epochs"], pct(r["f1"]), pct(r["tolerant_f1"]), pct(r["all_seams_tolerant_f1"]),
                              f"{r['shells_ok']} of {r['tests']}", num(r["shell_ratio"], 2),
                              num(r["area_distortion"], 3)] for r in rows])


def main(argv=None) -> int:
    from core.learn import recipes

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="creatures,suits,garment")
    ap.add_argument("--methods", default="scratch,finetune")
    ap.add_argument("--k", default="1,3")
    ap.add_argument("--budgets", default="15,30,60,120")
    ap.add_argument("--lrs", default="", help="fine-tuning learning rates to compare (default: the recipe's)")
    ap.add_argument("--select", action="store_true",
                    help="the settings search on the validation builds of the families (garment, creatures)")
    ap.add_argument("--set", action="append", default=[],
                    help="a fine-tuning variant to compare, KEY=VALUE[,KEY=VALUE] of TrainConfig, or pp=default "
                         "(the core post-processing defaults instead of the inherited ones); repeatable")
    ap.add_argument("--name", default=None)
    args = ap.parse_args(argv)
    lrs = tuple(float(x) for x in args.lrs.split(",") if x) or (None,)
    families = args.families.split(",")
    variants = tuple({k: v if k == "pp" else type(getattr(recipes.few_shot(), k))(v)
                      for k, v in (kv.split("=") for kv in spec.split(","))} for spec in args.set) or ({},)
    t = time.perf_counter()
    rows = run(families, args.methods.split(","), [int(x) for x in args.k.split(",")],
               [float(x) for x in args.budgets.split(",")], lrs, args.select, log=lambda s: print(s, flush=True),
               variants=variants)
    name = args.name or ("few_shot_select" if args.select else "few_shot")
    what = ("the fine-tuning settings search on the families' validation builds (other bodies, other creatures), "
            "never the reported meshes" if args.select else "the few-shot learning curves")
    body = (f"# Few-shot style learning: {what}\n\n{__doc__.split(chr(10) + chr(10))[1]}\n\n"
            f"Wall time of the whole run: {time.perf_counter() - t:.0f} s.\n\n{table(rows)}\n")
    write_table(name, body, {"rows": rows})
    print(body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
