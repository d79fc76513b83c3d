import json

import numpy as np
import pytest

from core.learn.checkpoint import CONFIG_FILE
from core.io import load_mesh
from core.mesh import seams_from_corner_uvs
from core.seams.labels import SeamLabelError, labels_for
from core.data.style_set import StyleSet, StyleSetError, safe_name
from tests.core.seams.test_edits import grid_mesh


def planar_uvs(mesh):
    return mesh.vertices[mesh.faces][:, :, :2] / mesh.vertices[:, :2].max()


def random_labels(mesh, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.random(mesh.n_edges) < 0.3) & mesh.topology.interior


def test_add_list_load_remove_roundtrip(tmp_path):
    mesh = grid_mesh(6)
    labels = random_labels(mesh)
    style = StyleSet(tmp_path / "style")
    assert style.entries() == [] and style.models() == []
    entry = style.add(mesh, labels, planar_uvs(mesh), name="my grid!")
    assert entry.name == "my_grid" and entry.seam_edges == int(labels.sum())
    assert [e.name for e in style.entries()] == ["my_grid"]
    loaded, loaded_labels = style.load("my_grid")
    assert np.array_equal(loaded.vertices, mesh.vertices) and np.array_equal(loaded.edges, mesh.edges)
    assert np.array_equal(loaded_labels, labels)
    # the OBJ is an ordinary labelled mesh: its vt are the UVs that were given
    reread = load_mesh(entry.mesh_path)
    assert np.allclose(reread.corner_uvs, planar_uvs(mesh), atol=1e-8)
    # a second add with the same name gets a suffix, replace=True overwrites
    assert style.add(mesh, labels, planar_uvs(mesh), name="my grid!").name == "my_grid_2"
    style.add(mesh, ~labels & mesh.topology.interior, planar_uvs(mesh), name="my_grid", replace=True)
    assert np.array_equal(style.load("my_grid")[1], ~labels & mesh.topology.interior)
    assert len(style.training_pairs()) == 2
    style.remove("my_grid")
    assert style.names() == ["my_grid_2"]
    with pytest.raises(StyleSetError, match="no labelled mesh named 'my_grid'"):
        style.load("my_grid")


def test_uv_seams_of_saved_obj_match_a_cut_map(tmp_path):
    """Corner UVs that split at the labels give an OBJ whose own UV seams are the labels."""
    mesh = grid_mesh(4)
    labels = np.zeros(mesh.n_edges, bool)
    # cut the grid along the column x = 2: faces left of it shift in u
    mid = np.flatnonzero((mesh.vertices[mesh.edges][:, :, 0] == 2).all(axis=1) & mesh.topology.interior)
    labels[mid] = True
    uvs = planar_uvs(mesh).copy()
    left = mesh.vertices[mesh.faces][:, :, 0].mean(axis=1) < 2
    uvs[left, :, 0] -= 0.1
    entry = StyleSet(tmp_path).add(mesh, labels, uvs, name="cut")
    assert np.array_equal(seams_from_corner_uvs(mesh, uvs), labels)
    assert np.array_equal(load_mesh(entry.mesh_path).uv_seams, labels)


def test_entry_is_a_labelled_mesh_for_the_cli_and_bad_entries_fail(tmp_path):
    mesh = grid_mesh(3)
    labels = random_labels(mesh)
    style = StyleSet(tmp_path / "s")
    entry = style.add(mesh, labels, planar_uvs(mesh), name="g")
    assert entry.labels_path.name == "g.obj.seams.json"
    # what `graphseam train STYLE/meshes` reads: the sidecar beside the OBJ
    assert np.array_equal(labels_for(load_mesh(entry.mesh_path)), labels)
    data = json.loads(entry.labels_path.read_text())
    data["seams"][0] = [9.0, 9.0, 9.0, 8.0, 8.0, 8.0]
    entry.labels_path.write_text(json.dumps(data))
    with pytest.raises(SeamLabelError, match="match no edge"):
        style.load("g")
    with pytest.raises(StyleSetError, match="corner UVs must have shape"):
        style.add(mesh, labels, np.zeros((2, 3, 2)))
    bad_uv = planar_uvs(mesh)
    bad_uv[0, 0, 0] = np.nan
    with pytest.raises(StyleSetError, match="NaN"):
        style.add(mesh, labels, bad_uv)


def test_models_listing_and_active(tmp_path):
    style = StyleSet(tmp_path)
    first = style.new_model_dir()
    first.mkdir(parents=True)
    (first / CONFIG_FILE).write_text(json.dumps({"metadata": {"best": {"val_f1": 0.5}}}))
    (style.models_dir / "not-a-model").mkdir()
    assert [m.name for m in style.models()] == [first.name]
    assert style.models()[0].metadata == {"best": {"val_f1": 0.5}}
    assert style.new_model_dir() != first
    assert style.active_model is None
    style.set_active_model(first.name)
    assert StyleSet(tmp_path).active_model.name == first.name
    with pytest.raises(StyleSetError, match="no model named 'nope'"):
        style.set_active_model("nope")
    style.remove_model(first.name)
    assert style.models() == [] and style.active_model is None


def test_safe_name():
    assert safe_name("/a/b/Body Mesh.obj") == "Body_Mesh"
    assert safe_name("...") == "mesh"
