"""How post-processing and unwrapping scale with mesh size: ``python bench/bench_scaling.py [--max-faces N]``.

The MakeHuman female1605 proxy (artist UVs) is midpoint-subdivided 1-4 times (12.7k, 50.7k, 203k, 811k faces);
the artist seams carry over exactly. Seam probabilities are derived from them as in bench_unwrap.py (no trained
model yet). Each stage is timed (median of 5 runs after a warm-up at 12.7k, 3 at 50.7k, 1 above; the unwrap stages by
``unwrap``'s own timers) and its peak memory measured with tracemalloc in a separate pass (numpy and Python allocations; memory inside libigl and xatlas is not seen by
tracemalloc, so the process's peak RSS is given too). Writes bench/results/scaling.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_unwrap import midpoint_subdivide, noisy_probabilities, table  # noqa: E402
from core.io import load_mesh  # noqa: E402
from core.postprocess import PostprocessParams, merge_small_shells  # noqa: E402
from core.skeleton import seam_eligible, skeletonize  # noqa: E402
from core.steiner import distortion_steiner_tree  # noqa: E402
from core.unwrap import UnwrapOptions, unwrap  # noqa: E402
from tables import write_table  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
STAGES = ("threshold", "skeleton", "merge", "dst", "cut", "lscm", "slim", "pack", "distortion")
UNWRAP_STAGES = ("cut", "lscm", "slim", "pack", "distortion")


def run_stages(mesh, p, params, measure):
    """Run every stage once; ``measure(name, fn)`` runs ``fn`` and returns its result. The unwrap stages are
    timed by ``unwrap`` itself (its report's ``seconds``) and measured as one for memory."""
    cand = measure("threshold", lambda: (p >= params.threshold) & seam_eligible(mesh))
    skel = measure("skeleton", lambda: skeletonize(mesh, cand, p, params.skeleton_distance))
    merged = measure("merge", lambda: merge_small_shells(mesh, skel, params.min_shell_faces))
    seams = measure("dst", lambda: distortion_steiner_tree(mesh, merged))
    result = measure("unwrap", lambda: unwrap(mesh, seams, UnwrapOptions(quality="final")))
    return result


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--max-faces", type=int, default=1_000_000)
    parser.add_argument("--trace-max-faces", type=int, default=300_000,
                        help="skip the (slow) tracemalloc pass above this size")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    src = DATA / "makehuman" / "proxymeshes" / "female1605.obj"
    if not src.exists():
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    params = PostprocessParams()
    mesh = load_mesh(src)
    rows, mem_rows = [], []
    level = 0
    while True:
        mesh = midpoint_subdivide(mesh)
        level += 1
        if mesh.n_faces > args.max_faces:
            break
        runs = 5 if mesh.n_faces < 20_000 else 3 if mesh.n_faces < 100_000 else 1
        print(f"{mesh.n_faces} faces, {runs} run(s)...", file=sys.stderr)
        p = noisy_probabilities(mesh, mesh.uv_seams, seed=1)
        times = {k: [] for k in STAGES + ("unwrap",)}
        cpu = []

        def timed(name, fn):
            t = time.perf_counter()
            out = fn()
            times[name].append(time.perf_counter() - t)
            return out

        if runs > 1:
            run_stages(mesh, p, params, lambda name, fn: fn())  # warm-up
        for _ in range(runs):
            c = time.process_time()
            result = run_stages(mesh, p, params, timed)
            cpu.append(time.process_time() - c)
            for k in UNWRAP_STAGES:
                times[k].append(result.report["seconds"][k])
        med = {k: statistics.median(v) for k, v in times.items()}
        rep = result.report
        peaks = {}

        def traced(name, fn):
            tracemalloc.start()
            out = fn()
            peaks[name] = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            return out

        if mesh.n_faces <= args.trace_max_faces:
            run_stages(mesh, p, params, traced)
        total = sum(med[k] for k in ("threshold", "skeleton", "merge", "dst", "unwrap"))
        rows.append([str(mesh.n_faces), str(runs)] + [f"{1000 * med[k]:.0f}" for k in STAGES]
                    + [f"{total:.2f}", f"{statistics.median(cpu):.2f}", str(rep["flips"]), str(rep["shells"]), f"{rep['area_distortion']:.4f}",
                       str(rep["added_cut_edges"])])
        mem_rows.append([str(mesh.n_faces)] + [f"{peaks[k] / 2 ** 20:.0f}" if k in peaks else "-" for k in
                                               ("threshold", "skeleton", "merge", "dst", "unwrap")]
                        + [f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"])
    load = os.getloadavg()
    text = "\n".join([
        "# Scaling benchmark (bench/bench_scaling.py)",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores shared with other engineers "
        f"working at the same time (load average at the end {load[0]:.1f}, {load[1]:.1f}, {load[2]:.1f}): **timings "
        "are pessimistic**. Mesh: MakeHuman female1605 proxy midpoint-subdivided (artist seams kept exactly); "
        "probabilities derived from the artist seams (no trained model yet). Post-processing defaults "
        f"(threshold {params.threshold}, skeleton distance {params.skeleton_distance}, min shell "
        f"{params.min_shell_faces}), final unwrap (LSCM + SLIM, xatlas packing).",
        "",
        "## Time per stage (ms; median of the given runs) and end to end (s)",
        "",
        table(["faces", "runs"] + list(STAGES) + ["end to end s", "end to end CPU s", "flips", "shells", "area dist.", "added cuts"],
              rows),
        "",
        "## Peak memory per stage (MiB, tracemalloc: numpy + Python only) and process peak RSS",
        "",
        table(["faces", "threshold", "skeleton", "merge", "dst", "unwrap (cut+flatten+pack+figures)",
               "process peak RSS MiB (so far)"], mem_rows),
        "",
    ]) + "\n"
    write_table("scaling", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
