"""``graphseam tune MODEL DATA... [--out DIR] [--json OUT]``: choose a model's post-processing settings on
labelled meshes and store them in the model.

The grid and the rule are ``core.seams.tuning``'s: lowest mean area distortion among the settings whose shells are
within 20 % of the labels' and that leave no shell below the minimum size. ``graphseam unwrap --model`` and the app
then start from the stored settings; flags given on the command line still win. Use meshes the model was not
trained on (e.g. its validation meshes).
"""

from __future__ import annotations

from pathlib import Path

from core.errors import GraphSeamError
from core.io.atomic import atomic_write_json
from core.cli.learning_data import load_labelled, short_name
from core.cli.progressbar import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("tune", help="choose a model's post-processing settings on labelled meshes and store them")
    p.add_argument("model", help="model folder written by `graphseam train`")
    p.add_argument("data", nargs="+", help="labelled mesh files or folders (UVs or .seams.json sidecars)")
    p.add_argument("--out", help="write the tuned model to this folder instead of updating MODEL in place")
    p.add_argument("--json", dest="json_out",
                   help="write the choice and every grid point's figures (under `grid`) to this JSON file")
    p.add_argument("--group", help="OBJ group to take from every file")
    p.add_argument("--min-shell-faces", type=int, default=None,
                   help="the minimum shell size the settings must respect (default: the model's, else 25)")
    p.add_argument("--dry-run", action="store_true", help="print the choice, write no model")
    p.set_defaults(func=run)


def run(args) -> int:
    from dataclasses import replace

    from core.seams import tuning as pp_tuning
    from core.learn.checkpoint import load_model, save_model
    from core.learn.predict import predict

    model = load_model(args.model)
    base = pp_tuning.params_for(model)
    if args.min_shell_faces is not None:
        base = replace(base, min_shell_faces=args.min_shell_faces)
    with ProgressBar(enabled=False if args.quiet else None) as bar:
        pairs = load_labelled(args.data, args.group, "tuning", progress=bar)
        result = pp_tuning.tune(pairs, [predict(m, model) for m, _ in pairs], base=base, progress=bar)
    if args.json_out:
        atomic_write_json(args.json_out, {**result.evidence(), "grid": result.figures})
    lab = result.labelled
    chosen = None if result.params is None else pp_tuning.grid_key(result.params)
    print(f"{'threshold/distance/DST/ends':<28} {'distortion':>10} {'shells':>7} {'min':>5} {'small':>5}")
    for key, f in result.figures.items():
        print(f"{key:<28} {f['area_distortion']:10.4f} {f['shells']:7.1f} {f['min_shell']:5d} "
              f"{f['small_shells']:5d}" + ("  <- chosen" if key == chosen else ""))
    print(f"{'labelled seams':<28} {lab['area_distortion']:10.4f} {lab['shells']:7.1f} {lab['min_shell']:5d} "
          f"{lab['small_shells']:5d}   ({', '.join(short_name(m) for m in result.meshes)})")
    if result.params is None:
        raise GraphSeamError(f"{args.model}: no setting gives shells within 20 % of the labels' "
                             f"({lab['shells']:.1f}) without shells below {base.min_shell_faces} faces; "
                             "the model is unchanged")
    if args.dry_run:
        print("dry run: no model written")
        return 0
    pp_tuning.carry(model, result.params, result.evidence())
    out = Path(args.out or args.model)
    save_model(out, model)
    p = result.params
    print(f"stored in {out}: threshold {p.threshold}, skeleton distance {p.skeleton_distance}, seam ends "
          f"{'on' if p.seam_ends else 'off'}, DST {'keeping' if p.dst_keep_seams else 're-routing'} "
          f"seams, min shell {p.min_shell_faces} faces")
    return 0
