"""OBJ reading speed against trimesh, and the polygon round trip: ``python -m bench.bench_obj [--runs N]``.

Times, side by side in one run, GraphSeam's OBJ reader (``core.io.obj.read_obj``: parse, triangulate, build the
mesh) and trimesh's loader (``trimesh.load(path, force="mesh", process=False)``: parse, triangulate, build the
mesh) on the MakeHuman base mesh and a proxy, alternating the two within every round so both see the same load on
the shared cores; also the parse alone, vectorized and line by line (the reference the vectorized parser falls back
to). Medians of N rounds after one warm-up, wall and process CPU time (the fairer figure on shared cores).

Then writes the proxy back as polygons with its own UVs, reads it again and counts its quads, seams and shells.
Writes bench/results/obj_parse.md (and .json).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from bench.common import MAKEHUMAN, md_table, num, write_table
from core.io import load_mesh
from core.io.obj import read_obj, write_obj
from core.io.obj_fast import parse_fast
from core.io.obj_text import parse_lines, prepare_text
from core.io.polygons import mesh_polygons
from core.mesh import shell_labels

CASES = [MAKEHUMAN / "base" / "base.obj", MAKEHUMAN / "proxymeshes" / "female_generic.obj"]
ROUND_TRIP = MAKEHUMAN / "proxymeshes" / "female_generic.obj"


def side_by_side(fns: dict, runs: int) -> dict:
    """``{name: (median wall s, median CPU s)}`` of each of ``fns``, called in turn within each of ``runs`` rounds
    after one warm-up round."""
    for fn in fns.values():
        fn()
    wall = {k: [] for k in fns}
    cpu = {k: [] for k in fns}
    for _ in range(runs):
        for name, fn in fns.items():
            t, c = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - t)
            cpu[name].append(time.process_time() - c)
    return {k: (statistics.median(wall[k]), statistics.median(cpu[k])) for k in fns}


def time_case(path: Path, runs: int) -> dict:
    import trimesh

    raw = path.read_bytes()
    text = prepare_text(raw)
    mesh = read_obj(path)
    tm = trimesh.load(path, force="mesh", process=False)
    times = side_by_side({
        "graphseam": lambda: read_obj(path),
        "trimesh": lambda: trimesh.load(path, force="mesh", process=False),
        "parse_vectorized": lambda: parse_fast(prepare_text(raw)),
        "parse_line_by_line": lambda: parse_lines(path, text),
    }, runs)
    return {"file": path.name, "bytes": len(raw), "polygons": mesh.metadata["n_polygons"],
            "triangles": mesh.n_faces, "trimesh_triangles": len(tm.faces),
            **{f"{k}_wall_ms": 1000 * v[0] for k, v in times.items()},
            **{f"{k}_cpu_ms": 1000 * v[1] for k, v in times.items()}}


def round_trip(path: Path) -> dict:
    """Read ``path``, write it back as polygons with its own UVs, read that: what survived."""
    mesh = load_mesh(path)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "back.obj"
        start = time.process_time()
        write_obj(out, mesh, polygons=True)
        write_ms = 1000 * (time.process_time() - start)
        written = [line for line in out.read_text().splitlines() if line.startswith("f ")]
        back = load_mesh(out)
    sizes = np.diff(mesh_polygons(back)[2])
    return {"file": path.name, "input_quads": int(sum(1 for line in path.read_text().splitlines()
                                                      if line.startswith("f ") and len(line.split()) == 5)),
            "written_faces": len(written), "reloaded_quads": int((sizes == 4).sum()),
            "same_faces": bool(np.array_equal(back.faces, mesh.faces)),
            "seams": int(mesh.uv_seams.sum()), "same_seams": bool(np.array_equal(back.uv_seams, mesh.uv_seams)),
            "shells": shell_labels(mesh, mesh.uv_seams)[0], "reloaded_shells": shell_labels(back, back.uv_seams)[0],
            "write_cpu_ms": write_ms}


def tables(cases: list[dict], trip: dict | None, runs: int) -> str:
    rows = [[c["file"], c["polygons"], c["triangles"],
             f"{num(c['graphseam_wall_ms'], 1)} / {num(c['graphseam_cpu_ms'], 1)}",
             f"{num(c['trimesh_wall_ms'], 1)} / {num(c['trimesh_cpu_ms'], 1)}",
             f"{num(c['trimesh_wall_ms'] / c['graphseam_wall_ms'], 2)} / "
             f"{num(c['trimesh_cpu_ms'] / c['graphseam_cpu_ms'], 2)}",
             f"{num(c['parse_vectorized_cpu_ms'], 1)} / {num(c['parse_line_by_line_cpu_ms'], 1)}"] for c in cases]
    out = [f"# OBJ reading: GraphSeam against trimesh (ms, median of {runs} rounds after a warm-up)", "",
           "Each round reads the file once with each reader, in turn. Times are wall / process CPU; the ratio is "
           "trimesh's time over GraphSeam's (above 1: GraphSeam is faster). Both readers parse the text, "
           "triangulate the quads and build a mesh (trimesh with `process=False`, so neither merges vertices). "
           "The last column is the parse alone, CPU: vectorized (what `read_obj` runs) / line by line (the "
           "reference it hands unusual files to).", "",
           md_table(["file", "polygons", "triangles", "GraphSeam read_obj", "trimesh.load", "ratio (wall / CPU)",
                     "parse: vectorized / line by line"], rows)]
    if trip:
        out += ["", "## Polygon round trip", "",
                f"`{trip['file']}` read, written with `write_obj(..., polygons=True)` (what `graphseam unwrap` does "
                "for an OBJ unless `--triangulate`) with its own UVs, and read again.", "",
                md_table(["input quads", "f lines written", "quads read back", "same triangles", "seams",
                          "same seams", "shells (in / back)", "write (ms CPU)"],
                         [[trip["input_quads"], trip["written_faces"], trip["reloaded_quads"],
                           "yes" if trip["same_faces"] else "NO", trip["seams"], "yes" if trip["same_seams"] else "NO",
                           f"{trip['shells']} / {trip['reloaded_shells']}", num(trip["write_cpu_ms"], 1)]])]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="timed rounds (>= 5)")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    missing = [p for p in CASES if not p.exists()]
    if missing:
        print(f"bench_obj: needs the shared artist meshes ({missing[0]} is absent)", file=sys.stderr)
        return 1
    cases = [time_case(p, max(args.runs, 5)) for p in CASES]
    trip = round_trip(ROUND_TRIP)
    write_table("obj_parse", tables(cases, trip, max(args.runs, 5)), {"cases": cases, "round_trip": trip})
    return 0


if __name__ == "__main__":
    sys.exit(main())
