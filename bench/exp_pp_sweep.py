"""Post-processing parameters chosen on MH10000's *validation* bodies (never the test bodies) for a trained model:
a small grid over threshold, skeleton distance, the seam-ends stage (``core.seam_ends``: close short gaps, prune
stubs; on or off) and the DST mode (keep the seams and only add links, or let DST replace seams), with shells,
smallest shell and area distortion of the final unwrap, beside the artist's seams through the same unwrap.

Usage::

    nice -n 10 python bench/exp_pp_sweep.py [--model long_fast]
"""

from __future__ import annotations

import argparse
import time

import torch

from exp_common import (MH10000_DIR, ROOT, artist_figures, load_mh10000, machine_note, md_table, model_folder, num,
                        probabilities, write_result)

from core.checkpoint import load_model
from core.postprocess import PostprocessParams, postprocess
from exp_common import mean_figures, uv_figures

HEADER = ["threshold", "skeleton distance", "seam ends", "DST", "area distortion", "shells", "min shell",
          "shells < 25"]


DST_MODES = {"keep": True, "replace": False}  # key word -> PostprocessParams.dst_keep_seams
ENDS_MODES = {"on": {}, "off": {"max_gap": 0, "max_spur": 0}}  # key word -> PostprocessParams fields


def grid_params(t: float, d: int, mode: str, ends: str) -> PostprocessParams:
    """The parameters of one grid point (the other fields at their defaults)."""
    return PostprocessParams(threshold=t, skeleton_distance=d, dst_keep_seams=DST_MODES[mode], **ENDS_MODES[ends])


def sweep(pairs_, probs, thresholds=(0.3, 0.5, 0.7), distances=(0, 2, 3),
          dst_modes=tuple(DST_MODES), ends_modes=tuple(ENDS_MODES)) -> tuple[list, dict]:
    """Rows and ``{"t/d/mode/ends": mean figures}`` over the grid."""
    rows, data = [], {}
    for t in thresholds:
        for d in distances:
            for ends in ends_modes:
                for mode in dst_modes:
                    params = grid_params(t, d, mode, ends)
                    figs = mean_figures([uv_figures(m, postprocess(m, p, params), params.min_shell_faces)
                                         for (m, _), p in zip(pairs_, probs)])
                    data[f"{t}/{d}/{mode}/{ends}"] = figs
                    rows.append([t, d, ends, mode, num(figs["area_distortion"]), num(figs["shells"], 1),
                                 figs["min_shell"], figs["small_shells"]])
    return rows, data


def _chosen(data: dict, art: dict) -> str:
    best = best_params({**data, "artist": art})
    return ("none qualifies" if best is None else
            f"threshold {best.threshold}, skeleton distance {best.skeleton_distance}, seam ends "
            f"{'on' if best.max_gap or best.max_spur else 'off'}, DST "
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
    t, d, *rest = key.split("/")  # older sweeps had no DST mode (then: keep) and no seam-ends stage (then: off)
    mode = rest[0] if rest else "keep"
    ends = rest[1] if len(rest) > 1 else "off"
    return grid_params(float(t), int(d), mode, ends)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--model", default="long_fast")
    ap.add_argument("--name", default="exp_pp_sweep", help="results file name (bench/results/NAME.md and .json)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    val = load_mh10000(args.data)["val"]
    folder = model_folder(args.model)
    model = load_model(folder)
    rows, data = sweep(val, probabilities(model, val))
    art = artist_figures(val)
    rows.append(["artist seams", "", "", "", num(art["area_distortion"]), num(art["shells"], 1), art["min_shell"],
                 art["small_shells"]])
    wall = time.perf_counter() - t0
    text = "\n".join(["# Post-processing parameters on the validation bodies", "", f"Machine: {machine_note()}", "",
                      f"Model: {folder.relative_to(ROOT)}; the {len(val)} MH10000 validation bodies; other "
                      "parameters at their defaults (min shell 25 faces, DST on; DST 'keep' only adds links between "
                      "the seams, 'replace' may re-route them; seam ends 'on' closes gaps of up to 2 edges and "
                      "prunes stubs of up to 2 edges below mean probability 0.95, 'off' skips the stage); unwrap "
                      "quality 'final'. Means over the bodies (min shell: smallest; shells < 25: total).", "",
                      md_table(HEADER, rows), "",
                      f"Chosen for the test bodies (bench/exp_table1.py): {_chosen(data, art)}.", "",
                      f"Whole run: {wall:.0f} s.", ""])
    data.update({"artist": art, "machine": machine_note(), "wall_seconds": wall, "model": args.model})
    write_result(args.name, text, data)


if __name__ == "__main__":
    main()
