"""``graphseam batch INPUTS... --model M --out DIR [--workers N] [--address ADDR] [--format obj|glb]``: a whole
library of meshes on Ray, one task per asset, with a manifest that makes a rerun skip what is done
(docs/batch.md)."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("batch", help="unwrap a whole library of meshes on Ray (local or a cluster), resumable")
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="mesh files, or folders searched for them")
    p.add_argument("--model", required=True, help="model folder")
    p.add_argument("--out", required=True, help="output folder: maps/, reports/, thumbs/, manifest.sqlite, "
                                                "summary.json, summary.csv, summary.html")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes, one model each (default: the cores here, or the cluster's CPUs)")
    p.add_argument("--address", default=None,
                   help="an existing Ray cluster (HOST:PORT of its head); default: Ray started in this process")
    p.add_argument("--format", choices=("obj", "glb"), default="obj", help="UV map file format (default obj)")
    p.add_argument("--quality", choices=("preview", "final"), default="final",
                   help="preview: LSCM only, quick; final (default): LSCM then SLIM, no flipped faces")
    p.add_argument("--timeout", type=float, default=600.0,
                   help="seconds one asset may take before its worker is stopped (default 600; 0 = none)")
    p.add_argument("--memory-limit", type=float, default=4096.0, metavar="MB",
                   help="a worker's resident memory limit while on an asset, model included (default 4096; "
                        "0 = none)")
    p.add_argument("--retries", type=int, default=1,
                   help="extra attempts of an asset that failed or lost its worker (default 1)")
    p.add_argument("--retry-failed", action="store_true",
                   help="also redo assets the manifest records as failed for the same input and settings")
    p.set_defaults(func=run)


def run(args) -> int:
    from core.batch.runner import BatchOptions, counts_line, run_batch
    from core.cli.progressbar import ProgressBar

    options = BatchOptions(model=Path(args.model), out=Path(args.out), workers=args.workers, address=args.address,
                           format=args.format, quality=args.quality, timeout_s=args.timeout or None,
                           memory_limit_mb=args.memory_limit or None, retries=args.retries,
                           retry_failed=args.retry_failed)
    command = shlex.join(["graphseam", *sys.argv[1:]]) if sys.argv and sys.argv[0] else "graphseam batch"
    with ProgressBar(enabled=None if not args.quiet else False) as bar:
        result = run_batch(args.inputs, options, progress=bar, command=command)
    if not args.quiet:
        print(f"{counts_line(result)}; summary: {result.out / 'summary.html'}")
        for row in result.rows:
            if row["status"] == "failed":
                print(f"  failed: {row['error']}")
    return 1 if any(row["status"] == "failed" for row in result.rows) else 0
