"""The bundled model's detection on MakeHuman bodies no choice has seen: ``python -m bench.bench_fresh_split``.

The bodies come from a family seed never used before this benchmark (``--seed``, default 20261218; MH10000 is seed
0, the tests' small builds seed 4), built and decimated to 10,000 faces the way MH10000 is
(``graphseam dataset mh10000 --count N --seed S``, so the decimation seeds are new too) into ``bench/data/fresh``
(ignored by git). No recipe, setting or threshold was chosen on them: the issue asks for this report once.

Per body and pooled over all (confusion summed): TPR, FPR and accuracy of the raw prediction at threshold 0.5 (the
paper's detection figures) and at the model's tuned threshold; then what a user gets, the post-processed seams with
the model's carried settings (``core.pipeline.run``): exact F1 against the body's own seams, shells against the
artist's. Writes bench/results/fresh_split.md (and .json).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.common import ROOT, machine_note, md_table, num, pct, write_table
from core import pipeline
from core.data.datasets import MH10000Config, build_mh10000
from core.io import load_mesh
from core.learn.infer import load_inference_model
from core.learn.metrics import confusion, rates, summed
from core.learn.predict import predict
from core.mesh import shell_labels
from core.seams.tuning import params_for

FRESH = ROOT / "bench" / "data" / "fresh"
TARGET_FPR, TARGET_TPR = 0.0004, 0.99


def bodies(out: Path, count: int, seed: int) -> list:
    config = MH10000Config.for_count(count, 10000, seed)
    manifest = build_mh10000(out, config=config, workers=2)
    return [out / r["file"] for r in manifest["bodies"]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(ROOT / "resources" / "models" / "default"))
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--seed", type=int, default=20261218)
    ap.add_argument("--out", default=str(FRESH))
    ap.add_argument("--name", default="fresh_split")
    args = ap.parse_args(argv)
    model = load_inference_model(args.model)
    params = params_for(model)
    rows, raw05, raw_t = [], [], []
    for path in bodies(Path(args.out), args.count, args.seed):
        mesh = load_mesh(path)
        labels = mesh.uv_seams
        p = predict(mesh, model)
        c05, ct = confusion(labels, p >= 0.5), confusion(labels, p >= params.threshold)
        raw05.append(c05)
        raw_t.append(ct)
        result = pipeline.run(mesh, probabilities=p, params=params, unwrap_map=False)
        post = rates(confusion(labels, result.seams))
        r05, rt = rates(c05), rates(ct)
        rows.append({"file": path.name, "faces": mesh.n_faces, "tpr_05": r05["tpr"], "fpr_05": r05["fpr"],
                     "accuracy_05": r05["accuracy"], "tpr_t": rt["tpr"], "fpr_t": rt["fpr"], "f1_post": post["f1"],
                     "shells": shell_labels(mesh, result.seams)[0], "artist_shells": shell_labels(mesh, labels)[0]})
    pooled05, pooled_t = rates(summed(raw05)), rates(summed(raw_t))
    met = pooled05["fpr"] <= TARGET_FPR and pooled05["tpr"] >= TARGET_TPR
    table = md_table(["body", "faces", "TPR @0.5", "FPR @0.5", "accuracy @0.5", f"TPR @{params.threshold:g}",
                      f"FPR @{params.threshold:g}", "post-processed exact F1", "shells / artist"],
                     [[r["file"], r["faces"], pct(r["tpr_05"]), pct(r["fpr_05"], 3), pct(r["accuracy_05"]),
                       pct(r["tpr_t"]), pct(r["fpr_t"], 3), num(r["f1_post"]), f"{r['shells']} / {r['artist_shells']}"]
                      for r in rows])
    md = (f"# Detection on MakeHuman bodies no choice has seen (bench.bench_fresh_split)\n\n{machine_note()}\n\n"
          f"{__doc__.split(chr(10) + chr(10), 1)[1]}\n"
          f"Model: `{Path(args.model).name}`; {len(rows)} bodies of family seed {args.seed}.\n\n"
          f"**Pooled at threshold 0.5: TPR {pct(pooled05['tpr'])}, FPR {pct(pooled05['fpr'], 3)}, accuracy "
          f"{pct(pooled05['accuracy'])}** (target: FPR <= {pct(TARGET_FPR, 2)} and TPR >= {pct(TARGET_TPR)}: "
          f"{'met' if met else 'not met'}). At the model's threshold {params.threshold:g}: TPR "
          f"{pct(pooled_t['tpr'])}, FPR {pct(pooled_t['fpr'], 3)}.\n\n{table}\n")
    write_table(args.name, md, {"rows": rows, "pooled_05": dict(pooled05), "pooled_threshold": dict(pooled_t),
                                "seed": args.seed, "met": met})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
