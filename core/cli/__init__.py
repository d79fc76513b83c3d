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
COMMAND_MODULES += ("blender", "blender_addon")  # the Blender add-on's protocol and its zip (docs/blender.md)
COMMAND_MODULES += ("batch",)  # a whole library on Ray, resumable (docs/batch.md)


def build_parser() -> tuple[argparse.ArgumentParser, argparse._SubParsersAction]:
    parser = argparse.ArgumentParser(prog="graphseam", description="Learn an artist's UV seam style and apply it.")
    parser.add_argument("--quiet", action="store_true", help="no progress bars or warnings")
    # Not required=True: a bare ``graphseam`` is caught in :func:`run`, which lists the commands (exit status 2).
    sub = parser.add_subparsers(dest="command", metavar="COMMAND",
                                help="the command to run (graphseam COMMAND --help lists its options)")
    for name in COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser, sub


TOGETHER = ("unwrap",)
"""Commands whose files (the UV map and its --report) are written together or not at all
(``core.io.atomic.write_together``)."""
MAX_MESSAGE = 1000


def error_line(command: str, message) -> str:
    """The one line a failed command prints: ``graphseam <command>: error: <message>`` (whitespace folded, cut to
    :data:`MAX_MESSAGE` characters, so a message can never spread over several lines or echo a whole file)."""
    from core.limits import brief_text

    return f"graphseam {command}: error: {brief_text(message, MAX_MESSAGE)}"


def _run_command(args) -> int:
    from contextlib import nullcontext

    from core.io.atomic import write_together
    from core.limits import check_flags

    check_flags(args)
    with write_together() if args.command in TOGETHER else nullcontext():
        return int(args.func(args) or 0)


def run(parser: argparse.ArgumentParser, argv=None) -> int:
    """Parse ``argv`` and run the command. Every failure the user can act on is one line on stderr and exit
    status 2: a :class:`GraphSeamError` (bad input, a write that failed), an ``OSError`` no reader or writer
    turned into one, memory running out or input nested too deeply; Ctrl-C is exit 130. No command at all prints
    the help (usage and the list of commands) on stderr, exit status 2."""
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        print(f"{parser.prog}: error: no command given; choose one of those above", file=sys.stderr)
        return 2
    with warnings.catch_warnings():
        if args.quiet:
            warnings.simplefilter("ignore")
        else:
            warnings.simplefilter("always")
            warnings.formatwarning = lambda msg, cat, *a, **k: f"warning: {msg}\n"
        try:
            return _run_command(args)
        except GraphSeamError as exc:
            message = str(exc)
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            message = f"{where}{exc.strerror or exc}"
        except MemoryError:
            message = "out of memory (the input is too large for this machine)"
        except RecursionError:
            message = "the input is nested too deeply"
        except KeyboardInterrupt:
            print(f"graphseam {args.command}: interrupted", file=sys.stderr)
            return 130
    print(error_line(args.command, message), file=sys.stderr)
    return 2


def main(argv=None) -> int:
    parser, _ = build_parser()
    return run(parser, argv)
