"""The threshold-nested skeleton and small-shell merge (core.seams.nested), the post-processing default.
(Tests that hold for both skeletons are parametrized in test_skeleton.py.)"""

import numpy as np
from hypothesis import given, settings, strategies as st

from core.mesh import shell_labels
from core.seams.nested import nested_seams
from core.seams.postprocess import PostprocessParams, postprocess, postprocess_stages, pre_dst_seams
from core.seams.skeleton import one_edge_thick, seam_eligible, skeletonize
from tests.core.learning_meshes import uv_cube
from tests.core.uv.test_cut import grid
from tests.core.seams.test_postprocess import noisy_probabilities, quad_ring
from tests.core.seams.test_skeleton import _band, _check_skeleton

THRESHOLDS = np.round(np.arange(0.95, 0.0, -0.05), 2)


def _field(mesh, seed):
    """A smooth-ish random probability field (blobs and bands of candidates, not just noise)."""
    rng = np.random.default_rng(seed)
    c = rng.random((3, 2))
    xy = mesh.vertices[:, :2]
    field = sum(np.exp(-((xy - ci) ** 2).sum(1) / 0.05) for ci in c)
    p = np.clip(0.5 * (field[mesh.edges[:, 0]] + field[mesh.edges[:, 1]]) + 0.2 * rng.random(mesh.n_edges), 0, 1)
    return p * seam_eligible(mesh)


def _sweep(mesh, p, distance, min_faces):
    """Seams at every threshold of THRESHOLDS, highest first."""
    return [nested_seams(mesh, p, (p >= t) & seam_eligible(mesh), distance, min_faces) for t in THRESHOLDS]


def test_thick_band_keeps_its_highest_row():
    g, cand, p = _band(12, 3)
    seams = nested_seams(g, p, cand, distance=2)
    _check_skeleton(g, cand, seams, 2)
    rows = g.vertices[:, 1] * 12
    assert (np.abs(rows[g.edges[seams]] - 6).max(1) < 1e-9).all()
    # The middle row arrives first and is kept whole but for at most `distance` edges at one end.
    assert 9 <= seams.sum() <= 12


def test_small_shell_is_never_cut_off():
    cube = uv_cube(4)
    # The cube's seams plus a ring around one quad (2 faces): the ring is not kept with min_shell_faces 3.
    cand = cube.uv_seams.copy()
    cand[quad_ring(cube)] = True
    cand &= seam_eligible(cube)
    p = np.where(cube.uv_seams, 0.9, 0.6) * cand
    kept = nested_seams(cube, p, cand, distance=3, min_shell_faces=3)
    n, lab = shell_labels(cube, kept)
    assert n == shell_labels(cube, cube.uv_seams)[0] and np.bincount(lab).min() >= 3
    assert shell_labels(cube, nested_seams(cube, p, cand, distance=3))[0] == n + 1


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), distance=st.integers(0, 4), min_faces=st.sampled_from([0, 4, 12]),
       on_cube=st.booleans())
def test_property_nested_in_the_threshold(seed, distance, min_faces, on_cube):
    """Raising the threshold never adds a seam; every threshold's seams are one edge thick, candidates, keep
    every shell at or above the minimum size, and (without the size rule) are a skeleton of the candidates."""
    mesh = uv_cube(4) if on_cube else grid(7)
    p = _field(mesh, seed)
    if seed % 2:
        p = np.round(p, 1)  # ties
    sweep = _sweep(mesh, p, distance, min_faces)
    for higher, lower in zip(sweep, sweep[1:]):
        assert not (higher & ~lower).any()
    for t, seams in zip(THRESHOLDS, sweep):
        cand = (p >= t) & seam_eligible(mesh)
        if min_faces == 0:
            _check_skeleton(mesh, cand, seams, distance)
        else:
            assert one_edge_thick(mesh, seams) and not (seams & ~cand).any()
            n, lab = shell_labels(mesh, seams)
            assert n == 1 or np.bincount(lab).min() >= min_faces


def test_postprocess_is_nested_and_the_paper_mode_is_not_always(mh_body):
    """On the MakeHuman body (26.8k faces) with thick, gappy probabilities: the default post-processing before
    DST is nested over 19 thresholds; the paper's per-threshold thinning and merge is kept as an option and shows
    why the default exists (it adds seams when the threshold rises)."""
    p = noisy_probabilities(mh_body, mh_body.uv_seams, seed=3)
    nested = [pre_dst_seams(mh_body, p, PostprocessParams(threshold=t)) for t in THRESHOLDS[2:-4]]
    for higher, lower in zip(nested, nested[1:]):
        assert not (higher & ~lower).any()
    for seams in nested:
        assert one_edge_thick(mh_body, seams)
        n, lab = shell_labels(mh_body, seams)
        assert np.bincount(lab).min() >= 25
    paper = [pre_dst_seams(mh_body, p, PostprocessParams(threshold=t, nested=False))
             for t in (0.4, 0.5, 0.6)]
    assert any((h & ~lo).any() for h, lo in zip(paper[1:], paper))


def test_stages_in_both_modes():
    cube = uv_cube(6)
    p = noisy_probabilities(cube, cube.uv_seams, seed=1)
    params = PostprocessParams(threshold=0.5, skeleton_distance=3, min_shell_faces=10)
    nested = postprocess_stages(cube, p, params)
    assert np.array_equal(nested["skeleton"], nested_seams(cube, p, nested["threshold"], 3))
    assert np.array_equal(nested["merge"], postprocess(cube, p, PostprocessParams(
        threshold=0.5, skeleton_distance=3, min_shell_faces=10, dst=False)))
    paper = postprocess_stages(cube, p, PostprocessParams(threshold=0.5, skeleton_distance=3, min_shell_faces=10,
                                                          nested=False))
    assert np.array_equal(paper["skeleton"], skeletonize(cube, paper["threshold"], p, 3))
    assert not (paper["merge"] & ~paper["skeleton"]).any()
    for stages in (nested, paper):
        assert not (stages["merge"] & ~stages["threshold"]).any()
        assert one_edge_thick(cube, stages["merge"])


def _grid_path_probabilities(g, n, path):
    """Probabilities on the edges of a vertex path ``[(x, y), ...]`` of ``grid(n)``, falling along the path."""
    idx = {tuple(e): k for k, e in enumerate(g.edges.tolist())}
    vid = [x * (n + 1) + y for x, y in path]
    p = np.zeros(g.n_edges)
    for k, (a, b) in enumerate(zip(vid, vid[1:])):
        p[idx[(min(a, b), max(a, b))]] = 1.0 - k / (2 * len(vid))
    return p


def test_a_refused_small_shell_leaves_a_gap_not_a_lost_seam():
    """A chain whose first path would cut a 2-face corner off against the border: only that corner's edges are
    refused, the rest of the chain (in rows 1, 3, 5) still becomes seams (review finding: it used to lose the
    whole chain, at quadratic cost)."""
    n = 30
    path = [(0, 1), (1, 1), (1, 0), (2, 1)]
    x, y, dx = 2, 1, 1
    for r in range(5):
        while 1 <= x + dx <= n - 1:
            x += dx
            path.append((x, y))
        if r < 4:
            path += [(x, y + 1), (x, y + 2)]
            y, dx = y + 2, -dx
    g = grid(n)
    p = _grid_path_probabilities(g, n, path)
    cand = (p > 0) & seam_eligible(g)
    seams = nested_seams(g, p, cand, distance=3, min_shell_faces=3)
    assert seams.sum() >= 0.95 * cand.sum()  # the refused links are the few around small corners
    assert np.bincount(shell_labels(g, seams)[1]).min() >= 3


def test_a_refused_branch_does_not_stop_the_other_branches():
    """A seamless blob joins a seam; one of its branches may not be connected (it would cut off a small shell), the
    other must still be, so it stays within the skeleton distance (review finding)."""
    n = 10
    g = grid(n)
    idx = {tuple(e): k for k, e in enumerate(g.edges.tolist())}
    order = [((1, 4), (2, 4)), ((1, 4), (1, 3)), ((1, 3), (0, 3)), ((2, 4), (3, 4)),
             ((0, 5), (1, 5)), ((1, 5), (2, 5)), ((2, 5), (3, 5)), ((3, 5), (4, 5)), ((4, 5), (5, 5)),
             ((5, 5), (6, 5)), ((1, 4), (1, 5))]
    p = np.zeros(g.n_edges)
    for k, (a, b) in enumerate(order):
        a, b = a[0] * (n + 1) + a[1], b[0] * (n + 1) + b[1]
        p[idx[(min(a, b), max(a, b))]] = 1 - 0.01 * k
    cand = (p > 0) & seam_eligible(g)
    seams = nested_seams(g, p, cand, distance=2, min_shell_faces=5)
    kept = set(np.unique(g.edges[seams]).tolist())
    assert {2 * (n + 1) + 4, 3 * (n + 1) + 4} <= kept  # the (2,4)-(3,4) branch is connected
    assert np.bincount(shell_labels(g, seams)[1]).min() >= 5


def test_a_small_shell_the_model_is_sure_of_is_kept():
    cube = uv_cube(4)
    cand = cube.uv_seams.copy()
    cand[quad_ring(cube)] = True
    cand &= seam_eligible(cube)
    for ring_p, kept_extra in ((0.95, 1), (0.6, 0)):
        p = np.where(cube.uv_seams, 0.9, ring_p) * cand  # the ring's edges off the cube's seams: ring_p
        seams = nested_seams(cube, p, cand, distance=3, min_shell_faces=3, keep_small_above=0.8)
        assert shell_labels(cube, seams)[0] == shell_labels(cube, cube.uv_seams)[0] + kept_extra
    # Still nested in the threshold: the decision depends only on the edge's own probability.
    p = np.where(cube.uv_seams, 0.9, 0.85) * cand
    sweep = [nested_seams(cube, p, (p >= t) & seam_eligible(cube), 3, 3, 0.8) for t in THRESHOLDS]
    for hi, lo in zip(sweep, sweep[1:]):
        assert not (hi & ~lo).any()
