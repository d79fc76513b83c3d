import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st
from scipy.sparse.csgraph import connected_components, dijkstra

import pytest

from core.seams.nested import nested_seams
from core.seams.skeleton import one_edge_thick, polygon_topology, seam_eligible, skeletonize, vertex_probabilities
from tests.core.learning_meshes import uv_cube
from tests.core.uv.test_cut import grid


def _labels(mesh, edges_mask):
    """Component label of every vertex in the graph of the ``edges_mask`` edges (-1 for untouched vertices)."""
    e = mesh.edges[edges_mask]
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(mesh.n_vertices,) * 2)
    _, lab = connected_components(g, directed=False)
    lab = lab.astype(np.int64)
    touched = np.zeros(mesh.n_vertices, bool)
    touched[e.reshape(-1)] = True
    return np.where(touched, lab, -1)


def _check_skeleton(mesh, cand, seams, distance):
    assert one_edge_thick(mesh, seams)
    assert not (seams & ~cand).any()
    # Topology: each candidate component holds exactly one seam component, or none when it was small enough
    # to thin down to a single vertex (then its diameter is at most 2 * distance edges).
    cl, sl = _labels(mesh, cand), _labels(mesh, seams)
    sv = np.flatnonzero(sl >= 0)
    pairs = set(zip(cl[sv].tolist(), sl[sv].tolist()))
    per_cand = {}
    for c, s_ in pairs:
        per_cand.setdefault(c, set()).add(s_)
    assert all(len(v) == 1 for v in per_cand.values())
    e = mesh.edges[cand]
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(mesh.n_vertices,) * 2).tocsr()
    for c in set(cl[cl >= 0].tolist()) - set(per_cand):
        members = np.flatnonzero(cl == c)
        d = dijkstra(g, directed=False, indices=members, unweighted=True)[:, members]
        assert d.max() <= 2 * distance
    # Every candidate vertex is within `distance` candidate edges of a skeleton vertex.
    cv = np.unique(mesh.edges[cand])
    sv = np.unique(mesh.edges[seams])
    if len(sv):
        d = dijkstra(g, directed=False, indices=sv, min_only=True, unweighted=True)
        covered = np.isin(cl[cv], list(per_cand))
        assert d[cv[covered]].max() <= distance


def _band(n=12, width=3):
    """A grid with a band of candidate edges ``width`` rows wide across it (a thick straight seam)."""
    g = grid(n)
    rows = g.vertices[:, 1] * n
    mid = n // 2
    in_band = np.abs(rows - mid) <= (width - 1) / 2 + 1e-9
    cand = in_band[g.edges[:, 0]] & in_band[g.edges[:, 1]] & g.topology.interior
    # Probability highest on the middle row.
    p = np.where(cand, 0.9 - 0.1 * np.abs(rows[g.edges].mean(1) - mid), 0.0)
    return g, cand, p


def test_thick_band_thins_to_its_middle_line():
    g, cand, p = _band(12, 3)
    seams = skeletonize(g, cand, p, distance=2)
    _check_skeleton(g, cand, seams, 2)
    rows = g.vertices[:, 1] * 12
    # The remaining seam is the middle row (the highest probabilities), minus at most `distance` at each end.
    on_mid = np.abs(rows[g.edges[seams]] - 6).max(1) < 1e-9
    assert on_mid.all()
    assert 8 <= seams.sum() <= 10


SKELETONS = {"paper": skeletonize,
             "nested": lambda mesh, cand, p, distance: nested_seams(mesh, p, cand, distance)}
"""Both skeletons (the paper's thinning and core.seams.nested) as ``f(mesh, candidates, probabilities, distance)``."""


@pytest.mark.parametrize("skeleton", SKELETONS.values(), ids=SKELETONS)
def test_distance_zero_keeps_every_candidate_vertex(skeleton):
    g, cand, p = _band(8, 3)
    seams = skeleton(g, cand, p, 0)
    assert set(np.unique(g.edges[seams]).tolist()) == set(np.unique(g.edges[cand]).tolist())
    assert one_edge_thick(g, seams)


@pytest.mark.parametrize("skeleton", SKELETONS.values(), ids=SKELETONS)
def test_loops_survive_thinning(skeleton):
    cube = uv_cube(4)
    cand = cube.uv_seams.copy()
    seams = skeleton(cube, cand, cand * 0.9, 3)
    # The cube's 12 sharp edges form loops around every side; thinning must keep them all.
    assert np.array_equal(seams, cand)


def test_vertex_probability_is_max_over_edges():
    g = grid(2)
    p = np.linspace(0, 1, g.n_edges) * seam_eligible(g)
    pv = vertex_probabilities(g, p)
    for v in range(g.n_vertices):
        inc = (g.edges == v).any(1) & seam_eligible(g)
        assert pv[v] == (p[inc].max() if inc.any() else 0)


def test_quads_count_as_polygons():
    from core.io.obj import read_obj
    import tempfile, pathlib
    text = "".join(f"v {x} {y} 0\n" for y in range(4) for x in range(4))
    text += "".join(f"f {y*4+x+1} {y*4+x+2} {(y+1)*4+x+2} {(y+1)*4+x+1}\n" for y in range(3) for x in range(3))
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / "quads.obj"
        path.write_text(text)
        m = read_obj(path)
    pt = polygon_topology(m)
    assert pt.n_polygons == 9
    assert (np.diff(pt.edge_ptr) == 4).all()
    # All eligible edges as candidates: every inner quad is filled; the skeleton leaves no quad closed.
    cand = seam_eligible(m)
    seams = skeletonize(m, cand, cand * 0.5, distance=3)
    assert one_edge_thick(m, seams)
    assert not seams[m.diagonal_edges].any()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), thr=st.floats(0.2, 0.8), distance=st.integers(0, 4))
def test_property_skeleton_is_one_edge_thick(seed, thr, distance):
    g = grid(7)
    rng = np.random.default_rng(seed)
    # Smooth-ish random field so candidates form blobs and bands, not just noise.
    c = rng.random((3, 2))
    field = sum(np.exp(-((g.vertices[:, :2] - ci) ** 2).sum(1) / 0.05) for ci in c)
    p = np.clip(0.5 * (field[g.edges[:, 0]] + field[g.edges[:, 1]]) + 0.2 * rng.random(g.n_edges), 0, 1)
    p *= seam_eligible(g)
    cand = (p >= thr) & seam_eligible(g)
    seams = skeletonize(g, cand, p, distance)
    _check_skeleton(g, cand, seams, distance)
