"""``graphseam dataset mh10000``: build the MH10000 dataset (MakeHuman bodies decimated with their seams kept)."""

from __future__ import annotations

from core.cli.progressbar import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("dataset", help="build a dataset (mh10000: the counterpart of the paper's CG10000)")
    p.add_argument("name", choices=["mh10000"], help="the dataset to build: mh10000 (MakeHuman bodies)")
    p.add_argument("--out", required=True, help="output folder (train/ val/ test/ records/ manifest.json)")
    p.add_argument("--data", help="the shared data folder with makehuman/ (default: ../shared/data)")
    p.add_argument("--count", type=int, default=99, help="bodies (default 99: 93 train, 3 val, 3 test)")
    p.add_argument("--faces", type=int, default=10000, help="faces per body after decimation (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (body i depends only on seed and i; default 0)")
    p.add_argument("--workers", type=int, default=1, help="parallel worker processes (default 1)")
    p.set_defaults(func=run)


def run(args) -> int:
    from core.data.datasets import MH10000Config, build_mh10000
    from core.errors import GraphSeamError

    if args.count < 3:
        raise GraphSeamError(f"--count must be at least 3 (train, validation and test), got {args.count}")
    if args.workers < 1:
        raise GraphSeamError(f"--workers must be at least 1, got {args.workers}")
    config = MH10000Config.for_count(args.count, args.faces, args.seed)
    with ProgressBar(enabled=None if not args.quiet else False) as bar:
        manifest = build_mh10000(args.out, args.data, config, workers=args.workers, progress=bar)
    if not args.quiet:
        sizes = ", ".join(f"{k} {len(v)}" for k, v in manifest["split"].items())
        t = manifest["timing"]
        print(f"MH10000 in {args.out}: {sizes}; built {t['bodies_built_this_run']} bodies this run in "
              f"{t['wall_seconds_this_run']:.1f} s (median {t['median_seconds_per_body']:.1f} s per body)")
    return 0
