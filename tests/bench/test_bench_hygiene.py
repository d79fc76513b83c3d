"""What makes the bench trustworthy: every results file starts with its provenance, bench/README.md names every
script and every current table, superseded tables stay in the archive, and the modules stay small."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from bench import common

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench"
RESULTS = BENCH / "results"
README = (BENCH / "README.md").read_text()
RESULT_FILES = sorted(p for p in RESULTS.rglob("*") if p.suffix in (".md", ".json") and p.name != "README.md")
SCRIPTS = sorted(p for p in BENCH.rglob("*.py") if "__pycache__" not in p.parts)
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 400, 80


@pytest.mark.parametrize("path", RESULT_FILES, ids=lambda p: p.relative_to(RESULTS).as_posix())
def test_every_results_file_starts_with_its_provenance(path):
    text = path.read_text()
    if path.suffix == ".md":
        assert text.startswith(common.PROVENANCE_MARK + "\n"), "start the table with bench.common.provenance_header"
        head = text.split("\n\n", 1)[0]
        for field in ("command", "commit", "date", "machine"):
            assert f"> - {field}: " in head
    else:
        data = json.loads(text)
        assert next(iter(data)) == "provenance"
        assert {"command", "commit", "date", "machine"} <= set(data["provenance"])


def test_the_readme_names_every_script_and_every_current_table():
    modules = [".".join(p.relative_to(ROOT).with_suffix("").parts) for p in SCRIPTS
               if p.stem.startswith(("bench_", "exp_")) and p.stem != "exp_common"]
    assert len(modules) >= 19
    missing = [m for m in modules if f"`{m}`" not in README]
    assert not missing, f"bench/README.md does not name {missing}"
    current = sorted({p.stem for p in RESULTS.glob("*.md")} - {"README"})
    missing = [name for name in current if f"`{name}`" not in README]
    assert not missing, f"bench/README.md does not say where {missing} come from"


def test_superseded_tables_are_archived_and_refused(tmp_path):
    archived = sorted(p.stem for p in common.ARCHIVE.glob("*.md") if p.stem != "README")
    assert archived == ["exp_table1_long", "fast_default"]
    assert all(not (RESULTS / f"{name}.md").exists() for name in archived)
    index = (common.ARCHIVE / "README.md").read_text()
    assert all(f"`{name}.md" in index for name in archived)
    with pytest.raises(ValueError, match="superseded"):
        common.write_table("fast_default", "x", echo=False)
    # no script names an archived table (as its default --name / --out or otherwise)
    for script in SCRIPTS:
        names = {n.value for n in ast.walk(ast.parse(script.read_text()))
                 if isinstance(n, ast.Constant) and isinstance(n.value, str)}
        assert not names & set(archived), f"{script.relative_to(ROOT)} writes {names & set(archived)}"


def test_write_table_starts_both_files_with_the_provenance(tmp_path):
    prov = common.provenance(command="python -m bench.example --x 1")
    assert prov["commit"] and prov["date"].endswith("UTC") and "load average" in prov["machine"]
    path = common.write_table("example", "# Example\n\nbody\n", {"figure": 1.5}, results_dir=tmp_path, echo=False,
                              prov=prov)
    text = path.read_text()
    assert text.startswith(common.PROVENANCE_MARK) and "`python -m bench.example --x 1`" in text
    assert text.endswith("# Example\n\nbody\n")
    data = json.loads((tmp_path / "example.json").read_text())
    assert list(data) == ["provenance", "figure"] and data["provenance"] == prov


def test_number_formats_and_timing():
    assert common.pct(0.12345) == "12.35" and common.pct(0.5, 0) == "50"
    assert common.pct(None) == common.pct(float("nan")) == common.num(float("inf")) == "nan"
    assert common.num(1.23456) == "1.235"
    cpu = {}
    seconds, out = common.median_s(lambda: 7, runs=3, cpu=cpu, name="x")
    assert out == 7 and seconds >= 0 and cpu["x"] >= 0
    assert common.md_table(["a", "b"], [[1, 2]]) == "| a | b |\n|---|---|\n| 1 | 2 |"


@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_modules_and_functions_stay_small(path):
    text = path.read_text()
    assert len(text.splitlines()) <= MAX_MODULE_LINES
    long = [f"{node.name}: {node.end_lineno - node.lineno + 1} lines" for node in ast.walk(ast.parse(text))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, ", ".join(long)
