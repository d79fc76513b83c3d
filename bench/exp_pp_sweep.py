"""Post-processing parameters chosen on MH10000's *validation* bodies (never the test bodies) for a trained model:
a small grid over threshold, skeleton distance, the seam-ends stage (``core.seams.ends``: close short gaps, prune
stubs; on or off) and the DST mode (keep the seams and only add links, or let DST replace seams), with shells,
smallest shell and area distortion of the final unwrap, beside the artist's seams through the same unwrap. The grid
and the choice are ``core.seams.tuning``'s, the same ``graphseam tune`` runs.

Usage::

    nice -n 10 python -m bench.exp_pp_sweep [--model long_fast] [--name exp_pp_sweep]
"""

from __future__ import annotations

import argparse
import time

import torch

from bench.common import ROOT, machine_note, md_table, num, write_table
from bench.exp_common import MH10000_DIR, artist_figures, load_mh10000, model_folder, probabilities
from core.learn.checkpoint import load_model
from core.seams import tuning as pp_tuning
from core.seams.postprocess import PostprocessParams

HEADER = ["threshold", "skeleton distance", "seam ends", "DST", "area distortion", "shells", "min shell",
          "shells < 25"]


def sweep(pairs_, probs, **grid) -> tuple[list, dict]:
    """Table rows and ``{"t/d/mode/ends": mean figures}`` over the grid (``core.seams.tuning.sweep``)."""
    data = pp_tuning.sweep(pairs_, probs, **grid)
    rows = []
    for key, figs in data.items():
        t, d, mode, ends = key.split("/")
        rows.append([t, d, ends, mode, num(figs["area_distortion"]), num(figs["shells"], 1), figs["min_shell"],
                     figs["small_shells"]])
    return rows, data


def _chosen(data: dict, art: dict) -> str:
    best = best_params({**data, "artist": art})
    return ("none qualifies" if best is None else
            f"threshold {best.threshold}, skeleton distance {best.skeleton_distance}, seam ends "
            f"{'on' if best.seam_ends else 'off'}, DST "
            f"{'keeping' if best.dst_keep_seams else 'replacing'} seams (lowest validation area "
            "distortion among the settings with shells within 20 % of the artist's and none below the minimum)")


def best_params(data: dict) -> PostprocessParams | None:
    """The swept parameters ``core.seams.tuning.choose`` picks from a sweep's ``data`` (grid keys plus ``"artist"``):
    lowest validation area distortion among those whose shell count is within 20 % of the artist's and that leave
    no shell below the minimum (None when none qualifies)."""
    key = pp_tuning.choose({k: f for k, f in data.items() if "/" in k}, data["artist"])
    return None if key is None else pp_tuning.params_from_key(key)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--model", default="long_fast")
    ap.add_argument("--name", default="exp_pp_sweep", help="results file name (bench/results/NAME.md and .json)")
    args = ap.parse_args(argv)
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
                      f"Chosen for the test bodies (bench.exp_table1): {_chosen(data, art)}.", "",
                      f"Whole run: {wall:.0f} s.", ""])
    data.update({"artist": art, "machine": machine_note(), "wall_seconds": wall, "model": args.model})
    write_table(args.name, text, data)


if __name__ == "__main__":
    main()
