"""The bundled model's familiarity with every mesh it may meet: ``python -m bench.bench_familiarity``.

For each OBJ of ../shared/data (``bench.bench_all_meshes.mesh_files``) and the validation meshes of MH10000 and
MHMIX (``bench/data``, when built), ``core.learn.familiarity.assess`` with the model's reference: the share of
edges unlike its training meshes ("unfamiliar"), the share whose probability is near the threshold ("uncertain"),
whether the mesh is flagged (unfamiliar above ``FLAG_UNFAMILIAR``), and beside them the raw exact F1 of the
prediction at the model's threshold against the mesh's own seams (before post-processing), so the flag can be
judged by whether the model actually fails there. Writes bench/results/familiarity.md (and .json).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from bench.bench_all_meshes import mesh_files
from bench.common import ROOT, machine_note, md_table, num, write_table
from core.io import load_mesh
from core.learn import familiarity
from core.learn.metrics import confusion, rates

VALIDATION = [("MH10000 validation", ROOT / "bench" / "data" / "mh10000" / "val"),
              ("MHMIX validation", ROOT / "bench" / "data" / "mhmix" / "val")]


def group_of(label: str) -> str:
    if label.startswith("makehuman/clothes/"):
        return "MakeHuman clothes"
    if label.startswith(("makehuman/proxymeshes/", "makehuman/base/")):
        return "MakeHuman bodies and proxies"
    if label.startswith("makehuman/"):
        return "MakeHuman eyes, hair, teeth"
    return label.split("/")[0]


def files() -> list:
    out = [(label, path, group, group_of(label)) for label, path, group in mesh_files()]
    for name, folder in VALIDATION:
        out += [(f"{folder.parent.name}/val/{p.name}", p, None, name) for p in sorted(folder.glob("*.obj"))]
    return out


def one(label, path, group, family, model, threshold) -> dict:
    mesh = load_mesh(path, group=group)
    t = time.perf_counter()
    p, found = familiarity.predict_and_assess(mesh, model, threshold)
    seconds = time.perf_counter() - t
    labels = mesh.uv_seams if mesh.has_uvs else None
    f1 = None if labels is None or not labels.any() else float(rates(confusion(labels, p >= threshold))["f1"])
    return {"file": label, "family": family, "edges": int(mesh.n_edges), "unfamiliar": found.unfamiliar,
            "uncertain": found.uncertain, "flagged": bool(found.flagged), "raw_f1": f1, "seconds": seconds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(ROOT / "resources" / "models" / "default"))
    ap.add_argument("--name", default="familiarity")
    args = ap.parse_args(argv)
    from core.learn.infer import load_inference_model
    from core.seams.tuning import carried_params

    model = load_inference_model(args.model)
    if model.familiarity is None:
        raise SystemExit(f"{args.model}: the model carries no familiarity reference")
    carried = carried_params(model)
    threshold = carried.threshold if carried is not None else 0.5
    rows = [one(*f, model, threshold) for f in files()]
    families = list(dict.fromkeys(r["family"] for r in rows))
    summary = []
    for fam in families:
        rs = [r for r in rows if r["family"] == fam]
        f1s = [r["raw_f1"] for r in rs if r["raw_f1"] is not None]
        summary.append([fam, len(rs), sum(r["flagged"] for r in rs),
                        f"{min(r['unfamiliar'] for r in rs):.1%} - {max(r['unfamiliar'] for r in rs):.1%}",
                        num(float(np.mean(f1s))) if f1s else ""])
    flagged = [r["raw_f1"] for r in rows if r["flagged"] and r["raw_f1"] is not None]
    kept = [r["raw_f1"] for r in rows if not r["flagged"] and r["raw_f1"] is not None]
    ref = model.familiarity
    missed = [r for r in rows if not r["flagged"] and r["raw_f1"] is not None and r["raw_f1"] < 0.5]
    val_max = max((r["unfamiliar"] for r in rows if r["family"].endswith("validation")), default=float("nan"))
    md = (f"# The bundled model's familiarity with every mesh (bench.bench_familiarity)\n\n{machine_note()}\n\n"
          f"{__doc__.split(chr(10) + chr(10), 1)[1]}\n"
          f"Reference: {ref.meshes} training and validation meshes of the model's last stage, {ref.edges} edges, "
          f"{len(ref.centroids)} centroids; radius = the {familiarity.QUANTILE:.0%} quantile of their distances. "
          f"Flag: unfamiliar > {familiarity.FLAG_UNFAMILIAR:.0%}; threshold {threshold:g}.\n\n"
          f"Flagged meshes: mean raw exact F1 {np.mean(flagged):.3f} over {len(flagged)}; not flagged: "
          f"{np.mean(kept):.3f} over {len(kept)}. The flag's {familiarity.FLAG_UNFAMILIAR:.0%} lies above every "
          f"validation mesh of the model's training data (at most {val_max:.1%} here). Not flagged but with raw "
          f"exact F1 below 0.5: {len(missed)} ({', '.join(sorted({r['family'] for r in missed}))}): meshes shaped "
          f"like the training ones whose seams follow another style (the suits are body-shaped); familiarity "
          f"measures the geometry the model saw, not the style of the labels, and the model is confident there "
          f"(uncertain edges {max((r['uncertain'] for r in missed), default=0):.1%} at most).\n\n"
          + md_table(["family", "meshes", "flagged", "unfamiliar (range)", "mean raw exact F1"], summary) + "\n\n"
          + md_table(["file", "family", "edges", "unfamiliar", "uncertain", "flagged", "raw exact F1", "s"],
                     [[r["file"], r["family"], r["edges"], f"{r['unfamiliar']:.1%}", f"{r['uncertain']:.1%}",
                       "yes" if r["flagged"] else "", "" if r["raw_f1"] is None else num(r["raw_f1"]),
                       num(r["seconds"], 2)] for r in rows]) + "\n")
    write_table(args.name, md, {"rows": rows, "threshold": threshold})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
