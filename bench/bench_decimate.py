"""Seam-preserving decimation on the real meshes and the demo, beside seam-blind peers.

``python -m bench.bench_decimate [--runs 5] [--mh10000 bench/data/mh10000]`` prints a markdown table and writes bench/results/decimate.md.
Timings are medians of ``--runs`` runs after one warm-up, all methods measured in the same run; the ratio column
is GraphSeam's time over fast_simplification's. The peers (fast_simplification, igl.decimate) know nothing of UVs,
so their outputs carry no seams; they are here for speed only. GraphSeam's seam figures are checked with
:func:`core.data.decimate.seam_preservation_problems` (every output seam edge follows an input seam chain, junctions
and endpoints kept with their degree, shells unchanged).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from bench.common import DATA, machine_line, median_s, write_table
from core.data.decimate import decimate, seam_preservation_problems
from core.data.demo import demo_character
from core.io import load_mesh
from core.mesh import shell_labels

CASES = [  # (label, loader, target faces)
    ("MakeHuman base (body)", lambda: load_mesh(DATA / "makehuman/base/base.obj", group="body"), 10000),
    ("female_generic proxy", lambda: load_mesh(DATA / "makehuman/proxymeshes/female_generic.obj"), 10000),
    ("male_muscle_13290 proxy", lambda: load_mesh(DATA / "makehuman/proxymeshes/male_muscle_13290.obj"), 10000),
    ("female1605 proxy (open)", lambda: load_mesh(DATA / "makehuman/proxymeshes/female1605.obj"), 1500),
    ("demo character 0 (biped)", lambda: demo_character(0), 3000),
]


def uv_flips(mesh) -> int:
    uv = mesh.corner_uvs
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    return int(((d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) <= 0).sum())


def sliver_share(vertices: np.ndarray, faces: np.ndarray, degrees: float = 10.0) -> float:
    """Share of triangles whose smallest angle is below ``degrees``."""
    p = vertices[faces]
    smallest = np.full(len(faces), 180.0)
    for k in range(3):
        a, b = p[:, (k + 1) % 3] - p[:, k], p[:, (k + 2) % 3] - p[:, k]
        cos = (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
        smallest = np.minimum(smallest, np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return float((smallest < degrees).mean())


def mh10000_summary(folder: Path, note: str = "") -> list[str]:
    """Lines describing a finished MH10000 build from its manifest (times as recorded while building)."""
    manifest = json.loads((folder / "manifest.json").read_text())
    bodies = manifest["bodies"]
    sec = {k: np.array([b["seconds"][k] for b in bodies]) for k in ("family", "decimate", "total")}
    t = manifest["timing"]
    return [
        "## MH10000 build (`graphseam dataset mh10000`, recorded in its manifest.json)",
        "",
        f"{len(bodies)} bodies, split " + ", ".join(f"{k} {len(v)}" for k, v in manifest["split"].items())
        + f"; {t['workers']} worker(s), wall {t['wall_seconds_this_run'] / 60:.1f} min for the "
        f"{t['bodies_built_this_run']} bodies built in the last run. {note}",
        "",
        "| seconds per body | median | 10th percentile | 90th percentile |",
        "|---|---|---|---|",
        *[f"| {k} | {np.median(v):.1f} | {np.percentile(v, 10):.1f} | {np.percentile(v, 90):.1f} |"
          for k, v in sec.items()],
        "",
        f"Every body: {sorted({b['faces'] for b in bodies})} faces, {sorted({b['shells'] for b in bodies})} shells, "
        f"{min(b['seam_edges'] for b in bodies)}-{max(b['seam_edges'] for b in bodies)} seam edges (from 1133), "
        "seams checked by `seam_preservation_problems` during the build.",
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--mh10000", help="a built MH10000 folder: add its per-body build times to the table")
    parser.add_argument("--mh10000-note", default="", help="how that build was run (machine load, priority)")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    import fast_simplification
    import igl

    rows = []
    for label, loader, target in CASES:
        try:
            mesh = loader()
        except Exception as exc:  # the shared data may be absent
            print(f"skipping {label}: {exc}", file=sys.stderr)
            continue
        ours_s, out = median_s(lambda: decimate(mesh, target, seed=0), args.runs)
        fs_s, fs_out = median_s(lambda: fast_simplification.simplify(
            mesh.vertices.astype(np.float32), mesh.faces.astype(np.int32), 1 - target / mesh.n_faces), args.runs)
        ig_s, _ = median_s(lambda: igl.decimate(mesh.vertices, mesh.faces, target), args.runs)
        problems = seam_preservation_problems(mesh, out)
        seeds = [decimate(mesh, target, seed=s) for s in (1, 2)]
        distinct = len({m.faces.tobytes() for m in [out] + seeds})
        rows.append((label, mesh.n_faces, out.n_faces, int(mesh.uv_seams.sum()), int(out.uv_seams.sum()),
                     shell_labels(mesh, mesh.uv_seams)[0], shell_labels(out, out.uv_seams)[0],
                     "yes" if not problems else "NO: " + "; ".join(problems), f"{uv_flips(mesh)} / {uv_flips(out)}",
                     distinct, 1000 * ours_s, 1000 * fs_s, 1000 * ig_s, ours_s / fs_s,
                     100 * sliver_share(mesh.vertices, mesh.faces), 100 * sliver_share(out.vertices, out.faces),
                     100 * sliver_share(fs_out[0].astype(np.float64), fs_out[1])))
        print(rows[-1], file=sys.stderr)
    lines = [
        f"# Seam-preserving decimation (median of {args.runs} runs after a warm-up)",
        "",
        f"Machine: {machine_line()}. Absolute timings depend on the load; the ratio is measured side by side.",
        "",
        "Faces are triangles (quads of the source split by the OBJ reader). Seams kept = "
        "`seam_preservation_problems` found nothing. Tessellations = distinct outputs over seeds 0, 1, 2. "
        "The peers carry no UVs (speed reference only).",
        "",
        "| mesh | faces in | faces out | seam edges in | seam edges out | shells in | shells out | seams kept "
        "| UV flips in / out | tessellations (3 seeds) | GraphSeam ms | fast_simplification ms | igl.decimate ms "
        "| GraphSeam / fast_simplification | % slivers (< 10 deg) in / GraphSeam / fast_simplification |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append("| " + " | ".join([r[0], *map(str, r[1:10]), f"{r[10]:.0f}", f"{r[11]:.1f}", f"{r[12]:.1f}",
                                         f"{r[13]:.0f}x", f"{r[14]:.1f} / {r[15]:.1f} / {r[16]:.1f}"]) + " |")
    lines += ["", "GraphSeam's decimation is a Python loop over half-edge collapses with seam locks, link, fold "
              "and UV-flip checks; the peers are compiled and ignore seams, hence the ratio."]
    if args.mh10000:
        lines += ["", *mh10000_summary(Path(args.mh10000), args.mh10000_note)]
    text = "\n".join(lines) + "\n"
    write_table("decimate", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
