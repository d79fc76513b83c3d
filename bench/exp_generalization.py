"""Generalization: a model trained on MakeHuman bodies (MH10000's training split) tested on other tessellations of
the same style (the four high-resolution MakeHuman proxies, as they are and decimated to 10000 faces with
``core.data.decimate``) and on other artists' meshes in ../shared/data (other styles, so low figures are expected).

Figure: the tolerant F1 of shared/docs/metrics.md (``core.learn.metrics.tolerant_f1``, k = 2 mean edge lengths of the
reference mesh), of the thresholded predictions (0.5) and of the post-processed seams (``core.pipeline.run`` from
the model, post-processing defaults, no unwrap), against the file's own UV seams; also the exact edge F1 (same mesh,
so exact matching is possible).

Usage::

    nice -n 10 python -m bench.exp_generalization [--arch fast | --model NAME]   (default: table1_ARCH)
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import torch

from bench.common import ROOT, machine_note, md_table, pct, write_table
from bench.exp_common import MH10000_DIR, SHARED_DATA, cached_model, config_for, load_mh10000, model_folder
from core import pipeline
from core.learn.checkpoint import load_model
from core.learn.metrics import confusion, rates, tolerant_f1
from core.seams.postprocess import PostprocessParams

PROXIES = ("female_generic", "male_generic", "female_muscle_13442", "male_muscle_13290")
OTHERS = ("makehuman/proxymeshes/female1605.obj", "keenan_crane/spot_triangulated.obj",
          "keenan_crane/blub_triangulated.obj", "khronos_gltf1/CesiumMilkTruck_body.obj",
          "godot_demo_projects/squash_the_creeps_player.obj", "godot_demo_projects/squash_the_creeps_mob.obj",
          "godot_demo_projects/LeftHandHumanoid.obj", "godot_demo_projects/plastic_monobloc_chair_01.obj")
HEADER = ["mesh", "group", "faces", "true seams", "F1 % (exact, 0.5)", "tolerant F1 % (k=2, 0.5)",
          "tolerant P / R % (0.5)", "tolerant F1 % (k=2, post-processed)", "predict s"]
K = 2.0


def evaluate_mesh(model, mesh, params: PostprocessParams = PostprocessParams(), k: float = K) -> dict:
    """Exact and tolerant figures of ``model`` on ``mesh`` against its own UV seams."""
    truth = np.asarray(mesh.uv_seams, dtype=bool)
    found = pipeline.run(mesh, model=model, params=params, unwrap_map=False)
    p, seconds, post = found.probabilities, found.seconds["predict"], found.seams
    pred = p >= 0.5
    exact = rates(confusion(truth, pred))
    tol = tolerant_f1(mesh, pred, mesh, truth, k=k)
    tol_post = tolerant_f1(mesh, post, mesh, truth, k=k)
    return {"faces": mesh.n_faces, "true_seams": int(truth.sum()), "exact": exact, "tolerant": tol,
            "tolerant_post": tol_post, "predict_seconds": seconds}


def row(name: str, group: str, r: dict) -> list:
    return [name, group, r["faces"], r["true_seams"], pct(r["exact"]["f1"]), pct(r["tolerant"]["f1"]),
            f"{pct(r['tolerant']['precision'], 1)} / {pct(r['tolerant']['recall'], 1)}",
            pct(r["tolerant_post"]["f1"]), f"{r['predict_seconds']:.2f}"]


def run_generalization(model, groups: dict[str, list], params: PostprocessParams = PostprocessParams(),
                       log=print) -> tuple[list, dict]:
    """``groups``: ``{group name: [Mesh]}``. Rows per mesh and a mean row per group."""
    rows, data = [], {}
    for group, meshes in groups.items():
        results = []
        for mesh in meshes:
            r = evaluate_mesh(model, mesh, params)
            results.append(r)
            rows.append(row(mesh.name.split("/")[-1], group, r))
            data.setdefault(group, {})[mesh.name] = r
            log(" | ".join(str(c) for c in rows[-1]))
        if len(results) > 1:
            mean = lambda key, sub: float(np.mean([x[key][sub] for x in results]))  # noqa: E731
            rows.append([f"**mean of {len(results)}**", group, "", "", pct(mean("exact", "f1")),
                         pct(mean("tolerant", "f1")),
                         f"{pct(mean('tolerant', 'precision'), 1)} / {pct(mean('tolerant', 'recall'), 1)}",
                         pct(mean("tolerant_post", "f1")), ""])
            data[group]["mean_tolerant_f1"] = mean("tolerant", "f1")
            data[group]["mean_tolerant_post_f1"] = mean("tolerant_post", "f1")
    return rows, data


def load_groups(decimate_faces: int = 10000) -> dict[str, list]:
    from core.data.decimate import decimate
    from core.io import load_mesh

    proxies = [load_mesh(SHARED_DATA / "makehuman" / "proxymeshes" / f"{n}.obj") for n in PROXIES]
    groups = {"MakeHuman proxies (full res)": proxies,
              f"proxies decimated to {decimate_faces}": [decimate(m, decimate_faces, seed=0) for m in proxies]}
    others = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for rel in OTHERS:
            path = SHARED_DATA / rel
            if path.is_file():
                others.append(load_mesh(path))
    groups["other files (other styles)"] = others
    return groups


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--arch", default="fast", help="Table 1 model (trained here with a budget if not cached)")
    ap.add_argument("--model", help="a model folder name under bench/data/exp_models, else bench/models "
                                         "(default: table1_ARCH)")
    ap.add_argument("--budget", type=float, default=150.0, help="training seconds when no Table 1 model exists")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)  # measured: 2 threads are 3-4x slower than 1 on these loaded cores
    t0 = time.perf_counter()
    splits = load_mh10000(args.data)
    folder = model_folder(args.model or f"table1_{args.arch}")
    if (folder / "model.json").is_file():
        model = load_model(folder)
        facts = model.metadata["exp_facts"]
    else:
        config = config_for(args.arch, args.budget)
        model, facts = cached_model(f"table1_{args.arch}", splits["train"], splits["val"], config)
    groups = {"MH10000 test (same tessellation kind)": [m for m, _ in splits["test"]], **load_groups()}
    params = PostprocessParams()
    rows, data = run_generalization(model, groups, params)
    prox = data["MakeHuman proxies (full res)"]
    prox_f1 = prox["mean_tolerant_f1"]
    dec = next(v for g, v in data.items() if g.startswith("proxies decimated"))
    worst = min(r["tolerant"]["f1"] for n, r in prox.items() if isinstance(r, dict))
    wall = time.perf_counter() - t0
    text = "\n".join([
        "# Generalization: trained on MakeHuman bodies, tested on proxies and other files", "",
        f"Machine: {machine_note()}", "",
        f"Model: `{model.config.arch}` trained on {facts['train_meshes']} MH10000 training bodies (10000 faces each; "
        f"{facts['epochs']} epochs, {facts['train_seconds']:.0f} s; {folder.relative_to(ROOT)}). "
        "Threshold 0.5; post-processed = the post-processing of `core.pipeline` with "
        f"{params.to_dict()}. Tolerant F1: k = {K:g} mean edge lengths (of the file itself), "
        "shared/docs/metrics.md. The proxies reuse the hm08 UV layout on a different tessellation (26-28k "
        "triangles); the decimated rows are the same proxies through `core.data.decimate.decimate(m, 10000, seed=0)`.",
        "", md_table(HEADER, rows), "",
        "## Target", "",
        f"- Proxies tolerant F1 >= 0.9 (mean over the 4 full-resolution proxies, threshold 0.5): {prox_f1:.3f} "
        f"(worst {worst:.3f}), post-processed {prox['mean_tolerant_post_f1']:.3f}: "
        f"{'MET' if prox_f1 >= 0.9 else 'MISSED'}. Decimated to 10000: {dec['mean_tolerant_f1']:.3f} "
        f"(post-processed {dec['mean_tolerant_post_f1']:.3f}).", "",
        f"Whole run: {wall:.0f} s.", ""])
    data.update({"model": folder.name, "facts": facts, "machine": machine_note(), "wall_seconds": wall})
    write_table("exp_generalization", text, data)


if __name__ == "__main__":
    main()
