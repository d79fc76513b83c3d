"""The layering of bench/ (read from the sources, like tests/core/test_layering.py):

- bench may import ``core``, never ``graphseam_gui``, except the GUI benchmark, which lives in ``bench/gui/``;
- no bench module edits ``sys.path``: the scripts run as ``python -m bench.NAME`` from the repository root;
- end-to-end work goes through ``core.pipeline``: no module of bench/ (nor ``core/cli/unwrap.py``, nor
  ``graphseam_gui/``) uses two or more of the stage entry points (predict, post-process, unwrap, export). A module
  may call one stage alone (e.g. inference timing with ``core.learn.predict.predict``, the unwrap of given seams
  with ``core.uv.unwrap.unwrap``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
GUI_BENCH = BENCH / "gui"

ENTRY_POINTS = {
    "core.learn.predict": {"predict": "predict"},
    "core.seams.postprocess": {"postprocess": "postprocess", "postprocess_stages": "postprocess",
                               "postprocess_steps": "postprocess"},
    "core.uv.unwrap": {"unwrap": "unwrap"},
    "core.uv.export": {"export_uv_map": "export"},
}
"""``module -> {function: stage}``: the stage entry points that only ``core.pipeline`` may sequence."""

KNOWN_SEQUENCERS: dict[str, str] = {}
"""Modules outside bench/ known to use two stages directly: their check is an expected failure (strict, so a fix
shows up as a failure asking to remove the entry)."""


def _python_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def imported_modules(source: str) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in ``source`` (also inside functions), plus
    ``importlib.import_module("...")`` / ``__import__("...")`` calls with a literal name."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found += [(node.lineno, node.module)] + [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("import_module", "__import__"):
                found.append((node.lineno, node.args[0].value))
    return found


def sys_path_edits(source: str) -> list[tuple[int, str]]:
    """``(line, what)`` of every use of ``sys.path`` (insert, append, assignment, ...) and of
    ``site.addsitedir``, however ``sys`` / ``site`` were imported."""
    tree = ast.parse(source)
    names = {"sys": {"sys"}, "site": {"site"}}  # the local names of the two modules
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name in names:
                    names[a.name].add(a.asname or a.name)
        elif isinstance(node, ast.ImportFrom) and node.module in names:
            found += [(node.lineno, f"from {node.module} import {a.name}") for a in node.names
                      if a.name in ("path", "addsitedir")]
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            if (node.value.id in names["sys"] and node.attr == "path") or \
                    (node.value.id in names["site"] and node.attr == "addsitedir"):
                found.append((node.lineno, ast.unparse(node)))
    return found


def stages_used(source: str) -> dict[str, list[int]]:
    """``{stage: [lines]}`` of the stage entry points ``source`` imports or reaches through an imported module
    (``from core.learn import predict as p; p.predict(...)``, ``import core.uv.unwrap; core.uv.unwrap.unwrap``)."""
    tree = ast.parse(source)
    aliases: dict[str, str] = {}  # a local name -> the entry-point module it is
    found: dict[str, list[int]] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            for a in node.names:
                if a.name in ENTRY_POINTS.get(node.module, {}):
                    found.setdefault(ENTRY_POINTS[node.module][a.name], []).append(node.lineno)
                elif f"{node.module}.{a.name}" in ENTRY_POINTS:
                    aliases[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            aliases.update({a.asname: a.name for a in node.names if a.asname and a.name in ENTRY_POINTS})
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            base = ast.unparse(node.value)
            functions = ENTRY_POINTS.get(aliases.get(base, base), {})
            if node.attr in functions:
                found.setdefault(functions[node.attr], []).append(node.lineno)
    return found


def test_the_checkers_see_hidden_uses():
    src = ("import numpy\n"
           "def f():\n    from graphseam_gui.pipeline import run\n"
           "def g():\n    import importlib; importlib.import_module('graphseam_gui')\n"
           "import sys as system\nsystem.path.insert(0, 'x')\n"
           "from sys import path\n")
    assert [(n, m) for n, m in imported_modules(src) if m.startswith("graphseam_gui")] == [
        (3, "graphseam_gui.pipeline"), (3, "graphseam_gui.pipeline.run"), (5, "graphseam_gui")]
    assert sorted(sys_path_edits(src)) == [(7, "system.path"), (8, "from sys import path")]
    assert sys_path_edits("import sys\nprint(sys.argv)\n") == []
    src = ("from core.learn.predict import _GRAPH_CACHE, predict\n"
           "from core.uv import unwrap as uv\n"
           "import core.uv.export\n"
           "from core.seams.postprocess import PostprocessParams\n"
           "def f(m, s):\n    uv.unwrap(m, s)\n    core.uv.export.export_uv_map('x', m, s)\n"
           "from core.uv.unwrap import UnwrapOptions\n")
    assert stages_used(src) == {"predict": [1], "unwrap": [6], "export": [7]}
    assert stages_used("from core import pipeline\nfrom core.uv.unwrap import unwrap\n") == {"unwrap": [2]}


BENCH_FILES = _python_files(BENCH)


def test_bench_is_a_package_of_modules():
    assert (BENCH / "__init__.py").is_file() and (GUI_BENCH / "__init__.py").is_file()
    assert len(BENCH_FILES) > 15
    assert not (BENCH / "bench_gui.py").exists() and (GUI_BENCH / "bench_gui.py").is_file()


@pytest.mark.parametrize("path", BENCH_FILES, ids=_rel)
def test_bench_imports_no_gui_outside_bench_gui(path):
    if GUI_BENCH in path.parents:
        return
    bad = [f"{_rel(path)}:{line}: imports {name}" for line, name in imported_modules(path.read_text())
           if name.split(".")[0] in ("graphseam_gui", "PySide6", "pyvista", "pyvistaqt") or name.startswith("bench.gui")]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("path", BENCH_FILES, ids=_rel)
def test_bench_does_not_edit_sys_path(path):
    bad = [f"{_rel(path)}:{line}: {what}" for line, what in sys_path_edits(path.read_text())]
    assert not bad, "\n".join(bad)


def _sequencer_params():
    files = BENCH_FILES + [ROOT / "core" / "cli" / "unwrap.py"] + _python_files(ROOT / "graphseam_gui")
    out = []
    for path in files:
        reason = KNOWN_SEQUENCERS.get(_rel(path))
        marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
        out.append(pytest.param(path, marks=marks, id=_rel(path)))
    return out


@pytest.mark.parametrize("path", _sequencer_params())
def test_end_to_end_work_goes_through_core_pipeline(path):
    used = stages_used(path.read_text())
    assert len(used) < 2, (f"{_rel(path)} uses {len(used)} stages directly "
                           f"({', '.join(f'{s} at line {ls[0]}' for s, ls in sorted(used.items()))}): "
                           "sequence them with core.pipeline.run / seams_from_probabilities")

