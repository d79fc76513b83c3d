"""The ``graphseam`` command line. Each subcommand lives in its own module with ``register(subparsers)``.

The ``gui`` subcommand is added by the top-level ``main`` module, so that ``core`` never imports Qt.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from core.errors import GraphSeamError

COMMAND_MODULES = ("info", "family", "train", "predict", "evaluate", "tune", "unwrap", "augment", "decimate",
                   "demo", "dataset")


def build_parser() -> tuple[argparse.ArgumentParser, argparse._SubParsersAction]:
    parser = argparse.ArgumentParser(prog="graphseam", description="Learn an artist's UV seam style and apply it.")
    parser.add_argument("--quiet", action="store_true", help="no progress bars or warnings")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser, sub


def run(parser: argparse.ArgumentParser, argv=None) -> int:
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        if args.quiet:
            warnings.simplefilter("ignore")
        else:
            warnings.simplefilter("always")
            warnings.formatwarning = lambda msg, cat, *a, **k: f"warning: {msg}\n"
        try:
            return int(args.func(args) or 0)
        except GraphSeamError as exc:
            print(f"graphseam {args.command}: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"graphseam {args.command}: interrupted", file=sys.stderr)
            return 130


def main(argv=None) -> int:
    parser, _ = build_parser()
    return run(parser, argv)
