"""Class 6 and the small findings (10): sidecar matching in bounded memory, JSON depth limited everywhere,
``schema_version: true`` refused, no error line echoing a 5000-digit number."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from core.errors import MeshError
from core.io import load_mesh
from core.jsonsafe import JsonProblem, parse
from core.learn.config import TrainConfig
from core.learn.config import ConfigError
from core.seams import labels
from core.seams.labels import SeamLabelError, load_seam_labels, sidecar_path
from tests.core.hostile import corpus
from tests.core.hostile.harness import assert_clean_error, run_batch

TRI = [[0, 0, 0, 1, 0, 0], [1, 0, 0, 0, 1, 0], [0, 1, 0, 0, 0, 0]]


def test_stacked_triangles_match_in_bounded_time_and_memory(tmp_path):
    mesh = load_mesh(corpus.stacked_triangles(tmp_path, 2000))
    side = corpus.write_json(tmp_path / "s.json", corpus.sidecar_doc((TRI * 7)[:20]))
    t = time.perf_counter()
    seams = load_seam_labels(mesh, side)
    assert time.perf_counter() - t < 5  # was 32 s and 4.96 GB
    assert int(seams.sum()) == mesh.n_edges == 6000  # every copy of every edge: a crack marks them all


def test_matching_that_would_explode_is_refused(tmp_path, monkeypatch):
    mesh = load_mesh(corpus.stacked_triangles(tmp_path, 200))
    side = corpus.write_json(tmp_path / "s.json", corpus.sidecar_doc(TRI))
    monkeypatch.setattr(labels, "MAX_MATCH_WORK", 100)
    with pytest.raises(SeamLabelError, match="cannot be matched to .*many vertices share a position"):
        load_seam_labels(mesh, side)


def test_matching_agrees_with_the_all_pairs_definition():
    from core.mesh import Mesh, edge_ids
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(3)
    grid = corpus.seam_grid(5)
    verts = np.concatenate([grid.vertices, grid.vertices[:8]])  # a crack: 8 positions twice
    faces = grid.faces.copy()
    faces[:6] = np.where(faces[:6] < 8, faces[:6] + grid.n_vertices, faces[:6])
    mesh = Mesh(verts, faces)
    ends = np.concatenate([mesh.vertices[mesh.edges[rng.choice(mesh.n_edges, 25)]], rng.random((4, 2, 3))])
    seams, matched = labels.match_seam_positions(mesh, ends, 1e-6)
    tree = cKDTree(mesh.vertices)
    want, hit = np.zeros(mesh.n_edges, bool), np.zeros(len(ends), bool)
    for s, (a_list, b_list) in enumerate(zip(tree.query_ball_point(ends[:, 0], 1e-6),
                                             tree.query_ball_point(ends[:, 1], 1e-6))):
        ids = edge_ids(mesh, np.array([(a, b) for a in a_list for b in b_list if a != b]).reshape(-1, 2))
        want[ids[ids >= 0]] = True
        hit[s] = (ids >= 0).any()
    assert np.array_equal(seams, want) and np.array_equal(matched, hit)


@pytest.mark.parametrize("text, fragment", [
    (corpus.deep_json(100_000), "nested deeper than 100 levels"),
    (corpus.deep_json(500), "nested deeper than 100 levels"),
    ('{"format": "graphseam-seam-labels", "schema_version": true, "seams": []}', "bad schema_version True"),
    ('{"format": "graphseam-seam-labels", "schema_version": 1, "seams": [[' + "9" * 5000 + ", 0, 0, 0, 0, 0]]}",
     "invalid JSON (Exceeds the limit"),
    ('{"format": "graphseam-seam-labels", "schema_version": 1, "seams": [[1e999, 0, 0, 0, 0, 0]]}',
     "NaN or infinite"),
], ids=["deep-100000", "deep-500", "schema-true", "5000-digits", "overflow"])
def test_hostile_sidecars_are_one_short_error(tmp_path, text, fragment):
    mesh = corpus.seam_grid(3)
    (tmp_path / "s.json").write_text(text)
    with pytest.raises(SeamLabelError) as err:
        load_seam_labels(mesh, tmp_path / "s.json")
    assert fragment in str(err.value) and len(str(err.value)) < 400


def test_json_depth_is_limited_for_every_reader(tmp_path):
    deep = corpus.deep_json(100_000)
    with pytest.raises(JsonProblem, match="nested deeper"):
        parse(deep)
    assert parse(corpus.deep_json(100)) == json.loads(corpus.deep_json(100))
    (tmp_path / "deep.gltf").write_text('{"asset": ' + deep.replace("1", "{}") + "}")
    with pytest.raises(MeshError, match=r"not a glTF file \(nested deeper than 100 levels\)"):
        load_mesh(tmp_path / "deep.gltf")
    with pytest.raises(ConfigError, match="nested deeper"):
        TrainConfig.from_json('{"model": ' + deep + "}")


def test_long_numbers_are_not_echoed(tmp_path):
    doc = corpus.instancing_doc(1)
    doc["nodes"][1]["mesh"] = int("7" * 4000)
    with pytest.raises(MeshError) as err:
        load_mesh(corpus.write_json(tmp_path / "n.gltf", doc))
    assert "is referenced but does not exist" in str(err.value) and len(str(err.value)) < 300
    ply = tmp_path / "n.ply"
    ply.write_text("ply\nformat ascii 1.0\nelement vertex " + "9" * 4000 + "\nproperty float x\nend_header\n")
    with pytest.raises(MeshError) as err:
        load_mesh(ply)
    assert "malformed" in str(err.value) and len(str(err.value)) < 300


def test_the_command_line(tmp_path, model_dir):
    stacked, deep, long, obj_index = (tmp_path / name for name in ("stacked", "deep", "long", "obj"))
    for folder in (stacked, deep, long, obj_index):
        folder.mkdir()
    mesh = corpus.stacked_triangles(stacked, 2000)
    corpus.write_json(sidecar_path(mesh), corpus.sidecar_doc((TRI * 7)[:20]))
    sidecar_path(corpus.labelled_obj(deep)).write_text(corpus.deep_json(100_000))
    sidecar_path(corpus.labelled_obj(long)).write_text(json.dumps(corpus.sidecar_doc([])).replace(
        '"schema_version": 1', '"schema_version": true'))
    (obj_index / "i.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + "9" * 5000 + "\n")
    results = run_batch([("stacked", ["eval", "--model", model_dir, stacked]),
                         ("deep", ["eval", "--model", model_dir, deep]),
                         ("schema-true", ["eval", "--model", model_dir, long]),
                         ("obj-index", ["info", obj_index / "i.obj"])], seconds=60)
    assert results["stacked"]["rc"] == 0 and results["stacked"]["max_rss_mb"] < 2048, results["stacked"]
    assert_clean_error(results["deep"], "seams.json: not a seam label file (nested deeper than 100 levels)")
    assert_clean_error(results["schema-true"], "bad schema_version True")
    assert len(assert_clean_error(results["obj-index"])) < 1100
