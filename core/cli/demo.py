"""``graphseam demo``: write the built-in demo creatures (seams labelled by construction) as OBJ files with UVs."""

from __future__ import annotations

from pathlib import Path

from core.errors import GraphSeamError
from core.progress import report
from core.cli.progressbar import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("demo", help="write the built-in demo creatures (labelled meshes) as OBJ")
    p.add_argument("--out", required=True, help="output folder (demo_000.obj ...)")
    p.add_argument("--count", type=int, default=1, help="number of creatures (default 1)")
    p.add_argument("--seed", type=int, default=0, help="family seed (creature i is the same for any --count)")
    p.set_defaults(func=run)


def run(args) -> int:
    from core.data.demo import demo_character
    from core.io.obj import write_obj

    if args.count < 1:
        raise GraphSeamError(f"--count must be at least 1, got {args.count}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise GraphSeamError(f"{out}: exists and is not a folder")
    with ProgressBar(enabled=None if not args.quiet else False) as bar:
        for i in range(args.count):
            mesh = demo_character(int(args.seed) * 100003 + i)
            write_obj(out / f"demo_{i:03d}.obj", mesh, group="creature", quads=True,
                      header=f"GraphSeam demo creature {i} (seed {args.seed}); seams labelled by construction")
            report(bar, "demo", i + 1, args.count)
    if not args.quiet:
        print(f"wrote {args.count} demo creature(s) to {out}")
    return 0
