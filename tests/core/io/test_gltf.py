import base64
import json
import struct
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.cli.info import mesh_info
from core.errors import MeshError, MeshRepairWarning
from core.io import load_mesh
from core.io.gltf import read_gltf, split_corners, write_gltf
from core.io.polygons import weld_positions
from core.mesh import Mesh, shell_labels
from tests.conftest import require_data


def seam_grid(n: int = 4) -> Mesh:
    """An n x n grid of quads (2 triangles each) whose UVs are cut along the column x = n/2."""
    xs, ys = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="xy")
    vertices = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)]).astype(float)
    vid = lambda i, j: j * (n + 1) + i  # noqa: E731
    faces = []
    for j in range(n):
        for i in range(n):
            faces += [[vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)], [vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)]]
    faces = np.array(faces)
    corner_uvs = vertices[faces][:, :, :2] / n
    right = vertices[faces][:, :, 0].mean(axis=1) > n / 2
    corner_uvs[right] += [2.0, 0.0]
    return Mesh(vertices, faces, corner_uvs=corner_uvs, name="grid")


def test_seam_grid_fixture_has_exact_seams():
    m = seam_grid(4)
    assert (m.n_vertices, m.n_faces, int(m.uv_seams.sum())) == (25, 32, 4)
    seam_pairs = m.edges[m.uv_seams]
    assert np.all(m.vertices[seam_pairs][:, :, 0] == 2.0)


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_round_trip_keeps_vertices_faces_and_seams(tmp_path, suffix):
    m = seam_grid(4)
    path = tmp_path / f"grid{suffix}"
    write_gltf(path, m)
    back = read_gltf(path)
    assert back.n_vertices == 25 and back.faces.tolist() == m.faces.tolist()
    np.testing.assert_allclose(back.vertices, m.vertices, atol=1e-6)
    assert back.uv_seams.tolist() == m.uv_seams.tolist()
    assert shell_labels(back, back.uv_seams)[0] == 2
    np.testing.assert_allclose(back.corner_uvs, m.corner_uvs, atol=1e-6)
    # The file itself holds the seam column twice: 25 + 5 split vertices.
    raw = path.read_bytes()
    doc = json.loads(raw[20:20 + struct.unpack_from("<I", raw, 12)[0]] if suffix == ".glb" else raw)
    pos = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
    assert pos["count"] == 30
    assert sorted(doc["meshes"][0]["primitives"][0]["attributes"]) == ["NORMAL", "POSITION", "TEXCOORD_0"]
    # A default material, so viewers that show UVs only on a material (three.js, trimesh) show them.
    material = doc["materials"][doc["meshes"][0]["primitives"][0]["material"]]
    assert material["pbrMetallicRoughness"]["baseColorFactor"] == [0.8, 0.8, 0.8, 1.0] and material["doubleSided"]


def test_trimesh_reads_the_written_uvs_through_the_material(tmp_path):
    import trimesh  # a dependency (pyproject.toml)

    m = seam_grid(4)
    write_gltf(tmp_path / "grid.glb", m)
    scene = trimesh.load(tmp_path / "grid.glb")
    geometry = next(iter(scene.geometry.values()))
    assert isinstance(geometry.visual, trimesh.visual.TextureVisuals) and geometry.visual.uv.shape == (30, 2)
    assert geometry.visual.material is not None


def test_write_without_uvs_and_without_normals(tmp_path):
    m = seam_grid(2).without_uvs()
    write_gltf(tmp_path / "a.glb", m, normals=False)
    back = read_gltf(tmp_path / "a.glb")
    assert back.corner_uvs is None and back.n_vertices == 9 and back.faces.tolist() == m.faces.tolist()


def test_write_rejects_other_suffix(tmp_path):
    with pytest.raises(MeshError, match=r"x\.obj: cannot write glTF to a \.obj file"):
        write_gltf(tmp_path / "x.obj", seam_grid(2))
    assert not (tmp_path / "x.obj").exists()


def test_split_corners_duplicates_the_seam_column():
    m = seam_grid(2)
    _, tris, uvs = split_corners(m.faces, m.corner_uvs)
    assert len(uvs) == 9 + 3 and tris.shape == (8, 3)


def test_weld_joins_exact_and_tiny_offsets_only():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [1 + 1e-9, 0, 0], [0.5, 0, 0]], float)
    welded, index = weld_positions(p)
    assert index.tolist() == [0, 1, 0, 1, 2]
    assert welded.tolist() == [[0, 0, 0], [1, 0, 0], [0.5, 0, 0]]


# ---------------------------------------------------------------------------------------- hand-built documents


def _pack(arrays):
    """Concatenate arrays into one 4-aligned buffer; returns (bytes, [(offset, length)])."""
    body, spans = b"", []
    for a in arrays:
        body += b"\x00" * (-len(body) % 4)
        data = np.ascontiguousarray(a).tobytes()
        spans.append((len(body), len(data)))
        body += data
    return body, spans


def _grid_doc(n=2, mode=4, node_extra=None, normalized_uv=False, v1=False):
    """A glTF document for seam_grid(n), as two primitives (left and right of the seam) in one mesh."""
    m = seam_grid(n)
    right = m.vertices[m.faces][:, :, 0].mean(axis=1) > n / 2
    prims, arrays = [], []
    for part in (~right, right):
        src, tris, uvs = split_corners(m.faces[part], m.corner_uvs[part])
        tex = np.column_stack([uvs[:, 0], 1 - uvs[:, 1]]) / 3.0
        if normalized_uv:
            tex = np.round(tex * 65535).astype(np.uint16)
        arrays += [tris.astype(np.uint16).ravel(), m.vertices[src].astype(np.float32), tex.astype(tex.dtype if
                   normalized_uv else np.float32)]
        prims.append((len(tris) * 3, len(src)))
    body, spans = _pack(arrays)
    views = [{"buffer": "b" if v1 else 0, "byteOffset": o, "byteLength": n_} for o, n_ in spans]
    accessors, primitives = [], []
    for k, (n_idx, n_v) in enumerate(prims):
        base = len(accessors)
        accessors += [
            {"bufferView": 3 * k, "componentType": 5123, "count": n_idx, "type": "SCALAR"},
            {"bufferView": 3 * k + 1, "componentType": 5126, "count": n_v, "type": "VEC3"},
            {"bufferView": 3 * k + 2, "componentType": 5123 if normalized_uv else 5126, "count": n_v,
             "type": "VEC2", "normalized": normalized_uv},
        ]
        primitives.append({"attributes": {"POSITION": base + 1, "TEXCOORD_0": base + 2}, "indices": base,
                           "mode": mode})
    uri = "data:application/octet-stream;base64," + base64.b64encode(body).decode()
    node = {"name": "grid_node", "mesh": 0, **(node_extra or {})}
    if v1:
        ids = lambda prefix, items: {f"{prefix}{i}": x for i, x in enumerate(items)}  # noqa: E731
        for a in accessors:
            a["bufferView"] = f"bv{a['bufferView']}"
            a["byteStride"] = 0
        for p in primitives:
            p["attributes"] = {k: f"acc{v}" for k, v in p["attributes"].items()}
            p["indices"] = f"acc{p['indices']}"
        node = {"name": "grid_node", "meshes": ["m0"]}
        return {"asset": {"version": "1.0"}, "scene": "s", "scenes": {"s": {"nodes": ["n0"]}},
                "nodes": {"n0": node}, "meshes": {"m0": {"name": "grid", "primitives": primitives}},
                "accessors": ids("acc", accessors), "bufferViews": ids("bv", views),
                "buffers": {"b": {"uri": uri, "byteLength": len(body), "type": "arraybuffer"}}}, m
    return {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [node],
            "meshes": [{"name": "grid", "primitives": primitives}], "accessors": accessors, "bufferViews": views,
            "buffers": [{"uri": uri, "byteLength": len(body)}]}, m


def _write(tmp_path, doc, name="t.gltf"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_two_primitives_weld_into_one_surface(tmp_path):
    doc, m = _grid_doc(2)
    back = read_gltf(_write(tmp_path, doc))
    info = mesh_info(back)
    assert (info["vertices"], info["faces"], info["seam_edges"], info["shells"], info["components"]) == (9, 8, 2, 2, 1)
    assert back.group_names == ("grid_node",)


def test_gltf1_document_with_string_ids(tmp_path):
    doc, m = _grid_doc(2, v1=True)
    back = read_gltf(_write(tmp_path, doc))
    assert (back.n_vertices, back.n_faces, int(back.uv_seams.sum())) == (9, 8, 2)


def test_glb_version1_container(tmp_path):
    doc, _ = _grid_doc(2, v1=True)
    body = base64.b64decode(doc["buffers"]["b"]["uri"].split(",", 1)[1])
    doc["buffers"] = {"binary_glTF": {"byteLength": len(body), "type": "arraybuffer"}}
    doc["bufferViews"] = {k: {**v, "buffer": "binary_glTF"} for k, v in doc["bufferViews"].items()}
    text = json.dumps(doc).encode()
    raw = struct.pack("<4sIIII", b"glTF", 1, 20 + len(text) + len(body), len(text), 0) + text + body
    (tmp_path / "v1.glb").write_bytes(raw)
    back = read_gltf(tmp_path / "v1.glb")
    assert (back.n_vertices, back.n_faces, int(back.uv_seams.sum())) == (9, 8, 2)


def test_normalized_texcoords(tmp_path):
    doc, _ = _grid_doc(2, normalized_uv=True)
    back = read_gltf(_write(tmp_path, doc))
    assert int(back.uv_seams.sum()) == 2 and back.corner_uvs.max() <= 1.0


def test_node_transform_applied_and_mirror_flips_winding(tmp_path):
    doc, m = _grid_doc(2, node_extra={"translation": [10, 0, 0], "scale": [-1, 2, 1]})
    back = read_gltf(_write(tmp_path, doc))
    assert sorted(set(back.vertices[:, 0].tolist())) == [8.0, 9.0, 10.0]
    assert sorted(set(back.vertices[:, 1].tolist())) == [0.0, 2.0, 4.0]
    # The grid faces +z; mirrored in x its triangles must still face +z after the winding flip.
    v = back.vertices[back.faces]
    normals = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert np.all(normals[:, 2] > 0)
    assert int(back.uv_seams.sum()) == 2


def test_matrix_and_parent_chain(tmp_path):
    doc, _ = _grid_doc(2)
    doc["nodes"] = [{"children": [1], "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 5, 1]},
                    {"name": "child", "mesh": 0, "translation": [1, 0, 0]}]
    back = read_gltf(_write(tmp_path, doc))
    assert back.vertices[:, 0].min() == 1.0 and set(back.vertices[:, 2].tolist()) == {5.0}


def test_instanced_mesh_gives_two_groups_and_group_selects(tmp_path):
    doc, _ = _grid_doc(2)
    doc["nodes"] = [{"name": "a", "mesh": 0}, {"name": "a", "mesh": 0, "translation": [0, 0, 3]}]
    doc["scenes"] = [{"nodes": [0, 1]}]
    path = _write(tmp_path, doc)
    both = read_gltf(path)
    assert both.group_names == ("a", "a#2") and both.n_vertices == 18 and mesh_info(both)["components"] == 2
    one = load_mesh(path, group="a#2")
    assert one.n_vertices == 9 and set(one.vertices[:, 2].tolist()) == {3.0}
    with pytest.raises(MeshError, match=r"t\.gltf: no mesh or node named 'zzz'; meshes are: a, a#2"):
        read_gltf(path, group="zzz")


def test_triangle_strip_and_fan(tmp_path):
    pos = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [2, 0, 0]], np.float32)
    body, spans = _pack([pos])
    uri = "data:application/octet-stream;base64," + base64.b64encode(body).decode()
    for mode, expected in [(5, [[0, 1, 2], [1, 3, 2], [2, 3, 4]]), (6, [[0, 1, 2], [0, 2, 3], [0, 3, 4]])]:
        doc = {"asset": {"version": "2.0"}, "meshes": [{"primitives": [{"attributes": {"POSITION": 0},
                                                                         "mode": mode}]}],
               "accessors": [{"bufferView": 0, "componentType": 5126, "count": 5, "type": "VEC3"}],
               "bufferViews": [{"buffer": 0, "byteLength": spans[0][1]}], "buffers": [{"uri": uri}]}
        back = read_gltf(_write(tmp_path, doc, f"m{mode}.gltf"))
        assert back.faces.tolist() == expected


def test_sparse_accessor_and_interleaved_view(tmp_path):
    # Interleaved position + uv records (stride 20 bytes); a sparse accessor moves vertex 3 to (5, 5, 0).
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [9, 9, 9]], np.float32)
    uv = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float32)
    inter = np.concatenate([pos, uv], axis=1).astype(np.float32)
    idx = np.array([0, 1, 2, 1, 3, 2], np.uint32)
    body, spans = _pack([inter, idx, np.array([3], np.uint32), np.array([[5, 5, 0]], np.float32)])
    uri = "data:application/octet-stream;base64," + base64.b64encode(body).decode()
    doc = {"asset": {"version": "2.0"}, "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                                                     "indices": 2}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                          "sparse": {"count": 1, "indices": {"bufferView": 2, "componentType": 5125},
                                     "values": {"bufferView": 3}}},
                         {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC2"},
                         {"bufferView": 1, "componentType": 5125, "count": 6, "type": "SCALAR"}],
           "bufferViews": [{"buffer": 0, "byteOffset": spans[0][0], "byteLength": spans[0][1], "byteStride": 20},
                           *[{"buffer": 0, "byteOffset": o, "byteLength": n} for o, n in spans[1:]]],
           "buffers": [{"uri": uri, "byteLength": len(body)}]}
    back = read_gltf(_write(tmp_path, doc))
    assert back.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 0]]
    assert back.corner_uvs[1].tolist() == [[1, 1], [1, 0], [0, 0]]  # v flipped: (u, 1 - v)


def test_primitive_without_uvs_is_cut_off_with_warning(tmp_path):
    doc, _ = _grid_doc(2)
    del doc["meshes"][0]["primitives"][1]["attributes"]["TEXCOORD_0"]
    with pytest.warns(MeshRepairWarning, match=r"t\.gltf: 4 triangle\(s\) have no TEXCOORD_0"):
        back = read_gltf(_write(tmp_path, doc))
    # Cut column (2 edges) + the 3 interior edges among the 4 UV-less triangles; each of those is its own shell.
    assert int(back.uv_seams.sum()) == 2 + 3 and shell_labels(back, back.uv_seams)[0] == 1 + 4


def test_external_buffer_file_missing(tmp_path):
    doc, _ = _grid_doc(2)
    doc["buffers"][0]["uri"] = "missing%20data.bin"
    with pytest.raises(MeshError, match=r"t\.gltf: cannot read buffer file 'missing%20data.bin'"):
        read_gltf(_write(tmp_path, doc))


def test_draco_is_refused_clearly(tmp_path):
    doc, _ = _grid_doc(2)
    doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    with pytest.raises(MeshError, match=r"uses KHR_draco_mesh_compression \(compressed geometry\)"):
        read_gltf(_write(tmp_path, doc))


def test_cyclic_nodes_are_refused(tmp_path):
    doc, _ = _grid_doc(2)
    doc["nodes"] = [{"children": [1]}, {"children": [0], "mesh": 0}]
    doc["scenes"] = [{"nodes": [0]}]
    with pytest.raises(MeshError, match=r"cyclic node hierarchy"):
        read_gltf(_write(tmp_path, doc))


# ---------------------------------------------------------------------------------------- the real files

GODOT = [
    ("originals/plastic_monobloc_chair_01_1k.gltf", None, "plastic_monobloc_chair_01.obj"),
    ("originals/dutch_ship_medium_1k.gltf", "dutch_ship_medium_hull", "dutch_ship_medium_hull.obj"),
    ("originals/dutch_ship_medium_1k.gltf", "dutch_ship_medium_rigging", "dutch_ship_medium_rigging.obj"),
    ("originals/dutch_ship_medium_1k.gltf", "dutch_ship_medium_sails", "dutch_ship_medium_sails.obj"),
    ("originals/truck_town_tree/scene.gltf", "tree_tree material_0", "truck_town_tree_trunk.obj"),
    ("originals/LeftHandHumanoid.gltf", None, "LeftHandHumanoid.obj"),
    ("originals/squash_the_creeps_player.glb", None, "squash_the_creeps_player.obj"),
    ("originals/squash_the_creeps_mob.glb", None, "squash_the_creeps_mob.obj"),
]


@pytest.mark.data
@pytest.mark.parametrize("original,group,converted", GODOT, ids=[c for _, _, c in GODOT])
def test_godot_originals_match_their_obj_conversions(original, group, converted):
    folder = require_data("godot_demo_projects")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshRepairWarning)
        from_gltf = mesh_info(load_mesh(folder / original, group=group))
        from_obj = mesh_info(load_mesh(folder / converted))
    assert from_gltf == from_obj


@pytest.mark.data
def test_dutch_ship_holds_three_meshes():
    folder = require_data("godot_demo_projects")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshRepairWarning)
        ship = load_mesh(folder / "originals" / "dutch_ship_medium_1k.gltf")
    assert ship.group_names == ("dutch_ship_medium_rigging", "dutch_ship_medium_hull", "dutch_ship_medium_sails")
    info = mesh_info(ship)
    # Sums of the three PROVENANCE rows (hull + rigging + sails).
    assert info["vertices"] == 15123 + 22077 + 4020
    assert info["seam_edges"] == 3926 + 8379 + 0
    assert info["boundary_edges"] == 1864 + 9886 + 484
    assert info["shells"] == 707 + 3516 + 4
    assert info["nonmanifold_edges"] == 19


@pytest.mark.data
def test_real_file_round_trip(tmp_path):
    folder = require_data("godot_demo_projects")
    chair = load_mesh(folder / "originals" / "plastic_monobloc_chair_01_1k.gltf")
    write_gltf(tmp_path / "chair.glb", chair)
    back = read_gltf(tmp_path / "chair.glb")
    assert back.faces.tolist() == chair.faces.tolist()
    assert back.uv_seams.tolist() == chair.uv_seams.tolist() and int(back.uv_seams.sum()) == 1302


def _shell_uv_mesh(n: int, cut_mask: np.ndarray) -> Mesh:
    """seam_grid(n)'s geometry with UVs offset per shell of the cut ``cut_mask`` (over interior edges)."""
    grid = seam_grid(n)
    cut = np.zeros(grid.n_edges, bool)
    interior = np.flatnonzero(grid.topology.interior)
    cut[interior[cut_mask[:len(interior)]]] = True
    _, shell = shell_labels(grid, cut)
    uvs = grid.vertices[grid.faces][:, :, :2] / n + (10.0 * shell)[:, None, None] * np.array([1.0, 0.0])
    return Mesh(grid.vertices, grid.faces, corner_uvs=uvs, name="shells")


@settings(max_examples=25, deadline=None)
@given(bits=st.lists(st.booleans(), min_size=40, max_size=40), binary=st.booleans())
def test_round_trip_keeps_random_seams(tmp_path_factory, bits, binary):
    mesh = _shell_uv_mesh(4, np.array(bits))
    path = tmp_path_factory.mktemp("rt") / ("m.glb" if binary else "m.gltf")
    write_gltf(path, mesh)
    back = read_gltf(path)
    assert back.faces.tolist() == mesh.faces.tolist()
    assert back.uv_seams.tolist() == mesh.uv_seams.tolist()
    assert shell_labels(back, back.uv_seams)[0] == shell_labels(mesh, mesh.uv_seams)[0]


@pytest.mark.data
@pytest.mark.parametrize("original,group,converted", GODOT, ids=[c for _, _, c in GODOT])
def test_godot_originals_match_provenance_rows(original, group, converted):
    from tests.provenance import expected_counts, provenance_rows

    folder = require_data("godot_demo_projects")
    rows = {p.name: row for p, _, row in provenance_rows(folder.parent) if p.parent == folder}
    expected = expected_counts(rows[converted])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshRepairWarning)
        info = mesh_info(load_mesh(folder / original, group=group))
    assert {k: info[k] for k in ("seam_edges", "boundary_edges", "shells", "nonmanifold_edges", "components")} == \
        {k: expected[k] for k in ("seam_edges", "boundary_edges", "shells", "nonmanifold_edges", "components")}
    assert info["edges"] == expected["polygon_edges"]
