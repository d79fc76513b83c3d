import json

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings, strategies as st

from core.errors import GraphSeamError, MeshError
from core.uv.export import export_uv_map, write_report
from core.io import load_mesh
from core.mesh import Mesh, shell_labels
from core.uv.unwrap import UnwrapOptions, unwrap
from tests.core.learning_meshes import uv_cube


def test_obj_and_glb_reload_with_the_same_seams_and_shells(tmp_path):
    cube = uv_cube(3)
    r = unwrap(cube, cube.uv_seams)
    for name in ("cube.obj", "cube.glb"):
        export_uv_map(tmp_path / name, cube, r)
        back = load_mesh(tmp_path / name)
        assert back.n_faces == cube.n_faces
        # glTF may renumber vertices; compare seams through positions of seam edge endpoints.
        key = lambda m, s: sorted(tuple(sorted(map(tuple, np.round(m.vertices[e], 6).tolist())))
                                  for e in m.edges[s])
        assert key(back, back.uv_seams) == key(cube, r.seams_used)
        assert shell_labels(back, back.uv_seams)[0] == r.report["shells"]
        assert np.abs(back.corner_uvs.min()) >= 0 and back.corner_uvs.max() <= 1 + 1e-6


def test_obj_text_has_vt_and_face_vt_indices(tmp_path):
    cube = uv_cube(2)
    r = unwrap(cube, cube.uv_seams, UnwrapOptions(quality="preview"))
    export_uv_map(tmp_path / "c.obj", cube, r)
    text = (tmp_path / "c.obj").read_text()
    assert "\nvt " in text
    face = next(l for l in text.splitlines() if l.startswith("f "))
    assert all("/" in tok for tok in face.split()[1:])
    # One vt per (vertex, shell) corner group: the 6 sides of a 2x2 cube have 6 * 9 UV vertices.
    assert sum(1 for l in text.splitlines() if l.startswith("vt ")) == 54


def test_bad_export_targets(tmp_path):
    cube = uv_cube(2)
    r = unwrap(cube, cube.uv_seams, UnwrapOptions(quality="preview"))
    with pytest.raises(MeshError, match="x.fbx"):
        export_uv_map(tmp_path / "x.fbx", cube, r)
    from dataclasses import replace
    bad = replace(r, corner_uvs=np.full_like(r.corner_uvs, np.nan))
    with pytest.raises(GraphSeamError, match="NaN"):
        export_uv_map(tmp_path / "x.obj", cube, bad)
    assert not (tmp_path / "x.obj").exists()


def test_write_report_is_plain_json(tmp_path):
    rep = {"a": np.float64(1.5), "b": np.int64(3), "c": np.array([1, 2]), "d": float("inf"), "e": None,
           "f": {"g": np.bool_(True)}}
    write_report(tmp_path / "r.json", rep)
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": 1.5, "b": 3, "c": [1, 2], "d": None, "e": None,
                                                              "f": {"g": True}}


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), frac=st.floats(0.0, 0.4))
def test_property_export_reload_same_seams_and_no_flips(tmp_path_factory, seed, frac):
    s = trimesh.creation.icosphere(1)
    m = Mesh(s.vertices, s.faces, name="sphere")
    rng = np.random.default_rng(seed)
    seams = (rng.random(m.n_edges) < frac) & m.topology.interior
    r = unwrap(m, seams, UnwrapOptions(quality="final", slim_iterations=4))
    assert r.report["flips"] == 0 and np.isfinite(r.corner_uvs).all()
    path = tmp_path_factory.mktemp("rt") / "s.obj"
    export_uv_map(path, m, r)
    back = load_mesh(path)
    assert np.array_equal(back.faces, m.faces)
    assert np.array_equal(back.uv_seams, r.seams_used)
    from core.uv.distortion import face_distortion
    assert not face_distortion(back, back.corner_uvs, shell_labels(back, back.uv_seams)[1])["flipped"].any()


# --- the artist's polygons -----------------------------------------------------------------------------------------

def _polygon_file(tmp_path):
    from tests.core.io.test_obj_polygons import grid_polygons, obj

    positions, polygons, corners, uvs = grid_polygons(4)
    path = tmp_path / "grid.obj"
    path.write_text(obj(positions, corners, uvs))
    return path, polygons


def _face_sizes(path) -> list[int]:
    return sorted(len(line.split()) - 1 for line in path.read_text().splitlines() if line.startswith("f "))


def test_obj_export_keeps_quads_and_ngons(tmp_path):
    from core.io.polygons import mesh_polygons

    path, polygons = _polygon_file(tmp_path)
    mesh = load_mesh(path)
    r = unwrap(mesh, mesh.uv_seams, UnwrapOptions(quality="preview"))
    assert r.report["flips"] == 0 and r.report["shells"] == 2
    assert not (r.seams_used & mesh.diagonal_edges).any()
    export_uv_map(tmp_path / "out.obj", mesh, r)
    assert _face_sizes(tmp_path / "out.obj") == sorted(len(p) for p in polygons)
    back = load_mesh(tmp_path / "out.obj")
    assert np.array_equal(back.faces, mesh.faces)
    assert [c.tolist() for c in np.split(*mesh_polygons(back)[1:])] == \
        [c.tolist() for c in np.split(*mesh_polygons(mesh)[1:])]
    assert np.array_equal(back.uv_seams, r.seams_used)
    assert shell_labels(back, back.uv_seams)[0] == r.report["shells"]
    # --triangulate and glTF: triangles.
    export_uv_map(tmp_path / "tri.obj", mesh, r, triangulate=True)
    assert _face_sizes(tmp_path / "tri.obj") == [3] * mesh.n_faces
    export_uv_map(tmp_path / "out.glb", mesh, r)
    assert load_mesh(tmp_path / "out.glb").n_faces == mesh.n_faces


def test_cli_unwrap_triangulate_flag(tmp_path):
    from core.cli import main

    path, polygons = _polygon_file(tmp_path)
    assert main(["--quiet", "unwrap", str(path), "--from-uv", "--quality", "preview",
                 "--out", str(tmp_path / "poly.obj")]) == 0
    assert main(["--quiet", "unwrap", str(path), "--from-uv", "--quality", "preview", "--triangulate",
                 "--out", str(tmp_path / "tri.obj"), "--report", str(tmp_path / "r.json")]) == 0
    assert _face_sizes(tmp_path / "poly.obj") == sorted(len(p) for p in polygons)
    assert set(_face_sizes(tmp_path / "tri.obj")) == {3}
    assert json.loads((tmp_path / "r.json").read_text())["shells"] == 2


@pytest.mark.data
def test_female_generic_unwrap_export_keeps_the_quads(tmp_path):
    from core.io.polygons import mesh_polygons
    from tests.conftest import require_data

    mesh = load_mesh(require_data("makehuman", "proxymeshes", "female_generic.obj"))
    r = unwrap(mesh, mesh.uv_seams, UnwrapOptions(quality="preview"))
    export_uv_map(tmp_path / "female.obj", mesh, r)
    back = load_mesh(tmp_path / "female.obj")
    sizes = np.diff(mesh_polygons(back)[2])
    # The unwrap's extra cuts (distortion, discs) run along polygon edges only, so every quad stays a quad.
    assert len(r.added_cut_edges) and not (r.seams_used & mesh.diagonal_edges).any()
    assert int((sizes == 4).sum()) == 13866 and not (sizes == 3).any()
    assert np.array_equal(back.faces, mesh.faces)
    assert np.array_equal(back.uv_seams, r.seams_used)
    assert shell_labels(back, back.uv_seams)[0] == r.report["shells"]
