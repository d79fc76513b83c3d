"""``graphseam family``: MakeHuman bodies (base mesh + random morph targets) written as OBJ with the artist UVs."""

from __future__ import annotations

from core.data.family import write_family
from core.cli.progressbar import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("family", help="generate MakeHuman bodies that share the base body's UV seams")
    p.add_argument("--base", required=True, help="MakeHuman base.obj")
    p.add_argument("--targets", required=True, help="MakeHuman targets folder (with macrodetails/)")
    p.add_argument("--count", type=int, required=True, help="number of bodies")
    p.add_argument("--seed", type=int, default=0, help="random seed (body i depends only on seed and i)")
    p.add_argument("--out", required=True, help="output folder (body_000.obj ... and family.json)")
    p.add_argument("--group", default="body", help="OBJ group of the base mesh to keep (default: body)")
    p.set_defaults(func=run)


def run(args) -> int:
    from core.errors import GraphSeamError

    if args.count < 1:
        raise GraphSeamError(f"--count must be at least 1, got {args.count}")
    with ProgressBar(enabled=None if not args.quiet else False) as bar:
        paths = write_family(args.out, args.base, args.targets, args.count, args.seed, group=args.group,
                             progress=bar)
    if not args.quiet:
        print(f"wrote {len(paths)} bodies to {args.out}")
    return 0
