import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from core.errors import GraphSeamError, MeshError
from core.mesh import Mesh, edge_ids, shell_labels
from core.uv.unwrap import REPORT_KEYS, UnwrapOptions, unwrap
from tests.conftest import require_data
from tests.core.learning_meshes import uv_cube
from tests.core.uv.test_cut import grid
from tests.core.uv.test_robust import NUMERIC

ROOT = Path(__file__).resolve().parents[3]
CLI = [sys.executable, "-c", "import sys; from core.cli import main; sys.exit(main())"]


def _valid(mesh, r, quality="final"):
    assert r.corner_uvs.shape == (mesh.n_faces, 3, 2)
    assert np.isfinite(r.corner_uvs).all()
    assert r.corner_uvs.min() >= 0 and r.corner_uvs.max() <= 1
    assert r.report["flips"] == 0 and not r.flipped.any()
    assert set(REPORT_KEYS) <= set(r.report) and set(r.report) - set(REPORT_KEYS) == {"global"}
    assert np.isfinite([r.report[k] for k in NUMERIC]).all()
    assert isinstance(r.report["warnings"], list) and isinstance(r.report["fallback_shells"], list)
    assert r.report["shells"] == shell_labels(mesh, r.seams_used)[0]
    assert np.isfinite(r.face_ratio).all()
    json.dumps(r.report)


def _sphere():
    s = trimesh.creation.icosphere(2)
    return Mesh(s.vertices, s.faces, name="sphere")


def test_closed_sphere_without_seams():
    m = _sphere()
    r = unwrap(m, np.zeros(m.n_edges, bool), UnwrapOptions(max_distortion=None))
    _valid(m, r)
    assert r.report["shells"] == 1 and r.report["added_cut_edges"] == 2
    assert r.seams_used.sum() == 2
    assert [c["kind"] for c in r.report["added_cuts"]] == ["disc"] and len(r.added_cuts["disc"]) == 2
    # With the default distortion bound the closing cut grows until the shell is within it.
    bounded = unwrap(m, np.zeros(m.n_edges, bool))
    _valid(m, bounded)
    assert bounded.report["shells_over_bound"] == 0 and bounded.report["shells"] == 1
    assert bounded.report["area_distortion"] <= bounded.report["max_distortion"]


def test_every_edge_a_seam_gives_one_triangle_shells():
    m = _sphere()
    r = unwrap(m, np.ones(m.n_edges, bool), UnwrapOptions(quality="final"))
    _valid(m, r)
    assert r.report["shells"] == m.n_faces
    # A lone triangle flattens isometrically.
    assert r.report["area_distortion"] < 1e-9 and r.report["angle_distortion"] < 1e-9


def test_open_mesh_several_components_and_lone_seams():
    g = grid(5)
    v2 = g.vertices + [3, 0, 0.5]
    m = Mesh(np.r_[g.vertices, v2], np.r_[g.faces, g.faces + g.n_vertices], name="two grids")
    seams = np.zeros(m.n_edges, bool)
    seams[edge_ids(m, np.array([[7, 13]]))[0]] = True  # a lone interior edge: cuts nothing
    r = unwrap(m, seams)
    _valid(m, r)
    assert r.report["shells"] == 2 and not r.seams_used.any() and r.report["added_cut_edges"] == 0
    assert r.report["area_distortion"] < 1e-6


def test_zero_area_faces_give_a_valid_map():
    g = grid(4)
    v = g.vertices.copy()
    v[6] = 0.5 * (v[0] + v[1])
    m = Mesh(v, g.faces, name="degenerate")
    r = unwrap(m, np.zeros(m.n_edges, bool))
    _valid(m, r)


def test_torus_gets_handle_cuts():
    t = trimesh.creation.torus(1.0, 0.3, 24, 12)
    m = Mesh(t.vertices, t.faces, name="torus")
    r = unwrap(m, np.zeros(m.n_edges, bool), UnwrapOptions(quality="preview"))
    _valid(m, r, "preview")
    assert r.report["added_cut_edges"] == 38
    assert np.array_equal(np.flatnonzero(r.seams_used), r.added_cut_edges)


def test_wrong_inputs_are_clear_errors():
    cube = uv_cube(2)
    with pytest.raises(ValueError, match="shape"):
        unwrap(cube, np.zeros(3, bool))
    with pytest.raises(GraphSeamError, match="quality"):
        UnwrapOptions(quality="best")
    bad = Mesh(np.full((3, 3), np.nan), np.array([[0, 1, 2]]), name="nan")
    with pytest.raises(MeshError, match="nan: vertex positions"):
        unwrap(bad, np.zeros(bad.n_edges, bool))
    assert UnwrapOptions.from_dict(UnwrapOptions(pack=False).to_dict()) == UnwrapOptions(pack=False)


def test_cube_charts_are_isometric_and_keep_the_seams():
    cube = uv_cube(3)
    r = unwrap(cube, cube.uv_seams)
    _valid(cube, r)
    assert r.report["shells"] == 6
    assert np.array_equal(r.seams_used, cube.uv_seams)
    assert r.report["area_distortion"] < 1e-6 and r.report["angle_distortion"] < 1e-6
    assert r.face_ratio == pytest.approx(np.ones(cube.n_faces))


def test_artist_body_final_has_no_flips(mh_body):
    r = unwrap(mh_body, mh_body.uv_seams)
    _valid(mh_body, r)
    assert r.report["shells"] == 9
    assert r.report["area_distortion"] < 0.2


def test_cli_from_uv_and_seams_file(tmp_path):
    src = require_data("keenan_crane", "spot_triangulated.obj")
    out, rep = tmp_path / "spot.obj", tmp_path / "spot.json"
    cmd = CLI + ["unwrap", str(src), "--from-uv", "--quality", "preview",
           "--out", str(out), "--report", str(rep)]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    report = json.loads(rep.read_text())
    assert report["flips"] == 0 and report["shells"] == 13
    from core.io import load_mesh
    a, b = load_mesh(src), load_mesh(out)
    assert np.array_equal(a.uv_seams, b.uv_seams)
    # --seams with probabilities over the canonical edges, checked against `edges`.
    cube = uv_cube(4)
    from core.io.obj import write_obj
    write_obj(tmp_path / "cube.obj", cube)
    cube = load_mesh(tmp_path / "cube.obj")
    np.savez(tmp_path / "p.npz", probabilities=cube.uv_seams * 0.9, edges=cube.edges)
    res = subprocess.run(CLI + ["unwrap", str(tmp_path / "cube.obj"), "--seams",
                          str(tmp_path / "p.npz"), "--out", str(tmp_path / "cube.glb")],
                         cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    assert "6 shells, 0 flips" in res.stdout
    np.savez(tmp_path / "bad.npz", seams=np.zeros(5, bool))
    res = subprocess.run(CLI + ["unwrap", str(tmp_path / "cube.obj"), "--seams",
                          str(tmp_path / "bad.npz"), "--out", str(tmp_path / "x.obj")],
                         cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert res.returncode == 2 and "bad.npz" in res.stderr and "shape (5,)" in res.stderr


def test_cli_model_path_runs_prediction_then_postprocess(tmp_path):
    """Wiring only: an untrained model gives arbitrary probabilities; the map must still be valid."""
    import torch
    from core.learn.checkpoint import save_model
    from core.cli import main as cli_main
    from core.learn.config import FeatureConfig, ModelConfig
    from core.io.obj import write_obj
    from core.learn.models import build_model
    torch.manual_seed(0)
    model = build_model(FeatureConfig(vertex=("position", "normal"), edge=("dihedral",)),
                        ModelConfig(arch="gcn", hidden=8))
    save_model(tmp_path / "m", model)
    write_obj(tmp_path / "cube.obj", uv_cube(3))
    code = cli_main(["unwrap", str(tmp_path / "cube.obj"), "--model", str(tmp_path / "m"), "--threshold", "0.5",
                     "--quality", "preview", "--out", str(tmp_path / "o.obj"), "--report", str(tmp_path / "r.json")])
    assert code == 0
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["flips"] == 0 and "predict" in rep["seconds"] and rep["postprocess"]["threshold"] == 0.5


def test_closed_character_without_seams_flattens_without_flips():
    from core.data.demo import demo_character

    mesh = demo_character(0)
    result = unwrap(mesh, np.zeros(mesh.n_edges, dtype=bool), UnwrapOptions(quality="final"))
    assert result.report["flips"] == 0 and not result.flipped.any()
    assert result.report["shells"] == 1 and np.isfinite(result.corner_uvs).all()
    # The two-edge closing cut lets LSCM shrink most of the body to nothing; that map must count as folded
    # (against each face's own 3D area once the shell is scaled) so relief and distortion cuts open it: area
    # distortion 0.32 with relief cuts alone, was 1.64.
    assert result.report["area_distortion"] < 0.6 and result.report["added_cut_edges"] > 2


def test_closed_body_without_seams_and_without_bound_has_no_flips(mh_body):
    """The whole MakeHuman body opened only by the minimal two-edge cut folds when flattened by LSCM (an untrained
    model predicts no seams); unwrap returns a map without flips and says how it got there."""
    # Without the distortion bound (which would split the body where slits do not relieve it enough): LSCM folds,
    # the Tutte start squeezes faces to almost nothing, SLIM from it unfolds every one. The map is valid but far
    # from isometric, and the report says so.
    result = unwrap(mh_body, np.zeros(mh_body.n_edges, dtype=bool), UnwrapOptions(max_distortion=None))
    assert result.report["flips"] == 0 and not result.flipped.any()
    assert result.report["shells"] == 1
    assert result.seams_used[result.added_cut_edges].all()
    fb = result.report["fallback_shells"]
    assert "relief" in result.added_cuts or (fb and fb[0]["method"] == "tutte+slim")
    assert any("distortion" in w for w in result.report["warnings"])
    assert np.isfinite(result.corner_uvs).all()
