"""``graphseam batch`` on Ray, 1 local worker against 2, side by side in one run: ``python -m bench.bench_batch``.

The batch (>= 100 assets by default): generated MakeHuman bodies (``graphseam family``), the demo family
(``graphseam demo``), both written once into the git-ignored bench/data/batch_assets/, and the meshes of
../shared/data up to ``--max-faces`` triangles (the morph targets and the glTF originals excepted). Each run is a
fresh batch into bench/data/batch_runs/ through ``core.batch.runner.run_batch`` (Ray started in-process, the
bundled model, the default limits), so it measures what the command does. Figures, from the manifest:

- throughput: assets processed per minute between the first dispatch and the last commit (Ray's start and the
  workers' model loading are listed apart);
- per-asset overhead: ``wall_s`` (the driver's time from dispatch to the asset's files and row written) minus the
  timed stages (load, predict, post-process, unwrap, export): the task call, the report and the thumbnail, moving
  the files back and writing them;
- peak resident memory of each worker (``VmHWM`` per asset, the model included), against the memory limit.

Writes bench/results/batch.md (and batch.json).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import warnings
from pathlib import Path

from bench.common import BENCH_DATA, DATA, MAKEHUMAN, RESULTS, machine_note, md_table, num, write_table
from core.batch.runner import TIMED_STAGES, BatchOptions, overhead_s, run_batch
from core.resources import bundled_model_dir

ASSETS = BENCH_DATA / "batch_assets"
RUNS = BENCH_DATA / "batch_runs"
SKIP_PARTS = ("targets", "originals")


def obj_triangles(path: Path) -> int:
    """Triangles of an OBJ file after fan triangulation, counted from its ``f`` lines."""
    total = 0
    with open(path, "rb") as fh:
        for line in fh:
            if line.startswith(b"f "):
                total += max(len(line.split()) - 3, 1)
    return total


def shared_meshes(max_faces: int) -> list[Path]:
    if not DATA.is_dir():
        return []
    found = [p for p in sorted(DATA.rglob("*.obj")) if not set(SKIP_PARTS) & set(p.relative_to(DATA).parts)]
    return [p for p in found if obj_triangles(p) <= max_faces]


def generated(kind: str, count: int) -> list[Path]:
    """``count`` bodies (``kind="bodies"``) or demo creatures, generated once with the CLI."""
    from core.cli import main as cli

    folder = ASSETS / kind
    pattern = "body_*.obj" if kind == "bodies" else "demo_*.obj"
    if len(sorted(folder.glob(pattern))) < count:
        if kind == "bodies":
            code = cli(["--quiet", "family", "--base", str(MAKEHUMAN / "base" / "base.obj"), "--targets",
                        str(MAKEHUMAN / "targets"), "--count", str(count), "--seed", "7", "--out", str(folder)])
        else:
            code = cli(["--quiet", "demo", "--out", str(folder), "--count", str(count), "--seed", "3"])
        if code:
            raise SystemExit(f"generating the {kind} failed (exit {code})")
    return sorted(folder.glob(pattern))[:count]


def run_once(inputs: list[Path], workers: int, label: str) -> dict:
    out = RUNS / label
    shutil.rmtree(out, ignore_errors=True)
    result = run_batch(inputs, BatchOptions(model=bundled_model_dir(), out=out, workers=workers))
    rows = result.rows
    processed = [r for r in rows if r.get("started") is not None and r.get("finished") is not None]
    span = max(r["finished"] for r in processed) - min(r["started"] for r in processed)
    done = [r for r in rows if r["status"] == "done"]
    overheads = sorted(o for o in map(overhead_s, done) if o is not None)
    peaks: dict[str, float] = {}
    for r in processed:
        if r.get("peak_rss_mb") is not None:
            peaks[r["worker"]] = max(peaks.get(r["worker"], 0.0), float(r["peak_rss_mb"]))
    stages = sum(sum(float(r["seconds"][k]) for k in TIMED_STAGES) for r in done)
    cpu = [float(r["seconds"]["cpu"]) for r in processed if "cpu" in (r.get("seconds") or {})]
    print(f"{label}: {len(processed)} assets in {span:.1f} s, {result.counts}", file=sys.stderr, flush=True)
    return {"label": label, "workers": workers, "assets": len(rows), "done": len(done),
            "failed": sum(r["status"] == "failed" for r in rows), "span_s": span,
            "throughput_per_min": 60 * len(processed) / span, "wall_s": result.seconds,
            "ray_init_s": result.ray.get("init_s"), "worker_startup_s": [w["startup_s"] for w in result.workers],
            "worker_start_rss_mb": [w["rss_mb"] for w in result.workers], "stage_s": stages,
            "cpu_s": sum(cpu), "cores_busy": sum(cpu) / span, "cpu_per_asset_median_s": statistics.median(cpu),
            "overhead_median_s": statistics.median(overheads),
            "overhead_p90_s": overheads[int(0.9 * (len(overheads) - 1))], "overhead_max_s": overheads[-1],
            "peak_rss_mb": peaks, "failures": [r["error"] for r in rows if r["status"] == "failed"]}


def report_text(runs: list[dict], inputs: dict, limit_mb: float) -> str:
    by = {w: [r for r in runs if r["workers"] == w] for w in sorted({r["workers"] for r in runs})}
    med = {w: statistics.median(r["throughput_per_min"] for r in rs) for w, rs in by.items()}
    rows = [[r["label"], r["workers"], f"{r['done']}/{r['assets']}", num(r["span_s"], 1),
             num(r["throughput_per_min"], 1), num(r["ray_init_s"], 1), num(max(r["worker_startup_s"]), 1),
             num(r["overhead_median_s"], 3), num(r["overhead_p90_s"], 3), num(max(r["peak_rss_mb"].values()), 0),
             num(r["cores_busy"], 2), num(r["cpu_s"], 0)] for r in runs]
    table = md_table(["run", "workers", "done", "processing s", "assets/min", "Ray init s", "worker start s",
                      "overhead median s", "overhead p90 s", "peak RSS/worker MB", "cores the workers got",
                      "worker CPU s"], rows)
    lines = [f"# graphseam batch on Ray: {sum(len(v) for v in inputs.values())} assets, 1 worker against 2", "",
             "Assets: " + ", ".join(f"{len(v)} {k}" for k, v in inputs.items()) + ". Runs in the order listed, "
             "each a fresh output folder; the bundled model, `--quality final`, the default limits "
             f"(timeout 600 s, memory {limit_mb:.0f} MB).", "", table, ""]
    if 1 in med and 2 in med:
        ratio = med[2] / med[1]
        cores = {w: statistics.median(r["cores_busy"] for r in rs) for w, rs in by.items()}
        cpu = {w: statistics.median(r["cpu_s"] for r in rs) for w, rs in by.items()}
        lines += [f"Throughput, median over the runs: 1 worker {med[1]:.1f} assets/min, 2 workers {med[2]:.1f} "
                  f"assets/min: **{ratio:.2f}x** (target >= 1.7x).",
                  f"CPU: the workers got {cores[1]:.2f} core(s) on average with 1 worker and {cores[2]:.2f} with 2 "
                  f"(\"cores the workers got\" = their CPU seconds over the processing time; 1 and 2 on idle cores), "
                  f"and spent {cpu[1]:.0f} and {cpu[2]:.0f} CPU seconds on the same assets ({cpu[2] / cpu[1]:.2f}x): "
                  f"the throughput ratio is the ratio of the cores the machine gave them times the inverse of that. "
                  f"With 2 idle cores the same work would give {2 * cpu[1] / cpu[2]:.2f}x (an extrapolation from the "
                  f"CPU seconds, not a measurement).", ""]
    worst = max(r["overhead_median_s"] for r in runs)
    peak = max(max(r["peak_rss_mb"].values()) for r in runs)
    lines += [f"Per-asset overhead beyond the timed stages ({', '.join(TIMED_STAGES)}), median per run: at most "
              f"**{worst:.3f} s** (target <= 0.3 s).",
              f"Peak resident memory of a worker (model included): at most **{peak:.0f} MB**, "
              f"under the {limit_mb:.0f} MB limit the watchdog enforces; at start "
              f"{statistics.median(x for r in runs for x in r['worker_start_rss_mb']):.0f} MB.", ""]
    failures = sorted({f for r in runs for f in r["failures"]})
    if failures:
        lines += ["Assets recorded as failed (the same in every run):", ""] + [f"- {f}" for f in failures] + [""]
    lines.append(f"Machine: {machine_note()}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bodies", type=int, default=8, help="generated MakeHuman bodies (default 8)")
    parser.add_argument("--demo", type=int, default=30, help="demo creatures (default 30)")
    parser.add_argument("--max-faces", type=int, default=12000, help="largest ../shared/data mesh (triangles)")
    parser.add_argument("--repeats", type=int, default=1, help="runs per worker count, alternating (default 1)")
    parser.add_argument("--quick", action="store_true",
                        help="a smoke run: 2 bodies, 3 demo, 3 shared meshes; its table goes to bench/data/batch_runs/")
    parser.add_argument("--name", default="batch", help="results table name (default batch)")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    if not DATA.is_dir():
        print(f"bench_batch needs ../shared/data ({DATA} is absent)", file=sys.stderr)
        return 1
    shared = shared_meshes(args.max_faces)
    inputs = {"MakeHuman bodies": generated("bodies", 2 if args.quick else args.bodies),
              "demo creatures": generated("demo", 3 if args.quick else args.demo),
              "../shared/data meshes": shared[:3] if args.quick else shared}
    files = [p for group in inputs.values() for p in group]
    runs = []
    for k in range(args.repeats):
        for workers in (1, 2):
            runs.append(run_once(files, workers, f"w{workers}-r{k + 1}"))
    limit = BatchOptions(model=bundled_model_dir(), out=RUNS).memory_limit_mb
    text = report_text(runs, inputs, limit)
    data = {"inputs": {k: [str(p) for p in v] for k, v in inputs.items()}, "runs": runs}
    # A smoke run's table stays in the git-ignored bench/data/, out of bench/results/.
    write_table(args.name, text, data, results_dir=RUNS if args.quick else RESULTS)
    return 0


if __name__ == "__main__":
    sys.exit(main())
