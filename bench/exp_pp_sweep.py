"""Post-processing parameters chosen on MH10000's *validation* bodies (never the test bodies) for a trained model:
a small grid over threshold, skeleton distance and the DST mode (keep the seams and only add links, or let DST
replace seams), with shells, smallest shell and area distortion of the final
unwrap, beside the artist's seams through the same unwrap.

Usage::

    nice -n 10 python bench/exp_pp_sweep.py [--model long_fast]
"""

from __future__ import annotations

import argparse
import time

import torch

from exp_common import (MH10000_DIR, MODELS_DIR, artist_figures, load_mh10000, machine_note, md_table, num,
                        probabilities, write_result)

from core.checkpoint import load_model
from core.postprocess import PostprocessParams, postprocess
from exp_common import mean_figures, uv_figures

HEADER = ["threshold", "skeleton distance", "DST", "area distortion", "shells", "min shell", "shells < 25"]


DST_MODES = {"keep": True, "replace": False}  # key word -> PostprocessParams.dst_keep_seams


def sweep(pairs_, probs, thresholds=(0.3, 0.5, 0.7), distances=(2, 3, 4),
          dst_modes=tuple(DST_MODES)) -> tuple[list, dict]:
    """Rows and ``{"t/d/mode": mean figures}`` over the grid."""
    rows, data = [], {}
    for t in thresholds:
        for d in distances:
            for mode in dst_modes:
                params = PostprocessParams(threshold=t, skeleton_distance=d, dst_keep_seams=DST_MODES[mode])
                figs = mean_figures([uv_figures(m, postprocess(m, p, params), params.min_shell_faces)
                                     for (m, _), p in zip(pairs_, probs)])
                data[f"{t}/{d}/{mode}"] = figs
                rows.append([t, d, mode, num(figs["area_distortion"]), num(figs["shells"], 1), figs["min_shell"],
                             figs["small_shells"]])
    return rows, data


def _chosen(data: dict, art: dict) -> str:
    best = best_params({**data, "artist": art})
    return ("none qualifies" if best is None else
            f"threshold {best.threshold}, skeleton distance {best.skeleton_distance}, DST "
            f"{'keeping' if best.dst_keep_seams else 'replacing'} seams (lowest validation area "
            "distortion among the settings with shells within 20 % of the artist's and none below the minimum)")


def best_params(data: dict) -> PostprocessParams | None:
    """The swept parameters with the lowest validation area distortion among those whose shell count is within
    20 % of the artist's and that leave no shell below the minimum (None when none qualifies)."""
    art = data["artist"]
    ok = {k: f for k, f in data.items() if "/" in k and f["small_shells"] == 0
          and abs(f["shells"] - art["shells"]) <= 0.2 * art["shells"]}
    if not ok:
        return None
    key = min(ok, key=lambda k: ok[k]["area_distortion"])
    t, d, *mode = key.split("/")  # older sweeps had no DST mode: the default, keep
    return PostprocessParams(threshold=float(t), skeleton_distance=int(d),
                             dst_keep_seams=DST_MODES[mode[0] if mode else "keep"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--model", default="long_fast")
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    val = load_mh10000(args.data)["val"]
    model = load_model(MODELS_DIR / args.model)
    rows, data = sweep(val, probabilities(model, val))
    art = artist_figures(val)
    rows.append(["artist seams", "", "", num(art["area_distortion"]), num(art["shells"], 1), art["min_shell"],
                 art["small_shells"]])
    wall = time.perf_counter() - t0
    text = "\n".join(["# Post-processing parameters on the validation bodies", "", f"Machine: {machine_note()}", "",
                      f"Model: bench/data/exp_models/{args.model}; the {len(val)} MH10000 validation bodies; other "
                      "parameters at their defaults (min shell 25 faces, DST on; DST 'keep' only adds links between "
                      "the seams, 'replace' may re-route them); unwrap quality 'final'. Means "
                      "over the bodies (min shell: smallest; shells < 25: total).", "",
                      md_table(HEADER, rows), "",
                      f"Chosen for the test bodies (bench/exp_table1.py): {_chosen(data, art)}.", "",
                      f"Whole run: {wall:.0f} s.", ""])
    data.update({"artist": art, "machine": machine_note(), "wall_seconds": wall, "model": args.model})
    write_result("exp_pp_sweep", text, data)


if __name__ == "__main__":
    main()
