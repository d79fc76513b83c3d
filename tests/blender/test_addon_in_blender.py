"""The add-on in a real (headless) Blender: the ``bpy`` pip package in its own venv (numpy<2), driven by driver.py.

One Blender run installs the zip built by ``graphseam blender-addon``, imports real meshes from ../shared/data (quads:
MakeHuman's female1605; triangles, quads and pentagons: Keenan Crane's spot control mesh), calls the operators and
records what Blender ends with. Here, in the project's own Python, core.pipeline computes the same things for the
same mesh (built from Blender's own vertex and polygon lists) and the two must agree.
"""

import json
import os
import shlex
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from graphseam_blender import mapping
from tests.blender.conftest import ROOT, graphseam_argv
from tests.conftest import require_data

pytestmark = [pytest.mark.slow, pytest.mark.data]

QUADS = ("makehuman", "proxymeshes", "female1605.obj")
NGONS = ("keenan_crane", "spot_control_mesh.obj")
BAD_MODEL = "/nonexistent/graphseam-model"


def _plan(tmp_path, addon_zip) -> dict:
    model = {"use_model_settings": True}
    return {
        "zip": str(addon_zip), "executable": shlex.join(graphseam_argv()), "style_set": str(tmp_path / "style_set"),
        "meshes": [
            {"path": str(require_data(*QUADS)), "name": "female1605", "steps": [
                {"op": "predict_seams", "settings": model},
                {"op": "predict_seams", "settings": {"threshold": 0.15}, "edit_mode": True},
                {"op": "unwrap", "args": {"method": "GRAPHSEAM"}},
                {"op": "unwrap", "args": {"method": "BLENDER"}}]},
            {"path": str(require_data(*NGONS)), "name": "spot_control", "steps": [
                {"op": "predict_seams", "settings": model},
                {"op": "unwrap", "settings": {"unwrap_method": "GRAPHSEAM"}},
                {"op": "add_to_style_set", "args": {"name": "spot_from_blender"}},
                {"op": "check_executable"},
                {"op": "predict_seams", "prefs": {"model_dir": BAD_MODEL}},
                {"op": "predict_seams", "prefs": {"executable": "graphseam-not-installed-here"}}]}],
        "retrain": {"max_epochs": 1},
    }


@pytest.fixture(scope="module")
def blender_run(blender_python, addon_zip, tmp_path_factory):
    """The driver's record of the whole run, and what Blender printed."""
    tmp = tmp_path_factory.mktemp("blender")
    plan = _plan(tmp, addon_zip)
    (tmp / "plan.json").write_text(json.dumps(plan))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(BLENDER_USER_SCRIPTS=str(tmp / "scripts"), BLENDER_USER_CONFIG=str(tmp / "config"),
               GRAPHSEAM_HOME=str(tmp / "home"))
    proc = subprocess.run([str(blender_python), str(ROOT / "tests" / "blender" / "driver.py"), str(tmp / "plan.json"),
                           str(tmp / "out.json")], capture_output=True, text=True, env=env, cwd=tmp, timeout=900)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    out = json.loads((tmp / "out.json").read_text())
    out["printed"] = proc.stdout + proc.stderr
    steps = [f"{m['name']}.{s['op']} {s['seconds']:.1f}" for m in out["meshes"] for s in m["steps"]]
    print(f"Blender run: {', '.join(steps)}, retrain {out['retrain']['seconds']:.1f} s")
    out["plan"] = plan
    return out


@pytest.fixture(scope="module")
def model():
    from core.learn.checkpoint import load_model
    from core.resources import bundled_model_dir

    return load_model(bundled_model_dir())


def graphseam_mesh(raw: dict):
    """The triangle mesh GraphSeam makes of Blender's vertex and polygon lists (its loaders' triangulation)."""
    from core.io.polygons import triangulate_polygons

    sizes = raw["polygon_sizes"]
    starts = mapping.polygon_starts(sizes)
    polys = [raw["polygon_vertices"][s:s + n] for s, n in zip(starts, sizes)]
    mesh = triangulate_polygons("blender", np.asarray(raw["vertices"], dtype=np.float64).reshape(-1, 3),
                                np.zeros((0, 2)), polys, [None] * len(polys), [0] * len(polys), ("blender",))
    assert np.array_equal(mesh.metadata["source_vertex_ids"], np.arange(len(raw["vertices"]) // 3))
    return mesh


def blender_pairs(raw: dict, edges) -> set:
    ev = raw["edges"]
    return {tuple(sorted((ev[2 * e], ev[2 * e + 1]))) for e in edges}


def mask_of(mesh, pairs: set) -> np.ndarray:
    from core.mesh import edge_ids

    ids = edge_ids(mesh, np.asarray(sorted(pairs), dtype=np.int64).reshape(-1, 2))
    assert (ids >= 0).all()
    seams = np.zeros(mesh.n_edges, dtype=bool)
    seams[ids] = True
    return seams


def polygon_of_triangles(raw: dict) -> np.ndarray:
    return np.repeat(np.arange(len(raw["polygon_sizes"])), np.asarray(raw["polygon_sizes"]) - 2)


def record(blender_run, name: str) -> dict:
    return next(m for m in blender_run["meshes"] if m["name"] == name)


def test_the_zip_installs_the_operators_and_both_sidebar_panels(blender_run):
    install = blender_run["install"]
    assert blender_run["blender"].startswith("4.2")
    assert install["operators"] == ["add_to_style_set", "cancel_retrain", "check_executable", "predict_seams",
                                    "retrain", "unwrap"]
    assert install["panels"] == ["GRAPHSEAM_PT_uv", "GRAPHSEAM_PT_view3d"]
    # The sidebar has the three post-processing sliders and the four actions; the preferences the three paths.
    panel = install["drawn"]["panel"]
    props = [name for kind, name in panel if kind == "prop"]
    assert {"threshold", "skeleton_distance", "min_shell_faces", "use_model_settings", "unwrap_method"} <= set(props)
    assert [name for kind, name in panel if kind == "operator"] == [
        "graphseam.predict_seams", "graphseam.unwrap", "graphseam.add_to_style_set", "graphseam.retrain"]
    assert install["drawn"]["preferences"] == [["prop", "executable"], ["operator", "graphseam.check_executable"],
                                               ["prop", "model_dir"], ["prop", "style_set_dir"]]
    # Blender runs the add-on installed from the zip, not the checkout's package.
    assert install["addon_file"] == str(Path(blender_run["plan"]["style_set"]).parent / "scripts" / "addons" /
                                        "graphseam_blender" / "__init__.py")


@pytest.mark.parametrize("name, path", [("female1605", QUADS), ("spot_control", NGONS)])
def test_vertex_edge_and_polygon_order_are_kept(blender_run, name, path):
    rec = record(blender_run, name)
    assert rec["before"] == rec["after"]
    raw = rec["after"]
    sizes = set(raw["polygon_sizes"])
    assert sizes == ({4} if name == "female1605" else {3, 4, 5})
    # GraphSeam's mesh of it has exactly Blender's edges (plus the triangulation diagonals, which are never seams).
    mesh = graphseam_mesh(raw)
    assert mesh.n_polygon_edges == len(raw["edges"]) // 2
    polygon_edges = {tuple(e) for e in mesh.edges[~mesh.diagonal_edges].tolist()}
    assert polygon_edges == blender_pairs(raw, range(len(raw["edges"]) // 2))


def _expected_seams(model, mesh, step: dict, probabilities) -> tuple:
    """GraphSeam's seams for a step's settings (the model's on the first call; its probabilities after that)."""
    from core import pipeline
    from core.seams.tuning import params_for

    params = params_for(model)
    if not step["use_model_settings"]:
        t, d, m = step["sliders"]
        params = replace(params, threshold=round(t, 6), skeleton_distance=d, min_shell_faces=m)
    source = {"model": model} if probabilities is None else {"probabilities": probabilities}
    result = pipeline.run(mesh, **source, params=params, unwrap_map=False)
    return {tuple(e) for e in mesh.edges[result.seams].tolist()}, result.probabilities


@pytest.mark.parametrize("name", ["female1605", "spot_control"])
def test_blenders_seams_are_graphseams_seams_for_the_same_settings(blender_run, model, name):
    from core.seams.tuning import params_for

    rec = record(blender_run, name)
    raw, mesh = rec["after"], graphseam_mesh(rec["after"])
    plan = next(m for m in blender_run["plan"]["meshes"] if m["name"] == name)
    predicted = [(s, p) for s, p in zip(rec["steps"], plan["steps"]) if s["op"] == "predict_seams" and "prefs" not in p]
    probabilities = None
    for step, _ in predicted:
        assert step["outcome"] == ["FINISHED"], step["message"]
        expected, probabilities = _expected_seams(model, mesh, step, probabilities)
        assert blender_pairs(raw, step["seams"]) == expected
        assert "seam edges" in step["message"] and "Error" not in step["message"]
    first = predicted[0][0]
    assert first["use_model_settings"]
    tuned = params_for(model)
    assert first["sliders"] == [pytest.approx(tuned.threshold), tuned.skeleton_distance, tuned.min_shell_faces]
    if name == "female1605":
        # Re-running with a lower threshold (from edit mode) replaced the seams with the new ones.
        second = predicted[1][0]
        assert not second["use_model_settings"] and second["mode_after"] == "EDIT"
        assert second["sliders"][0] == pytest.approx(0.15) and set(second["seams"]) != set(first["seams"])


def _expected_corner_uvs(raw, mesh, corner_uvs) -> tuple:
    """GraphSeam's triangle-corner UVs per Blender polygon corner, and which polygons they fit (their triangles
    agree at every shared corner; a cut added through a diagonal cannot be held by one polygon)."""
    tri_polygon = polygon_of_triangles(raw)
    starts = mapping.polygon_starts(raw["polygon_sizes"])
    out = np.full((len(raw["polygon_vertices"]), 2), np.nan)
    fits = np.ones(len(starts), dtype=bool)
    for t, p in enumerate(tri_polygon.tolist()):
        n = raw["polygon_sizes"][p]
        corners = raw["polygon_vertices"][starts[p]:starts[p] + n]
        for c, v in enumerate(mesh.faces[t].tolist()):
            k = starts[p] + corners.index(v)
            if not np.isnan(out[k, 0]) and np.abs(out[k] - corner_uvs[t, c]).max() > 1e-9:
                fits[p] = False
            out[k] = corner_uvs[t, c]
    return out, fits


def test_the_uv_map_blender_ends_with_has_graphseams_shells(blender_run):
    from core import pipeline

    for name in ("female1605", "spot_control"):
        rec = record(blender_run, name)
        raw, mesh = rec["after"], graphseam_mesh(rec["after"])
        index = [i for i, s in enumerate(rec["steps"]) if s["op"] == "unwrap"][0]
        step, seams_before = rec["steps"][index], rec["steps"][index - 1]["seams"]
        assert step["outcome"] == ["FINISHED"] and step["seams"] == seams_before, "unwrapping must not touch seams"
        result = pipeline.run(mesh, seams=mask_of(mesh, blender_pairs(raw, seams_before)))
        uv = np.asarray(step["uv"]).reshape(-1, 2)
        assert uv.min() >= -1e-6 and uv.max() <= 1 + 1e-6, "GraphSeam's map is packed into the unit square"
        assert step["uv_layer"] == "UVMap" and f"{result.unwrap.report['shells']} shells" in step["message"]
        # A polygon holds one UV per corner: where the unwrap added a cut through a polygon (along a triangulation
        # diagonal), that polygon cannot hold both sides, and the add-on says so. Every other polygon corner has
        # exactly GraphSeam's UV, and those polygons fall into Blender's UV islands exactly as into its shells.
        expected, fits = _expected_corner_uvs(raw, mesh, result.unwrap.corner_uvs)
        corner_fits = np.repeat(fits, raw["polygon_sizes"])
        np.testing.assert_allclose(uv[corner_fits], expected[corner_fits], atol=2e-6)
        assert fits.mean() > 0.8
        count, islands = mapping.uv_islands(raw["polygon_sizes"], raw["polygon_vertices"], step["uv"])
        shells = result.unwrap.shell_of_face[np.r_[0, np.cumsum(np.asarray(raw["polygon_sizes"]) - 2)[:-1]]]
        assert mapping.same_partition(np.asarray(islands)[fits].tolist(), shells[fits].tolist())
        if fits.all():
            assert count == result.unwrap.report["shells"]
        else:
            assert f"{name}: {int((~fits).sum())} polygon(s) hold a cut the unwrap added" in blender_run["printed"]


def test_blenders_own_unwrap_gives_the_shells_of_the_marked_seams(blender_run):
    from core.mesh import shell_labels

    rec = record(blender_run, "female1605")
    raw, mesh = rec["after"], graphseam_mesh(rec["after"])
    step = next(s for s in rec["steps"] if s["op"] == "unwrap" and s["message"].startswith("Blender"))
    count, shells = shell_labels(mesh, mask_of(mesh, blender_pairs(raw, step["seams"])))
    islands_count, islands = mapping.uv_islands(raw["polygon_sizes"], raw["polygon_vertices"], step["uv"])
    assert islands_count == count
    assert mapping.same_partition(islands, shells[np.r_[0, np.cumsum(np.asarray(raw["polygon_sizes"]) - 2)[:-1]]])


def test_add_to_style_set_writes_an_entry_the_style_set_reads_back_with_blenders_seams(blender_run):
    from core.data.style_set import StyleSet

    rec = record(blender_run, "spot_control")
    raw = rec["after"]
    step = next(s for s in rec["steps"] if s["op"] == "add_to_style_set")
    assert step["outcome"] == ["FINISHED"] and "spot_from_blender" in step["message"]
    style = StyleSet(blender_run["plan"]["style_set"])
    assert style.names() == ["spot_from_blender"]
    mesh, labels = style.load("spot_from_blender")
    assert labels.sum() == len(step["seams"]) > 0
    np.testing.assert_allclose(mesh.vertices, np.asarray(raw["vertices"]).reshape(-1, 3), atol=1e-6)
    assert {tuple(e) for e in mesh.edges[labels].tolist()} == blender_pairs(raw, step["seams"])


def test_retrain_trains_on_the_style_set_with_progress_and_makes_the_model_active(blender_run):
    from core.data.style_set import StyleSet

    retrain = blender_run["retrain"]
    assert retrain["outcome"] == ["FINISHED"], retrain["message"]
    style = StyleSet(blender_run["plan"]["style_set"])
    active = style.active_model
    assert active is not None and [m.name for m in style.models()] == [active.name]
    assert [os.path.basename(m) for m in active.metadata["style_set_meshes"]] == ["spot_from_blender.obj"]
    assert active.name in retrain["message"] and "active model" in retrain["message"]
    assert "GraphSeam retrain [####################] epoch 1/1" in blender_run["printed"]


def test_bad_input_is_one_line_in_blenders_report_and_no_traceback(blender_run):
    rec = record(blender_run, "spot_control")
    check, bad_model, no_executable = rec["steps"][3:]
    assert check["outcome"] == ["FINISHED"] and "Info: graphseam 0.1.0 (protocol 1); bundled model: " in \
        blender_run["printed"]
    for step in (bad_model, no_executable):
        assert step["outcome"] == ["CANCELLED"]
        assert step["seams"] == rec["steps"][0]["seams"], "a failed run leaves the seams as they were"
    assert bad_model["error"] == f"Error: graphseam blender: error: {BAD_MODEL}: model folder not found"
    assert no_executable["error"].startswith("Error: graphseam executable 'graphseam-not-installed-here' not found: "
                                             "set it in Edit > Preferences > Add-ons > GraphSeam")
    assert "\n" not in no_executable["error"] and "Traceback" not in blender_run["printed"]
