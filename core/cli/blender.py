"""``graphseam blender ACTION ...``: the Blender add-on's side of its protocol (files in, JSON out; docs/blender.md).

The add-on (graphseam_blender/) writes the active mesh as an exchange file (:mod:`core.cli.blender_exchange`), runs
one of these actions in a subprocess and reads the JSON result back, so Blender's own Python needs no numpy 2 or
torch. Every action goes through :mod:`core.pipeline`; bad input is one line on stderr and exit status 2.

    version                                             the protocol version and where the bundled model is
    predict  --mesh X.json [--model M | --style-set S]  seams (Blender vertex pairs), shells, report
    unwrap   --mesh X.json [--quality final]            per-corner UVs of the flattened, packed map of its seams
    add      --mesh X.json --style-set S [--name N]     save it with its seams as a labelled style-set entry
    retrain  --style-set S                              the app's one-click retrain; JSON progress lines on stdout
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np

from core.cli.blender_exchange import PROTOCOL, VERSION, read_exchange, result_document, write_result

UV_DECIMALS = 7
"""UVs go back rounded to 1e-7 of the unit square, about what Blender's float32 UVs resolve near 1 (6e-8), so the
JSON stays short."""


def register(sub) -> None:
    p = sub.add_parser("blender", help="the Blender add-on's protocol: files in, JSON out (docs/blender.md)")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True, help="the protocol action")
    v = actions.add_parser("version", help="print the protocol version as JSON")
    v.set_defaults(func=run_version)

    pr = actions.add_parser("predict", help="seams of an exchange mesh from a model")
    _common(pr)
    pr.add_argument("--model", help="model folder (default: the style set's active model, else the bundled one)")
    pr.add_argument("--style-set", help="style-set folder whose active model is used when --model is not given")
    pr.add_argument("--threshold", type=float, help="seam probability threshold (default: the model's setting)")
    pr.add_argument("--skeleton-distance", type=int, help="skeleton distance in edges (default: the model's)")
    pr.add_argument("--min-shell-faces", type=int, help="merge shells smaller than this (default: the model's)")
    pr.add_argument("--cache", help="folder for seam probabilities, so that new settings on the same mesh and model "
                                    "skip the network")
    pr.set_defaults(func=_recording(run_predict))

    un = actions.add_parser("unwrap", help="flatten and pack the exchange mesh cut at its seams")
    _common(un)
    un.add_argument("--quality", choices=("preview", "final"), default="final",
                    help="preview: LSCM only, quick; final (default): LSCM then SLIM, no flipped faces")
    un.set_defaults(func=_recording(run_unwrap))

    ad = actions.add_parser("add", help="add the exchange mesh with its seams to a style set")
    _common(ad)
    ad.add_argument("--style-set", required=True, help="style-set folder (created on first use)")
    ad.add_argument("--name", help="entry name (default: the mesh's name; a taken name gets a number)")
    ad.add_argument("--replace", action="store_true", help="replace an entry of that name")
    ad.set_defaults(func=_recording(run_add))

    rt = actions.add_parser("retrain", help="train a new model on a style set and make it the active one")
    rt.add_argument("--style-set", required=True, help="style-set folder")
    rt.add_argument("--max-epochs", type=int, help="at most this many epochs (default: the app's retrain)")
    rt.add_argument("--max-seconds", type=float, help="time budget in seconds (default: the app's retrain)")
    rt.add_argument("--json", required=True, help="result JSON to write")
    rt.set_defaults(func=_recording(run_retrain))


def _common(p) -> None:
    p.add_argument("--mesh", required=True, help="exchange mesh written by the add-on (JSON)")
    p.add_argument("--json", required=True, help="result JSON to write")


def _recording(action):
    """Run ``action(args) -> (status, doc)``, put the warnings it raised into ``doc["warnings"]`` (and on stderr,
    unless --quiet), then write ``doc`` to ``--json``."""
    def run(args) -> int:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            status, doc = action(args)
        lines = [str(w.message) for w in caught]
        if not args.quiet:
            for line in lines:
                print(f"warning: {line}", file=sys.stderr)
        doc["warnings"] = lines
        write_result(args.json, doc)
        return status
    return run


def run_version(args) -> int:
    import core
    from core.resources import bundled_model_dir

    print(json.dumps({"protocol": PROTOCOL, "version": VERSION, "kind": "version", "graphseam": core.__version__,
                      "bundled_model": str(bundled_model_dir()), "python": sys.executable}))
    return 0


def model_dir_for(args) -> Path:
    """``--model``, else the active model of ``--style-set``, else the bundled model."""
    from core.resources import bundled_model_dir

    if args.model:
        return Path(args.model)
    if args.style_set:
        from core.data.style_set import StyleSet

        active = StyleSet(args.style_set).active_model
        if active is not None:
            return active.path
    return bundled_model_dir()


def run_predict(args):
    from dataclasses import replace

    from core import pipeline
    from core.cli.blender_cache import ProbabilityCache
    from core.mesh import shell_labels

    exchange = read_exchange(args.mesh)
    mesh = exchange.mesh
    model_dir = model_dir_for(args)
    cache = ProbabilityCache(args.cache, mesh, model_dir)
    probabilities = cache.load()
    model = None if probabilities is not None else _load_model(model_dir)
    params = _model_params(model, model_dir)
    given = {"threshold": args.threshold, "skeleton_distance": args.skeleton_distance,
             "min_shell_faces": args.min_shell_faces}
    params = replace(params, **{k: v for k, v in given.items() if v is not None})
    source = {"model": model} if model is not None else {"probabilities": probabilities}
    result = pipeline.run(mesh, **source, params=params, unwrap_map=False)
    if model is not None:
        cache.store(result.probabilities)
    count, shells = shell_labels(mesh, result.seams)
    return 0, result_document("predict", exchange, model=str(model_dir), cached=probabilities is not None,
                              params=result.params.to_dict(), seams=exchange.pairs(result.seams), shells=count,
                              polygon_shell=exchange.polygon_values(shells).tolist(),
                              unmatched_seams=exchange.unmatched_seams, report=result.report())


def _load_model(model_dir: Path):
    from core.errors import ModelError

    if not model_dir.is_dir():  # the checkpoint loader's own message, without importing torch first
        raise ModelError(f"{model_dir}: model folder not found")
    from core.learn.checkpoint import load_model

    return load_model(model_dir)


def _model_params(model, model_dir: Path):
    """The model's tuned post-processing settings (``core.seams.tuning.params_for``), read from its config file when
    the model itself was not loaded (cached probabilities: no torch)."""
    from types import SimpleNamespace

    from core.learn.config import CONFIG_FILE
    from core.seams.tuning import params_for

    if model is None:
        document = json.loads((model_dir / CONFIG_FILE).read_text(encoding="utf-8"))
        model = SimpleNamespace(metadata=document.get("metadata") or {})
    return params_for(model)


def run_unwrap(args):
    from core import pipeline
    from core.uv.unwrap import UnwrapOptions

    exchange = read_exchange(args.mesh)
    mesh = exchange.mesh
    result = pipeline.run(mesh, seams=exchange.seams, options=UnwrapOptions(quality=args.quality))
    corner_uvs, split = exchange.corner_values(result.unwrap.corner_uvs)
    added = result.unwrap.added_cut_edges
    on_diagonal = mesh.diagonal_edges[added]
    if split:
        warnings.warn(f"{mesh.name}: {split} polygon(s) hold a cut the unwrap added through them (their UVs are "
                      "stretched across it); triangulate them in Blender to keep those cuts")
    report = result.report(labels=exchange.seams)
    return 0, result_document("unwrap", exchange, seams=exchange.pairs(result.seams),
                              added_cuts=exchange.pairs(added[~on_diagonal]),
                              added_diagonal_cuts=int(on_diagonal.sum()), shells=int(report["shells"]),
                              polygon_shell=exchange.polygon_values(result.unwrap.shell_of_face).tolist(),
                              corner_uvs=np.round(corner_uvs, UV_DECIMALS).reshape(-1).tolist(), split_polygons=split,
                              unmatched_seams=exchange.unmatched_seams, report=report)


def run_add(args):
    from core import pipeline
    from core.data.style_set import StyleSet
    from core.uv.unwrap import UnwrapOptions

    exchange = read_exchange(args.mesh)
    mesh = exchange.mesh
    labels = exchange.seams & mesh.topology.interior
    style = StyleSet(args.style_set)
    # As the app's "Add current mesh": the labels, with a quick map cut at them so any tool can open the OBJ.
    result = pipeline.run(mesh, seams=labels, options=UnwrapOptions(quality="preview"))
    entry = style.add(mesh, labels, result.unwrap.corner_uvs, name=args.name or mesh.name, replace=args.replace)
    return 0, result_document("add", exchange, style_set=str(style.root), entry={
        "name": entry.name, "mesh": str(entry.mesh_path), "labels": str(entry.labels_path),
        "edges": entry.n_edges, "seam_edges": entry.seam_edges}, entries=len(style.names()),
        seams=exchange.pairs(labels), unmatched_seams=exchange.unmatched_seams)


def run_retrain(args):
    from core.cli.blender_retrain import retrain

    return retrain(args.style_set, args.max_epochs, args.max_seconds, _progress_line)


def _progress_line(event) -> None:
    """One progress event as a JSON line on stdout (the add-on's status bar reads them)."""
    from core.versioned import json_ready

    line = {"protocol": PROTOCOL, "version": VERSION, "kind": "progress", "stage": event.stage, "done": event.done,
            "total": event.total, "message": event.message, "metrics": json_ready(event.metrics)}
    print(json.dumps(line), flush=True)
