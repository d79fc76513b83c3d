"""MakeHuman proxy fitting (``core.data.proxy``) and the MHMIX dataset built from it (``core.data.mh_mixed``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.data.datasets import MH10000Config, split_assignment
from core.data.mh_mixed import BODY, PROXIES, MixConfig, variants
from core.data.proxy import ProxyError, read_proxy
from tests.conftest import require_data

PROXY_TEXT = """# a proxy
name tiny
x_scale 0 1 2.0
y_scale 0 2 1.0
verts 0
0
0 1 2 0.5 0.5 0.0 0.0 0.0 0.0
0 1 2 0.0 0.0 1.0 1.0 1.0 0.5

weights
"""


def test_a_vertex_follows_its_base_triangle_and_the_scaled_offset(tmp_path):
    path = tmp_path / "tiny.proxy"
    path.write_text(PROXY_TEXT)
    fitting = read_proxy(path)
    base = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert np.allclose(fitting.positions(base), [[0, 0, 0], [1, 0, 0], [1, 2, 0.5]])
    # The body doubles in x: x offsets double with it (x_scale), y offsets follow y_scale, z is unscaled.
    wide = base * [2.0, 1.0, 1.0]
    assert np.allclose(fitting.positions(wide), [[0, 0, 0], [2, 0, 0], [2, 2, 0.5]])


@pytest.mark.parametrize("body, message", [
    ("verts 0\n", "no vertex lines"),
    ("verts 0\n1 2 3 0.5\n", "1 or 9 numbers"),
    ("verts 0\n1 x 3 0.5 0.5 0 0 0 0\n", "not a vertex index"),
    ("verts 0\n1 2 3 0.3 0.3 nan 0 0 0\n", "not finite"),
])
def test_a_bad_proxy_file_is_one_clear_error_naming_it(tmp_path, body, message):
    path = tmp_path / "bad.proxy"
    path.write_text(body)
    with pytest.raises(ProxyError, match=message) as info:
        read_proxy(path)
    assert str(path) in str(info.value)


def test_a_proxy_that_refers_past_the_base_is_refused(tmp_path):
    path = tmp_path / "tiny.proxy"
    path.write_text(PROXY_TEXT)
    with pytest.raises(ProxyError, match="refers to base vertex 2"):
        read_proxy(path).positions(np.zeros((2, 3)))


def test_the_mix_keeps_mh10000s_split_and_holds_out_every_kind():
    config = MixConfig()
    splits = split_assignment(MH10000Config.for_count(config.bodies, seed=config.seed))
    kinds = {s: set() for s in ("train", "val", "test")}
    for i, split in splits.items():
        for kind, faces in variants(config, i, split):
            kinds[split].add(kind)
            assert split == "train" or faces is None  # held-out meshes at full resolution only
    assert kinds["val"] == kinds["test"] == kinds["train"] == {*PROXIES, BODY}


@pytest.mark.data
def test_a_fitted_proxy_follows_a_generated_body_and_keeps_its_seams():
    from core.data.family import BodyFamily, macro_weights
    from core.data.proxy import fitted_meshes
    from core.io import load_mesh
    from core.mesh import shell_labels

    root = require_data("makehuman")
    base_obj, targets = root / "base" / "base.obj", root / "targets"
    family, whole = BodyFamily(base_obj, targets), BodyFamily(base_obj, targets, group=None)
    proxy_obj = root / "proxymeshes" / "female_generic.obj"
    proxy = load_mesh(proxy_obj)
    fitting = read_proxy(proxy_obj.with_suffix(".proxy"))
    assert fitting.n_vertices == proxy.n_vertices and whole.base.n_vertices > fitting.refs.max()
    # The proxy's OBJ is modelled on a female body: fitted to one, it lands on the OBJ's own shape (within a
    # centimetre-scale shift: the MakeHuman default body is not exactly the one the proxy was made on).
    female = whole.positions(macro_weights({"gender": 0.0, "age": 0.5, "muscle": 0.5, "weight": 0.5, "height": 0.5,
                                            "proportions": 0.5, "race": [1 / 3] * 3}))
    gap = np.linalg.norm(fitting.positions(female) - proxy.vertices, axis=1)
    assert np.median(gap) < 0.02 * np.ptp(proxy.vertices[:, 1])
    # A generated body's positions of every base vertex (helpers too) come from the same draw as the body's own.
    body = family.body(0, 5)
    every = whole.positions(whole.weights_of(body.metadata["family"]))
    src = np.asarray(family.base.metadata["source_vertex_ids"])
    assert np.allclose(every[src], body.vertices)
    # Fitted to it, the proxy moves with the body and keeps its topology, UVs and seams.
    (on_body,) = fitted_meshes(proxy_obj, [body], whole)
    assert np.allclose(on_body.vertices, fitting.positions(every))
    assert np.array_equal(on_body.faces, proxy.faces) and np.array_equal(on_body.uv_seams, proxy.uv_seams)
    assert shell_labels(on_body, on_body.uv_seams)[0] == shell_labels(proxy, proxy.uv_seams)[0] == 9
    assert abs(np.ptp(on_body.vertices[:, 1]) - np.ptp(body.vertices[:, 1])) < 0.05 * np.ptp(body.vertices[:, 1])


@pytest.mark.data
@pytest.mark.slow
def test_a_small_mix_builds_with_its_labels(tmp_path):
    from core.data.datasets import load_split
    from core.data.mh_mixed import build_mix
    from core.mesh import shell_labels

    data = require_data()
    manifest = build_mix(tmp_path, data, MixConfig(bodies=6, train_every=1, decimate_to=(4000,)))
    assert set(manifest["split"]) == {"train", "val", "test"} and all(manifest["split"].values())
    for record in manifest["meshes"]:
        assert (tmp_path / record["file"]).is_file() and record["shells"] == (11 if record["kind"] == "female1605"
                                                                             else 9)
    for mesh in load_split(tmp_path, "val"):
        assert mesh.uv_seams.any() and shell_labels(mesh, mesh.uv_seams)[0] in (9, 11)
    again = build_mix(tmp_path, data, MixConfig(bodies=6, train_every=1, decimate_to=(4000,)))
    assert again["meshes"] == manifest["meshes"]  # resumed from the records, nothing rebuilt
    assert json.loads((tmp_path / "manifest.json").read_text())["dataset"] == "MHMIX"
