"""Seams to UV map, side by side on the same meshes in one run: ``python -m bench.bench_unwrap [--runs N]``.

Rows per mesh: the artist's own UVs; the artist's seams through our unwrap (preview and final); predicted seams
after each post-processing step (threshold, skeleton, small-shell merge, DST, seam ends; the steps of
``core.pipeline.run``) through our final unwrap; ``xatlas.parametrize``. Then a timing table against the targets
(medians of N runs after one warm-up): each stage alone (post-processing before DST, DST, the unwrap of given
seams) and the whole pipeline from probabilities (``core.pipeline.run``).

"Predicted" probabilities come from a trained model with ``--model DIR`` (e.g. one trained on MakeHuman bodies,
predicted through ``core.pipeline.run``); without one they are derived from the artist seams
(``bench.synthetic.noisy_probabilities``: thick, noisy and gappy, as a network's are). The first mesh is the
MakeHuman body decimated to 10000 faces with its seams kept (``core.data.decimate``), the "10k-face body" of the
targets. Writes bench/results/unwrap.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import warnings

import numpy as np

from bench.common import DATA, machine_line, md_table, median_s, write_table
from bench.synthetic import BASE_BODY, FEMALE1605, midpoint_subdivide, mh_body_10k, noisy_probabilities
from core import pipeline
from core.io import load_mesh
from core.learn.checkpoint import load_model
from core.mesh import Mesh, shell_labels
from core.seams.postprocess import PostprocessParams, dst_seams, pre_dst_seams
from core.uv.distortion import distortion_report
from core.uv.unwrap import UnwrapOptions, unwrap

FINAL = UnwrapOptions(quality="final")


def figures_row(name, seams_count, shells, rep, seconds, util=None, added=0):
    return [name, str(seams_count), str(shells), str(rep["flips"]), f"{rep['area_distortion']:.4f}",
            f"{rep['log_area_distortion']:.4f}", f"{rep['angle_distortion']:.4f}", f"{rep['l2_stretch']:.4f}",
            f"{rep['symmetric_dirichlet']:.3f}", f"{rep['global']['area_distortion']:.4f}",
            f"{rep['seam_length']:.2f}", "-" if util is None else f"{util:.3f}", str(added),
            f"{1000 * seconds:.0f}"]


def xatlas_map(mesh: Mesh):
    import xatlas
    vmapping, indices, uvs = xatlas.parametrize(mesh.vertices, mesh.faces)
    return uvs[indices].astype(np.float64)


def uv_map_figures(mesh: Mesh, corner_uvs: np.ndarray) -> dict:
    """Figures of an external UV map (the artist's or xatlas's): shells from its own seams."""
    from core.uv.distortion import seam_length
    from core.mesh import seams_from_corner_uvs
    seams = seams_from_corner_uvs(mesh, corner_uvs)
    n, shell = shell_labels(mesh, seams)
    rep = distortion_report(mesh, corner_uvs, shell)
    rep["seam_length"] = seam_length(mesh, seams)
    a = corner_uvs[:, 1] - corner_uvs[:, 0]
    b = corner_uvs[:, 2] - corner_uvs[:, 0]
    area = np.abs(0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])).sum()
    lo, hi = corner_uvs.reshape(-1, 2).min(0), corner_uvs.reshape(-1, 2).max(0)
    box = float(np.prod(np.maximum(hi, 1) - np.minimum(lo, 0)))
    return {"rep": rep, "seams": int(seams.sum()), "shells": n, "util": float(area / box)}


def predicted_stages(mesh: Mesh, params: PostprocessParams, model=None) -> tuple[np.ndarray, dict]:
    """The probabilities (the model's through ``core.pipeline.run``, else noisy ones from the artist seams) and the
    seams after every post-processing step, by step name."""
    source = {"model": model} if model is not None else {"probabilities": noisy_probabilities(mesh, mesh.uv_seams,
                                                                                              seed=1)}
    found = pipeline.run(mesh, **source, params=params, every_stage=True, unwrap_map=False)
    return found.probabilities, found.stages


def bench_mesh(label: str, mesh: Mesh, runs: int, params: PostprocessParams, model=None):
    rows, timing, cpu = [], {}, {}
    artist = mesh.uv_seams
    f = uv_map_figures(mesh, mesh.corner_uvs)
    rows.append(figures_row("artist's own UVs", f["seams"], f["shells"], f["rep"], 0.0, f["util"]))
    for q in ("preview", "final"):  # the unwrap stage alone, on the artist's seams
        t, r = median_s(lambda: unwrap(mesh, artist, UnwrapOptions(quality=q)), runs, cpu=cpu, name=f"unwrap_{q}")
        rep = {**r.report}
        rows.append(figures_row(f"artist seams -> our unwrap ({q})", int(r.seams_used.sum()), rep["shells"], rep,
                                t, rep["utilization"], rep["added_cut_edges"]))
        timing[f"unwrap_{q}"] = t
        timing[f"unwrap_{q}_stages"] = r.report["seconds"]
    p, stages = predicted_stages(mesh, params, model)
    for name, s in stages.items():
        r = unwrap(mesh, s, FINAL)
        rows.append(figures_row(f"predicted ({'model' if model is not None else 'noisy'}) after {name}",
                                int(r.seams_used.sum()), r.report["shells"], r.report, r.report["seconds"]["total"],
                                r.report["utilization"], r.report["added_cut_edges"]))
        if name in ("merge", "dst"):
            timing["pre_dst_area" if name == "merge" else "dst_area"] = r.report["area_distortion"]
    t, xa = median_s(lambda: xatlas_map(mesh), max(1, min(runs, 3)), cpu=cpu, name="xatlas")
    f = uv_map_figures(mesh, xa)
    rows.append(figures_row("xatlas.parametrize", f["seams"], f["shells"], f["rep"], t, f["util"]))
    timing["xatlas"] = t
    # Post-processing stage timings against the targets: before DST, and DST alone.
    timing["threshold_skeleton_merge"], _ = median_s(lambda: pre_dst_seams(mesh, p, params), runs, cpu=cpu,
                                                     name="threshold_skeleton_merge")
    timing["dst"], _ = median_s(lambda: dst_seams(mesh, stages["merge"], params), runs, cpu=cpu, name="dst")
    # LSCM preview and SLIM + pack: unwrap's own stage timers over more runs of the artist seams.
    reports = [unwrap(mesh, artist, FINAL).report["seconds"] for _ in range(runs)]
    timing["lscm_preview"] = statistics.median(s["lscm"] for s in reports)
    timing["slim_pack"] = statistics.median(s["slim"] + s["pack"] for s in reports)
    # The whole pipeline from probabilities to the final map.
    timing["full_from_probabilities"], _ = median_s(
        lambda: pipeline.run(mesh, probabilities=p, params=params, options=FINAL), max(1, min(runs, 3)), cpu=cpu,
        name="full")
    timing["cpu"] = cpu
    return rows, timing


def dst_effect(mesh: Mesh, params: PostprocessParams, seeds: int) -> list[list[str]]:
    """Area distortion (final unwrap) of the seams before and after DST, over several noise seeds."""
    rows = []
    for seed in range(seeds):
        p = noisy_probabilities(mesh, mesh.uv_seams, seed=seed)
        st = pipeline.seams_from_probabilities(mesh, p, params)
        figs = {name: unwrap(mesh, st[name], FINAL).report for name in ("threshold", "merge", "dst")}
        rows.append([str(seed)] + [f"{figs[k]['area_distortion']:.4f} ({figs[k]['shells']} shells, "
                                   f"{figs[k]['added_cut_edges']} added cuts)" for k in ("threshold", "merge", "dst")]
                    + [f"{figs['dst']['angle_distortion']:.4f} vs {figs['merge']['angle_distortion']:.4f}",
                       "yes" if figs["dst"]["area_distortion"] < figs["merge"]["area_distortion"] else "no"])
    return rows


HEAD = ["map", "seam edges", "shells", "flips", "area dist.", "log-area", "angle", "L2 stretch", "sym. Dirichlet",
        "area dist. (global)", "seam length", "utilization", "added cuts", "time ms"]


def load_cases(quick: bool) -> list:
    """``[(label, Mesh)]``: the 10k-face body, and without ``quick`` three more meshes of ../shared/data."""
    cases = []
    prox = FEMALE1605.parent
    if BASE_BODY.exists():
        cases.append(("MakeHuman body decimated to 10000 faces (core.data.decimate, seams kept)", mh_body_10k()))
    if FEMALE1605.exists() and not quick:
        cases.append(("MakeHuman female1605 proxy, midpoint-subdivided once (12.7k faces)",
                      midpoint_subdivide(load_mesh(FEMALE1605))))
        cases.append(("MakeHuman female_generic proxy (27.7k triangles)", load_mesh(prox / "female_generic.obj")))
        cases.append(("Keenan Crane spot (5.9k triangles)", load_mesh(DATA / "keenan_crane" / "spot_triangulated.obj")))
    return cases


def short(label: str) -> str:
    return label.split(",")[0].split(" (")[0]


def timing_tables(timings: list) -> list[str]:
    """The timings against the targets, wall and process CPU."""
    th = ["mesh", "faces", "threshold+skeleton+merge ms (<=50)", "LSCM preview ms (<=100)", "DST ms (<=300)",
          "SLIM+pack ms (<=1000)", "our preview unwrap ms", "our final unwrap ms", "xatlas ms",
          "xatlas / our preview (>=5)", "xatlas / our final", "xatlas / (postprocess+unwrap)",
          "area dist. before DST", "after DST"]
    trows = [[short(label), str(mesh.n_faces)]
             + [f"{1000 * t[k]:.0f}" for k in ("threshold_skeleton_merge", "lscm_preview", "dst", "slim_pack",
                                                "unwrap_preview", "unwrap_final", "xatlas")]
             + [f"{t['xatlas'] / t['unwrap_preview']:.1f}x", f"{t['xatlas'] / t['unwrap_final']:.1f}x",
                f"{t['xatlas'] / t['full_from_probabilities']:.1f}x", f"{t['pre_dst_area']:.4f}",
                f"{t['dst_area']:.4f}"] for label, mesh, t in timings]
    ch = ["mesh", "threshold+skeleton+merge", "DST", "our preview unwrap", "our final unwrap", "xatlas.parametrize",
          "xatlas / our final", "xatlas / our preview", "xatlas / (postprocess + final unwrap)"]
    crows = [[short(label)] + [f"{1000 * c[k]:.0f}" for k in ("threshold_skeleton_merge", "dst", "unwrap_preview",
                                                               "unwrap_final", "xatlas")]
             + [f"{c['xatlas'] / c['unwrap_final']:.1f}x", f"{c['xatlas'] / c['unwrap_preview']:.1f}x",
                f"{c['xatlas'] / c['full']:.1f}x"] for label, mesh, c in ((lb, m, t["cpu"]) for lb, m, t in timings)]
    return ["## Timings against the targets (same run, same machine)", "", md_table(th, trows), "",
            "Process CPU time (ms, medians of the same runs): the cores are shared, so CPU time is the fairer "
            "speed figure; libigl, xatlas and our code all ran single-threaded here.", "", md_table(ch, crows), ""]


def dst_and_stage_tables(timings: list, params: PostprocessParams, seeds: int) -> list[str]:
    """DST's effect over noise seeds, and the unwrap's own per-stage seconds."""
    lines = []
    dh = ["seed", "area dist. after threshold", "after skeleton + merge (before DST)", "after DST",
          "angle dist. DST vs before", "DST lower?"]
    for label, mesh, _ in timings:
        rows = dst_effect(mesh, params, seeds)
        wins = sum(r[-1] == "yes" for r in rows)
        lines += [f"## DST effect on {short(label)} ({seeds} noise seeds, final unwrap): "
                  f"lower area distortion than before DST in {wins} of {len(rows)}", "", md_table(dh, rows), ""]
    stage_rows = [[short(label), q] + [f"{1000 * t[f'unwrap_{q}_stages'].get(k, 0):.0f}" for k in
                                       ("cut", "lscm", "slim", "pack", "distortion", "total")]
                  for label, mesh, t in timings for q in ("preview", "final")]
    return lines + ["Per-stage seconds of one unwrap of the artist seams (from the report, ms):", "",
                    md_table(["mesh", "quality", "cut", "lscm", "slim", "pack", "distortion", "total"], stage_rows),
                    ""]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="only the 10k-face MakeHuman body")
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds for the DST table")
    parser.add_argument("--model", help="model folder whose predictions are the 'predicted' rows")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    model = load_model(args.model) if args.model else None
    cases = load_cases(args.quick)
    if not cases:
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    params = PostprocessParams()
    lines = [
        "# Unwrap benchmark (bench.bench_unwrap)", "",
        f"Machine: {machine_line()}. Timings: median of {args.runs} runs after a warm-up "
        "(xatlas and the full pipeline: median of up to 3). Post-processing: "
        f"threshold {params.threshold}, skeleton distance {params.skeleton_distance}, min shell "
        f"{params.min_shell_faces} faces. Distortion figures per ../shared/docs/metrics.md (per-shell scaling; "
        "'global' scales all shells together).", "",
        (f"'Predicted' seams come from the model in `{args.model}` (its predictions on each mesh)." if model else
         "'Predicted' seams come from probabilities derived from the artist seams (high on seams, fading over two "
         "rings, uniform noise 0.25, six gaps where probabilities are scaled by 0.3), so the raw prediction is "
         "thick and incomplete; pass --model DIR to use a trained model instead."), ""]
    timings = []
    for label, mesh in cases:
        print(f"benchmarking {label} ({mesh.n_faces} faces)...", file=sys.stderr)
        rows, timing = bench_mesh(label, mesh, args.runs, params, model)
        lines += [f"## {label}: {mesh.n_faces} faces, {mesh.n_edges} edges", "", md_table(HEAD, rows), ""]
        timings.append((label, mesh, timing))
    lines += timing_tables(timings) + dst_and_stage_tables(timings, params, args.seeds)
    write_table("unwrap", "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
