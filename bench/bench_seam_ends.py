"""Speed of the seam-ends stage (``core.seams.ends`` via ``core.seams.postprocess.ends_seams``) at 12.7k, 114k and 1.03M
faces, beside the steps before it, on bench_scaling's meshes (``bench.synthetic``: the MakeHuman female1605 proxy
subdivided, noisy probabilities from its artist seams). The steps before it are timed once by the pipeline's own
post-processing (``core.pipeline.seams_from_probabilities``); the stage is then timed alone on the DST output, as
the pipeline runs it.

Usage::

    nice -n 10 python -m bench.bench_seam_ends [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from bench.common import machine_line, md_table, write_table
from bench.synthetic import FEMALE1605, SPLITS, noisy_probabilities, subdivide
from core.io import load_mesh
from core.pipeline import seams_from_probabilities
from core.seams.ends import open_ends
from core.seams.postprocess import PostprocessParams, ends_seams

HEADER = ["faces", "threshold + skeleton + merge ms", "dst ms", "seam ends ms (median)", "seam ends / whole",
          "open ends before", "open ends after", "edges added", "edges removed"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    src = FEMALE1605
    if not src.exists():
        print("../shared/data is absent; nothing to benchmark", file=sys.stderr)
        return 1
    params = PostprocessParams()
    mesh = load_mesh(src)
    rows = []
    for split in SPLITS:
        mesh = subdivide(mesh, split)
        p = noisy_probabilities(mesh, mesh.uv_seams, seed=1)
        sec: dict[str, float] = {}
        st = seams_from_probabilities(mesh, p, params, seconds=sec)
        times = []
        for _ in range(args.runs):
            t = time.perf_counter()
            out = ends_seams(mesh, p, st["dst"], params)
            times.append(time.perf_counter() - t)
        ends = statistics.median(times)
        before = sec["threshold"] + sec["merge"]  # merge: the skeleton and small-shell merge, one nested sweep
        whole = before + sec["dst"] + ends
        rows.append([str(mesh.n_faces), f"{1000 * before:.0f}", f"{1000 * sec['dst']:.0f}", f"{1000 * ends:.0f}",
                     f"{100 * ends / whole:.1f} %", str(len(open_ends(mesh, st["dst"]))), str(len(open_ends(mesh, out))),
                     str(int((out & ~st["dst"]).sum())), str(int((st["dst"] & ~out).sum()))])
        print(rows[-1], file=sys.stderr)
    text = "\n".join([
        "# Seam-ends stage speed (bench.bench_seam_ends)", "",
        f"Machine: {machine_line()}. Meshes and probabilities as bench_scaling.md (female1605 subdivided; noisy "
        f"probabilities from the artist seams); post-processing defaults {params.to_dict()}. The stage is timed "
        f"{args.runs} times on the same DST output (median); the other stages once.", "",
        md_table(HEADER, rows), ""]) + "\n"
    write_table("seam_ends_speed", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
