import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.errors import GraphSeamError
from core.mesh import shell_labels
from core.seams.postprocess import (PostprocessParams, merge_small_shells, postprocess, postprocess_stages,
                              pre_dst_seams, threshold_seams)
from core.seams.skeleton import one_edge_thick, seam_eligible
from tests.core.learning_meshes import uv_cube
from tests.core.uv.test_cut import grid


def noisy_probabilities(mesh, seams, seed=0, noise=0.25):
    """Seam probabilities derived from known seams: high on them, fading over two rings, plus noise."""
    from scipy.sparse.csgraph import dijkstra
    from core.mesh import vertex_graph
    sv = np.unique(mesh.edges[seams])
    d = dijkstra(vertex_graph(mesh), indices=sv, min_only=True, unweighted=True)
    de = np.maximum(d[mesh.edges[:, 0]], d[mesh.edges[:, 1]])
    rng = np.random.default_rng(seed)
    p = 0.85 * np.exp(-de ** 2 / 1.5) + noise * rng.random(mesh.n_edges)
    p[seams] = np.maximum(p[seams], 0.7)
    return np.clip(p, 0, 1) * seam_eligible(mesh)


def quad_ring(mesh):
    """Edge ids around the quad of faces 0 and 1 (its 4 outer edges, not the diagonal)."""
    fe = mesh.topology.face_edges
    return np.setdiff1d(fe[[0, 1]].reshape(-1), np.intersect1d(fe[0], fe[1]))


def test_params_round_trip_and_validation():
    p = PostprocessParams(threshold=0.3, skeleton_distance=2, min_shell_faces=5, dst=False)
    d = json.loads(json.dumps(p.to_dict()))
    assert d["schema_version"] == 1
    assert PostprocessParams.from_dict(d) == p
    with pytest.raises(GraphSeamError, match="unknown"):
        PostprocessParams.from_dict({**d, "bogus": 1})
    with pytest.raises(GraphSeamError, match="schema_version"):
        PostprocessParams.from_dict({**d, "schema_version": 99})
    with pytest.raises(GraphSeamError, match="threshold"):
        PostprocessParams(threshold=1.5)


def test_bad_probabilities_are_one_clear_error():
    cube = uv_cube(2)
    with pytest.raises(GraphSeamError, match=r"shape \(%d,\)" % cube.n_edges):
        postprocess(cube, np.zeros(cube.n_edges + 1))
    with pytest.raises(GraphSeamError, match="NaN"):
        postprocess(cube, np.full(cube.n_edges, np.nan))
    with pytest.raises(GraphSeamError, match=r"\[0, 1\]"):
        postprocess(cube, np.full(cube.n_edges, 2.0))


def test_cube_recovered_from_noisy_probabilities():
    cube = uv_cube(6)
    p = noisy_probabilities(cube, cube.uv_seams, seed=1)
    stages = postprocess_stages(cube, p, PostprocessParams(threshold=0.5, skeleton_distance=3, min_shell_faces=10))
    assert list(stages) == ["threshold", "skeleton", "merge", "dst", "ends"]
    for name in ("skeleton", "merge", "ends", "dst"):
        assert one_edge_thick(cube, stages[name]), name
    assert not (stages["skeleton"] & ~stages["threshold"]).any()
    assert not (stages["merge"] & ~stages["threshold"]).any()
    for name in ("merge", "ends"):
        n, lab = shell_labels(cube, stages[name])
        assert np.bincount(lab).min() >= 10 or n == 1


def test_merge_small_shells_merges_into_the_longest_neighbour():
    cube = uv_cube(3)
    # Seams: the cube's sides, plus a loop around one quad of side 0 (a 2-face shell).
    seams = cube.uv_seams.copy()
    seams[quad_ring(cube)] = True
    seams &= cube.topology.interior
    n0 = shell_labels(cube, seams)[0]
    merged = merge_small_shells(cube, seams, 3)
    n1, lab = shell_labels(cube, merged)
    assert n1 == n0 - 1 and np.bincount(lab).min() >= 3
    assert not (merged & ~seams).any()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 1000), t1=st.floats(0.05, 0.95), dt=st.floats(0.0, 0.5))
def test_property_raising_threshold_never_adds_seams_before_dst(seed, t1, dt):
    g = grid(6)
    p = np.random.default_rng(seed).random(g.n_edges)
    t2 = min(1.0, t1 + dt)
    a, b = threshold_seams(g, p, t1), threshold_seams(g, p, t2)
    assert not (b & ~a).any()
    s1, s2 = (pre_dst_seams(g, p, PostprocessParams(threshold=t, min_shell_faces=4)) for t in (t1, t2))
    assert not (s2 & ~s1).any()
    for s, cand in ((s1, a), (s2, b)):
        assert not (s & ~cand).any()
        assert one_edge_thick(g, s)


def test_seam_ends_switch_keeps_set_sizes_and_restores_defaults():
    from core.seams.postprocess import PostprocessParams
    off = PostprocessParams().with_seam_ends(False)
    assert (off.max_gap, off.max_spur, off.seam_ends) == (0, 0, False)
    on = off.with_seam_ends(True)
    assert on == PostprocessParams() and on.seam_ends
    wide = PostprocessParams(max_gap=4, max_spur=0).with_seam_ends(True)
    assert (wide.max_gap, wide.max_spur) == (4, PostprocessParams().max_spur)


def test_sizes_scale_with_the_face_count():
    from types import SimpleNamespace

    base = PostprocessParams(skeleton_distance=3, max_gap=2, max_spur=2, min_shell_faces=25, scale_faces=10000)
    big = base.for_mesh(SimpleNamespace(n_faces=40000))  # edges half as long: lengths x2, face counts x4
    assert (big.skeleton_distance, big.max_gap, big.max_spur, big.min_shell_faces, big.scale_faces) == (6, 4, 4,
                                                                                                          100, 0)
    small = base.for_mesh(SimpleNamespace(n_faces=100))
    # Never below one edge or face where the setting is on; off stays off.
    assert (small.skeleton_distance, small.max_gap, small.min_shell_faces) == (1, 1, 1)
    off = PostprocessParams(skeleton_distance=0, max_gap=0, scale_faces=10000).for_mesh(SimpleNamespace(n_faces=100))
    assert off.skeleton_distance == 0 and off.max_gap == 0
    assert PostprocessParams().for_mesh(SimpleNamespace(n_faces=100)) == PostprocessParams()  # 0: as given
    assert PostprocessParams.from_dict(base.to_dict()) == base
    with pytest.raises(GraphSeamError):
        PostprocessParams(scale_faces=-1)


def test_scaled_sizes_are_what_the_stages_use(mh_body):
    rng = np.random.default_rng(0)
    p = np.clip(mh_body.uv_seams * 0.8 + 0.3 * rng.random(mh_body.n_edges), 0, 1)
    scaled = PostprocessParams(scale_faces=mh_body.n_faces // 4, max_gap=2, min_shell_faces=10)
    assert np.array_equal(postprocess(mh_body, p, scaled), postprocess(mh_body, p, scaled.for_mesh(mh_body)))
