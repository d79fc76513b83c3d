"""``core`` never imports Qt, pyvista/VTK or ``graphseam_gui``: checked at import time and in the sources."""

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "core"
FORBIDDEN = ("PySide6", "PySide2", "PyQt5", "PyQt6", "shiboken6", "shiboken2", "qtpy", "superqt", "pyvista",
             "pyvistaqt", "vtk", "vtkmodules", "graphseam_gui")

# Runs in a fresh interpreter: refuse forbidden imports outright, import every core module, report what happened.
PROBE = r"""
import importlib, json, pkgutil, sys, traceback
FORBIDDEN = set(json.loads(sys.argv[1]))

class Refuse:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in FORBIDDEN:
            raise ImportError(f"core must not import {name}")
        return None

sys.meta_path.insert(0, Refuse())
import core
names = ["core"] + [m.name for m in pkgutil.walk_packages(core.__path__, "core.")]
errors = {}
for name in names:
    try:
        importlib.import_module(name)
    except BaseException as exc:
        errors[name] = "".join(traceback.format_exception_only(type(exc), exc)).strip()
from core.cli import build_parser
build_parser()
loaded = sorted(m for m in sys.modules if m.split(".")[0] in FORBIDDEN)
print(json.dumps({"modules": names, "errors": errors, "loaded": loaded}))
"""


def forbidden_imports(source: str) -> list[tuple[int, str]]:
    """``(line, module)`` of every import of a forbidden package in ``source`` (anywhere, also inside
    functions), plus ``importlib.import_module("...")`` / ``__import__("...")`` calls with a literal name."""
    found = []
    for node in ast.walk(ast.parse(source)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            func = node.func
            fname = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if fname in ("import_module", "__import__"):
                names = [node.args[0].value]
        found += [(node.lineno, n) for n in names if n.split(".")[0] in FORBIDDEN]
    return found


def test_checker_catches_hidden_imports():
    src = ("import numpy\n"
           "def f():\n    from PySide6.QtWidgets import QWidget\n"
           "def g():\n    import importlib; importlib.import_module('pyvista')\n"
           "from graphseam_gui import app\n"
           "from .io import obj\n")
    assert sorted(forbidden_imports(src)) == [(3, "PySide6.QtWidgets"), (5, "pyvista"), (6, "graphseam_gui")]


def test_core_sources_have_no_forbidden_imports():
    files = sorted(CORE.rglob("*.py"))
    assert len(files) > 10
    bad = []
    for f in files:
        text = f.read_text(encoding="utf-8")
        bad += [f"{f.relative_to(ROOT)}:{line}: imports {name}" for line, name in forbidden_imports(text)]
        # Belt and braces for imports the AST cannot see (exec strings and the like).
        for m in re.finditer(r"^\s*(?:from|import)\s+(PySide\d|PyQt\d|pyvista\w*|vtk\w*|graphseam_gui)\b", text, re.M):
            line = text.count("\n", 0, m.start()) + 1
            entry = f"{f.relative_to(ROOT)}:{line}: imports {m.group(1)}"
            if not any(b.startswith(f"{f.relative_to(ROOT)}:{line}:") for b in bad):
                bad.append(entry)
    assert not bad, "\n".join(bad)


def test_importing_every_core_module_loads_no_gui_package():
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(FORBIDDEN)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "core.io.gltf" in report["modules"] and "core.cli.info" in report["modules"]
    assert report["errors"] == {}, "\n".join(f"{k}: {v}" for k, v in report["errors"].items())
    assert report["loaded"] == []


def _architecture():
    """scripts/architecture.py (the import graph the architecture diagram is drawn from)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("architecture", ROOT / "scripts" / "architecture.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ALLOWED = {
    # unit -> units it may import (each package's __init__.py says the same in words)
    "base": set(),
    "io": {"base"},
    "uv": {"base", "io"},
    "seams": {"base", "io", "uv"},
    "learn": {"base", "io"},
    "data": {"base", "io", "seams", "learn"},  # learn: only the torch-free config (checked below)
    "pipeline": {"base", "io", "uv", "seams", "learn", "data"},
    "batch": {"base", "io", "uv", "seams", "learn", "data", "pipeline"},
    "cli": {"base", "io", "uv", "seams", "learn", "data", "pipeline", "batch"},
}


def test_every_stage_package_imports_only_what_its_docstring_allows():
    arch = _architecture()
    bad = []
    for path in sorted(CORE.rglob("*.py")):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        unit = arch.unit_of(module)
        for name in sorted(arch.imports_of(path, module)):
            target = arch.unit_of(name)
            if target is None or target == unit:
                continue
            if target not in ALLOWED[unit]:
                bad.append(f"{module} ({unit}) imports {name} ({target})")
            elif unit == "data" and target == "learn" and not name.startswith("core.learn.config"):
                bad.append(f"{module} (data) imports {name}: data may only use the torch-free core.learn.config")
    assert not bad, "\n".join(bad)


def test_the_stage_rules_catch_an_upward_import():
    arch = _architecture()
    assert arch.unit_of("core.uv.unwrap") == "uv" and arch.unit_of("core.mesh") == "base"
    assert "seams" not in ALLOWED[arch.unit_of("core.uv.cut")]
    assert "learn" not in ALLOWED["seams"] and "pipeline" not in ALLOWED["learn"]


def test_importing_the_cli_and_the_pipeline_without_a_model_loads_no_torch():
    probe = ("import sys; import core.pipeline, core.cli, core.data.style_set, core.learn.recipes; "
             "from core.cli import build_parser; build_parser(); print('torch' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == "False"
