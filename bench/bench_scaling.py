"""How the pipeline scales with mesh size: ``python -m bench.bench_scaling [--max-faces N]``.

The MakeHuman female1605 proxy (3168 faces, artist UVs) is subdivided to the issue's sizes (``bench.synthetic``):
edges split in 2 (12.7k faces), then in 3 (114k), then in 3 again (1.03M); every triangle becomes n*n, corner UVs
are interpolated, so the artist seams carry over exactly. Seam probabilities are derived from them
(``bench.synthetic.noisy_probabilities``, no trained model). Each size runs ``core.pipeline.run`` from the
probabilities to the final map (median of 5 runs after a warm-up below 20k faces, 3 runs above): the
post-processing steps are timed by the pipeline (its ``seconds``), the unwrap stages by ``unwrap``'s own timers.
Peak memory per step is measured with tracemalloc in a separate run, between the pipeline's progress events (numpy
and Python allocations; memory inside libigl, xatlas and PARDISO is not seen by tracemalloc, so the process's peak
RSS after each size is given too). The unwrap runs at the default final quality, whose size-aware SLIM budget
(``UnwrapOptions.slim_work``) sets the SLIM iterations per size; the table lists the iterations that ran.
Writes bench/results/scaling.md.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import time
import tracemalloc
import warnings

from bench.common import machine_line, md_table, write_table
from bench.synthetic import FEMALE1605, SPLITS, noisy_probabilities, subdivide
from core import pipeline
from core.io import load_mesh
from core.seams.postprocess import PostprocessParams
from core.uv.sparse_solve import PARDISO_MIN_UNKNOWNS, backend_for
from core.uv.unwrap import SLIM_WORK, UnwrapOptions

STEPS = ("threshold", "merge", "dst", "ends")
"""The pipeline's post-processing steps (the skeleton and the small-shell merge are one nested sweep, ``merge``)."""
UNWRAP_STAGES = ("cut", "lscm", "slim", "pack", "distortion")
STAGES = STEPS + UNWRAP_STAGES
FINAL = UnwrapOptions(quality="final")


def run_once(mesh, p, params):
    """One ``core.pipeline.run`` from probabilities; returns ``(PipelineResult, wall seconds, CPU seconds)``."""
    t, c = time.perf_counter(), time.process_time()
    result = pipeline.run(mesh, probabilities=p, params=params, options=FINAL)
    return result, time.perf_counter() - t, time.process_time() - c


def traced_peaks(mesh, p, params) -> dict[str, int]:
    """Peak traced bytes above the level at its start of each post-processing step and of the unwrap, read between
    the pipeline's progress events."""
    peaks: dict[str, int] = {}
    base = [0]

    def watch(event):
        current, peak = tracemalloc.get_traced_memory()
        name = event.message if event.stage == "postprocess" else ("unwrap" if event.done else None)
        if name is not None:
            peaks[name] = max(peaks.get(name, 0), peak - base[0])
        tracemalloc.reset_peak()
        base[0] = current

    tracemalloc.start()
    try:
        pipeline.run(mesh, probabilities=p, params=params, options=FINAL, progress=watch)
    finally:
        tracemalloc.stop()
    return peaks


def measure_size(mesh, params, runs: int, trace: bool, baseline: bool) -> dict:
    """Median stage times, end to end wall and CPU, the last report, memory, and the libigl baseline of one size."""
    p = noisy_probabilities(mesh, mesh.uv_seams, seed=1)
    if runs > 1:
        run_once(mesh, p, params)  # warm-up
    times = {k: [] for k in STAGES}
    wall, cpu = [], []
    for _ in range(runs):
        result, w, c = run_once(mesh, p, params)
        wall.append(w)
        cpu.append(c)
        for k in STEPS:
            times[k].append(result.seconds[k])
        for k in UNWRAP_STAGES:
            times[k].append(result.unwrap.report["seconds"][k])
    out = {"med": {k: statistics.median(v) for k, v in times.items()}, "wall": statistics.median(wall),
           "cpu": statistics.median(cpu), "report": result.unwrap.report, "runs": runs,
           "peaks": traced_peaks(mesh, p, params) if trace else {}, "base": None}
    if baseline:  # the same pipeline with libigl's LSCM and SLIM at every size (the solver before PARDISO), one run
        os.environ["GRAPHSEAM_SOLVER"] = "superlu"
        try:
            base, base_wall, _ = run_once(mesh, p, params)
        finally:
            os.environ.pop("GRAPHSEAM_SOLVER", None)
        out["base"] = (base.unwrap.report, base_wall)
    return out


def rows_of(n_faces: int, m: dict) -> tuple[list, list, list | None]:
    """The time, memory and baseline rows of one size."""
    med, rep = m["med"], m["report"]
    row = ([str(n_faces), str(m["runs"]), str(rep["slim_iterations"])] + [f"{1000 * med[k]:.0f}" for k in STAGES]
           + [f"{m['wall']:.2f}", f"{m['cpu']:.2f}", str(rep["flips"]), str(rep["shells"]),
              f"{rep['area_distortion']:.4f}", f"{rep['symmetric_dirichlet']:.3f}", str(rep["added_cut_edges"])])
    peaks = m["peaks"]
    mem = ([str(n_faces)] + [f"{peaks[k] / 2 ** 20:.0f}" if k in peaks else "-" for k in STEPS + ("unwrap",)]
           + [f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"])
    base = None
    if m["base"] is not None:
        b, b_wall = m["base"]
        base = [str(n_faces), f"{b_wall:.2f}", f"{m['wall']:.2f}", f"{b_wall / m['wall']:.1f}x",
                f"{1000 * b['seconds']['lscm']:.0f}", f"{1000 * med['lscm']:.0f}",
                f"{1000 * b['seconds']['slim']:.0f}", f"{1000 * med['slim']:.0f}", str(b["slim_iterations"]),
                f"{b['area_distortion']:.4f}", f"{rep['area_distortion']:.4f}", str(b["flips"])]
    return row, mem, base


def verdict(sizes: list) -> str:
    big = [(n, m) for n, m in sizes if n >= 1_000_000]
    if not big:
        return "No row reached 1M faces (see --max-faces)."
    n, m = big[-1]
    return (f"**Target (issue 3): 1M faces end to end within 60 s on 2 cores: "
            f"{'met' if m['wall'] <= 60 else 'not met'}** ({n:,} faces: {m['wall']:.1f} s wall, {m['cpu']:.1f} s "
            f"CPU, {m['report']['slim_iterations']} SLIM iterations, {m['report']['flips']} flips).")


def report_text(sizes: list, params: PostprocessParams) -> str:
    rows, mem_rows, base_rows = [], [], []
    for n, m in sizes:
        row, mem, base = rows_of(n, m)
        rows.append(row)
        mem_rows.append(mem)
        if base is not None:
            base_rows.append(base)
    solver = "MKL PARDISO" if backend_for(PARDISO_MIN_UNKNOWNS) == "pardiso" else "SuperLU / libigl (pypardiso missing)"
    return "\n".join([
        "# Scaling benchmark (bench.bench_scaling)", "",
        f"Machine: {machine_line()}. Mesh: MakeHuman female1605 proxy (3168 faces) subdivided, edges split in 2, "
        "then 3, then 3 (artist seams kept exactly); probabilities derived from the artist seams with noise (so every "
        "size has the same known answer). `core.pipeline.run` from the probabilities with the post-processing "
        f"defaults (threshold {params.threshold}, skeleton distance {params.skeleton_distance}, min shell "
        f"{params.min_shell_faces}; 'merge' is the skeleton and small-shell merge, one nested sweep; 'ends' the "
        "seam-ends stage), final unwrap (LSCM + SLIM, xatlas packing) with the default size-aware SLIM budget "
        f"`slim_work={SLIM_WORK:_}` face-iterations per solve (at most `slim_iterations={FINAL.slim_iterations}`, "
        f"tolerance {FINAL.slim_tolerance:g}; the \"SLIM it.\" column is what ran, Tutte-started shells included). "
        f"Sparse solver: {solver} from {PARDISO_MIN_UNKNOWNS:,} unknowns, libigl below.", "",
        verdict(sizes), "",
        "## Time per stage (ms; median of the given runs) and end to end (s)", "",
        md_table(["faces", "runs", "SLIM it."] + list(STAGES) + ["end to end s", "end to end CPU s", "flips",
                                                                "shells", "area dist.", "sym. Dirichlet",
                                                                "added cuts"], rows), "",
        "## Side by side: libigl's LSCM and SLIM (Eigen, the solver before) against ours on MKL PARDISO", "",
        "Same mesh, same probabilities, same process, one libigl run right after the timed runs above "
        "(`GRAPHSEAM_SOLVER=superlu` forces libigl at every size; by default systems from "
        f"{PARDISO_MIN_UNKNOWNS:,} unknowns use PARDISO).", "",
        md_table(["faces", "libigl end to end s", "ours end to end s", "speed-up", "libigl lscm ms", "ours lscm ms",
                  "libigl slim ms", "ours slim ms", "libigl SLIM it.", "libigl area dist.", "ours area dist.",
                  "libigl flips"], base_rows) if base_rows else "(skipped: --no-baseline)", "",
        "## Peak memory per stage (MiB, tracemalloc: numpy + Python only, so not PARDISO's factor) and process "
        "peak RSS", "",
        md_table(["faces", *STEPS, "unwrap (cut+flatten+pack+figures)", "process peak RSS MiB (so far)"], mem_rows),
        ""]) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-faces", type=int, default=2_000_000)
    parser.add_argument("--trace-max-faces", type=int, default=2_000_000,
                        help="skip the (slow) tracemalloc pass above this size")
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip the side-by-side run with libigl's LSCM and SLIM at every size")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    if not FEMALE1605.exists():
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    params = PostprocessParams()
    mesh = load_mesh(FEMALE1605)
    sizes = []
    for split in SPLITS:
        mesh = subdivide(mesh, split)
        if mesh.n_faces > args.max_faces:
            break
        runs = 5 if mesh.n_faces < 20_000 else 3
        print(f"{mesh.n_faces} faces, {runs} run(s)...", file=sys.stderr)
        sizes.append((mesh.n_faces, measure_size(mesh, params, runs, mesh.n_faces <= args.trace_max_faces,
                                                 not args.no_baseline)))
        print(rows_of(*sizes[-1])[0], file=sys.stderr)
    write_table("scaling", report_text(sizes, params))
    return 0


if __name__ == "__main__":
    sys.exit(main())
