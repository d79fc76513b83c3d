"""The seam-ends stage (core.seams.ends): short gaps between open seam ends are closed, short stubs are pruned."""

import numpy as np
from hypothesis import given, settings, strategies as st

from core.mesh import shell_labels
from core.seams.postprocess import PostprocessParams, postprocess, postprocess_stages
from core.seams.ends import close_gaps, open_ends, prune_spurs, seam_degree
from core.seams.skeleton import seam_eligible
from tests.core.learning_meshes import uv_cube
from tests.core.uv.test_cut import grid


def _chain_middles(mesh, seams):
    """Seam edges both of whose ends have exactly two seam edges (the middle of a seam chain)."""
    deg = seam_degree(mesh, seams)
    e = mesh.edges
    return np.flatnonzero(seams & (deg[e[:, 0]] == 2) & (deg[e[:, 1]] == 2))


def _probabilities(mesh, seams, gap_edges, gap_p=0.3, other=0.01):
    p = np.where(seams, 0.95, other)
    p[gap_edges] = gap_p
    return p


def test_one_edge_gap_is_closed_and_the_shells_come_back():
    cube = uv_cube(3)
    truth = cube.uv_seams
    gap = _chain_middles(cube, truth)[0]
    broken = truth.copy()
    broken[gap] = False
    assert shell_labels(cube, broken)[0] == shell_labels(cube, truth)[0] - 1
    assert len(open_ends(cube, broken)) == 2
    closed = close_gaps(cube, _probabilities(cube, truth, [gap]), broken, seam_eligible(cube), max_gap=2)
    assert np.array_equal(closed, truth)
    assert len(open_ends(cube, closed)) == 0


def test_a_gap_below_the_probability_floor_stays_open():
    cube = uv_cube(3)
    truth = cube.uv_seams
    gap = _chain_middles(cube, truth)[0]
    broken = truth.copy()
    broken[gap] = False
    p = _probabilities(cube, truth, [gap], gap_p=0.02)
    assert np.array_equal(close_gaps(cube, p, broken, seam_eligible(cube), min_probability=0.05), broken)
    assert np.array_equal(close_gaps(cube, p, broken, seam_eligible(cube), min_probability=0.01), truth)


def test_max_gap_bounds_the_bridge_length():
    cube = uv_cube(4)
    truth = cube.uv_seams
    middles = set(_chain_middles(cube, truth).tolist())
    # Two consecutive middle edges of one chain: a two-edge gap.
    e = cube.edges
    pair = next((a, b) for a in middles for b in middles
                if a < b and len(set(e[a]) & set(e[b])) == 1)
    broken = truth.copy()
    broken[list(pair)] = False
    p = _probabilities(cube, truth, list(pair))
    assert np.array_equal(close_gaps(cube, p, broken, seam_eligible(cube), max_gap=1), broken)
    assert np.array_equal(close_gaps(cube, p, broken, seam_eligible(cube), max_gap=2), truth)
    assert np.array_equal(close_gaps(cube, p, broken, seam_eligible(cube), max_gap=0), broken)


def test_a_bridge_that_would_cut_off_a_small_shell_is_refused():
    cube = uv_cube(3)  # each side is 18 faces
    truth = cube.uv_seams
    gap = _chain_middles(cube, truth)[0]
    broken = truth.copy()
    broken[gap] = False
    p = _probabilities(cube, truth, [gap])
    assert np.array_equal(close_gaps(cube, p, broken, seam_eligible(cube), min_shell_faces=19), broken)
    assert np.array_equal(close_gaps(cube, p, broken, seam_eligible(cube), min_shell_faces=18), truth)


def _stub(mesh, seams):
    """A non-seam edge from a seam-chain vertex into a side (it makes that vertex a junction)."""
    deg = seam_degree(mesh, seams)
    e = mesh.edges
    for i in np.flatnonzero(~seams & seam_eligible(mesh)):
        a, b = e[i]
        if (deg[a] == 2) != (deg[b] == 2) and min(deg[a], deg[b]) == 0:
            return i
    raise AssertionError("no stub edge")


def test_short_stub_at_a_junction_is_pruned_unless_confident():
    cube = uv_cube(3)
    truth = cube.uv_seams
    stub = _stub(cube, truth)
    spurred = truth.copy()
    spurred[stub] = True
    assert np.array_equal(prune_spurs(cube, spurred, max_spur=2), truth)
    assert np.array_equal(prune_spurs(cube, spurred, max_spur=0), spurred)
    p = np.where(spurred, 0.99, 0.0)
    assert np.array_equal(prune_spurs(cube, spurred, 2, p, max_probability=0.95), spurred)
    p[stub] = 0.7
    assert np.array_equal(prune_spurs(cube, spurred, 2, p, max_probability=0.95), truth)


def test_long_dead_end_and_seams_to_the_boundary_are_kept():
    g = grid(6)
    # A straight seam from the boundary (x = 0) to the middle: its boundary end is not an open end.
    e = g.edges
    on_row = (np.abs(g.vertices[e[:, 0], 1] - 0.5) < 1e-9) & (np.abs(g.vertices[e[:, 1], 1] - 0.5) < 1e-9)
    short = on_row & (g.vertices[e].max(axis=1)[:, 0] <= 2 / 6 + 1e-9)
    assert short.sum() == 2
    ends = open_ends(g, short)
    assert len(ends) == 1 and abs(g.vertices[ends[0], 0] - 2 / 6) < 1e-9
    assert np.array_equal(prune_spurs(g, short, max_spur=2), short)  # it reaches the boundary: not a stub
    free = on_row & (g.vertices[e].min(axis=1)[:, 0] >= 1 / 6 - 1e-9) & (g.vertices[e].max(axis=1)[:, 0] <= 3 / 6
                                                                          + 1e-9)
    assert free.sum() == 2 and len(open_ends(g, free)) == 2
    assert not prune_spurs(g, free, max_spur=2).any()  # a free two-edge piece is a stub
    assert np.array_equal(prune_spurs(g, free, max_spur=1), free)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 3), st.integers(0, 2))
def test_property_ends_stage_invariants(seed, max_gap, max_spur):
    """Closing only adds eligible edges, at most ``max_gap`` per open end, and never makes a small shell; pruning
    only removes edges and never changes the shells."""
    cube = uv_cube(4)
    rng = np.random.default_rng(seed)
    truth = cube.uv_seams
    seams = truth.copy()
    seams[rng.choice(np.flatnonzero(truth), 6, replace=False)] = False
    extra = rng.choice(np.flatnonzero(~truth & seam_eligible(cube)), 4, replace=False)
    seams[extra] = True
    p = np.clip(np.where(truth, 0.9, 0.05) + 0.1 * rng.standard_normal(cube.n_edges), 0, 1)
    n_ends = len(open_ends(cube, seams))
    closed = close_gaps(cube, p, seams, seam_eligible(cube), max_gap=max_gap, min_shell_faces=10)
    assert (closed >= seams).all() and not (closed & ~seams & ~seam_eligible(cube)).any()
    assert int((closed & ~seams).sum()) <= max_gap * n_ends
    n0 = shell_labels(cube, seams)[0]
    n1, lab = shell_labels(cube, closed)
    if n1 > n0:
        assert np.bincount(lab).min() >= 10 or np.bincount(shell_labels(cube, seams)[1]).min() < 10
    pruned = prune_spurs(cube, closed, max_spur)
    assert (pruned <= closed).all()
    assert shell_labels(cube, pruned)[0] == n1


def test_postprocess_has_an_ends_stage_and_it_can_be_switched_off():
    cube = uv_cube(3)
    truth = cube.uv_seams
    gap = _chain_middles(cube, truth)[0]
    p = _probabilities(cube, truth, [gap])
    on = PostprocessParams(threshold=0.5, skeleton_distance=0, min_shell_faces=10, dst=False)
    stages = postprocess_stages(cube, p, on)
    assert list(stages) == ["threshold", "skeleton", "merge", "ends"]
    assert not stages["merge"][gap] and stages["ends"][gap]
    assert np.array_equal(postprocess(cube, p, on), truth)
    off = PostprocessParams(threshold=0.5, skeleton_distance=0, min_shell_faces=10, dst=False, max_gap=0, max_spur=0)
    assert np.array_equal(postprocess(cube, p, off), postprocess_stages(cube, p, off)["merge"])


def test_real_body_gaps_are_closed(mh_body):
    """On the MakeHuman body: five one-edge gaps in the artist's seams are all closed, the shells come back."""
    truth = mh_body.uv_seams
    rng = np.random.default_rng(0)
    gaps = rng.choice(_chain_middles(mh_body, truth), 5, replace=False)
    broken = truth.copy()
    broken[gaps] = False
    p = _probabilities(mh_body, truth, gaps)
    closed = close_gaps(mh_body, p, broken, seam_eligible(mh_body), max_gap=2, min_shell_faces=25)
    assert np.array_equal(closed, truth)
    assert shell_labels(mh_body, closed)[0] == shell_labels(mh_body, truth)[0]
