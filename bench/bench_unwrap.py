"""Seams to UV map, side by side on the same meshes in one run: ``python bench/bench_unwrap.py [--runs N]``.

Rows per mesh: the artist's own UVs; the artist's seams through our unwrap (preview and final); predicted seams
after each post-processing stage (threshold, skeleton, small-shell merge, DST) through our final unwrap;
``xatlas.parametrize``. Then a timing table against the targets (medians of N runs after one warm-up).

"Predicted" probabilities come from a trained model with ``--model DIR`` (e.g. one trained on MakeHuman bodies);
without one they are derived from the artist seams: high on seams, fading over two rings of neighbours, uniform
noise, and a few gaps (patches where the probability is scaled down) so that the raw prediction is both thick and
incomplete, as a network's is. The first mesh is the MakeHuman body decimated to 10000 faces with its seams kept
(``core.data.decimate``), the "10k-face body" of the targets. Writes bench/results/unwrap.md.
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

from core.uv.distortion import distortion_report  # noqa: E402
from core.io import load_mesh  # noqa: E402
from core.mesh import Mesh, shell_labels, vertex_graph  # noqa: E402
from core.seams.postprocess import PostprocessParams, dst_seams, postprocess_stages, pre_dst_seams  # noqa: E402
from core.seams.skeleton import seam_eligible  # noqa: E402
from core.uv.unwrap import UnwrapOptions, unwrap  # noqa: E402
from core.learn.checkpoint import load_model  # noqa: E402
from core.data.decimate import decimate  # noqa: E402
from core.learn.predict import predict  # noqa: E402
from tables import machine_line, write_table  # noqa: E402

DATA = ROOT.parent / "shared" / "data"


def midpoint_subdivide(mesh: Mesh) -> Mesh:
    """Split every triangle into four at its edge midpoints; corner UVs are split the same way, so the UV map
    (and its seams: every half of a seam edge is a seam) carries over exactly."""
    topo = mesh.topology
    v = mesh.vertices
    e = topo.edges
    nv = len(v)
    mid = nv + topo.face_edges  # (F,3): midpoint of edge k = F[f,k] -> F[f,k+1]
    a, b, c = mesh.faces[:, 0], mesh.faces[:, 1], mesh.faces[:, 2]
    mab, mbc, mca = mid[:, 0], mid[:, 1], mid[:, 2]
    faces = np.concatenate([np.stack([a, mab, mca], 1), np.stack([mab, b, mbc], 1),
                            np.stack([mca, mbc, c], 1), np.stack([mab, mbc, mca], 1)])
    verts = np.r_[v, 0.5 * (v[e[:, 0]] + v[e[:, 1]])]
    uv = None
    if mesh.corner_uvs is not None:
        t = mesh.corner_uvs
        ua, ub, uc = t[:, 0], t[:, 1], t[:, 2]
        uab, ubc, uca = 0.5 * (ua + ub), 0.5 * (ub + uc), 0.5 * (uc + ua)
        uv = np.concatenate([np.stack([ua, uab, uca], 1), np.stack([uab, ub, ubc], 1),
                             np.stack([uca, ubc, uc], 1), np.stack([uab, ubc, uca], 1)])
    return Mesh(verts, faces, corner_uvs=uv, name=f"{Path(mesh.name).stem}-sub{len(faces)}")


def noisy_probabilities(mesh: Mesh, seams: np.ndarray, seed: int = 0, noise: float = 0.25,
                        gaps: int = 6) -> np.ndarray:
    """Seam probabilities derived from known seams (see module doc)."""
    from scipy.sparse.csgraph import dijkstra
    rng = np.random.default_rng(seed)
    g = vertex_graph(mesh)
    sv = np.unique(mesh.edges[seams])
    d = dijkstra(g, indices=sv, min_only=True, unweighted=True)
    de = np.maximum(d[mesh.edges[:, 0]], d[mesh.edges[:, 1]])
    p = 0.85 * np.exp(-de ** 2 / 1.5) + noise * rng.random(mesh.n_edges)
    p[seams] = np.maximum(p[seams], 0.7)
    if gaps and len(sv):
        centres = rng.choice(sv, size=min(gaps, len(sv)), replace=False)
        dg = dijkstra(g, indices=centres, min_only=True, unweighted=True)
        near = np.minimum(dg[mesh.edges[:, 0]], dg[mesh.edges[:, 1]]) <= 1
        p[near] *= 0.3
    return np.clip(p, 0, 1) * seam_eligible(mesh)


CPU: dict[str, float] = {}
"""Median process CPU seconds of the last median_s call, by name (less sensitive to the shared cores' load)."""


def median_s(fn, runs: int, name: str | None = None) -> tuple[float, object]:
    out = fn()
    times, cpu = [], []
    for _ in range(runs):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    if name:
        CPU[name] = statistics.median(cpu)
    return statistics.median(times), out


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


def bench_mesh(label: str, mesh: Mesh, runs: int, params: PostprocessParams, model=None):
    rows, timing = [], {}
    artist = mesh.uv_seams
    f = uv_map_figures(mesh, mesh.corner_uvs)
    rows.append(figures_row("artist's own UVs", f["seams"], f["shells"], f["rep"], 0.0, f["util"]))
    for q in ("preview", "final"):
        t, r = median_s(lambda: unwrap(mesh, artist, UnwrapOptions(quality=q)), runs, f"unwrap_{q}")
        rep = {**r.report}
        rows.append(figures_row(f"artist seams -> our unwrap ({q})", int(r.seams_used.sum()), rep["shells"], rep,
                                t, rep["utilization"], rep["added_cut_edges"]))
        timing[f"unwrap_{q}"] = t
        timing[f"unwrap_{q}_stages"] = r.report["seconds"]
    p = noisy_probabilities(mesh, artist, seed=1) if model is None else predict(mesh, model)
    stages = postprocess_stages(mesh, p, params)
    for name, s in stages.items():
        r = unwrap(mesh, s, UnwrapOptions(quality="final"))
        rows.append(figures_row(f"predicted ({'model' if model is not None else 'noisy'}) after {name}", int(r.seams_used.sum()), r.report["shells"],
                                r.report, r.report["seconds"]["total"], r.report["utilization"],
                                r.report["added_cut_edges"]))
        if name == "merge":
            timing["pre_dst_area"] = r.report["area_distortion"]
        if name == "dst":
            timing["dst_area"] = r.report["area_distortion"]
    t, xa = median_s(lambda: xatlas_map(mesh), max(1, min(runs, 3)), "xatlas")
    f = uv_map_figures(mesh, xa)
    rows.append(figures_row("xatlas.parametrize", f["seams"], f["shells"], f["rep"], t, f["util"]))
    timing["xatlas"] = t
    # Stage timings against the targets.
    t_pp, _ = median_s(lambda: pre_dst_seams(mesh, p, params), runs, "threshold_skeleton_merge")
    timing["threshold_skeleton_merge"] = t_pp
    t_dst, _ = median_s(lambda: dst_seams(mesh, stages["merge"], params), runs, "dst")
    timing["dst"] = t_dst
    # LSCM preview and SLIM + pack: unwrap's own stage timers, medians over the runs above and these.
    lscm_t, slimpack_t = [], []
    for _ in range(runs):
        r = unwrap(mesh, artist, UnwrapOptions(quality="final"))
        s = r.report["seconds"]
        lscm_t.append(s["lscm"])
        slimpack_t.append(s["slim"] + s["pack"])
    timing["lscm_preview"] = statistics.median(lscm_t)
    timing["slim_pack"] = statistics.median(slimpack_t)
    t_full, _ = median_s(lambda: unwrap(mesh, postprocess_stages(mesh, p, params)["ends"],
                                        UnwrapOptions(quality="final")), max(1, min(runs, 3)), "full")
    timing["full_from_probabilities"] = t_full
    timing["cpu"] = dict(CPU)
    return rows, timing


def dst_effect(mesh: Mesh, params: PostprocessParams, seeds: int) -> list[list[str]]:
    """Area distortion (final unwrap) of the seams before and after DST, over several noise seeds."""
    rows = []
    for seed in range(seeds):
        p = noisy_probabilities(mesh, mesh.uv_seams, seed=seed)
        st = postprocess_stages(mesh, p, params)
        figs = {}
        for name in ("threshold", "merge", "dst"):
            r = unwrap(mesh, st[name], UnwrapOptions(quality="final"))
            figs[name] = r.report
        rows.append([str(seed)] + [f"{figs[k]['area_distortion']:.4f} ({figs[k]['shells']} shells, "
                                   f"{figs[k]['added_cut_edges']} added cuts)" for k in ("threshold", "merge", "dst")]
                    + [f"{figs['dst']['angle_distortion']:.4f} vs {figs['merge']['angle_distortion']:.4f}",
                       "yes" if figs["dst"]["area_distortion"] < figs["merge"]["area_distortion"] else "no"])
    return rows


HEAD = ["map", "seam edges", "shells", "flips", "area dist.", "log-area", "angle", "L2 stretch", "sym. Dirichlet",
        "area dist. (global)", "seam length", "utilization", "added cuts", "time ms"]


def table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="only the 10k-face MakeHuman body")
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds for the DST table")
    parser.add_argument("--model", help="model folder whose predictions are the 'predicted' rows")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    model = load_model(args.model) if args.model else None
    cases = []
    prox = DATA / "makehuman" / "proxymeshes"
    base = DATA / "makehuman" / "base" / "base.obj"
    if base.exists():
        cases.append(("MakeHuman body decimated to 10000 faces (core.data.decimate, seams kept)",
                      decimate(load_mesh(base, group="body"), 10000, seed=0)))
    if (prox / "female1605.obj").exists() and not args.quick:
        cases.append(("MakeHuman female1605 proxy, midpoint-subdivided once (12.7k faces)",
                      midpoint_subdivide(load_mesh(prox / "female1605.obj"))))
        if not args.quick:
            cases.append(("MakeHuman female_generic proxy (27.7k triangles)", load_mesh(prox / "female_generic.obj")))
            cases.append(("Keenan Crane spot (5.9k triangles)", load_mesh(DATA / "keenan_crane" / "spot_triangulated.obj")))
    if not cases:
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    params = PostprocessParams()
    lines = [
        "# Unwrap benchmark (bench/bench_unwrap.py)",
        "",
        f"Machine: {machine_line()}. Timings: median of {args.runs} runs after a warm-up "
        "(xatlas and the full pipeline: median of up to 3). Post-processing: "
        f"threshold {params.threshold}, skeleton distance {params.skeleton_distance}, min shell "
        f"{params.min_shell_faces} faces. Distortion figures per ../shared/docs/metrics.md (per-shell scaling; "
        "'global' scales all shells together).",
        "",
        (f"'Predicted' seams come from the model in `{args.model}` (its predictions on each mesh)." if model else
         "'Predicted' seams come from probabilities derived from the artist seams (high on seams, fading over two "
         "rings, uniform noise 0.25, six gaps where probabilities are scaled by 0.3), so the raw prediction is "
         "thick and incomplete; pass --model DIR to use a trained model instead."),
        "",
    ]
    timings = []
    for label, mesh in cases:
        print(f"benchmarking {label} ({mesh.n_faces} faces)...", file=sys.stderr)
        rows, timing = bench_mesh(label, mesh, args.runs, params, model)
        lines += [f"## {label}: {mesh.n_faces} faces, {mesh.n_edges} edges", "", table(HEAD, rows), ""]
        timings.append((label, mesh, timing))
    th = ["mesh", "faces", "threshold+skeleton+merge ms (<=50)", "LSCM preview ms (<=100)", "DST ms (<=300)",
          "SLIM+pack ms (<=1000)", "our preview unwrap ms", "our final unwrap ms", "xatlas ms",
          "xatlas / our preview (>=5)", "xatlas / our final",
          "xatlas / (postprocess+unwrap)", "area dist. before DST", "after DST"]
    trows = []
    for label, mesh, t in timings:
        trows.append([label.split(",")[0].split(" (")[0], str(mesh.n_faces),
                      f"{1000 * t['threshold_skeleton_merge']:.0f}", f"{1000 * t['lscm_preview']:.0f}",
                      f"{1000 * t['dst']:.0f}", f"{1000 * t['slim_pack']:.0f}", f"{1000 * t['unwrap_preview']:.0f}",
                      f"{1000 * t['unwrap_final']:.0f}", f"{1000 * t['xatlas']:.0f}",
                      f"{t['xatlas'] / t['unwrap_preview']:.1f}x", f"{t['xatlas'] / t['unwrap_final']:.1f}x",
                      f"{t['xatlas'] / t['full_from_probabilities']:.1f}x", f"{t['pre_dst_area']:.4f}",
                      f"{t['dst_area']:.4f}"])
    lines += ["## Timings against the targets (same run, same machine)", "", table(th, trows), ""]
    ch = ["mesh", "threshold+skeleton+merge", "DST", "our preview unwrap", "our final unwrap", "xatlas.parametrize",
          "xatlas / our final", "xatlas / our preview", "xatlas / (postprocess + final unwrap)"]
    crows = []
    for label, mesh, t in timings:
        c = t["cpu"]
        crows.append([label.split(",")[0].split(" (")[0]] + [f"{1000 * c[k]:.0f}" for k in
                     ("threshold_skeleton_merge", "dst", "unwrap_preview", "unwrap_final", "xatlas")]
                     + [f"{c['xatlas'] / c['unwrap_final']:.1f}x", f"{c['xatlas'] / c['unwrap_preview']:.1f}x",
                        f"{c['xatlas'] / c['full']:.1f}x"])
    lines += ["Process CPU time (ms, medians of the same runs): the cores are shared, so CPU time is the fairer "
              "speed figure; libigl, xatlas and our code all ran single-threaded here.", "", table(ch, crows), ""]
    dh = ["seed", "area dist. after threshold", "after skeleton + merge (before DST)", "after DST",
          "angle dist. DST vs before", "DST lower?"]
    for label, mesh, t in timings:
        rows = dst_effect(mesh, params, args.seeds)
        wins = sum(r[-1] == "yes" for r in rows)
        lines += [f"## DST effect on {label.split(',')[0].split(' (')[0]} ({args.seeds} noise seeds, final unwrap): "
                  f"lower area distortion than before DST in {wins} of {len(rows)}", "", table(dh, rows), ""]
    stage_rows = []
    for label, mesh, t in timings:
        for q in ("preview", "final"):
            s = t[f"unwrap_{q}_stages"]
            stage_rows.append([label.split(",")[0].split(" (")[0], q] + [f"{1000 * s.get(k, 0):.0f}" for k in
                                                                         ("cut", "lscm", "slim", "pack",
                                                                          "distortion", "total")])
    lines += ["Per-stage seconds of one unwrap of the artist seams (from the report, ms):", "",
              table(["mesh", "quality", "cut", "lscm", "slim", "pack", "distortion", "total"], stage_rows), ""]
    text = "\n".join(lines) + "\n"
    write_table("unwrap", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
