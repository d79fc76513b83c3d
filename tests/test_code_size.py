"""Modules stay small and functions short (outside tests): at most 400 lines a module, 80 lines a function."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = ("core", "graphseam_gui", "graphseam_blender", "bench", "scripts")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80


def sources() -> list[Path]:
    found = [ROOT / "main.py"]
    for tree in TREES:
        if (ROOT / tree).is_dir():
            found += sorted((ROOT / tree).rglob("*.py"))
    return found


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """``(name, lines)`` of every function or method longer than ``limit`` lines (decorators excluded)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            if length > limit:
                out.append((node.name, length))
    return out


def test_the_checker_measures_functions():
    body = "\n".join(f"    x{i} = {i}" for i in range(85))
    assert long_functions(f"def big():\n{body}\n\ndef small():\n    return 1\n") == [("big", 86)]


def test_no_module_over_400_lines():
    big = [f"{p.relative_to(ROOT)}: {n} lines" for p in sources()
           if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES]
    assert not big, "\n".join(big)


def test_no_function_over_80_lines():
    long = [f"{p.relative_to(ROOT)}: {name} has {n} lines" for p in sources()
            for name, n in long_functions(p.read_text(encoding="utf-8"))]
    assert not long, "\n".join(long)
