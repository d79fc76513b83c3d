import json
import subprocess
import sys
from pathlib import Path

import pytest

from core.cli import main as cli_main
from core.cli.info import mesh_info
from core.io import load_mesh
from tests.conftest import require_data

ROOT = Path(__file__).resolve().parents[3]
KEYS = ["vertices", "faces", "edges", "seam_edges", "shells", "boundary_edges", "nonmanifold_edges", "components"]

# Two separate quads with UVs; the second is cut into two UV islands along its diagonal-free middle edge.
TWO_PIECES = """v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 5 0 0
v 6 0 0
v 7 0 0
v 5 1 0
v 6 1 0
v 7 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vt 3 0
vt 3 1
f 1/1 2/2 3/3 4/4
f 5/1 6/2 9/3 8/4
f 6/5 7/2 10/3 9/6
"""


def test_info_figures_of_a_small_mesh(tmp_path):
    path = tmp_path / "two.obj"
    path.write_text(TWO_PIECES)
    info = mesh_info(load_mesh(path))
    assert list(info) == KEYS
    assert info == {"vertices": 10, "faces": 3, "edges": 4 + 7, "seam_edges": 1, "shells": 3,
                    "boundary_edges": 4 + 6, "nonmanifold_edges": 0, "components": 2}


def test_info_text_output(tmp_path, capsys):
    path = tmp_path / "two.obj"
    path.write_text(TWO_PIECES)
    assert cli_main(["info", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == KEYS
    assert lines[3].split() == ["seam_edges", "1"]


@pytest.mark.data
def test_info_json_on_makehuman_body_via_console():
    base = require_data("makehuman", "base", "base.obj")
    proc = subprocess.run([sys.executable, "-c", "import sys, main; sys.exit(main.cli())", "info", str(base),
                           "--group", "body", "--json"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert list(info) == KEYS
    assert info == {"vertices": 13380, "faces": 13378, "edges": 26756, "seam_edges": 1133, "shells": 9,
                    "boundary_edges": 0, "nonmanifold_edges": 0, "components": 1}


@pytest.mark.data
def test_info_on_a_glb_matches_its_obj():
    folder = require_data("godot_demo_projects")
    glb = mesh_info(load_mesh(folder / "originals" / "squash_the_creeps_mob.glb"))
    assert glb == {"vertices": 1024, "faces": 2020, "edges": 3030, "seam_edges": 417, "shells": 15,
                   "boundary_edges": 0, "nonmanifold_edges": 0, "components": 7}
