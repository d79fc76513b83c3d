import numpy as np
import pytest

from core.errors import MeshError, MeshRepairWarning
from core.io import load_mesh
from core.io.obj import read_obj, write_obj
from core.mesh import edge_ids, shell_labels

# A quad, a pentagon and a triangle in two groups, plus an unused vertex (#9); UVs per corner.
POLYGONS = """# test polygons
v 0 0 0
v 2 0 0
v 2 1 0
v 0 1 0
v 3 0 0
v 4 1 0
v 3.5 2 0
v 2.5 2 0
v 50 50 50
v 0 2 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vt 0.5 0.5
g left
f 1/1 2/2 3/3 4/4
f 4/4 3/3 10/5
g right
f 2/1 5/2 6/3 7/4 8/5
"""


@pytest.fixture
def polygons(tmp_path):
    path = tmp_path / "poly.obj"
    path.write_text(POLYGONS)
    return path


def test_polygons_triangulated_without_new_vertices(polygons):
    m = read_obj(polygons)
    assert m.n_vertices == 9  # 10 in the file, the unreferenced #9 dropped
    assert m.metadata["source_vertex_ids"].tolist() == [0, 1, 2, 3, 4, 5, 6, 7, 9]
    assert m.metadata["n_polygons"] == 3
    assert m.n_faces == 2 + 1 + 3
    assert int(m.diagonal_edges.sum()) == 1 + 2  # quad: one diagonal, pentagon: two
    assert m.n_polygon_edges == m.n_edges - 3
    assert not (m.uv_seams & m.diagonal_edges).any()


def test_quad_uses_shorter_diagonal(tmp_path):
    # Vertices 1 and 3 (1-based 2 and 4) are close; 0 and 2 far apart: the diagonal must be (1, 3).
    path = tmp_path / "kite.obj"
    path.write_text("v -5 0 0\nv 0 -1 0\nv 5 0 0\nv 0 1 0\nf 1 2 3 4\n")
    m = read_obj(path)
    assert m.edges[m.diagonal_edges].tolist() == [[1, 3]]


def test_diagonals_never_seams_even_with_per_face_uvs(tmp_path):
    # Two quads side by side with UVs that differ on their shared edge: that edge is a seam, diagonals are not.
    path = tmp_path / "two.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
                    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 5 0\nvt 6 0\nvt 6 1\nvt 5 1\n"
                    "f 1/1 2/2 5/3 4/4\nf 2/5 3/6 6/7 5/8\n")
    m = read_obj(path)
    assert m.edges[m.uv_seams].tolist() == [[1, 4]]
    assert int(m.diagonal_edges.sum()) == 2 and not (m.uv_seams & m.diagonal_edges).any()
    assert shell_labels(m, m.uv_seams)[0] == 2


def test_groups_kept_and_selected(polygons):
    m = read_obj(polygons)
    assert m.group_names == ("left", "right")
    assert m.face_group.tolist() == [0, 0, 0, 1, 1, 1]
    right = load_mesh(polygons, group="right")
    assert right.group_names == ("right",) and right.n_faces == 3 and right.n_vertices == 5
    assert right.metadata["source_vertex_ids"].tolist() == [1, 4, 5, 6, 7]
    with pytest.raises(MeshError, match=r"poly\.obj: no group named 'middle'; groups are: left, right"):
        load_mesh(polygons, group="middle")


def test_object_names_are_groups_when_no_g(tmp_path):
    path = tmp_path / "o.obj"
    path.write_text("o first\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no second\nv 0 0 1\nf 1 2 4\n")
    m = read_obj(path)
    assert m.group_names == ("first", "second") and m.face_group.tolist() == [0, 1]


def test_negative_indices_are_relative(tmp_path):
    path = tmp_path / "neg.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf -3/-3 -2/-2 -1/-1\n"
                    "v 1 1 0\nvt 1 1\nf -3/-3 -1/-1 -2/-2\n")
    m = read_obj(path)
    assert m.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    assert m.corner_uvs[1].tolist() == [[1, 0], [1, 1], [0, 1]]


def test_face_token_forms(tmp_path):
    path = tmp_path / "forms.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\n"
                    "f 1//1 2//1 3//1\nf 2/1/1 4/1/1 3/1/1\n")
    with pytest.warns(MeshRepairWarning, match=r"forms\.obj: 1 face\(s\) have no texture coordinates"):
        m = read_obj(path)
    assert m.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    # Only the second face has texture coordinates: the first becomes its own island (with a warning).
    assert m.has_uvs and int(m.uv_seams.sum()) == 1


def test_seams_from_values_not_vt_indices(tmp_path):
    # Repeated identical vt lines must not create seams.
    path = tmp_path / "dup.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 1 0\nvt 0 1\n"
                    "f 1/1 2/2 3/3\nf 2/5 4/4 3/6\n")
    m = read_obj(path)
    assert int(m.uv_seams.sum()) == 0 and shell_labels(m, m.uv_seams)[0] == 1


def test_write_obj_round_trip(tmp_path, polygons):
    m = read_obj(polygons)
    write_obj(tmp_path / "out.obj", m)
    back = read_obj(tmp_path / "out.obj")
    assert back.faces.tolist() == m.faces.tolist()
    np.testing.assert_allclose(back.vertices, m.vertices)
    assert back.uv_seams.tolist() == m.uv_seams.tolist()


@pytest.mark.data
def test_makehuman_body_counts(mh_body):
    assert mh_body.n_vertices == 13380 and mh_body.metadata["n_polygons"] == 13378
    assert mh_body.n_faces == 2 * 13378 and mh_body.n_edges == 40134
    assert mh_body.n_polygon_edges == 26756 and int(mh_body.diagonal_edges.sum()) == 40134 - 26756
    assert int(mh_body.uv_seams.sum()) == 1133 and not (mh_body.uv_seams & mh_body.diagonal_edges).any()
    assert shell_labels(mh_body, mh_body.uv_seams)[0] == 9
    # Every diagonal joins opposite corners of one quad: its two faces are that quad's two triangles.
    diag = mh_body.edges[mh_body.diagonal_edges]
    assert (edge_ids(mh_body, diag) >= 0).all() and (mh_body.topology.edge_face_count[mh_body.diagonal_edges] == 2).all()


# --- OBJ as real exporters write it ------------------------------------------------------------------------------

CLEAN = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
         "g side\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")
HOSTILE = ("\ufeff# exported by SomeTool\r\n"
           "mtllib scene.mtl # materials\r\n"
           "o thing # object\r\n"
           "v 0 0 0 # origin\r\n"
           "  v 1 0 0\r\n"
           "\tv 1 1 \\\r\n"
           "   0\r\n"
           "v 0 1 0#no space\r\n"
           "vt 0 0 # uv\r\nvt 1 0\r\nvt 1 1\r\nvt 0 1\r\n"
           "vn 0 0 1 # normal\r\n"
           "g side # group\r\n"
           "usemtl skin # material\r\n"
           "s off # smoothing\r\n"
           "f 1/1/1 2/2/1 \\\r\n"
           "  3/3/1 4/4/1 # a quad\r\n")


def test_bom_continuations_and_trailing_comments_are_obj(tmp_path):
    (tmp_path / "clean.obj").write_text(CLEAN)
    (tmp_path / "hostile.obj").write_bytes(HOSTILE.encode("utf-8"))
    clean, hostile = read_obj(tmp_path / "clean.obj"), read_obj(tmp_path / "hostile.obj")
    assert hostile.faces.tolist() == clean.faces.tolist()
    np.testing.assert_allclose(hostile.vertices, clean.vertices)
    np.testing.assert_allclose(hostile.corner_uvs, clean.corner_uvs)
    # `o` names a group until the first `g`: both are listed, the face is in `side`.
    assert hostile.group_names == ("thing", "side") and hostile.metadata["n_polygons"] == 1
    assert [hostile.group_names[g] for g in hostile.face_group] == ["side", "side"]


def test_errors_after_a_continuation_name_the_physical_line(tmp_path):
    path = tmp_path / "cont.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nf 1 2 \\\n 3\nv 0 1 0 # late\nf 1 2 \\\n  9\n")
    with pytest.raises(MeshError, match=r"cont\.obj: line 3: vertex index 3 out of range \(the file has 2 so far\)"):
        read_obj(path)
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n 3\nf 1 2 \\\n  9\n")
    with pytest.raises(MeshError, match=r"cont\.obj: line 6: vertex index 9 out of range"):
        read_obj(path)


@pytest.mark.parametrize("body,fragment", [
    ("f 1 2 " + "9" * 5000, "line 4: vertex index '999999999999999999999999'... (5000 characters) out of range"),
    ("f 1 2 -" + "9" * 5000, "line 4: vertex index '-99999999999999999999999'... (5001 characters) out of range"),
    ("f 1 2 " + "9" * 3000 + "x", "line 4: bad vertex index '999999999999999999999999'... (3001 characters)"),
    ("vt 0 0\nf 1/1 2/1 3/" + "7" * 4000, "line 5: texture coordinate index '777777777777777777777777'..."),
    ("f 1 2 3\n" + "q" * 5000, "line 5: not OBJ syntax ('qqqq"),
    ("v 0 0 " + "a" * 5000, "line 4: malformed vertex 'v 0 0 aaaa"),
])
def test_hostile_tokens_give_short_errors(tmp_path, body, fragment):
    path = tmp_path / "hostile.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + body + "\n")
    with pytest.raises(MeshError) as info:
        read_obj(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and fragment in message, message
    assert len(message) < len(str(path)) + 130, message


def test_unknown_group_message_stays_short(tmp_path):
    path = tmp_path / "groups.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "".join(f"g {'n' * 300}{i}\nf 1 2 3\n" for i in range(30)))
    with pytest.raises(MeshError, match=r"no group named 'x") as info:
        load_mesh(path, group="x" * 1000)
    assert len(str(info.value)) < 1200


def test_huge_index_costs_no_memory_or_time(tmp_path):
    import time

    path = tmp_path / "huge.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "f 1 2 3\n" * 1000 + "f 1 2 999999999999\n")
    start = time.perf_counter()
    with pytest.raises(MeshError, match=r"line 1004: vertex index 999999999999 out of range"):
        read_obj(path)
    assert time.perf_counter() - start < 2.0
