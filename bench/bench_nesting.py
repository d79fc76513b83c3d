"""Post-processing before DST: the default, nested in the threshold, against the paper's per-threshold thinning.

Both run on the same meshes and the same probabilities in one run (bench_unwrap's noisy, gappy probabilities
derived from the artist seams, several noise seeds):

- nesting: over the thresholds 0.30, 0.35, ..., 0.80 (55 pairs t1 < t2), how many pairs have a seam at t2 that
  is not a seam at t1 (the property issue 3 asks for: raising the threshold never adds seams before DST);
- at the default threshold 0.5: seam edges, shells, the smallest shell, one edge thick, the tolerant F1 against
  the artist's seams (shared/docs/metrics.md, k = 2 mean edge lengths), the area distortion of the final unwrap
  before and after DST, and the time of threshold + skeleton + small shells (median of 5).

Writes bench/results/nesting.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from core.data.decimate import decimate  # noqa: E402
from core.io import load_mesh  # noqa: E402
from core.mesh import shell_labels  # noqa: E402
from core.learn.metrics import tolerant_f1  # noqa: E402
from core.seams.postprocess import PostprocessParams, dst_seams, pre_dst_seams  # noqa: E402
from core.seams.skeleton import one_edge_thick  # noqa: E402
from core.uv.unwrap import UnwrapOptions, unwrap  # noqa: E402
from bench_unwrap import DATA, midpoint_subdivide, noisy_probabilities, table  # noqa: E402
from tables import machine_line, write_table  # noqa: E402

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
    n, lab = shell_labels(mesh, pre)
    dst = dst_seams(mesh, pre, params)
    before = unwrap(mesh, pre, UnwrapOptions(quality="final")).report
    after = unwrap(mesh, dst, UnwrapOptions(quality="final")).report
    bad, worst = nesting_violations(mesh, p, nested)
    return {"seams": int(pre.sum()), "shells": n, "min_shell": int(np.bincount(lab).min()),
            "thick": one_edge_thick(mesh, pre), "f1": tolerant_f1(mesh, pre, mesh, mesh.uv_seams)["f1"],
            "f1_dst": tolerant_f1(mesh, dst, mesh, mesh.uv_seams)["f1"],
            "before": before["area_distortion"], "after": after["area_distortion"],
            "shells_dst": after["shells"], "ms": 1000 * statistics.median(times), "bad": bad, "worst": worst}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="only the 10k-face MakeHuman body")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    base = DATA / "makehuman" / "base" / "base.obj"
    prox = DATA / "makehuman" / "proxymeshes"
    if not base.exists():
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    cases = [("MakeHuman body decimated to 10000 faces", decimate(load_mesh(base, group="body"), 10000, seed=0))]
    if not args.quick:
        cases += [("MakeHuman female1605 proxy, midpoint-subdivided (12.7k faces)",
                   midpoint_subdivide(load_mesh(prox / "female1605.obj"))),
                  ("MakeHuman female_generic proxy (27.7k faces)", load_mesh(prox / "female_generic.obj")),
                  ("Keenan Crane spot (5.9k faces)", load_mesh(DATA / "keenan_crane" / "spot_triangulated.obj"))]
    start = time.perf_counter()
    lines = ["# Post-processing before DST: nested in the threshold vs the paper's per-threshold thinning "
             "(bench/bench_nesting.py)", ""]
    summary = []
    for label, mesh in cases:
        n_art, lab_art = shell_labels(mesh, mesh.uv_seams)
        rows = []
        per_mode = {}
        for seed in range(args.seeds):
            p = noisy_probabilities(mesh, mesh.uv_seams, seed=seed)
            for name, nested in MODES:
                r = one_case(mesh, p, nested, args.runs)
                per_mode.setdefault(name, []).append(r)
                rows.append([str(seed), name, f"{r['bad']} / 55", str(r["worst"]), str(r["seams"]), str(r["shells"]),
                             str(r["min_shell"]), "yes" if r["thick"] else "NO", f"{r['f1']:.3f}", f"{r['f1_dst']:.3f}",
                             f"{r['before']:.4f}", f"{r['after']:.4f}", "yes" if r["after"] < r["before"] else "no",
                             f"{r['ms']:.0f}"])
                print(label, rows[-1], file=sys.stderr, flush=True)
        lines += [f"## {label}: {mesh.n_faces} faces; artist seams: {int(mesh.uv_seams.sum())} edges, {n_art} shells",
                  "",
                  table(["seed", "mode", "threshold pairs adding seams", "most added edges", "seam edges", "shells",
                         "min shell", "one edge thick", "tolerant F1 vs artist", "F1 after DST",
                         "area dist. before DST", "after DST", "DST lower?", "ms (<=50)"], rows), ""]
        for name, rs in per_mode.items():
            summary.append([label, name, str(sum(r["bad"] for r in rs)) + f" / {55 * len(rs)}",
                            f"{statistics.median(r['shells'] for r in rs):.0f} (artist {n_art})",
                            str(min(r["min_shell"] for r in rs)),
                            f"{statistics.mean(r['f1'] for r in rs):.3f}", f"{statistics.mean(r['f1_dst'] for r in rs):.3f}",
                            f"{statistics.mean(r['before'] for r in rs):.4f}",
                            f"{statistics.mean(r['after'] for r in rs):.4f}",
                            f"{sum(r['after'] < r['before'] for r in rs)} / {len(rs)}",
                            f"{statistics.median(r['ms'] for r in rs):.0f}"])
    text = "\n".join([
        lines[0], "",
        f"Machine: {machine_line()}. Probabilities: bench_unwrap's (high on the artist seams, fading over two "
        "rings, uniform noise 0.25, six gaps scaled by 0.3), noise seeds 0.." f"{args.seeds - 1}. Defaults: threshold "
        "0.5, skeleton distance 3, min shell 25 faces; unwraps are final quality (LSCM + SLIM). Both modes run on "
        "the same probabilities in the same run.", "",
        "## Summary (over the seeds: sums, medians of shells, means of F1 and distortion)", "",
        table(["mesh", "mode", "threshold pairs adding seams", "shells", "min shell", "tolerant F1 vs artist",
               "F1 after DST", "area dist. before DST", "after DST", "DST lower", "ms"], summary), "",
        *lines[2:],
        f"Whole run: {time.perf_counter() - start:.0f} s.", ""])
    write_table("nesting", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
