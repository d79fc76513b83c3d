import numpy as np
import trimesh

from core.uv.cut import cut_mesh, effective_seams, make_discs
from core.mesh import Mesh, edge_ids, shell_labels
from tests.core.learning_meshes import uv_cube


def grid(n=4):
    """Planar ``n x n`` square grid (open disc), two triangles per square."""
    t = np.linspace(0, 1, n + 1)
    x, y = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    f = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
            f += [(a, b, c), (a, c, d)]
    return Mesh(v, np.array(f), name="grid")


def test_cut_mesh_maps_back_and_matches_shells():
    cube = uv_cube(3)
    cut = cut_mesh(cube, cube.uv_seams)
    n, labels = shell_labels(cube, cube.uv_seams)
    assert cut.n_shells == n == 6
    assert np.array_equal(cut.shell_of_face, labels)
    # Every cut face is the source face over copies of the same vertices.
    assert np.array_equal(cut.source_vertex[cut.faces], cube.faces)
    assert np.array_equal(cut.vertices, cube.vertices[cut.source_vertex])
    # Each side of a 3x3 cube is a 4x4 vertex grid: 6 * 16 cut vertices, each shell a disc.
    assert len(cut.vertices) == 96
    assert cut.is_disc.all()
    assert np.array_equal(effective_seams(cube, cut), cube.uv_seams)


def test_no_seams_keeps_vertices_and_lone_seam_cuts_nothing():
    g = grid(4)
    cut = cut_mesh(g, np.zeros(g.n_edges, bool))
    assert len(cut.vertices) == g.n_vertices and cut.n_shells == 1
    # One interior edge between two interior vertices: its endpoints stay joined around their fans.
    e = edge_ids(g, np.array([[6, 12]]))[0]
    assert e >= 0 and g.topology.interior[e]
    seams = np.zeros(g.n_edges, bool)
    seams[e] = True
    cut = cut_mesh(g, seams)
    assert len(cut.vertices) == g.n_vertices
    assert not effective_seams(g, cut).any()


def test_closed_sphere_gets_two_edge_closing_cut():
    s = trimesh.creation.icosphere(2)
    m = Mesh(s.vertices, s.faces, name="sphere")
    seams, added, cut = make_discs(m, np.zeros(m.n_edges, bool))
    assert len(added) == 2
    assert seams.sum() == 2 and seams[added].all()
    # The two edges share a vertex (a path u-v-w) and open the sphere into a disc.
    assert len(np.unique(m.edges[added])) == 3
    assert cut.is_disc.all()


def test_torus_handles_are_cut_into_a_disc():
    t = trimesh.creation.torus(1.0, 0.3, 24, 12)
    m = Mesh(t.vertices, t.faces, name="torus")
    assert cut_mesh(m, np.zeros(m.n_edges, bool)).shell_stats["genus"].tolist() == [1]
    seams, added, cut = make_discs(m, np.zeros(m.n_edges, bool))
    assert cut.is_disc.all() and cut.n_shells == 1
    # Opening cut (2) + a meridian (12 edges) + a longitude (24 edges) on this 24x12 torus.
    assert len(added) == 2 + 12 + 24


def test_disc_with_holes_is_left_alone_unless_asked():
    g = grid(6)
    # Two separate slits inside the grid: each makes an inner boundary loop (an annulus-like planar shell).
    seams = np.zeros(g.n_edges, bool)
    for path in ([8, 9, 10], [29, 30, 31]):
        for a, b in zip(path, path[1:]):
            seams[edge_ids(g, np.array([[a, b]]))[0]] = True
    seams2, added, cut = make_discs(g, seams)
    assert len(added) == 0
    assert cut.shell_stats["boundary_loops"].tolist() == [3]
    assert cut.is_flattenable.all() and not cut.is_disc.all()
    seams3, added3, cut3 = make_discs(g, seams, shells=np.array([0]), connect_boundaries=True)
    assert len(added3) > 0 and cut3.is_disc.all()
    assert not (seams3 & ~seams)[np.setdiff1d(np.arange(g.n_edges), added3)].any()


def test_several_components_and_artist_body(mh_body):
    seams, added, cut = make_discs(mh_body, mh_body.uv_seams)
    assert cut.is_flattenable.all()
    assert cut.n_shells == 9 and len(added) == 0
