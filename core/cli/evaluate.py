"""``graphseam eval --model DIR DATA... [--json OUT]``: seam-detection metrics of a model on labelled meshes.

Figures are those of ``../shared/docs/metrics.md`` (core.learn.metrics): micro TPR, FPR, accuracy, precision and F1 over
all meshes (counts summed), and the same per mesh.
"""

from __future__ import annotations


from core.io.atomic import atomic_write_json
from core.learn.metrics import confusion, rates, summed
from core.cli.learning_data import load_labelled, short_name
from core.cli.progressbar import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("eval", help="TPR, FPR, accuracy, precision, F1 of a model on labelled meshes")
    p.add_argument("--model", required=True, help="model folder written by `graphseam train`")
    p.add_argument("data", nargs="+", help="mesh files or folders (searched recursively)")
    p.add_argument("--json", dest="json_out", help="write the report as JSON to this file")
    p.add_argument("--group", help="OBJ group to take from every file")
    p.add_argument("--threshold", type=float, default=0.5, help="seam when probability >= this (default 0.5)")
    p.add_argument("--orders", type=int, default=1,
                   help="average the model over this many endpoint orders (2 = both orders of every edge; "
                        "default 1; costs that many predictions)")
    p.set_defaults(func=run)


def evaluation_report(model, pairs, threshold: float = 0.5, progress=None, orders: int = 1) -> dict:
    """``{tpr, fpr, accuracy, precision, f1, counts, threshold, orders, per_mesh: [...]}`` for ``(Mesh, seams)``
    pairs (``orders``: ``core.learn.predict.predict``'s)."""
    from core.learn.predict import predict
    from core.progress import report

    per_mesh, counts = [], []
    for i, (mesh, seams) in enumerate(pairs):
        c = confusion(seams, predict(mesh, model, orders=orders) >= threshold)
        counts.append(c)
        per_mesh.append({"mesh": mesh.name, "edges": mesh.n_edges, "seam_edges": int(seams.sum()), **c, **rates(c)})
        report(progress, "eval", i + 1, len(pairs))
    total = summed(counts)
    return {**rates(total), "counts": total, "threshold": threshold, "orders": orders, "meshes": len(pairs),
            "per_mesh": per_mesh}


def run(args) -> int:
    from core.learn.infer import load_inference_model as load_model

    model = load_model(args.model)
    with ProgressBar(enabled=False if args.quiet else None) as bar:
        pairs = load_labelled(args.data, args.group, "evaluation", progress=bar)
        result = evaluation_report(model, pairs, args.threshold, progress=bar, orders=args.orders)
    if args.json_out:
        atomic_write_json(args.json_out, result)
    name_w = max(len("mesh"), *(len(short_name(r["mesh"])) for r in result["per_mesh"]))
    print(f"{'mesh':<{name_w}}  {'TPR':>7} {'FPR':>7} {'acc':>7} {'prec':>7} {'F1':>7}")
    for r in result["per_mesh"] + [{"mesh": "ALL (micro)", **result}]:
        print(f"{short_name(r['mesh']):<{name_w}}  " + " ".join(f"{r[k]:7.4f}" for k in
                                                                   ("tpr", "fpr", "accuracy", "precision", "f1")))
    if args.json_out:
        print(f"wrote {args.json_out}")
    return 0
