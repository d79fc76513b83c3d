"""``graphseam decimate``: seam-preserving decimation of a labelled mesh to a face count, written as OBJ with UVs."""

from __future__ import annotations

from pathlib import Path

from core.cli.progressbar import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("decimate", help="decimate a labelled mesh to N faces keeping its UV seams and shells")
    p.add_argument("mesh", help="the mesh file (.obj, .ply, .gltf or .glb)")
    p.add_argument("--group", help="OBJ group to take (e.g. body)")
    p.add_argument("--faces", type=int, required=True, help="target number of triangles")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the collapse-order jitter (tessellation varies; default 0)")
    p.add_argument("--out", required=True, help="output .obj")
    p.set_defaults(func=run)


def run(args) -> int:
    from core.data.decimate import decimate
    from core.errors import GraphSeamError
    from core.io import load_mesh
    from core.io.obj import write_obj

    if Path(args.out).suffix.lower() != ".obj":
        raise GraphSeamError(f"{args.out}: --out must be an .obj file")
    mesh = load_mesh(args.mesh, group=args.group)
    with ProgressBar(enabled=None if not args.quiet else False) as bar:
        out = decimate(mesh, args.faces, seed=args.seed, progress=bar)
    write_obj(args.out, out, group=args.group or mesh.group_names[0])
    if not args.quiet:
        print(f"{mesh.n_faces} -> {out.n_faces} faces, {int(mesh.uv_seams.sum())} -> {int(out.uv_seams.sum())} "
              f"seam edges; wrote {args.out}")
    return 0
