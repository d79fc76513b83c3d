"""How post-processing and unwrapping scale with mesh size: ``python bench/bench_scaling.py [--max-faces N]``.

The MakeHuman female1605 proxy (3168 faces, artist UVs) is subdivided to the issue's sizes: edges split in 2 (12.7k
faces), then in 3 (114k), then in 3 again (1.03M); every triangle becomes n*n, corner UVs are interpolated, so the
artist seams carry over exactly. Seam probabilities are derived from them as in bench_unwrap.py (no trained
model yet). Each stage is timed (median of 5 runs after a warm-up below 20k faces, 3 below 200k, 1 above; the
unwrap stages by ``unwrap``'s own timers) and its peak memory measured with tracemalloc in a separate pass (numpy
and Python allocations; memory inside libigl and xatlas is not seen by tracemalloc, so the process's peak RSS
after each size is given too). The unwrap runs at the default final quality, whose size-aware SLIM budget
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
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_unwrap import noisy_probabilities, table  # noqa: E402
from core.io import load_mesh  # noqa: E402
from core.seams.postprocess import PostprocessParams, dst_seams, merge_small_shells  # noqa: E402
from core.seams.nested import nested_seams  # noqa: E402
from core.seams.skeleton import seam_eligible, skeletonize  # noqa: E402
from core.uv.sparse_solve import PARDISO_MIN_UNKNOWNS, backend_for  # noqa: E402
from core.mesh import Mesh  # noqa: E402
from core.uv.unwrap import SLIM_WORK, UnwrapOptions, unwrap  # noqa: E402
from tables import machine_line, write_table  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
STAGES = ("threshold", "skeleton", "merge", "dst", "cut", "lscm", "slim", "pack", "distortion")
UNWRAP_STAGES = ("cut", "lscm", "slim", "pack", "distortion")
SPLITS = (2, 3, 3)
"""Edge splits per subdivision step: 3168 -> 12,672 -> 114,048 -> 1,026,432 faces."""


def subdivide(mesh: Mesh, n: int) -> Mesh:
    """Split every edge into ``n`` equal parts and every triangle into ``n * n`` (``n = 2``: midpoint
    subdivision); corner UVs are interpolated linearly, so the UV map and its seams carry over exactly."""
    topo = mesh.topology
    v, e, f, fe = mesh.vertices, topo.edges, mesh.faces, topo.face_edges
    nv, ne, nf = len(v), len(e), mesh.n_faces
    # Lattice points (i, j), i + j <= n, of each face: barycentric weights (n-i-j, i, j) / n on its corners.
    lattice = [(i, j) for i in range(n + 1) for j in range(n + 1 - i)]
    index = {p: k for k, p in enumerate(lattice)}
    bary = np.array([[n - i - j, i, j] for i, j in lattice], dtype=np.float64) / n
    inner = [k for k, (i, j) in enumerate(lattice) if i > 0 and j > 0 and i + j < n]
    gid = np.empty((nf, len(lattice)), dtype=np.int64)

    def on_edge(k: int, t: int) -> np.ndarray:
        # The point t/n of the way along face edge k (corner k -> k+1): edge points are shared by both faces.
        ids = fe[:, k]
        s = np.where(e[ids, 0] == f[:, k], t, n - t)
        return nv + ids * (n - 1) + s - 1

    for k, (i, j) in enumerate(lattice):
        w = n - i - j
        if max(i, j, w) == n:
            gid[:, k] = f[:, 0 if w == n else 1 if i == n else 2]
        elif j == 0:
            gid[:, k] = on_edge(0, i)
        elif w == 0:
            gid[:, k] = on_edge(1, j)
        elif i == 0:
            gid[:, k] = on_edge(2, w)
    gid[:, inner] = nv + ne * (n - 1) + np.arange(nf)[:, None] * len(inner) + np.arange(len(inner))
    tris = []
    for i in range(n):
        for j in range(n - i):
            tris.append((index[(i, j)], index[(i + 1, j)], index[(i, j + 1)]))
            if i + j < n - 1:
                tris.append((index[(i + 1, j)], index[(i + 1, j + 1)], index[(i, j + 1)]))
    tris = np.array(tris)
    t = (np.arange(1, n) / n)[None, :, None]
    verts = np.r_[v, (v[e[:, 0], None] * (1 - t) + v[e[:, 1], None] * t).reshape(-1, 3),
                  np.einsum("pk,fkd->fpd", bary[inner], v[f]).reshape(-1, 3)]
    uv = None
    if mesh.corner_uvs is not None:
        uv = np.einsum("pk,fkd->fpd", bary, mesh.corner_uvs)[:, tris].reshape(-1, 3, 2)
    return Mesh(verts, gid[:, tris].reshape(-1, 3), corner_uvs=uv, name=f"{Path(mesh.name).stem}-sub{nf * n * n}")


def run_stages(mesh, p, params, measure):
    """Run every stage once; ``measure(name, fn)`` runs ``fn`` and returns its result. The unwrap stages are
    timed by ``unwrap`` itself (its report's ``seconds``) and measured as one for memory."""
    cand = measure("threshold", lambda: (p >= params.threshold) & seam_eligible(mesh))
    if params.nested:
        # The default: one sweep thins and merges small shells (core.seams.nested); it is timed as "skeleton".
        merged = measure("skeleton", lambda: nested_seams(mesh, p, cand, params.skeleton_distance,
                                                          params.min_shell_faces))
        measure("merge", lambda: merged)
    else:
        skel = measure("skeleton", lambda: skeletonize(mesh, cand, p, params.skeleton_distance))
        merged = measure("merge", lambda: merge_small_shells(mesh, skel, params.min_shell_faces))
    seams = measure("dst", lambda: dst_seams(mesh, merged, params))
    result = measure("unwrap", lambda: unwrap(mesh, seams, UnwrapOptions(quality="final")))
    return result


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--max-faces", type=int, default=2_000_000)
    parser.add_argument("--trace-max-faces", type=int, default=2_000_000,
                        help="skip the (slow) tracemalloc pass above this size")
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip the side-by-side run with libigl's LSCM and SLIM at every size")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    src = DATA / "makehuman" / "proxymeshes" / "female1605.obj"
    if not src.exists():
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    params = PostprocessParams()
    mesh = load_mesh(src)
    rows, mem_rows, base_rows = [], [], []
    for split in SPLITS:
        mesh = subdivide(mesh, split)
        if mesh.n_faces > args.max_faces:
            break
        runs = 5 if mesh.n_faces < 20_000 else 3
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
        if not args.no_baseline:
            # The same pipeline with libigl's LSCM and SLIM at every size (the solver before PARDISO), one run.
            os.environ["GRAPHSEAM_SOLVER"] = "superlu"
            try:
                t = time.perf_counter()
                base = run_stages(mesh, p, params, lambda name, fn: fn())
                base_s = time.perf_counter() - t
            finally:
                os.environ.pop("GRAPHSEAM_SOLVER", None)
            now_s = sum(med[k] for k in ("threshold", "skeleton", "merge", "dst", "unwrap"))
            base_rows.append([str(mesh.n_faces), f"{base_s:.2f}", f"{now_s:.2f}", f"{base_s / now_s:.1f}x",
                              f"{1000 * base.report['seconds']['lscm']:.0f}", f"{1000 * med['lscm']:.0f}",
                              f"{1000 * base.report['seconds']['slim']:.0f}", f"{1000 * med['slim']:.0f}",
                              str(base.report["slim_iterations"]), f"{base.report['area_distortion']:.4f}",
                              f"{rep['area_distortion']:.4f}", str(base.report["flips"])])
            print(base_rows[-1], file=sys.stderr)
        total = sum(med[k] for k in ("threshold", "skeleton", "merge", "dst", "unwrap"))
        rows.append([str(mesh.n_faces), str(runs), str(rep["slim_iterations"])] + [f"{1000 * med[k]:.0f}" for k in STAGES]
                    + [f"{total:.2f}", f"{statistics.median(cpu):.2f}", str(rep["flips"]), str(rep["shells"]),
                       f"{rep['area_distortion']:.4f}", f"{rep['symmetric_dirichlet']:.3f}", str(rep["added_cut_edges"])])
        print(rows[-1], file=sys.stderr)
        mem_rows.append([str(mesh.n_faces)] + [f"{peaks[k] / 2 ** 20:.0f}" if k in peaks else "-" for k in
                                               ("threshold", "skeleton", "merge", "dst", "unwrap")]
                        + [f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"])
    big = [r for r in rows if int(r[0]) >= 1_000_000]
    verdict = ("No row reached 1M faces (see --max-faces)." if not big else
               f"**Target (issue 3): 1M faces end to end within 60 s on 2 cores: "
               f"{'met' if float(big[-1][12]) <= 60 else 'not met'}** ({int(big[-1][0]):,} faces: "
               f"{float(big[-1][12]):.1f} s wall, {float(big[-1][13]):.1f} s CPU, {big[-1][2]} SLIM iterations, "
               f"{big[-1][14]} flips).")
    text = "\n".join([
        "# Scaling benchmark (bench/bench_scaling.py)",
        "",
        f"Machine: {machine_line()}. Mesh: MakeHuman female1605 proxy (3168 faces) subdivided, edges split in 2, then 3, "
        "then 3 (artist seams kept exactly); "
        "probabilities derived from the artist seams with noise (so every size has the same known answer). Post-processing defaults "
        f"(threshold {params.threshold}, skeleton distance {params.skeleton_distance}, min shell "
        f"{params.min_shell_faces}; {'nested in the threshold: one sweep thins and merges small shells, timed as skeleton, so merge is 0' if params.nested else 'the paper per-threshold thinning, then the merge'}), final unwrap (LSCM + SLIM, xatlas packing) with the default size-aware SLIM "
        f"budget `slim_work={SLIM_WORK:_}` face-iterations per solve (at most `slim_iterations={UnwrapOptions().slim_iterations}`, tolerance {UnwrapOptions().slim_tolerance:g}; the "
        "\"SLIM it.\" column is what ran, Tutte-started shells included). Sparse solver: "
        f"{'MKL PARDISO' if backend_for(PARDISO_MIN_UNKNOWNS) == 'pardiso' else 'SuperLU / libigl (pypardiso missing)'}"
        f" from {PARDISO_MIN_UNKNOWNS:,} unknowns, libigl below.",
        "",
        verdict,
        "",
        "## Time per stage (ms; median of the given runs) and end to end (s)",
        "",
        table(["faces", "runs", "SLIM it."] + list(STAGES) + ["end to end s", "end to end CPU s", "flips", "shells",
                                                             "area dist.", "sym. Dirichlet", "added cuts"], rows),
        "",
        "## Side by side: libigl's LSCM and SLIM (Eigen, the solver before) against ours on MKL PARDISO",
        "",
        "Same mesh, same probabilities, same process, one libigl run right after the timed runs above "
        "(`GRAPHSEAM_SOLVER=superlu` forces libigl at every size; by default systems from "
        f"{PARDISO_MIN_UNKNOWNS:,} unknowns use PARDISO).",
        "",
        table(["faces", "libigl end to end s", "ours end to end s", "speed-up", "libigl lscm ms", "ours lscm ms",
               "libigl slim ms", "ours slim ms", "libigl SLIM it.", "libigl area dist.", "ours area dist.",
               "libigl flips"], base_rows) if base_rows else "(skipped: --no-baseline)",
        "",
        "## Peak memory per stage (MiB, tracemalloc: numpy + Python only, so not PARDISO's factor) and process "
        "peak RSS",
        "",
        table(["faces", "threshold", "skeleton", "merge", "dst", "unwrap (cut+flatten+pack+figures)",
               "process peak RSS MiB (so far)"], mem_rows),
        "",
    ]) + "\n"
    write_table("scaling", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
