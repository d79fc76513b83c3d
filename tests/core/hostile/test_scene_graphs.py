"""Class 3: scene graphs are expanded with bounds. Many instances of one mesh load fast (one read and weld per
mesh, linear unique naming); a cycle, a hierarchy too deep, a DAG whose paths multiply, or more instanced
triangles than the limit is one clear error, found before the graph is expanded."""

from __future__ import annotations

import time

import pytest

from core.errors import MeshError
from core.io import load_mesh
from core.io.gltf_scene import _unique_names
from tests.core.hostile import corpus
from tests.core.hostile.harness import assert_clean_error, run_batch


@pytest.mark.parametrize("named", [False, True])
def test_two_thousand_instances_of_one_mesh_load_in_well_under_a_second_each(tmp_path, named):
    path = corpus.write_json(tmp_path / "many.gltf", corpus.instancing_doc(2000, named=named))
    t = time.perf_counter()
    mesh = load_mesh(path)
    assert time.perf_counter() - t < 10  # was 52 s unnamed, 3.6 s named
    assert len(mesh.group_names) == 2000 and len(set(mesh.group_names)) == 2000
    assert mesh.n_faces == 2000 * 8
    if not named:
        assert mesh.group_names[:3] == ("mesh0", "mesh0#2", "mesh0#3")


def test_unique_names_are_linear_and_never_collide():
    names = _unique_names(["a", "a", "a#2", "a", "b", "a#3", "a"])
    assert names == ["a", "a#2", "a#2#2", "a#3", "b", "a#3#2", "a#4"]
    assert len(set(names)) == len(names)
    t = time.perf_counter()
    big = _unique_names(["x"] * 100_000)
    assert time.perf_counter() - t < 2 and len(set(big)) == 100_000


@pytest.mark.parametrize("levels", [16, 40])
def test_an_exploding_dag_is_refused_before_it_is_expanded(tmp_path, levels):
    path = corpus.write_json(tmp_path / "dag.gltf", corpus.dag_doc(levels))
    t = time.perf_counter()
    with pytest.raises(MeshError, match=f"expands to {2 ** (levels + 1) - 1} node instances, more than the limit"):
        load_mesh(path)
    assert time.perf_counter() - t < 2


def test_a_small_dag_is_expanded_path_by_path(tmp_path):
    path = corpus.write_json(tmp_path / "dag.gltf", corpus.dag_doc(4))
    assert len(load_mesh(path).group_names) == 16


def test_cycles_and_depth(tmp_path):
    doc = corpus.instancing_doc(1)
    doc["nodes"] = [{"children": [1]}, {"children": [2]}, {"children": [0], "mesh": 0}]
    with pytest.raises(MeshError, match="cyclic node hierarchy"):
        load_mesh(corpus.write_json(tmp_path / "cycle.gltf", doc))
    doc["nodes"] = [{"children": [0]}]
    with pytest.raises(MeshError, match="cyclic node hierarchy"):
        load_mesh(corpus.write_json(tmp_path / "self.gltf", doc))
    doc["nodes"] = [{"children": [i + 1]} for i in range(300)] + [{"mesh": 0}]
    with pytest.raises(MeshError, match="deeper than 256 levels"):
        load_mesh(corpus.write_json(tmp_path / "deep.gltf", doc))
    doc["nodes"] = [{"children": [5000]}]
    with pytest.raises(MeshError, match="node 5000 is referenced but does not exist"):
        load_mesh(corpus.write_json(tmp_path / "dangling.gltf", doc))


def test_the_instanced_triangle_limit(tmp_path, monkeypatch):
    path = corpus.write_json(tmp_path / "many.gltf", corpus.instancing_doc(300))
    monkeypatch.setenv("GRAPHSEAM_MAX_FACES", "1000")
    with pytest.raises(MeshError, match=r"places 2400 triangles \(300 mesh instance\(s\)\), more than the limit of 1000"):
        load_mesh(path)
    doc = corpus.instancing_doc(1)
    doc["accessors"][0]["count"] = 3 * 10 ** 9  # declared, never read: refused from the JSON alone
    monkeypatch.delenv("GRAPHSEAM_MAX_FACES")
    with pytest.raises(MeshError, match="more than the limit of 2000000"):
        load_mesh(corpus.write_json(tmp_path / "huge.gltf", doc))


def test_the_command_line(tmp_path):
    cases = [("dag40", ["info", corpus.write_json(tmp_path / "dag40.gltf", corpus.dag_doc(40))]),
             ("cycle", ["info", corpus.write_json(tmp_path / "cycle.gltf", dict(
                 corpus.instancing_doc(1), nodes=[{"children": [1]}, {"children": [0], "mesh": 0}]))])]
    results = run_batch(cases, seconds=15)
    assert_clean_error(results["dag40"], "more than the limit", max_seconds=5)
    assert_clean_error(results["cycle"], "cyclic node hierarchy", max_seconds=5)
