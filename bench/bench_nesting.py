"""Post-processing before DST: the default, nested in the threshold, against the paper's per-threshold thinning.

Both run on the same meshes and the same probabilities in one run (``bench.synthetic``'s noisy, gappy
probabilities derived from the artist seams, several noise seeds):

- nesting: over the thresholds 0.30, 0.35, ..., 0.80 (55 pairs t1 < t2), how many pairs have a seam at t2 that
  is not a seam at t1 (the property issue 3 asks for: raising the threshold never adds seams before DST);
- at the default threshold 0.5: seam edges, shells, the smallest shell, one edge thick, the tolerant F1 against
  the artist's seams (shared/docs/metrics.md, k = 2 mean edge lengths), the area distortion of the final unwrap
  before and after DST, and the time of threshold + skeleton + small shells (median of 5).

The seams come from the pipeline's post-processing (``core.pipeline.seams_from_probabilities``); the stage before
DST is timed alone (``core.seams.postprocess.pre_dst_seams``), and each result is unwrapped alone. Usage::

    python -m bench.bench_nesting [--seeds 5] [--runs 5] [--quick]

Writes bench/results/nesting.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings

import numpy as np

from bench.common import DATA, machine_line, md_table, write_table
from bench.synthetic import BASE_BODY, FEMALE1605, midpoint_subdivide, mh_body_10k, noisy_probabilities
from core.io import load_mesh
from core.learn.metrics import tolerant_f1
from core.mesh import shell_labels
from core.pipeline import seams_from_probabilities
from core.seams.postprocess import PostprocessParams, pre_dst_seams
from core.seams.skeleton import one_edge_thick
from core.uv.unwrap import UnwrapOptions, unwrap

THRESHOLDS = np.round(np.arange(0.30, 0.801, 0.05), 2)
MODES = (("nested (default)", True), ("paper", False))


def nesting_violations(mesh, p, nested: bool) -> tuple[int, int]:
    """Pairs t1 < t2 of THRESHOLDS where the seams at t2 are not all seams at t1, and the most extra edges."""
    seams = [pre_dst_seams(mesh, p, PostprocessParams(threshold=float(t), nested=nested)) for t in THRESHOLDS]
    bad, worst = 0, 0
    for i in range(len(seams)):
        for j in range(i + 1, len(seams)):
            extra = int((seams[j] & ~seams[i]).sum())
            bad += extra > 0
            worst = max(worst, extra)
    return bad, worst


def one_case(mesh, p, nested: bool, runs: int) -> dict:
    params = PostprocessParams(nested=nested)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        pre = pre_dst_seams(mesh, p, params)
        times.append(time.perf_counter() - t)
    stages = seams_from_probabilities(mesh, p, params)
    assert np.array_equal(stages["merge"], pre)  # the pipeline's seams before DST are the ones timed above
    dst = stages["dst"]
    n, lab = shell_labels(mesh, pre)
    before = unwrap(mesh, pre, UnwrapOptions(quality="final")).report
    after = unwrap(mesh, dst, UnwrapOptions(quality="final")).report
    bad, worst = nesting_violations(mesh, p, nested)
    return {"seams": int(pre.sum()), "shells": n, "min_shell": int(np.bincount(lab).min()),
            "thick": one_edge_thick(mesh, pre), "f1": tolerant_f1(mesh, pre, mesh, mesh.uv_seams)["f1"],
            "f1_dst": tolerant_f1(mesh, dst, mesh, mesh.uv_seams)["f1"],
            "before": before["area_distortion"], "after": after["area_distortion"],
            "shells_dst": after["shells"], "ms": 1000 * statistics.median(times), "bad": bad, "worst": worst}


def load_cases(quick: bool) -> list:
    cases = [("MakeHuman body decimated to 10000 faces", mh_body_10k())]
    if not quick:
        prox = FEMALE1605.parent
        cases += [("MakeHuman female1605 proxy, midpoint-subdivided (12.7k faces)",
                   midpoint_subdivide(load_mesh(FEMALE1605))),
                  ("MakeHuman female_generic proxy (27.7k faces)", load_mesh(prox / "female_generic.obj")),
                  ("Keenan Crane spot (5.9k faces)", load_mesh(DATA / "keenan_crane" / "spot_triangulated.obj"))]
    return cases


HEADER = ["seed", "mode", "threshold pairs adding seams", "most added edges", "seam edges", "shells", "min shell",
          "one edge thick", "tolerant F1 vs artist", "F1 after DST", "area dist. before DST", "after DST",
          "DST lower?", "ms (<=50)"]
SUMMARY_HEADER = ["mesh", "mode", "threshold pairs adding seams", "shells", "min shell", "tolerant F1 vs artist",
                  "F1 after DST", "area dist. before DST", "after DST", "DST lower", "ms"]


def bench_mesh(label: str, mesh, seeds: int, runs: int) -> tuple[list[str], list[list]]:
    """The per-seed section of one mesh, and its summary rows (one per mode)."""
    n_art, _ = shell_labels(mesh, mesh.uv_seams)
    rows, per_mode = [], {}
    for seed in range(seeds):
        p = noisy_probabilities(mesh, mesh.uv_seams, seed=seed)
        for name, nested in MODES:
            r = one_case(mesh, p, nested, runs)
            per_mode.setdefault(name, []).append(r)
            rows.append([str(seed), name, f"{r['bad']} / 55", str(r["worst"]), str(r["seams"]), str(r["shells"]),
                         str(r["min_shell"]), "yes" if r["thick"] else "NO", f"{r['f1']:.3f}", f"{r['f1_dst']:.3f}",
                         f"{r['before']:.4f}", f"{r['after']:.4f}", "yes" if r["after"] < r["before"] else "no",
                         f"{r['ms']:.0f}"])
            print(label, rows[-1], file=sys.stderr, flush=True)
    section = [f"## {label}: {mesh.n_faces} faces; artist seams: {int(mesh.uv_seams.sum())} edges, {n_art} shells",
               "", md_table(HEADER, rows), ""]
    summary = [[label, name, str(sum(r["bad"] for r in rs)) + f" / {55 * len(rs)}",
                f"{statistics.median(r['shells'] for r in rs):.0f} (artist {n_art})",
                str(min(r["min_shell"] for r in rs)),
                f"{statistics.mean(r['f1'] for r in rs):.3f}", f"{statistics.mean(r['f1_dst'] for r in rs):.3f}",
                f"{statistics.mean(r['before'] for r in rs):.4f}", f"{statistics.mean(r['after'] for r in rs):.4f}",
                f"{sum(r['after'] < r['before'] for r in rs)} / {len(rs)}",
                f"{statistics.median(r['ms'] for r in rs):.0f}"] for name, rs in per_mode.items()]
    return section, summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="only the 10k-face MakeHuman body")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if not BASE_BODY.exists():
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    start = time.perf_counter()
    sections, summary = [], []
    for label, mesh in load_cases(args.quick):
        section, rows = bench_mesh(label, mesh, args.seeds, args.runs)
        sections += section
        summary += rows
    text = "\n".join([
        "# Post-processing before DST: nested in the threshold vs the paper's per-threshold thinning "
        "(bench.bench_nesting)", "",
        f"Machine: {machine_line()}. Probabilities: bench.synthetic's (high on the artist seams, fading over two "
        "rings, uniform noise 0.25, six gaps scaled by 0.3), noise seeds 0.." f"{args.seeds - 1}. Defaults: threshold "
        "0.5, skeleton distance 3, min shell 25 faces; unwraps are final quality (LSCM + SLIM). Both modes run on "
        "the same probabilities in the same run.", "",
        "## Summary (over the seeds: sums, medians of shells, means of F1 and distortion)", "",
        md_table(SUMMARY_HEADER, summary), "",
        *sections,
        f"Whole run: {time.perf_counter() - start:.0f} s.", ""])
    write_table("nesting", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
