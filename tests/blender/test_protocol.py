"""The add-on's pure-Python parts and GraphSeam's side of the protocol, without Blender: the mapping on quads and
n-gons, the exchange file, the CLI actions that need no model, one-line errors, and the zip."""

import ast
import json
import shlex
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from core.cli import main as cli_main
from core.cli import blender_exchange
from graphseam_blender import mapping, protocol, runner
from tests.blender.conftest import ROOT, graphseam_argv

# A 3 x 2 grid of quads (vertices 1..12; vertex 0 is loose), a pentagon and a triangle on its top row:
#
#   13 --- 14          (pentagon 9 10 13 14 ... see POLYS)
#    9 -- 10 -- 11 -- 12
#    5 --  6 --  7 --  8
#    1 --  2 --  3 --  4
POLYS = [[1, 2, 6, 5], [2, 3, 7, 6], [3, 4, 8, 7], [5, 6, 10, 9], [6, 7, 11, 10], [7, 8, 12, 11],
         [9, 10, 15, 14, 13], [10, 11, 15]]


def _positions() -> list:
    pts = [(9.0, 9.0, 9.0)]  # loose vertex 0: no polygon uses it
    pts += [(float(x), float(y), 0.0) for y in range(3) for x in range(4)]
    pts += [(0.0, 3.0, 0.0), (0.5, 3.5, 0.0), (1.5, 3.2, 0.0)]
    return [c for p in pts for c in p]


def mesh_doc(seams=()) -> dict:
    return protocol.mesh_document("grid", _positions(), [len(p) for p in POLYS], [v for p in POLYS for v in p], seams)


def write_doc(tmp_path, doc, name="mesh.json") -> Path:
    path = tmp_path / name
    protocol.write_json(str(path), doc)
    return path


def test_both_sides_speak_the_same_protocol_version():
    assert (protocol.PROTOCOL, protocol.VERSION) == (blender_exchange.PROTOCOL, blender_exchange.VERSION)


def test_the_addon_is_pure_bpy_and_standard_library():
    for path in sorted((ROOT / "graphseam_blender").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            for name in names:
                top = name.split(".")[0]
                assert top in sys.stdlib_module_names or top == "bpy" or top == "__future__", f"{path.name}: {name}"


def test_seam_pairs_map_onto_blender_edges_on_quads_and_ngons():
    edges = []
    for poly in POLYS:
        for k, a in enumerate(poly):
            b = poly[(k + 1) % len(poly)]
            if (min(a, b), max(a, b)) not in {(min(x, y), max(x, y)) for x, y in zip(edges[::2], edges[1::2])}:
                edges += [b, a] if k % 2 else [a, b]  # Blender stores either order
    n_edges = len(edges) // 2
    flags = [e % 3 == 0 for e in range(n_edges)]
    pairs = mapping.seam_pairs(edges, flags)
    assert all(pairs[i] < pairs[i + 1] for i in range(0, len(pairs), 2))
    back, unmatched = mapping.seam_flags(edges, pairs + [1, 15])  # 1-15 is no edge
    assert back == flags and unmatched == 1
    assert mapping.corner_order([0, 4, 8], [4, 4, 5]) == list(range(13))
    assert mapping.corner_order([5, 0], [3, 5]) == [5, 6, 7, 0, 1, 2, 3, 4]


def test_uv_islands_join_polygons_whose_shared_edge_agrees_in_uv():
    sizes, corners = [len(p) for p in POLYS], [v for p in POLYS for v in p]
    pos = np.asarray(_positions()).reshape(-1, 3)
    uv = [float(c) for v in corners for c in pos[v, :2]]  # one island: the UV is the position
    assert mapping.uv_islands(sizes, corners, uv) == (1, [0] * len(POLYS))
    # Move the top row (polygons 3..7) away: the edge row 5-6-7-8 becomes a seam.
    starts = mapping.polygon_starts(sizes)
    for p in range(3, len(POLYS)):
        for k in range(sizes[p]):
            uv[2 * (starts[p] + k)] += 10.0
    count, island = mapping.uv_islands(sizes, corners, uv)
    assert count == 2 and mapping.same_partition(island, [0, 0, 0, 1, 1, 1, 1, 1])
    assert not mapping.same_partition([0, 0, 1], [0, 1, 1]) and mapping.same_partition([3, 3, 1], [0, 0, 2])


def test_the_exchange_file_keeps_blenders_vertex_and_polygon_order(tmp_path):
    seams = [5, 6, 6, 7, 0, 1]  # two polygon edges and a pair with the loose vertex (no edge)
    ex = blender_exchange.read_exchange(write_doc(tmp_path, mesh_doc(seams)))
    assert ex.n_blender_vertices == 16 and ex.mesh.n_vertices == 15
    assert ex.blender_vertex.tolist() == list(range(1, 16))
    assert ex.triangle_polygon.tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 6, 7]
    np.testing.assert_array_equal(ex.mesh.vertices, np.asarray(_positions()).reshape(-1, 3)[1:])
    assert ex.pairs(ex.seams) == [5, 6, 6, 7] and ex.unmatched_seams == 1
    assert ex.mesh.n_polygon_edges == 22 and ex.mesh.n_edges == 22 + 6 + 2  # + the diagonals of 6 quads, 1 pentagon
    # Each triangle corner's value comes back at its polygon's corner: here the UV of a corner is its position.
    corner_uvs = ex.mesh.vertices[ex.mesh.faces][:, :, :2]
    per_corner, split = ex.corner_values(corner_uvs)
    expected = np.asarray(_positions()).reshape(-1, 3)[[v for p in POLYS for v in p], :2]
    np.testing.assert_array_equal(per_corner, expected)
    assert split == 0
    assert ex.polygon_values(np.arange(ex.mesh.n_faces)).tolist() == [0, 2, 4, 6, 8, 10, 12, 15]


def test_a_cut_through_a_polygon_is_counted(tmp_path):
    ex = blender_exchange.read_exchange(write_doc(tmp_path, mesh_doc()))
    corner_uvs = np.zeros((ex.mesh.n_faces, 3, 2))
    corner_uvs[1] = 1.0  # the second triangle of the first quad gets other UVs at the shared corners
    assert ex.corner_values(corner_uvs)[1] == 1


def _cli(capsys, *argv) -> tuple:
    code = cli_main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("change, problem", [
    (lambda d: d.update(version=99), "protocol version 99, but this graphseam speaks 1: update graphseam"),
    (lambda d: d.update(version=0), "update the Blender add-on"),
    (lambda d: d.update(protocol="other"), "not a graphseam-blender exchange file"),
    (lambda d: d.update(polygon_sizes=[4] * 7), "'polygon_sizes' add up to 28 corners, 'polygon_vertices' has 32"),
    (lambda d: d["polygon_vertices"].__setitem__(0, 99), "'polygon_vertices' holds a vertex index outside 0..15"),
    (lambda d: d["polygon_vertices"].__setitem__(1, 1), "a polygon repeats a vertex"),
    (lambda d: d.update(vertices=d["vertices"][:-1]), "'vertices' must hold three coordinates per vertex"),
    (lambda d: d.update(seams=[1, 2, 3]), "'seams' must hold vertex pairs"),
    (lambda d: d.update(polygon_sizes="4"), "exchange field 'polygon_sizes' must be a list"),
])
def test_bad_exchange_files_are_one_line_and_exit_2(tmp_path, capsys, change, problem):
    doc = mesh_doc()
    change(doc)
    path = write_doc(tmp_path, doc)
    code, out, err = _cli(capsys, "blender", "unwrap", "--mesh", str(path), "--json", str(tmp_path / "r.json"))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"graphseam blender: error: {path}: ") and problem in err, err
    assert not (tmp_path / "r.json").exists()


def test_unreadable_inputs_are_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "broken.json").write_text("{not json")
    for path in (tmp_path / "missing.json", tmp_path / "broken.json"):
        code, _, err = _cli(capsys, "blender", "unwrap", "--mesh", str(path), "--json", str(tmp_path / "r.json"))
        assert code == 2 and err.count("\n") == 1 and err.startswith(f"graphseam blender: error: {path}: ")
    code, _, err = _cli(capsys, "blender", "retrain", "--style-set", str(tmp_path / "empty"),
                        "--json", str(tmp_path / "r.json"))
    assert code == 2 and err.count("\n") == 1 and "has no labelled meshes to train on" in err


def test_unwrap_answers_per_polygon_corner_through_the_runner(tmp_path):
    executable = shlex.join(graphseam_argv())
    result = runner.run_action(executable, "unwrap", {"quality": "preview"}, mesh_doc([5, 6, 6, 7, 7, 8]))
    assert result["command"] == "unwrap" and result["mesh"]["polygons"] == len(POLYS)
    assert len(result["corner_uvs"]) == 2 * sum(len(p) for p in POLYS)
    assert result["seams"] == [5, 6, 6, 7, 7, 8] and result["shells"] == 2
    sizes, corners = [len(p) for p in POLYS], [v for p in POLYS for v in p]
    count, island = mapping.uv_islands(sizes, corners, result["corner_uvs"])
    assert count == 2 and mapping.same_partition(island, result["polygon_shell"])
    with pytest.raises(protocol.GraphSeamCallError, match=r"^graphseam blender: error: .*mesh.json: 'seams' must"):
        runner.run_action(executable, "unwrap", {}, mesh_doc([1, 2, 3]))


def test_add_saves_a_style_set_entry_with_the_seams(tmp_path):
    from core.data.style_set import StyleSet

    executable = shlex.join(graphseam_argv())
    options = {"style_set": str(tmp_path / "style"), "name": "grid piece"}
    result = runner.run_action(executable, "add", options, mesh_doc([5, 6, 6, 7, 7, 8]))
    assert result["entry"]["name"] == "grid_piece" and result["entry"]["seam_edges"] == 3
    mesh, labels = StyleSet(tmp_path / "style").load("grid_piece")
    # The entry's mesh has the used vertices in Blender's order (the loose vertex 0 dropped): ids shift by one.
    assert sorted((a + 1, b + 1) for a, b in mesh.edges[labels].tolist()) == [(5, 6), (6, 7), (7, 8)]


def test_runner_errors_are_one_line():
    with pytest.raises(protocol.GraphSeamCallError, match="graphseam executable 'no-such-graphseam' not found"):
        runner.run_action("no-such-graphseam", "unwrap", {}, mesh_doc())
    with pytest.raises(protocol.GraphSeamCallError, match="no graphseam executable is set"):
        runner.command_argv("  ")
    assert runner.error_line("warning: x\ngraphseam blender: error: bad\n\n", 2) == "graphseam blender: error: bad"
    assert runner.error_line("", 1) == "graphseam exited with status 1 and printed nothing"
    assert protocol.options_argv(min_shell_faces=25, model=None, replace=True, quick=False) == \
        ["--min-shell-faces", "25", "--replace"]
    with pytest.raises(protocol.GraphSeamCallError, match="update graphseam"):
        protocol.check_header({"protocol": protocol.PROTOCOL, "version": 0, "kind": "result"}, "result", "x")


def test_status_text_shows_the_epoch_and_what_is_left():
    class Run:
        seconds = 30.0
        progress = {"stage": "train", "done": 3, "total": 60, "metrics": {"loss": 0.25, "left_s": 90}}

    text = runner.status_text(Run(), width=8)
    assert text == "GraphSeam retrain [##------] epoch 3/60 | loss 0.250 | at most 90 s left"
    Run.progress = {"stage": "load", "done": 0, "total": 2}
    assert runner.status_text(Run()).startswith("GraphSeam retrain: loading the style set")


def test_the_addon_zip_holds_the_package_with_bl_info(tmp_path, capsys):
    out = tmp_path / "graphseam.zip"
    code, printed, _ = _cli(capsys, "blender-addon", "--out", str(out), "--executable", "/opt/gs/bin/graphseam")
    assert code == 0 and str(out) in printed
    with zipfile.ZipFile(out) as z:
        names = z.namelist()
        init = z.read("graphseam_blender/__init__.py").decode()
        defaults = json.loads(z.read("graphseam_blender/defaults.json"))
    expected = {f"graphseam_blender/{p.name}" for p in (ROOT / "graphseam_blender").glob("*.py")}
    assert set(names) == expected | {"graphseam_blender/defaults.json"}
    assert defaults == {"executable": "/opt/gs/bin/graphseam"}
    info = next(n for n in ast.parse(init).body if isinstance(n, ast.Assign) and n.targets[0].id == "bl_info")
    bl_info = ast.literal_eval(info.value)
    assert bl_info["name"] == "GraphSeam" and bl_info["blender"] >= (4, 2, 0)
    code, _, err = _cli(capsys, "blender-addon", "--out", str(tmp_path / "addon.tar"))
    assert code == 2 and err == f"graphseam blender-addon: error: {tmp_path / 'addon.tar'}: the add-on must be " \
                                "written as a .zip file\n"
