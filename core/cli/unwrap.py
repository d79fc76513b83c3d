"""``graphseam unwrap MESH (--model DIR | --from-uv | --seams FILE) --out OUT.{obj,glb}``: seams to a UV map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import MeshError
from core.io import load_mesh
from core.mesh import Mesh


def register(sub) -> None:
    p = sub.add_parser("unwrap", help="cut, flatten, pack and export a UV map from seams or a model")
    p.add_argument("mesh", help="the mesh file (.obj, .ply, .gltf or .glb)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--model", help="model folder: predict seam probabilities, then post-process them")
    src.add_argument("--from-uv", action="store_true", help="re-flatten the file's own UV seams")
    src.add_argument("--seams", help=".npz with `seams` or `probabilities` over the canonical edges (+ `edges` "
                                     "to check), or a seam label sidecar (.seams.json)")
    p.add_argument("--group", help="OBJ group to take (e.g. body)")
    p.add_argument("--threshold", type=float, default=None,
                   help="seam probability threshold (default: the model's tuned setting, else 0.5)")
    p.add_argument("--skeleton-distance", type=int, default=None,
                   help="skeleton distance in edges (default: the model's tuned setting, else 3)")
    p.add_argument("--min-shell-faces", type=int, default=None,
                   help="merge shells smaller than this many faces (default: the model's tuned setting, else 25)")
    p.add_argument("--no-dst", action="store_true", help="skip the Distortion Steiner Tree")
    p.add_argument("--dst-mode", choices=("keep", "replace"), default=None,
                   help="keep: DST only adds links between the seams (the default); replace: its tree may re-route "
                        "them, as in the paper")
    p.add_argument("--max-gap", type=int, default=None,
                   help="close gaps of up to this many edges between open seam ends (default 2; 0 = off)")
    p.add_argument("--max-spur", type=int, default=None,
                   help="prune seam stubs of up to this many edges (default 2; 0 = off)")
    p.add_argument("--paper-skeleton", action="store_true",
                   help="the paper's per-threshold thinning and merge instead of the default threshold-nested one "
                        "(docs/postprocess.md)")
    p.add_argument("--quality", choices=("preview", "final"), default="final",
                   help="preview: LSCM only, quick; final (default): LSCM then SLIM, no flipped faces")
    p.add_argument("--orders", type=int, default=1,
                   help="with --model: average it over this many endpoint orders (2 = both orders of every edge; "
                        "default 1; costs that many predictions)")
    p.add_argument("--out", required=True, help="output .obj or .glb/.gltf")
    p.add_argument("--triangulate", action="store_true",
                   help="write an OBJ's faces as triangles (default: the input's quads and n-gons, with the new UVs; "
                        "glTF is always triangles)")
    p.add_argument("--report", help="write every figure to this JSON file")
    p.set_defaults(func=run)


def read_seam_file(mesh: Mesh, path: str | Path) -> tuple[str, np.ndarray]:
    """``("seams", (E,) bool)`` or ``("probabilities", (E,) float)`` from an ``.npz`` or a label sidecar."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(path, "file not found")
    if path.suffix.lower() == ".json":
        from core.seams.labels import load_seam_labels
        return "seams", load_seam_labels(mesh, path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise MeshError(path, f"not a readable .npz file ({exc})") from None
    if "edges" in data:
        edges = np.asarray(data["edges"])
        if edges.shape != mesh.edges.shape or not np.array_equal(edges, mesh.edges):
            raise MeshError(path, f"its `edges` do not match the canonical edges of {mesh.name} "
                                  f"({edges.shape[0] if edges.ndim else 0} vs {mesh.n_edges} edges): "
                                  "it was written for another mesh")
    for key in ("seams", "probabilities"):
        if key in data:
            values = np.asarray(data[key])
            if values.shape != (mesh.n_edges,):
                raise MeshError(path, f"`{key}` has shape {values.shape}, expected ({mesh.n_edges},) "
                                      f"(one per canonical edge of {mesh.name})")
            return key, values.astype(bool) if key == "seams" else values.astype(np.float64)
    raise MeshError(path, f"has neither `seams` nor `probabilities` (keys: {', '.join(data) or 'none'})")


def command_line_params(args, model=None):
    """The post-processing settings of an unwrap: the model's tuned ones (``core.seams.tuning``, ``graphseam tune``)
    when it carries them, else the core defaults, with every flag given on the command line put over them."""
    from dataclasses import replace

    from core.seams.tuning import params_for

    params = params_for(model)
    given = {"threshold": args.threshold, "skeleton_distance": args.skeleton_distance,
             "min_shell_faces": args.min_shell_faces, "max_gap": args.max_gap, "max_spur": args.max_spur}
    changes = {k: v for k, v in given.items() if v is not None}
    if args.no_dst:
        changes["dst"] = False
    if args.dst_mode is not None:
        changes["dst_keep_seams"] = args.dst_mode == "keep"
    if args.paper_skeleton:
        changes["nested"] = False
    return replace(params, **changes)


def run(args) -> int:
    from core import pipeline
    from core.seams.tuning import carried_params
    from core.uv.export import check_export_path
    from core.uv.unwrap import UnwrapOptions

    out = check_export_path(args.out)
    mesh = load_mesh(args.mesh, group=args.group)
    source: dict = {}
    model = None
    if args.model:
        from core.learn.infer import load_inference_model  # numpy inference for the shipped models: no torch
        model = source["model"] = load_inference_model(args.model)
    elif args.from_uv:
        if not mesh.has_uvs:
            raise MeshError(args.mesh, "--from-uv needs a mesh with texture coordinates (vt); this one has none")
        source["seams"] = mesh.uv_seams
    else:
        kind, values = read_seam_file(mesh, args.seams)
        source[kind] = values
    params = command_line_params(args, model)
    result = pipeline.run(mesh, **source, params=params, options=UnwrapOptions(quality=args.quality),
                          orders=args.orders)
    labels = None if args.from_uv else pipeline.own_labels(mesh)
    figures = result.report(labels=labels)
    pipeline.write_outputs(mesh, result.unwrap, out, args.report, figures, triangulate=args.triangulate)
    settings_from = ""
    if result.params is not None:
        settings_from = ("; post-processing: the model's tuned settings" if carried_params(model) else
                         "; post-processing: the defaults") + " and the command line"
    print(f"{mesh.name}: {figures['shells']} shells, {figures['flips']} flips, "
          f"area distortion {figures['area_distortion']:.4f}, angle distortion {figures['angle_distortion']:.4f}, "
          f"seam length {figures['seam_length']:.3f}, utilization {figures['utilization']:.3f}, "
          f"{figures['added_cut_edges']} added cut edges{settings_from}; wrote {out}"
          + (f" and {args.report}" if args.report else ""))
    if result.familiarity is not None:
        print(f"{mesh.name}: {result.familiarity.line()}")
    return 0
