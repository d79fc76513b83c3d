"""GraphSeam entry points.

``python main.py [MESH] [--model DIR] [--screenshot PNG]`` opens the app (on the built-in demo by default);
``graphseam ...`` is the command line, whose ``gui`` subcommand opens the same app.
"""

from __future__ import annotations

import sys


def _add_gui_command(sub) -> None:
    p = sub.add_parser("gui", help="open the GraphSeam app")
    add_gui_arguments(p)
    p.set_defaults(func=_run_gui)


def add_gui_arguments(p) -> None:
    p.add_argument("mesh", nargs="?", help="mesh to open (default: the built-in demo)")
    p.add_argument("--model", help="model folder (default: the bundled model)")
    p.add_argument("--screenshot", metavar="PNG", help="render the window once to PNG and exit")


def _run_gui(args) -> int:
    from graphseam_gui.app import run_app

    return run_app(mesh_path=args.mesh, model_dir=args.model, screenshot=args.screenshot)


def cli(argv=None) -> int:
    """The ``graphseam`` console script."""
    from core.cli import build_parser, run

    parser, sub = build_parser()
    _add_gui_command(sub)
    return run(parser, argv)


def main(argv=None) -> int:
    """``python main.py``: the app."""
    import argparse

    parser = argparse.ArgumentParser(prog="main.py", description="Open the GraphSeam app.")
    add_gui_arguments(parser)
    return _run_gui(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
