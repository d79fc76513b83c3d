import numpy as np
import pytest

from core.cli import main as cli_main
from core.data.demo import _signed_areas, catmull_clark, demo_character, demo_family
from core.io import load_mesh
from core.mesh import build_edge_topology, mesh_components, seams_to_cut_flags, shell_labels


def test_catmull_clark_cube_counts_and_seam_children():
    # Unit cube as 6 outward quads.
    p = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    q = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
    seams = np.array([[0, 1], [1, 3]])
    p2, q2, s2 = catmull_clark(p, q, seams)
    assert p2.shape == (8 + 12 + 6, 3) and q2.shape == (24, 4) and s2.shape == (4, 2)
    # Cube corner rule: (Q + 2R + (n-3)P)/n with n = 3 moves (0,0,0) to (Q + 2R)/3 = (1/3 + 2/6)/3 = 2/9 per axis.
    assert np.allclose(p2[0], 2 / 9)
    # Every child seam is an edge of the new quads and touches an old seam endpoint.
    quad_edges = {tuple(sorted((a, b))) for f in q2.tolist() for a, b in zip(f, f[1:] + f[:1])}
    assert all(tuple(sorted(e)) in quad_edges for e in s2.tolist())
    assert sorted(set(s2[:, 0].tolist())) == [0, 1, 3]
    # Closed quad mesh stays closed: V - E + F = 2.
    assert len(p2) - len(quad_edges) + len(q2) == 2


@pytest.mark.parametrize("seed", [0, 1, 2, 5, 23])
def test_demo_character_is_labelled_by_construction(seed):
    m = demo_character(seed)
    topo = m.topology
    assert 5000 <= m.n_faces <= 15000
    assert topo.boundary.sum() == 0 and topo.nonmanifold.sum() == 0
    assert m.n_vertices - m.n_edges + m.n_faces == 2  # closed genus 0
    assert mesh_components(m)[0] == 1
    constructed = m.metadata["constructed_seams"]
    assert np.array_equal(m.uv_seams, constructed)
    assert not (constructed & m.diagonal_edges).any()
    n_shells, shell = shell_labels(m, constructed)
    # Torso and neck+head, plus 4 limbs (biped), or 4 or 6 legs and maybe a tail (creature).
    expected = {6} if m.metadata["kind"] == "biped" else {6, 7, 8, 9}
    assert n_shells in expected
    # Every shell is a disc: after cutting, each has Euler characteristic 1.
    import igl
    _, cut_f, _ = igl.cut_mesh(m.vertices, m.faces, seams_to_cut_flags(m, constructed).astype(np.int64))
    for s in range(n_shells):
        f = np.asarray(cut_f)[shell == s]
        t = build_edge_topology(f)
        assert len(np.unique(f)) - t.n_edges + len(f) == 1
    # UVs: in the unit square, no flipped or degenerate triangle.
    assert m.corner_uvs.min() >= 0 and m.corner_uvs.max() <= 1
    assert (_signed_areas(m.corner_uvs) > 0).all()


def test_both_kinds_occur():
    kinds = [demo_character(s).metadata["kind"] for s in range(8)]
    assert {"biped", "creature"} <= set(kinds)


def test_demo_family_is_seeded_and_varied():
    a = demo_family(3, seed=4)
    b = demo_family(2, seed=4)
    assert np.array_equal(a[1].vertices, b[1].vertices) and np.array_equal(a[1].faces, b[1].faces)
    assert len({m.n_faces for m in a} | {demo_family(3, seed=5)[0].n_faces}) >= 2
    extents = np.array([np.ptp(m.vertices, axis=0) for m in a])
    assert np.ptp(extents, axis=0).max() > 0.1


def test_cli_demo_writes_labelled_obj(tmp_path):
    assert cli_main(["--quiet", "demo", "--out", str(tmp_path), "--count", "2", "--seed", "3"]) == 0
    for i in range(2):
        back = load_mesh(tmp_path / f"demo_{i:03d}.obj")
        made = demo_character(3 * 100003 + i)
        assert back.n_vertices == made.n_vertices
        assert int(back.uv_seams.sum()) == int(made.uv_seams.sum())
        assert shell_labels(back, back.uv_seams)[0] == shell_labels(made, made.uv_seams)[0]
    assert cli_main(["--quiet", "demo", "--out", str(tmp_path), "--count", "0"]) == 2
