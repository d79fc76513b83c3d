"""Mesh loading and writing speed on the real artist meshes: ``python -m bench.bench_io [--runs N]``.

Prints a markdown table and writes it to bench/results/io.md. Timings are medians of N runs after one warm-up.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

from bench.common import DATA, machine_line, median_s, write_table
from core.io import load_mesh
from core.io.gltf import write_gltf
from core.io.obj import write_obj
from core.io.ply import write_ply
from core.seams.labels import load_seam_labels, save_seam_labels
CASES = [
    ("makehuman/base/base.obj", "body"),
    ("godot_demo_projects/originals/dutch_ship_medium_1k.gltf", None),
    ("godot_demo_projects/dutch_ship_medium_hull.obj", None),
    ("godot_demo_projects/originals/plastic_monobloc_chair_01_1k.gltf", None),
    ("godot_demo_projects/originals/squash_the_creeps_mob.glb", None),
]


def med_s(fn, runs: int) -> float:
    """Median wall seconds of ``fn()`` (``bench.common.median_s``)."""
    return median_s(fn, runs)[0]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for rel, group in CASES:
            path = DATA / rel
            if not path.exists():
                print(f"skipping {rel}: ../shared/data absent", file=sys.stderr)
                continue
            mesh = load_mesh(path, group=group)
            load = 1000 * med_s(lambda: load_mesh(path, group=group), args.runs)
            glb = tmp / "m.glb"
            ply = tmp / "m.ply"
            obj = tmp / "m.obj"
            side = tmp / "m.seams.json"
            w_glb = 1000 * med_s(lambda: write_gltf(glb, mesh), args.runs)
            r_glb = 1000 * med_s(lambda: load_mesh(glb), args.runs)
            w_ply = 1000 * med_s(lambda: write_ply(ply, mesh), args.runs)
            r_ply = 1000 * med_s(lambda: load_mesh(ply), args.runs)
            w_obj = 1000 * med_s(lambda: write_obj(obj, mesh), args.runs)
            seams = mesh.uv_seams
            w_side = 1000 * med_s(lambda: save_seam_labels(side, mesh, seams), args.runs)
            r_side = 1000 * med_s(lambda: load_seam_labels(mesh, side), args.runs)
            same = all((load_mesh(p).uv_seams == seams).all() for p in (glb, ply, obj))
            rows.append((f"{Path(rel).name}" + (f" ({group})" if group else ""), mesh.n_faces, int(seams.sum()),
                         load, w_glb, r_glb, w_ply, r_ply, w_obj, w_side, r_side, same))
    lines = [
        f"# Mesh I/O timings (ms, median of {args.runs} runs after a warm-up)",
        "",
        f"Machine: {machine_line()}.",
        "",
        "| mesh | triangles | seams | load source | write .glb | read .glb | write .ply | read .ply | write .obj "
        "| save sidecar | load sidecar | seams identical after each round trip |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | " + " | ".join(f"{x:.1f}" for x in r[3:11]) +
                     f" | {'yes' if r[11] else 'NO'} |")
    table = "\n".join(lines) + "\n"
    write_table("io", table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
