import json

import numpy as np
import pytest

from core.cli import main as cli_main
from core.data.family import BodyFamily, FamilyError, _ages, macro_weights, parse_target, sample_bodies
from core.io.obj import mesh_obj_text
from core.io.polygons import polygons_from_triangles
from core.io import load_mesh
from core.mesh import Mesh, shell_labels
from tests.conftest import require_data


def mh_paths():
    base = require_data("makehuman", "base", "base.obj")
    targets = require_data("makehuman", "targets")
    return base, targets


def test_age_and_level_weights_are_partitions_of_unity():
    for a in np.linspace(0.0, 1.0, 41):
        w = _ages(float(a))
        assert min(w.values()) >= 0
        assert sum(w.values()) == pytest.approx(1.0, abs=1e-3)
    assert _ages(0.5) == {"baby": 0.0, "child": 0.0, "young": 1.0, "old": 0.0}
    assert _ages(1.0)["old"] == 1.0


def test_macro_weights_exact():
    w = macro_weights({"gender": 1.0, "age": 0.5, "muscle": 0.5, "weight": 0.5, "height": 0.5,
                       "proportions": 0.5, "race": [0.0, 0.0, 1.0]})
    assert w == {"macrodetails/caucasian-male-young.target": 1.0,
                 "macrodetails/universal-male-young-averagemuscle-averageweight.target": 1.0}
    w = macro_weights({"gender": 0.25, "age": 0.75, "muscle": 1.0, "weight": 0.0, "height": 1.0,
                       "proportions": 0.0, "race": [0.5, 0.5, 0.0]})
    assert w["macrodetails/african-male-old.target"] == pytest.approx(0.5 * 0.25 * 0.5)
    assert w["macrodetails/height/female-young-maxmuscle-minweight-maxheight.target"] == pytest.approx(0.75 * 0.5)
    universal = sum(v for k, v in w.items() if "universal" in k)
    assert universal == pytest.approx(1.0)


def test_parse_target(tmp_path):
    p = tmp_path / "t.target"
    p.write_text("# comment\n3 0.5 -1 2\n\n7 0 0 1e-3\n")
    rows, offsets = parse_target(p)
    assert rows.tolist() == [3, 7]
    assert offsets.tolist() == [[0.5, -1.0, 2.0], [0.0, 0.0, 1e-3]]
    p.write_text("3 0.5 x\n")
    with pytest.raises(FamilyError, match="t.target"):
        parse_target(p)


def test_folder_without_targets_is_a_clear_error(tmp_path):
    base, _ = mh_paths()
    with pytest.raises(FamilyError, match="no MakeHuman .target files"):
        BodyFamily(base, tmp_path)
    (tmp_path / "nose").mkdir()
    (tmp_path / "nose" / "x.target").write_text("0 0 0 0\n")
    with pytest.raises(FamilyError, match="missing macro targets"):
        BodyFamily(base, tmp_path)
    with pytest.raises(FamilyError, match="not found"):
        BodyFamily(base, tmp_path / "nowhere")


def test_bodies_keep_topology_and_seams_and_differ(mh_body):
    base, targets = mh_paths()
    bodies = sample_bodies(base, targets, 3, seed=11)
    for b in bodies:
        assert np.array_equal(b.faces, mh_body.faces)
        assert np.array_equal(b.corner_uvs, mh_body.corner_uvs)
        assert np.isfinite(b.vertices).all()
        assert int(b.uv_seams.sum()) == 1133
        assert shell_labels(b, b.uv_seams)[0] == 9
        height = np.ptp(b.vertices[:, 1])
        assert 12.0 <= height <= 22.0
        assert b.metadata["family"]["height"] == pytest.approx(height)
        assert b.edge_lengths.min() > 1e-5
    for i in range(3):
        assert np.abs(bodies[i].vertices - mh_body.vertices).max() >= 0.05
        for j in range(i):
            assert np.abs(bodies[i].vertices - bodies[j].vertices).max() >= 0.05
    # Body i depends only on (seed, i): a resumed or split build gives the same bodies.
    again = sample_bodies(base, targets, 1, seed=11, start=2)
    assert np.array_equal(again[0].vertices, bodies[2].vertices)
    other = sample_bodies(base, targets, 1, seed=12)
    assert np.abs(other[0].vertices - bodies[0].vertices).max() >= 0.05


def test_quads_restored_on_write(tmp_path, mh_body):
    quads, tris = polygons_from_triangles(mh_body)
    assert quads.shape == (13378, 4) and len(np.unique(tris)) == mh_body.n_faces
    path = tmp_path / "b.obj"
    path.write_text(mesh_obj_text(mh_body, group="body", quads=True))
    back = load_mesh(path)
    assert back.metadata["n_polygons"] == 13378
    assert back.n_polygon_edges == 26756
    assert int(back.uv_seams.sum()) == 1133
    assert np.abs(back.vertices - mh_body.vertices).max() < 1e-6


def test_polygons_from_triangles_small():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 2]])
    diag = np.array([[False, False, True], [True, False, False], [False, False, False]])
    quads, tris = polygons_from_triangles(Mesh(v, f, diagonal_corners=diag))
    assert quads.tolist() == [[0, 1, 2, 3]] and tris.tolist() == [[0, 1]]


def test_cli_family_writes_bodies_and_manifest(tmp_path, capsys):
    base, targets = mh_paths()
    out = tmp_path / "fam"
    rc = cli_main(["--quiet", "family", "--base", str(base), "--targets", str(targets), "--count", "2",
                   "--seed", "5", "--out", str(out)])
    assert rc == 0
    manifest = json.loads((out / "family.json").read_text())
    assert manifest["schema_version"] == 1 and manifest["count"] == 2
    assert [b["file"] for b in manifest["bodies"]] == ["body_000.obj", "body_001.obj"]
    body = load_mesh(out / "body_001.obj", group="body")
    assert int(body.uv_seams.sum()) == 1133 and body.metadata["n_polygons"] == 13378
    rc = cli_main(["--quiet", "family", "--base", str(base), "--targets", str(tmp_path), "--count", "2",
                   "--out", str(tmp_path / "x")])
    assert rc == 2
    assert "no MakeHuman .target files" in capsys.readouterr().err
