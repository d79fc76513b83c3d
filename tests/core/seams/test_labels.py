import json
import warnings

import numpy as np
import pytest

from core.errors import GraphSeamError
from core.io.obj import write_obj
from core.seams.labels import (SCHEMA_VERSION, SeamLabelError, SeamLabelWarning, labels_for, load_seam_labels,
                         save_seam_labels, sidecar_path)
from core.mesh import Mesh, edge_ids
from tests.core.io.test_gltf import seam_grid


def _seam_position_set(mesh: Mesh, seams: np.ndarray) -> set:
    ends = mesh.vertices[mesh.edges[seams]]
    return {tuple(sorted((tuple(a), tuple(b)))) for a, b in ends.tolist()}


def shuffled(mesh: Mesh, seed: int = 0) -> Mesh:
    """The same surface with permuted vertices, permuted faces and rotated corners."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(mesh.n_vertices)
    new_index = np.empty_like(perm)
    new_index[perm] = np.arange(len(perm))
    faces = new_index[mesh.faces][rng.permutation(mesh.n_faces)]
    faces = np.array([np.roll(f, k) for f, k in zip(faces, rng.integers(0, 3, len(faces)))])
    return Mesh(mesh.vertices[perm], faces, name="shuffled")


def flip_diagonals(mesh: Mesh) -> Mesh:
    """Re-triangulate every quad along its other diagonal (the quads' triangles share a diagonal edge)."""
    diag = np.flatnonzero(mesh.diagonal_edges)
    pair = mesh.topology.edge_faces[diag]
    assert (pair >= 0).all()
    faces = mesh.faces.copy()
    for e, (f1, f2) in zip(diag, pair):
        a, b = mesh.edges[e]
        t1, t2 = faces[f1].tolist(), faces[f2].tolist()
        # Rotate t1 to (a, b, c) and t2 to (b, a, d): the quad is a -> d -> b -> c.
        while (t1[0], t1[1]) != (a, b) and (t1[0], t1[1]) != (b, a):
            t1 = t1[1:] + t1[:1]
        if (t1[0], t1[1]) == (b, a):
            t1, t2 = t2, t1
            while (t1[0], t1[1]) != (a, b):
                t1 = t1[1:] + t1[:1]
        while (t2[0], t2[1]) != (b, a):
            t2 = t2[1:] + t2[:1]
        c, d = t1[2], t2[2]
        faces[f1], faces[f2] = [a, d, c], [d, b, c]
    return Mesh(mesh.vertices, faces, name="flipped")


def test_document_fields(tmp_path):
    grid = seam_grid(4)
    save_seam_labels(tmp_path / "g.seams.json", grid, grid.uv_seams)
    doc = json.loads((tmp_path / "g.seams.json").read_text())
    assert doc["format"] == "graphseam-seam-labels" and doc["schema_version"] == SCHEMA_VERSION
    assert doc["vertex_count"] == 25 and doc["edge_count"] == grid.n_edges and doc["seam_count"] == 4
    assert doc["bbox"] == {"min": [0.0, 0.0, 0.0], "max": [4.0, 4.0, 0.0]}
    assert sorted(doc["seams"]) == [[2.0, k, 0.0, 2.0, k + 1, 0.0] for k in (0.0, 1.0, 2.0, 3.0)]


def test_round_trip_and_reindexing(tmp_path):
    grid = seam_grid(4)
    save_seam_labels(tmp_path / "s.json", grid, grid.uv_seams)
    assert load_seam_labels(grid, tmp_path / "s.json").tolist() == grid.uv_seams.tolist()
    other = shuffled(grid, seed=3)
    got = load_seam_labels(other, tmp_path / "s.json")
    assert int(got.sum()) == 4
    assert _seam_position_set(other, got) == _seam_position_set(grid, grid.uv_seams)


@pytest.mark.data
def test_makehuman_body_survives_reindexing_and_retriangulation(tmp_path, mh_body):
    seams = mh_body.uv_seams
    assert int(seams.sum()) == 1133
    save_seam_labels(tmp_path / "body.seams.json", mh_body, seams)
    expected = _seam_position_set(mh_body, seams)

    again = shuffled(mh_body, seed=1)
    got = load_seam_labels(again, tmp_path / "body.seams.json", on_unmatched="error")
    assert int(got.sum()) == 1133 and _seam_position_set(again, got) == expected

    flipped = flip_diagonals(mh_body)
    assert flipped.n_edges == mh_body.n_edges
    assert int((edge_ids(flipped, mh_body.edges[mh_body.diagonal_edges]) >= 0).sum()) == 0  # all diagonals changed
    got = load_seam_labels(flipped, tmp_path / "body.seams.json", on_unmatched="error")
    assert int(got.sum()) == 1133 and _seam_position_set(flipped, got) == expected


def test_rounding_survives_offset_and_scale(tmp_path):
    grid = seam_grid(4)
    far = grid.with_vertices(grid.vertices * 1e-3 + [1e4, -2e4, 3e4])
    save_seam_labels(tmp_path / "s.json", far, far.uv_seams)
    assert load_seam_labels(far, tmp_path / "s.json", on_unmatched="error").tolist() == far.uv_seams.tolist()


def test_partial_match_warns_with_count(tmp_path):
    grid = seam_grid(4)
    save_seam_labels(tmp_path / "s.json", grid, grid.uv_seams)
    top_removed = Mesh(grid.vertices, grid.faces[grid.vertices[grid.faces][:, :, 1].max(axis=1) <= 3], name="cut")
    with pytest.warns(SeamLabelWarning, match=r"s\.json: 1 of 4 seam edge\(s\) match no edge of cut "
                                              r"\(e\.g\. \(2, 3, 0\)-\(2, 4, 0\)\)"):
        got = load_seam_labels(top_removed, tmp_path / "s.json")
    assert int(got.sum()) == 3
    with pytest.raises(SeamLabelError, match=r"1 of 4 seam edge"):
        load_seam_labels(top_removed, tmp_path / "s.json", on_unmatched="error")


def test_no_match_is_an_error_naming_the_bbox(tmp_path):
    grid = seam_grid(4)
    save_seam_labels(tmp_path / "s.json", grid, grid.uv_seams)
    moved = grid.with_vertices(grid.vertices * 2, name="moved")
    with pytest.raises(SeamLabelError) as info:
        load_seam_labels(moved, tmp_path / "s.json")
    msg = str(info.value)
    assert msg.startswith(f"{tmp_path / 's.json'}: 4 of 4 seam edge(s) match no edge of moved")
    assert "saved for a mesh with bounding box [0.0, 0.0, 0.0]..[4.0, 4.0, 0.0]" in msg
    assert isinstance(info.value, GraphSeamError)


@pytest.mark.parametrize("content,fragment", [
    (None, "seam label file not found"),
    ("{", "not a seam label file (invalid JSON at line 1"),
    ('{"format": "something else"}', 'not a seam label file (expected "format": "graphseam-seam-labels")'),
    ('{"format": "graphseam-seam-labels", "schema_version": 99, "seams": []}',
     "written by a newer GraphSeam (schema_version 99"),
    ('{"format": "graphseam-seam-labels", "schema_version": 1, "seams": [[1, 2, 3]]}', "six numbers each"),
    ('{"format": "graphseam-seam-labels", "schema_version": 1, "seams": [[0, 0, 0, NaN, 0, 0]]}',
     "NaN or infinite"),
])
def test_bad_sidecars(tmp_path, content, fragment):
    path = tmp_path / "bad.seams.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(SeamLabelError) as info:
        load_seam_labels(seam_grid(2), path)
    assert str(info.value).startswith(f"{path}: ") and fragment in str(info.value)


def test_labels_for_prefers_sidecar_then_uvs(tmp_path):
    grid = seam_grid(4)
    mesh_file = tmp_path / "grid.obj"
    write_obj(mesh_file, grid)
    from core.io import load_mesh

    loaded = load_mesh(mesh_file)
    assert sidecar_path(mesh_file) == tmp_path / "grid.obj.seams.json"
    assert labels_for(loaded).tolist() == loaded.uv_seams.tolist()  # no sidecar: the UV map's seams
    assert labels_for(loaded.without_uvs()) is None
    one = np.zeros(loaded.n_edges, bool)
    one[np.flatnonzero(loaded.topology.interior)[0]] = True
    save_seam_labels(sidecar_path(mesh_file), loaded, one)
    assert labels_for(loaded).tolist() == one.tolist()  # the sidecar wins
    with pytest.raises(SeamLabelError, match="seam label file not found"):
        labels_for(loaded, tmp_path / "absent.json")


def test_save_is_atomic_and_rejects_wrong_length(tmp_path):
    grid = seam_grid(2)
    path = tmp_path / "s.json"
    save_seam_labels(path, grid, grid.uv_seams)
    before = path.read_bytes()
    with pytest.raises(ValueError, match="one per canonical edge"):
        save_seam_labels(path, grid, np.zeros(3, bool))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_seam_labels(grid, path)
