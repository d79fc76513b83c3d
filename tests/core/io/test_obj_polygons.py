"""Polygons in, polygons out: triangulation that never invents an edge, and OBJ that writes the polygons back."""

import numpy as np

from core.io import load_mesh
from core.io.obj import mesh_obj_text, read_obj, write_obj
from core.io.polygons import mesh_polygons, polygons_from_triangles
from core.mesh import Mesh, shell_labels


def polygon_edges(polygons: list[list[int]]) -> set[tuple[int, int]]:
    return {tuple(sorted((p[k], p[(k + 1) % len(p)]))) for p in polygons for k in range(len(p))}


def check_no_invented_edges(mesh: Mesh, polygons: list[list[int]]):
    """Every diagonal is new (not a polygon edge), every edge has at most two faces, as the polygons do."""
    ids = mesh.metadata.get("source_vertex_ids", np.arange(mesh.n_vertices))
    edges = {tuple(sorted(ids[e].tolist())) for e in mesh.edges[mesh.diagonal_edges]}
    assert not edges & polygon_edges(polygons)
    assert not mesh.topology.nonmanifold.any()
    assert int(mesh.diagonal_edges.sum()) == sum(len(p) - 3 for p in polygons)


def obj(positions, polygons, uvs=None) -> str:
    out = ["v %r %r %r" % tuple(map(float, p)) for p in positions]
    if uvs is None:
        out += ["f " + " ".join(str(v + 1) for v in p) for p in polygons]
    else:
        out += ["vt %r %r" % tuple(map(float, t)) for t in uvs]
        out += ["f " + " ".join(f"{v + 1}/{t + 1}" for v, t in p) for p in polygons]
    return "\n".join(out) + "\n"


# A pentagon 0-4 in the plane and a fin triangle (0, 5, 3) above it: the pentagon's fan from corner 0 would add
# the diagonal (0, 3), which the fin already has.
PENTAGON = [[0, 0, 0], [1, 0, 0], [1.5, 1, 0], [0.5, 1.8, 0], [-0.5, 1, 0], [0.2, 0.9, 1]]
FIN = [[0, 1, 2, 3, 4], [0, 5, 3]]


def test_ngon_fan_that_would_duplicate_an_edge_starts_elsewhere(tmp_path):
    path = tmp_path / "fin.obj"
    # The fin is its own UV island; the pentagon is one island.
    uvs = [[0, 0], [1, 0], [1.5, 1], [0.5, 1.8], [-0.5, 1], [5, 5], [6, 5], [5, 6]]
    polys = [[(v, v) for v in FIN[0]], [(0, 5), (5, 6), (3, 7)]]
    path.write_text(obj(PENTAGON, polys, uvs))
    mesh = read_obj(path)
    check_no_invented_edges(mesh, FIN)
    write_obj(tmp_path / "back.obj", mesh, polygons=True)
    back = read_obj(tmp_path / "back.obj")
    assert back.faces.tolist() == mesh.faces.tolist() and back.uv_seams.tolist() == mesh.uv_seams.tolist()
    # The file's own shells: the pentagon and the fin (a duplicated edge would be non-manifold, split the pentagon
    # and give a third shell).
    assert shell_labels(mesh, mesh.uv_seams)[0] == 2
    assert not (mesh.uv_seams & mesh.diagonal_edges).any()


def test_ngons_without_conflicts_keep_the_fan_from_their_first_corner(tmp_path):
    path = tmp_path / "hex.obj"
    angles = np.linspace(0, 2 * np.pi, 7)[:-1]
    path.write_text(obj(np.c_[np.cos(angles), np.sin(angles), np.zeros(6)], [list(range(6))]))
    mesh = read_obj(path)
    assert mesh.faces.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]


def test_every_fan_blocked_falls_back_to_ear_clipping(tmp_path):
    # A hexagon whose three long diagonals are edges of fins: every fan needs one of them, ears do not.
    angles = np.linspace(0, 2 * np.pi, 7)[:-1]
    positions = np.r_[np.c_[np.cos(angles), np.sin(angles), np.zeros(6)], [[0, 0, 1], [0, 0, 2], [0, 0, 3]]]
    polygons = [list(range(6)), [0, 6, 3], [1, 7, 4], [2, 8, 5]]
    path = tmp_path / "blocked.obj"
    path.write_text(obj(positions, polygons))
    mesh = read_obj(path)
    check_no_invented_edges(mesh, polygons)
    assert mesh.n_faces == 4 + 3
    # Written back as polygons, it reads as the same triangles.
    write_obj(tmp_path / "back.obj", mesh, polygons=True)
    assert read_obj(tmp_path / "back.obj").faces.tolist() == mesh.faces.tolist()


def test_two_quads_sharing_a_diagonal_split_differently(tmp_path):
    # Quads (0,1,2,3) and (0,4,2,5) both have 0-2 as their shorter diagonal: only one may use it.
    positions = [[0, 0, 0], [1, -0.2, 0], [1, 1, 0], [-0.2, 1, 0], [1.5, 0, 1], [0, 1.5, 1]]
    polygons = [[0, 1, 2, 3], [0, 4, 2, 5]]
    path = tmp_path / "pair.obj"
    path.write_text(obj(positions, polygons))
    mesh = read_obj(path)
    check_no_invented_edges(mesh, polygons)
    write_obj(tmp_path / "back.obj", mesh, polygons=True)
    assert read_obj(tmp_path / "back.obj").faces.tolist() == mesh.faces.tolist()


def grid_polygons(n: int = 4):
    """An n x n (n >= 3) quad grid whose rows 1 and 2 are pentagons: a vertex in the middle of each edge between
    them. Returns ``(positions, polygons, corners as (vertex, vt), vt table)``; the UVs are the grid itself, cut
    along the column x = n/2 (one shell each side)."""
    positions, index = [], {}

    def vid(x, y):
        if (x, y) not in index:
            index[(x, y)] = len(positions)
            # Mid-edge vertices stand off their edge's line, so no triangle is flat.
            positions.append([x, y, 0.1 * x * y + (0.2 if x % 1 else 0.0)])
        return index[(x, y)]

    polygons = []
    for j in range(n):
        for i in range(n):
            quad = [vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)]
            if j == 1:
                quad.insert(3, vid(i + 0.5, 2))
            elif j == 2:
                quad.insert(1, vid(i + 0.5, 2))
            polygons.append(quad)
    positions = np.array(positions)
    uv_of = {}
    corners = []
    for p in polygons:
        right = np.mean([positions[v][0] for v in p]) > n / 2
        row = []
        for v in p:
            key = (v, right)
            if key not in uv_of:
                uv_of[key] = len(uv_of)
            row.append((v, uv_of[key]))
        corners.append(row)
    uvs = np.zeros((len(uv_of), 2))
    for (v, right), t in uv_of.items():
        uvs[t] = positions[v][:2] / n + (2.0 if right else 0.0, 0.0)
    return positions, polygons, corners, uvs


def read_polygons(mesh: Mesh) -> list[tuple[int, ...]]:
    """The mesh's polygons as cycles of source vertex ids, each rotated to start at its smallest vertex."""
    _, corners, start = mesh_polygons(mesh)
    ids = mesh.metadata.get("source_vertex_ids", np.arange(mesh.n_vertices))
    out = []
    for p in range(len(start) - 1):
        c = ids[corners[start[p]:start[p + 1]]].tolist()
        k = c.index(min(c))
        out.append(tuple(c[k:] + c[:k]))
    return out


def canonical(polygons) -> list[tuple[int, ...]]:
    out = []
    for c in polygons:
        c = list(c)
        k = c.index(min(c))
        out.append(tuple(c[k:] + c[:k]))
    return out


def test_mesh_polygons_rebuilds_the_files_polygons(tmp_path):
    positions, polygons, corners, uvs = grid_polygons()
    path = tmp_path / "grid.obj"
    path.write_text(obj(positions, corners, uvs))
    mesh = read_obj(path)
    check_no_invented_edges(mesh, polygons)
    assert read_polygons(mesh) == canonical(polygons)
    assert polygons_from_triangles(mesh) is None  # it has pentagons


def test_polygons_written_back_read_the_same(tmp_path):
    positions, polygons, corners, uvs = grid_polygons()
    (tmp_path / "grid.obj").write_text(obj(positions, corners, uvs))
    mesh = read_obj(tmp_path / "grid.obj")
    write_obj(tmp_path / "back.obj", mesh, polygons=True)
    text = (tmp_path / "back.obj").read_text()
    sizes = sorted(len(line.split()) - 1 for line in text.splitlines() if line.startswith("f "))
    assert sizes == sorted(len(p) for p in polygons)
    back = read_obj(tmp_path / "back.obj")
    assert back.faces.tolist() == mesh.faces.tolist()
    assert back.uv_seams.tolist() == mesh.uv_seams.tolist() and int(back.uv_seams.sum()) == 4
    assert shell_labels(back, back.uv_seams)[0] == shell_labels(mesh, mesh.uv_seams)[0] == 2
    assert read_polygons(back) == read_polygons(mesh)
    np.testing.assert_allclose(back.corner_uvs, mesh.corner_uvs, atol=1e-8)
    # Without the option: triangles.
    assert {len(line.split()) for line in mesh_obj_text(mesh).splitlines() if line.startswith("f ")} == {4}


def test_a_cut_through_a_diagonal_writes_that_polygon_as_triangles(tmp_path):
    positions, polygons, corners, uvs = grid_polygons(3)
    (tmp_path / "grid.obj").write_text(obj(positions, corners, uvs))
    mesh = read_obj(tmp_path / "grid.obj")
    # Move the UVs of the first triangle only: its quad's two triangles now disagree along their diagonal.
    corner_uvs = mesh.corner_uvs.copy()
    corner_uvs[0] += 10.0
    text = mesh_obj_text(mesh, corner_uvs, polygons=True)
    (tmp_path / "cut.obj").write_text(text)
    back = read_obj(tmp_path / "cut.obj")
    sizes = [len(line.split()) - 1 for line in text.splitlines() if line.startswith("f ")]
    assert sizes.count(3) == 2 and len(sizes) == len(polygons) + 1
    assert back.faces.tolist() == mesh.faces.tolist()
    np.testing.assert_allclose(back.corner_uvs, corner_uvs, atol=1e-8)


def test_a_quad_split_along_its_longer_diagonal_is_still_written_as_a_quad(tmp_path):
    # A generated mesh (the demo creatures, a morphed MakeHuman body) may split a quad along its longer diagonal.
    # The artist's polygons are what a round trip keeps: the quad is written whole, and read back along its shorter
    # diagonal, with the same polygons and polygon edges.
    positions = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0], [4, 0, 0], [5, 1.5, 0]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])  # quad 1-4-5-2 split along its longer 1-5
    diag = np.zeros((4, 3), dtype=bool)  # corner k is the edge faces[f, k] -> faces[f, k + 1]
    diag[0, 2] = diag[1, 0] = diag[2, 2] = diag[3, 0] = True  # 2->0, 0->2, 5->1, 1->5
    mesh = Mesh(positions, faces, diagonal_corners=diag)
    text = mesh_obj_text(mesh, polygons=True)
    assert [len(line.split()) - 1 for line in text.splitlines() if line.startswith("f ")] == [4, 4]
    (tmp_path / "back.obj").write_text(text)
    back = read_obj(tmp_path / "back.obj")
    assert read_polygons(back) == read_polygons(mesh)
    polygon_edges = [sorted(map(tuple, m.edges[~m.diagonal_edges].tolist())) for m in (mesh, back)]
    assert polygon_edges[0] == polygon_edges[1]
    assert sorted(map(tuple, back.edges[back.diagonal_edges].tolist())) == [(0, 2), (2, 4)]


def test_polygons_without_uvs_and_meshes_without_polygons(tmp_path):
    positions, polygons, _, _ = grid_polygons(3)
    (tmp_path / "bare.obj").write_text(obj(positions, polygons))
    mesh = read_obj(tmp_path / "bare.obj")
    text = mesh_obj_text(mesh, polygons=True)
    assert "vt " not in text and sorted(len(l.split()) - 1 for l in text.splitlines() if l[:2] == "f ") == \
        sorted(len(p) for p in polygons)
    tri = Mesh(np.eye(3), np.array([[0, 1, 2]]))
    assert mesh_obj_text(tri, polygons=True).splitlines()[-1] == "f 1 2 3"


def test_loaded_quads_keep_their_corner_order(tmp_path):
    # Quads split along either diagonal are written with their corners in the file's order (rotated at most).
    path = tmp_path / "quads.obj"
    positions = [[0, 0, 0], [3, 0, 0], [3, 1, 0], [0, 1, 0], [3, 3, 0], [0, 3, 0]]
    path.write_text(obj(positions, [[0, 1, 2, 3], [3, 2, 4, 5]]))
    mesh = load_mesh(path)
    assert read_polygons(mesh) == [(0, 1, 2, 3), (2, 4, 5, 3)]
