"""Every mesh of ../shared/data unwrapped three ways, beside xatlas: ``python -m bench.bench_all_meshes``.

Seam sources per file: the file's own UV seams (``--from-uv``), the bundled model (``core.pipeline.run`` with
``core.seams.tuning.params_for(model)``, torch on the CPU) and xatlas' charts (the chart boundaries of
``xatlas.parametrize`` taken as seams). Each is unwrapped with the default ``UnwrapOptions`` (final quality, the
default distortion bound); the model's seam probabilities are given to ``unwrap`` as ``probabilities`` so its
distortion cuts prefer likely seams. Beside them, xatlas' own map of the same file (shells, distortion, seconds).

Checks (the issue's targets): every unwrap succeeds with a finite map, 0 flips and no shell over the bound; with
the model's seams, area distortion <= 0.15, angle distortion <= 0.3 and shells <= xatlas' on every MakeHuman proxy
and every Keenan Crane, Khronos and Godot mesh. Writes bench/results/all_meshes.md (and .json).

Options: ``--only SUBSTR ...`` (files whose path contains one of them), ``--sources uv,model,xatlas``,
``--name NAME`` (another results name, e.g. for a partial run), ``--max-distortion X|off`` (the bound).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np

from bench.common import DATA, machine_note, md_table, num, write_table
from core.io import load_mesh
from core.mesh import Mesh, seams_from_corner_uvs, shell_labels
from core.uv.distortion import distortion_report
from core.uv.unwrap import UnwrapOptions, unwrap

SOURCES = ("uv", "model", "xatlas")
SOURCE_NAMES = {"uv": "the file's own UV seams (--from-uv)", "model": "the bundled model's seams",
                "xatlas": "xatlas' charts as seams"}
TARGET_AREA, TARGET_ANGLE = 0.15, 0.3


def mesh_files() -> list:
    """``[(label, path, group)]``: every OBJ under ../shared/data but the glTF originals; the MakeHuman base mesh
    as its ``body`` group (the rest of it is helper geometry)."""
    out = []
    for path in sorted(DATA.rglob("*.obj")):
        if "originals" in path.parts:
            continue
        group = "body" if path.name == "base.obj" else None
        out.append((str(path.relative_to(DATA)), path, group))
    return out


def in_target_family(label: str) -> bool:
    """The files the distortion targets name: MakeHuman proxies, Keenan Crane, Khronos and Godot meshes."""
    return label.startswith(("makehuman/proxymeshes/", "keenan_crane/", "khronos_gltf", "godot_demo_projects/"))


def xatlas_own(mesh: Mesh) -> dict:
    """xatlas' own map of ``mesh``: its figures and its chart boundaries as seams."""
    import xatlas

    t = time.perf_counter()
    _, indices, uvs = xatlas.parametrize(mesh.vertices, mesh.faces)
    seconds = time.perf_counter() - t
    corner = uvs[indices].astype(np.float64)
    ids = np.stack([indices.astype(np.float64), np.zeros(indices.shape)], -1)
    seams = seams_from_corner_uvs(mesh, ids, tol=0.5)
    n, shell = shell_labels(mesh, seams)
    rep = distortion_report(mesh, corner, shell)
    return {"seams": seams, "shells": n, "flips": int(rep["flips"]), "area": rep["area_distortion"],
            "angle": rep["angle_distortion"], "seconds": seconds}


OPTIONS = UnwrapOptions()
"""The options of every unwrap (``--max-distortion`` changes the bound)."""


def run_unwrap(mesh: Mesh, seams, probabilities=None, seconds_before: float = 0.0) -> dict:
    """One unwrap's figures, or ``{"ok": False, "error": ...}`` when it raised."""
    t = time.perf_counter()
    try:
        r = unwrap(mesh, seams, OPTIONS, probabilities=probabilities)
    except Exception as exc:  # noqa: BLE001 (the table records any failure)
        return {"ok": False, "error": f"{type(exc).__name__}: {exc}"[:200],
                "seconds": seconds_before + time.perf_counter() - t}
    rep = r.report
    return {"ok": True, "finite": bool(np.isfinite(r.corner_uvs).all()), "shells": rep["shells"],
            "flips": rep["flips"], "area": rep["area_distortion"], "angle": rep["angle_distortion"],
            "added": {c["kind"]: c["edges"] for c in rep["added_cuts"]}, "over": rep["shells_over_bound"],
            "fallback": len(rep["fallback_shells"]), "split": rep["split_edges"], "warnings": rep["warnings"],
            "seconds": seconds_before + time.perf_counter() - t}


def model_seams(mesh: Mesh, model, params):
    """The bundled model's seams and probabilities through ``core.pipeline.run`` (prediction + post-processing),
    and their seconds."""
    from core import pipeline

    t = time.perf_counter()
    found = pipeline.run(mesh, model=model, params=params, unwrap_map=False)
    return found.seams, found.probabilities, time.perf_counter() - t


def bench_file(label, path, group, sources, model, params) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = load_mesh(path, group=group)
    row = {"file": label, "faces": mesh.n_faces, "nonmanifold": int(mesh.topology.nonmanifold.sum())}
    xa = xatlas_own(mesh)
    row["xatlas"] = {k: v for k, v in xa.items() if k != "seams"}
    if "uv" in sources:
        row["uv"] = run_unwrap(mesh, mesh.uv_seams) if mesh.has_uvs else None
    if "model" in sources:
        try:
            seams, probs, pre = model_seams(mesh, model, params)
            row["model"] = run_unwrap(mesh, seams, probs, pre)
        except Exception as exc:  # noqa: BLE001
            row["model"] = {"ok": False, "error": f"{type(exc).__name__}: {exc}"[:200], "seconds": 0.0}
    if "xatlas" in sources:
        row["xatlas_seams"] = run_unwrap(mesh, xa["seams"])
    return row


def _cell(res: dict | None) -> list:
    if res is None:
        return ["(no UVs)"] + ["-"] * 6
    if not res["ok"]:
        return ["FAIL: " + res["error"][:60]] + ["-"] * 6
    added = sum(res["added"].values())
    extra = res["added"].get("distortion", 0)
    return [str(res["shells"]), str(res["flips"]), num(res["area"]), num(res["angle"]),
            f"{added} ({extra})", str(res["over"]), f"{res['seconds']:.1f}"]


def source_table(rows: list, key: str) -> str:
    head = ["file", "faces", "shells", "flips", "area", "angle", "added cuts (distortion)", "shells over bound",
            "s", "xatlas shells", "xatlas area", "xatlas angle", "xatlas s"]
    body = []
    for r in rows:
        if key not in r:
            continue
        x = r["xatlas"]
        body.append([r["file"], str(r["faces"])] + _cell(r[key]) +
                    [str(x["shells"]), num(x["area"]), num(x["angle"]), f"{x['seconds']:.1f}"])
    return md_table(head, body)


def checks(rows: list) -> list:
    """Lines saying which targets are met, with the counts."""
    out = []
    for key, src in (("uv", "uv"), ("model", "model"), ("xatlas_seams", "xatlas")):
        res = [r[key] for r in rows if r.get(key) is not None]
        if not res:
            continue
        ok = [x for x in res if x["ok"]]
        good = [x for x in ok if x["finite"] and x["flips"] == 0 and not x["over"]]
        out.append(f"- {SOURCE_NAMES[src]}: {len(ok)}/{len(res)} unwrap, {sum(x['finite'] for x in ok)} finite, "
                   f"{sum(x['flips'] == 0 for x in ok)} with 0 flips, {sum(not x['over'] for x in ok)} with every "
                   f"shell within the bound; all four: {len(good)}/{len(res)}.")
    fam = [r for r in rows if in_target_family(r["file"]) and r.get("model") and r["model"]["ok"]]
    if fam:
        dist = [r for r in fam if r["model"]["area"] <= TARGET_AREA and r["model"]["angle"] <= TARGET_ANGLE]
        shells = [r for r in fam if r["model"]["shells"] <= r["xatlas"]["shells"]]
        both = [r for r in fam if r in dist and r in shells]
        miss = [f"{r['file']} ({num(r['model']['area'])}/{num(r['model']['angle'])}, {r['model']['shells']} vs "
                f"{r['xatlas']['shells']} shells)" for r in fam if r not in both]
        out.append(f"- Model seams on the MakeHuman proxies and the Keenan Crane, Khronos and Godot meshes: "
                   f"area <= {TARGET_AREA} and angle <= {TARGET_ANGLE} on {len(dist)}/{len(fam)}, shells <= "
                   f"xatlas' on {len(shells)}/{len(fam)}, both on {len(both)}/{len(fam)}"
                   + (f"; missed: {'; '.join(miss)}." if miss else "."))
    return out


def report(rows: list, sources, started: float) -> str:
    parts = ["# Every mesh of ../shared/data: our unwrap from three seam sources, beside xatlas\n",
             f"{len(rows)} files; `UnwrapOptions` final quality, max_distortion {OPTIONS.max_distortion}, angle "
             f"bound {OPTIONS.bound.angle if OPTIONS.bound else None}. \"added cuts\" counts "
             "every cut edge unwrap added (in brackets: those placed by distortion); \"s\" is the wall time of the "
             "unwrap (for the model: prediction and post-processing included). xatlas: `xatlas.parametrize` with "
             "its defaults, figures per ../shared/docs/metrics.md over its own charts.\n",
             "## Targets\n", "\n".join(checks(rows)) + "\n"]
    for key, src in (("uv", "uv"), ("model", "model"), ("xatlas_seams", "xatlas")):
        if src in sources:
            parts += [f"## {SOURCE_NAMES[src]}\n", source_table(rows, key) + "\n"]
    parts.append(f"Whole run: {time.perf_counter() - started:.0f} s. {machine_note()}\n")
    return "\n".join(parts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="files whose path contains one of these")
    ap.add_argument("--sources", default=",".join(SOURCES), help="comma-separated: uv, model, xatlas")
    ap.add_argument("--name", default="all_meshes", help="results name (bench/results/NAME.md)")
    ap.add_argument("--max-distortion", default=None, help="the unwrap bound (a number or 'off'; default: "
                                                          "UnwrapOptions' default)")
    args = ap.parse_args(argv)
    global OPTIONS
    if args.max_distortion is not None:
        OPTIONS = UnwrapOptions(max_distortion=None if args.max_distortion == "off" else float(args.max_distortion))
    if not DATA.exists():
        print(f"needs the shared meshes at {DATA}", file=sys.stderr)
        return 1
    sources = tuple(s for s in args.sources.split(",") if s)
    model = params = None
    if "model" in sources:
        import torch

        from core import resources
        from core.learn.checkpoint import load_model
        from core.seams.tuning import params_for

        torch.set_num_threads(1)
        model = load_model(resources.bundled_model_dir())
        params = params_for(model)
    files = [f for f in mesh_files() if not args.only or any(s in f[0] for s in args.only)]
    started = time.perf_counter()
    rows = []
    for label, path, group in files:
        row = bench_file(label, path, group, sources, model, params)
        rows.append(row)
        print(label, {k: (v if not isinstance(v, dict) else {kk: vv for kk, vv in v.items() if kk != "warnings"})
                      for k, v in row.items() if k not in ("file",)}, flush=True)
    write_table(args.name, report(rows, sources, started), {"rows": rows}, echo=False)
    print("\n".join(checks(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
