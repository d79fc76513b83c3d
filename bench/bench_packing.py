"""Packing utilization on the MakeHuman body and proxies, beside the most any square packing can reach:
``python -m bench.bench_packing``.

For each file and two seam sources (the file's own UV seams, and the bundled model's seams after its
post-processing), the shells are cut and flattened once at final quality (``core.pipeline.run`` with
``pack=False``), then packed in the same run by

- "min-area": every shell at its minimum-area rectangle, xatlas placing them (the packer before this bench);
- "default": ``core.uv.pack.pack``, what ``graphseam unwrap`` runs: the same, plus the largest shell tried at
  its smallest bounding square, keeping the better.

The bound: a square atlas at uniform texel density must hold the largest shell, so its side is at least that
shell's smallest bounding square (``core.uv.pack.min_square_rotation``), and utilization is at most the UV area
of all shells over that square (reached only if every other shell fits in the largest one's concavities and no
padding is needed). The artist's own layout (the file's UVs, over the unit square) is listed for scale.
Utilization per ../shared/docs/metrics.md: packed UV area / area of the unit square. Writes
bench/results/packing.md (and .json).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench.common import DATA, machine_note, md_table, num, write_table
from core import pipeline
from core.io import load_mesh
from core.uv.pack import PackOptions, min_square_rotation, pack
from core.uv.unwrap import UnwrapOptions

FILES = ["makehuman/base/base.obj"] + [f"makehuman/proxymeshes/{n}.obj" for n in
                                        ("female1605", "female_generic", "female_muscle_13442", "male_generic",
                                         "male_muscle_13290")]
TARGET = 0.70


def _areas(corner: np.ndarray) -> np.ndarray:
    a, b = corner[:, 1] - corner[:, 0], corner[:, 2] - corner[:, 0]
    return np.abs(0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))


def bound(corner: np.ndarray, shell_of_face: np.ndarray) -> float:
    """Upper bound of any square packing's utilization (see the module docstring)."""
    areas = np.bincount(shell_of_face, weights=_areas(corner))
    big = corner[shell_of_face == int(np.argmax(areas))].reshape(-1, 2)
    _, side = min_square_rotation(big)
    return float(min(1.0, areas.sum() / side ** 2))


def artist_layout(mesh) -> float:
    """Utilization of the file's own UV layout over the unit square."""
    corner = np.asarray(mesh.corner_uvs, dtype=np.float64)
    inside = (corner >= -1e-6).all() and (corner <= 1 + 1e-6).all()
    return float(_areas(corner).sum()) if inside else float("nan")


def one(label: str, source: str, model) -> dict:
    mesh = load_mesh(DATA / label, group="body" if label.endswith("base.obj") else None)
    options = UnwrapOptions(pack=False)
    if source == "uv":
        run = pipeline.run(mesh, seams=mesh.uv_seams, options=options)
    else:
        from core.seams.tuning import params_for

        run = pipeline.run(mesh, model=model, params=params_for(model), options=options)
    res = run.unwrap
    corner, sof = res.corner_uvs, res.shell_of_face
    n = int(sof.max()) + 1
    uv, faces, sov = corner.reshape(-1, 2), np.arange(corner.shape[0] * 3).reshape(-1, 3), np.repeat(sof, 3)
    t = time.perf_counter()
    _, before = pack(uv, faces, sof, sov, n, PackOptions(square=False))
    t_before = time.perf_counter() - t
    t = time.perf_counter()
    _, now = pack(uv, faces, sof, sov, n, PackOptions())
    t_now = time.perf_counter() - t
    return {"file": label, "source": source, "faces": int(mesh.n_faces), "shells": n,
            "artist_layout": artist_layout(mesh) if source == "uv" else None, "bound": bound(corner, sof),
            "min_area": before, "default": now, "s_min_area": t_before, "s_default": t_now}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="resources/models/default")
    ap.add_argument("--name", default="packing")
    args = ap.parse_args(argv)
    from core.learn.infer import load_inference_model

    model = load_inference_model(args.model)
    rows = [one(label, source, model) for source in ("uv", "model") for label in FILES]
    names = {"uv": "own UV seams", "model": "bundled model"}
    table = md_table(["file", "seams", "faces", "shells", "artist's layout", "bound", "min-area", "default",
                      "default s", "default / bound"],
                     [[r["file"], names[r["source"]], r["faces"], r["shells"],
                       "" if r["artist_layout"] is None else num(r["artist_layout"]), num(r["bound"]),
                       num(r["min_area"]), num(r["default"]), num(r["s_default"], 2),
                       num(r["default"] / r["bound"])] for r in rows])
    over = [r for r in rows if r["bound"] >= TARGET]
    reach = sum(r["default"] >= TARGET for r in rows)
    md = (f"# Packing utilization on the MakeHuman body and proxies (bench.bench_packing)\n\n{machine_note()}\n\n"
          f"{__doc__.split(chr(10) + chr(10), 1)[1]}\n"
          f"**Target (issue 16): utilization >= {TARGET}.** Reached on {reach} of {len(rows)}. The bound is "
          f"below {TARGET} on {len(rows) - len(over)} of {len(rows)}: there no square packing at uniform texel "
          f"density without mirroring can reach it. The default packing reaches "
          f"{min(r['default'] / r['bound'] for r in rows):.1%} of the bound or more on every file (mean "
          f"{np.mean([r['default'] / r['bound'] for r in rows]):.1%}; min-area alone: "
          f"{np.mean([r['min_area'] / r['bound'] for r in rows]):.1%}).\n\n{table}\n")
    write_table(args.name, md, {"rows": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
