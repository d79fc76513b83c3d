import numpy as np
import pytest

from core.mesh import (Mesh, build_edge_topology, edge_ids, mesh_components, seams_from_corner_uvs,
                       seams_to_cut_flags, shell_labels)


def two_triangles():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    return v, f


def test_canonical_edges_sorted_unique():
    v, f = two_triangles()
    topo = build_edge_topology(f)
    assert topo.edges.tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]
    assert topo.edge_face_count.tolist() == [1, 2, 1, 1, 1]
    # face_edges[f,k] is the edge F[f,k] -> F[f,k+1]
    for fi in range(2):
        for k in range(3):
            a, b = sorted((f[fi, k], f[fi, (k + 1) % 3]))
            assert topo.edges[topo.face_edges[fi, k]].tolist() == [a, b]
    assert topo.boundary.sum() == 4 and topo.interior.sum() == 1


def test_uv_seams_by_value_and_cut_flags():
    v, f = two_triangles()
    uv_same = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], float)
    mesh = Mesh(v, f, corner_uvs=uv_same)
    assert mesh.uv_seams.tolist() == [False] * 5
    uv_cut = uv_same.copy()
    uv_cut[1, 1] = [2, 2]  # second face moves vertex 2's UV: the shared edge (0,2) becomes a seam
    seams = seams_from_corner_uvs(mesh, uv_cut)
    assert seams.tolist() == [False, True, False, False, False]
    flags = seams_to_cut_flags(mesh, seams)
    assert flags.tolist() == [[False, False, True], [True, False, False]]
    assert shell_labels(mesh, seams)[0] == 2
    # marking boundary edges as seams cuts nothing more
    assert shell_labels(mesh, seams | mesh.topology.boundary)[0] == 2
    assert mesh_components(mesh)[0] == 1


def test_edge_ids_lookup():
    v, f = two_triangles()
    mesh = Mesh(v, f)
    assert edge_ids(mesh, [[2, 0], [3, 2], [1, 3]]).tolist() == [1, 4, -1]


def test_wrong_length_edge_array_is_rejected():
    v, f = two_triangles()
    with pytest.raises(ValueError, match=r"one per canonical edge"):
        seams_to_cut_flags(Mesh(v, f), np.zeros(3, bool))


def test_mesh_arrays_are_read_only_and_the_callers_stay_writeable():
    v, f = two_triangles()
    uv = np.zeros((2, 3, 2))
    mesh = Mesh(v, f, corner_uvs=uv)
    for name in ("vertices", "faces", "corner_uvs", "face_group", "diagonal_corners"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(mesh, name)[0] = 1
    with pytest.raises(ValueError, match="read-only"):
        mesh.with_vertices(v * 2).vertices[0, 0] = 5.0
    # The mesh holds read-only views: the arrays it was built from are not frozen behind the caller's back.
    assert v.flags.writeable and uv.flags.writeable
