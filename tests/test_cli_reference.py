"""docs/cli.md is what scripts/cli_reference.py writes from today's parser, the same on any terminal; every argument
of every ``graphseam`` command has a help text; bare ``graphseam`` lists the commands (exit status 2)."""

import argparse
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "cli_reference.py"
SUPPRESSED = set()
"""``(parser prog, dest)`` of the arguments whose help is deliberately ``argparse.SUPPRESS`` (none today)."""


def _script():
    spec = importlib.util.spec_from_file_location("cli_reference", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def script():
    return _script()


def test_docs_cli_md_is_what_the_script_generates(script):
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    assert text == script.reference(), "docs/cli.md is out of date: run python scripts/cli_reference.py"


def test_the_reference_does_not_depend_on_the_terminal_width(script, monkeypatch):
    monkeypatch.setenv("COLUMNS", "40")
    narrow = script.reference()
    monkeypatch.setenv("COLUMNS", "300")
    assert script.reference() == narrow


def test_check_mode_reports_a_stale_reference(script, tmp_path, monkeypatch, capsys):
    stale = tmp_path / "cli.md"
    stale.write_text("# old\n", encoding="utf-8")
    monkeypatch.setattr(script, "DOC", stale)
    assert script.main(["--check"]) == 1
    assert "out of date" in capsys.readouterr().err
    assert stale.read_text(encoding="utf-8") == "# old\n"
    stale.write_text(script.reference(), encoding="utf-8")
    assert script.main(["--check"]) == 0


def _walk(parser: argparse.ArgumentParser):
    """``(parser, action)`` for every argument of ``parser`` and of every parser below it; a subcommand's one-line
    help counts as an argument of the parser it belongs to."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from ((parser, choice) for choice in action._choices_actions)
            for child in dict.fromkeys(action.choices.values()):
                yield from _walk(child)
        yield parser, action


def test_every_argument_of_every_command_has_a_help(script):
    parser, _ = script.live_parser()
    seen, missing = 0, []
    for p, action in _walk(parser):
        seen += 1
        name = action.option_strings[0] if action.option_strings else (action.metavar or action.dest)
        if action.help == argparse.SUPPRESS:
            if (p.prog, action.dest) not in SUPPRESSED:
                missing.append(f"{p.prog} {name}: help=SUPPRESS")
        elif not (action.help or "").strip():
            missing.append(f"{p.prog} {name}")
    assert not missing, "arguments without a help text:\n" + "\n".join(missing)
    assert seen > 100  # the walk reached the subcommands and the blender actions


def test_the_parser_does_not_import_torch():
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import main; from core.cli import build_parser; "
            "p, sub = build_parser(); main._add_gui_command(sub); p.format_help(); "
            "print([m for m in ('torch', 'torch_geometric', 'PySide6') if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", code, str(ROOT)], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("argv", [[], ["--quiet"]])
def test_bare_graphseam_lists_the_commands(argv, capsys):
    import main

    assert main.cli(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: graphseam")
    for command in ("info", "train", "unwrap", "blender-addon", "gui"):
        assert f"\n    {command} " in err or f"\n    {command}\n" in err
    assert "the following arguments are required" not in err
    assert err.rstrip().splitlines()[-1].startswith("graphseam: error: no command given")
