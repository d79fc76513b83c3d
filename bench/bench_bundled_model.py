"""The bundled model as a user gets it, on every real file of ../shared/data with UVs: what ``graphseam unwrap
--model resources/models/default`` gives with the defaults (the model's carried post-processing settings).

Per file, against the file's own artist seams (shared/docs/metrics.md): exact F1 of the post-processed seams, the
tolerant F1 (k = 2) beside the all-seams baseline's (calling every edge a seam), the shells after post-processing
against the artist's, and the area distortion of the map (``quality="preview"``). The MakeHuman rows are every
MakeHuman file with UVs at its own resolution, and those above 10,000 faces also decimated to 10,000
(``core.data.decimate``, seed 0); the other families follow (the model never saw their styles). Usage::

    python -m bench.bench_bundled_model [--models resources/models/default,bench/models/demo-6x32]
                                        [--name bundled_model] [--quick]

Each model runs on the same meshes in the same run; ``bench/models/demo-6x32`` is the model bundled before
2026-12-17 (the demo family's).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from bench.common import md_table, num, pct, write_table
from core import pipeline
from core.data.decimate import decimate
from core.errors import GraphSeamError
from core.io import load_mesh
from core.learn.infer import load_inference_model
from core.learn.metrics import tolerant_f1
from core.mesh import shell_labels
from core.resources import bundled_model_dir
from core.seams.tuning import params_for
from core.uv.unwrap import UnwrapOptions

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
FAMILIES = ("makehuman", "keenan_crane", "khronos_gltf1", "khronos_gltf2", "godot_demo_projects")
HEADER = ["model", "file", "family", "faces", "artist shells", "shells", "shells within 20 %", "exact F1 %",
          "tolerant F1 %", "all-seams tolerant F1 %", "area distortion", "s"]


def files(family: str) -> list[Path]:
    root = DATA / family
    return sorted(p for p in root.rglob("*") if p.suffix.lower() in (".obj", ".glb", ".gltf", ".ply"))


def measure(model, mesh) -> dict:
    t = time.perf_counter()
    result = pipeline.run(mesh, model=model, params=params_for(model), options=UnwrapOptions(quality="preview"))
    seconds = time.perf_counter() - t
    labels = mesh.uv_seams
    report = result.report(labels=labels)
    artist = shell_labels(mesh, labels)[0]
    everything = mesh.topology.interior & ~mesh.diagonal_edges
    return {"faces": mesh.n_faces, "artist_shells": artist, "shells": report["shells"],
            "shells_ok": abs(report["shells"] - artist) <= 0.2 * artist, "f1": report["against_labels"]["f1"],
            "tolerant_f1": tolerant_f1(mesh, result.seams, mesh, labels)["f1"],
            "all_seams_tolerant_f1": tolerant_f1(mesh, everything, mesh, labels)["f1"],
            "area_distortion": report.get("area_distortion"), "seconds": seconds}


def cases(quick: bool):
    """``(label, family, mesh)`` for every file with a UV map that has seams (and its 10k copy, MakeHuman)."""
    for family in FAMILIES:
        for path in files(family)[:3] if quick else files(family):
            try:
                mesh = load_mesh(path)
            except GraphSeamError:
                continue
            if not mesh.has_uvs or not mesh.uv_seams.any():
                continue
            label = str(path.relative_to(DATA))
            group = family
            if family == "makehuman":
                group = "makehuman bodies" if "proxymeshes" in label else "makehuman other (base, clothes, hair, eyes)"
            yield label, group, mesh
            if family == "makehuman" and mesh.n_faces > 10_000:
                try:
                    yield f"{label} (10k)", f"{group}, decimated to 10k", decimate(mesh, 10_000, seed=0)
                except GraphSeamError:
                    pass


def short(path: str) -> str:
    """A model folder as the tables name it: relative to the repository."""
    p = Path(path).resolve()
    root = Path(__file__).resolve().parents[1]
    return str(p.relative_to(root)) if p.is_relative_to(root) else str(p)


def summary(rows: list[dict], family: str, model: str) -> str:
    mine = [r for r in rows if r["family"] == family and r["model"] == model]
    if not mine:
        return ""
    return (f"- `{model}`, {family}: {len(mine)} files, exact F1 mean {pct(np.mean([r['f1'] for r in mine]))} % (min "
            f"{pct(min(r['f1'] for r in mine))} %), tolerant F1 mean {pct(np.mean([r['tolerant_f1'] for r in mine]))}"
            f" % (all-seams baseline {pct(np.mean([r['all_seams_tolerant_f1'] for r in mine]))} %), shells within "
            f"20 % on {sum(r['shells_ok'] for r in mine)} of {len(mine)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default=f"{bundled_model_dir()},{Path(__file__).parent / 'models' / 'demo-6x32'}",
                    help="comma-separated model folders (default: the bundled one and the one before it)")
    ap.add_argument("--name", default="bundled_model", help="results table name")
    ap.add_argument("--quick", action="store_true", help="three files per family (a smoke run)")
    args = ap.parse_args(argv)
    models = {short(p): load_inference_model(p) for p in args.models.split(",")}
    rows = []
    for label, family, mesh in cases(args.quick):
        for name, model in models.items():
            r = {"model": name, "file": label, "family": family, **measure(model, mesh)}
            rows.append(r)
            print(f"{name} {label}: F1 {r['f1']:.3f} shells {r['shells']}/{r['artist_shells']}", flush=True)
    table = md_table(HEADER, [[r["model"], r["file"], r["family"], r["faces"], r["artist_shells"], r["shells"],
                               "yes" if r["shells_ok"] else "no", pct(r["f1"]), pct(r["tolerant_f1"]),
                               pct(r["all_seams_tolerant_f1"]), num(r["area_distortion"]), f"{r['seconds']:.1f}"]
                              for r in rows])
    groups = list(dict.fromkeys(r["family"] for r in rows))
    intro = __doc__.split("Usage::")[0].split("\n\n", 1)[1].replace("\n", " ").strip()
    text = "\n".join([f"# The bundled model on every real file with UVs ({', '.join(f'`{m}`' for m in models)})",
                      "", intro, "", table, "", "Per family (means over the files):", "",
                      *[line for m in models for g in groups if (line := summary(rows, g, m))], ""])
    write_table(args.name, text, {"rows": rows, "models": list(models)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
