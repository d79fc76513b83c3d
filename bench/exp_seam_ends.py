"""The seam-ends stage (``core.seams.ends``) on MH10000: where a trained model's seam errors sit, and what the stage
does to them, on the validation and the test bodies side by side.

1. Error structure at threshold 0.5: missed seam edges that touch an open seam end (a vertex with one seam edge,
   not on the mesh boundary) or lie between two; false seam edges in dead-end branches, and in stubs of at most
   two edges.
2. Variants of the post-processing with the stage off and on (skeleton distance 3, the default, and 0; DST keeping
   seams): edge-by-edge FPR / TPR / F1 of the final seams against the artist's, shells, smallest shell and mean
   area distortion of the final unwrap, beside the artist's seams through the same unwrap. Also the thresholded
   seams with the stage alone (no skeleton, merge or DST).

The defaults of the stage were chosen on the validation rows; the test rows are reported, not tuned on.

Usage::

    nice -n 10 python -m bench.exp_seam_ends [--model long_tuned]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import torch

from bench.common import ROOT, machine_note, md_table, num, pct, write_table
from bench.exp_common import MH10000_DIR, artist_figures, bpp_app, load_mh10000, model_folder, probabilities
from core.learn.checkpoint import load_model
from core.learn.metrics import confusion, rates, summed
from core.seams.ends import boundary_vertices, seam_degree
from core.seams.postprocess import PostprocessParams, ends_seams, threshold_seams

STRUCTURE_HEADER = ["split", "missed seam edges", "touching an open end", "between two open ends",
                    "median p (between two)", "false seam edges", "in dead-end branches", "in stubs <= 2 edges"]
VARIANT_HEADER = ["split", "post-processing", "FPR %", "TPR %", "F1 %", "shells", "min shell", "area distortion"]
OFF = {"max_gap": 0, "max_spur": 0}


def dead_end_chains(mesh, seams: np.ndarray) -> list[list[int]]:
    """Seam chains (between vertices whose seam degree is not 2) with at least one open end."""
    edges = mesh.edges
    idx = np.flatnonzero(seams)
    deg = seam_degree(mesh, seams)
    openv = (deg == 1) & ~boundary_vertices(mesh)
    incident: dict[int, list[int]] = {}
    for e in idx.tolist():
        for v in edges[e].tolist():
            incident.setdefault(v, []).append(e)
    seen, out = set(), []
    for v0 in np.flatnonzero(openv).tolist():
        e = incident[v0][0]
        if e in seen:
            continue
        chain, v = [e], v0
        seen.add(e)
        while True:
            a, b = edges[e].tolist()
            w = b if a == v else a
            if deg[w] != 2:
                break
            e = next(x for x in incident[w] if x != e)
            if e in seen:
                break
            seen.add(e)
            chain.append(e)
            v = w
        out.append(chain)
    return out


def error_structure(pairs_, probs, threshold: float = 0.5) -> dict:
    """Counts of section 1 of the module doc over the meshes."""
    out = {"fn": 0, "fn_touch": 0, "fn_between": 0, "fp": 0, "fp_dead_end": 0, "fp_stub": 0}
    between_p = []
    for (mesh, truth), p in zip(pairs_, probs):
        pred = threshold_seams(mesh, p, threshold)
        e = mesh.edges
        openv = (seam_degree(mesh, pred) == 1) & ~boundary_vertices(mesh)
        fn = np.flatnonzero(truth & ~pred)
        a, b = openv[e[fn, 0]], openv[e[fn, 1]]
        out["fn"] += len(fn)
        out["fn_touch"] += int((a | b).sum())
        out["fn_between"] += int((a & b).sum())
        between_p += p[fn[a & b]].tolist()
        fp = pred & ~truth
        out["fp"] += int(fp.sum())
        for chain in dead_end_chains(mesh, pred):
            n = int(fp[chain].sum())
            out["fp_dead_end"] += n
            out["fp_stub"] += n if len(chain) <= 2 else 0
    out["median_p_between"] = float(np.median(between_p)) if between_p else float("nan")
    return out


def variants(base: PostprocessParams = PostprocessParams()) -> dict[str, PostprocessParams]:
    return {"skeleton 3 + DST, seam ends off": replace(base, **OFF),
            "skeleton 3 + DST + seam ends (default)": base,
            "skeleton 0 + DST, seam ends off": replace(base, skeleton_distance=0, **OFF),
            "skeleton 0 + DST + seam ends": replace(base, skeleton_distance=0)}


def ends_only(pairs_, probs, params: PostprocessParams = PostprocessParams()) -> dict:
    """Detection of the thresholded seams after the seam-ends stage alone."""
    counts = [confusion(t, ends_seams(m, p, threshold_seams(m, p, params.threshold), params))
              for (m, t), p in zip(pairs_, probs)]
    return rates(summed(counts))


def raw(pairs_, probs, threshold: float = 0.5) -> dict:
    return rates(summed([confusion(t, threshold_seams(m, p, threshold)) for (m, t), p in zip(pairs_, probs)]))


def run(splits: dict, model, split_names=("val", "test"), log=print) -> tuple[list, list, dict]:
    structure_rows, variant_rows, data = [], [], {}
    for split in split_names:
        pairs_ = splits[split]
        probs = probabilities(model, pairs_)
        s = error_structure(pairs_, probs)
        structure_rows.append([split, s["fn"], s["fn_touch"], s["fn_between"], num(s["median_p_between"], 2),
                               s["fp"], s["fp_dead_end"], s["fp_stub"]])
        art = artist_figures(pairs_)
        d = {"structure": s, "artist": art, "variants": {}}
        for name, det in (("thresholded (no post-processing)", raw(pairs_, probs)),
                          ("thresholded + seam ends only", ends_only(pairs_, probs))):
            variant_rows.append([split, name, pct(det["fpr"], 3), pct(det["tpr"]), pct(det["f1"]), "", "", ""])
            d["variants"][name] = {"detection": det}
        for name, params in variants().items():
            _, app, _ = bpp_app(pairs_, probs, params)
            det = app["detection"]
            variant_rows.append([split, name, pct(det["fpr"], 3), pct(det["tpr"]), pct(det["f1"]),
                                 num(app["shells"], 1), app["min_shell"], num(app["area_distortion"], 4)])
            d["variants"][name] = {"params": params.to_dict(), **app}
            log(" | ".join(str(c) for c in variant_rows[-1]))
        variant_rows.append([split, "artist seams (same unwrap)", "0", "100", "100", num(art["shells"], 1),
                             art["min_shell"], num(art["area_distortion"], 4)])
        data[split] = d
    return structure_rows, variant_rows, data


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--model", default="long_tuned")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    splits = load_mh10000(args.data)
    folder = model_folder(args.model)
    model = load_model(folder)
    structure_rows, variant_rows, data = run(splits, model)
    wall = time.perf_counter() - t0
    p = PostprocessParams()
    text = "\n".join([
        "# The seam-ends stage on MH10000", "", f"Machine: {machine_note()}", "",
        f"Model: {folder.relative_to(ROOT)}; its predictions on the 3 validation and the 3 test bodies "
        f"(10000 faces each). Stage settings: gaps of up to {p.max_gap} edges closed at geometric-mean probability "
        f">= {p.gap_min_probability}, stubs of up to {p.max_spur} edges pruned below mean probability "
        f"{p.spur_max_probability} (chosen on the validation rows). Other post-processing parameters at their "
        "defaults (threshold 0.5, min shell 25 faces, DST keeping seams). Unwrap quality 'final', no packing; "
        "figures are micro (detection) or means over the bodies (shells, distortion; min shell: smallest).", "",
        "## Where the errors are (thresholded seams, threshold 0.5)", "",
        md_table(STRUCTURE_HEADER, structure_rows), "",
        "## Post-processing with the stage off and on (final seams against the artist's)", "",
        md_table(VARIANT_HEADER, variant_rows), "",
        f"Whole run: {wall:.0f} s.", ""])
    data.update({"model": args.model, "machine": machine_note(), "wall_seconds": wall})
    write_table("exp_seam_ends", text, data)


if __name__ == "__main__":
    main()
