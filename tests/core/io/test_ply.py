import numpy as np
import pytest
import trimesh

from core.errors import MeshError
from core.io import load_mesh
from core.io.ply import ply_bytes, read_ply, write_ply
from tests.core.io.test_gltf import seam_grid

ASCII_QUADS = """ply
format ascii 1.0
comment two quads and a triangle, a colour per vertex, an edge element after the faces
element vertex 8
property float x
property float y
property float z
property uchar red
element face 3
property list uchar int vertex_indices
element edge 1
property int vertex1
property int vertex2
end_header
0 0 0 255
1 0 0 255
2 0 0 255
0 1 0 255
1 1 0 255
2 1 0 255
1 2 0 255
9 9 9 0
4 0 1 4 3
4 1 2 5 4
3 3 5 6
0 1
"""


def test_ascii_polygons_are_triangulated_without_new_vertices(tmp_path):
    path = tmp_path / "quads.ply"
    path.write_text(ASCII_QUADS)
    m = load_mesh(path)
    # Vertex 7 is unreferenced and dropped; two quads give 4 triangles, plus the triangle.
    assert (m.n_vertices, m.n_faces) == (7, 5)
    assert m.metadata["n_polygons"] == 3
    assert int(m.diagonal_edges.sum()) == 2 and m.n_polygon_edges == m.n_edges - 2
    assert m.corner_uvs is None


def _binary(endian: str, with_uv_per_vertex: bool) -> bytes:
    """A big- or little-endian PLY of seam_grid(2), vertices split at the seam column with per-vertex uv."""
    from core.io.gltf import split_corners

    grid = seam_grid(2)
    src, tris, uvs = split_corners(grid.faces, grid.corner_uvs)
    e = "<" if endian == "little" else ">"
    props = ["property double x", "property double y", "property double z"]
    cols = [("x", e + "f8"), ("y", e + "f8"), ("z", e + "f8")]
    if with_uv_per_vertex:
        props += ["property float s", "property float t"]
        cols += [("s", e + "f4"), ("t", e + "f4")]
    head = "\n".join(["ply", f"format binary_{endian}_endian 1.0", f"element vertex {len(src)}", *props,
                      f"element face {len(tris)}", "property list uchar uint vertex_index", "end_header"]) + "\n"
    vert = np.zeros(len(src), dtype=cols)
    for k, c in enumerate("xyz"):
        vert[c] = grid.vertices[src, k]
    if with_uv_per_vertex:
        vert["s"], vert["t"] = uvs[:, 0], uvs[:, 1]
    faces = np.zeros(len(tris), dtype=[("n", "u1"), ("v", e + "u4", (3,))])
    faces["n"], faces["v"] = 3, tris
    return head.encode() + vert.tobytes() + faces.tobytes()


@pytest.mark.parametrize("endian", ["little", "big"])
def test_binary_per_vertex_uvs_are_welded_back(tmp_path, endian):
    path = tmp_path / "grid.ply"
    path.write_bytes(_binary(endian, True))
    m = read_ply(path)
    assert (m.n_vertices, m.n_faces, int(m.uv_seams.sum())) == (9, 8, 2)
    np.testing.assert_array_equal(np.sort(m.vertices[m.edges[m.uv_seams]][:, :, 0].ravel()), [1, 1, 1, 1])


def test_binary_without_uvs_is_not_welded(tmp_path):
    path = tmp_path / "grid.ply"
    path.write_bytes(_binary("big", False))
    m = read_ply(path)
    # Geometry-only files keep their vertices: the split seam column stays split (12 vertices, a crack).
    assert (m.n_vertices, m.n_faces, m.corner_uvs is None) == (12, 8, True)


@pytest.mark.parametrize("binary", [True, False])
def test_round_trip_with_corner_uvs(tmp_path, binary):
    grid = seam_grid(4)
    write_ply(tmp_path / "g.ply", grid, binary=binary)
    back = read_ply(tmp_path / "g.ply")
    assert back.faces.tolist() == grid.faces.tolist()
    np.testing.assert_allclose(back.vertices, grid.vertices)
    assert back.uv_seams.tolist() == grid.uv_seams.tolist() and int(back.uv_seams.sum()) == 4


def test_trimesh_can_read_what_we_write_and_we_read_trimesh(tmp_path):
    grid = seam_grid(3).without_uvs()
    (tmp_path / "ours.ply").write_bytes(ply_bytes(grid))
    theirs = trimesh.load(tmp_path / "ours.ply", process=False)
    assert theirs.faces.tolist() == grid.faces.tolist()
    (tmp_path / "theirs.ply").write_bytes(trimesh.exchange.ply.export_ply(theirs, encoding="ascii"))
    assert read_ply(tmp_path / "theirs.ply").faces.tolist() == grid.faces.tolist()


@pytest.mark.parametrize("text,fragment", [
    ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
     "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
     "face 0: vertex index 7 out of range (the file has 3 vertices)"),
    ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
     "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n",
     "truncated PLY data: element 'vertex' needs 3 rows"),
    ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
     "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n",
     "malformed number in element 'vertex'"),
    ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
     "end_header\n0 0 0\n1 0 0\n0 1 0\n", "no faces (a PLY point cloud"),
    ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n",
     "PLY header has no end_header line"),
    ("ply\nformat zip 1.0\nend_header\n", "unknown PLY format 'zip'"),
    ("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n", "unknown PLY type 'quad'"),
    ("solid cube\nfacet normal 0 0 1\n", "not a PLY file (it does not start with 'ply')"),
])
def test_bad_ply_messages(tmp_path, text, fragment):
    path = tmp_path / "bad.ply"
    path.write_text(text)
    with pytest.raises(MeshError) as info:
        read_ply(path)
    assert fragment in str(info.value) and str(info.value).startswith(str(path) + ": ")


def test_truncated_binary_faces(tmp_path):
    path = tmp_path / "cut.ply"
    path.write_bytes(_binary("little", True)[:-5])
    with pytest.raises(MeshError, match=r"cut\.ply: truncated PLY data in element 'face'"):
        read_ply(path)
