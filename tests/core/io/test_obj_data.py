"""The OBJ reader and writer on the shared artist meshes (skipped, with the reason, when ../shared/data is absent)."""

import types
from pathlib import Path

import numpy as np
import pytest

from core.io import load_mesh
from core.io.obj_fast import parse_fast
from core.io.obj_text import parse_lines, prepare_text
from core.io.polygons import mesh_polygons
from core.mesh import shell_labels
from core.uv.export import export_uv_map
from tests.conftest import require_data
from tests.core.io.test_obj_parse import assert_same

pytestmark = pytest.mark.data

FEMALE = ("makehuman", "proxymeshes", "female_generic.obj")
BASE = ("makehuman", "base", "base.obj")


def test_fast_parser_reads_every_shared_obj_as_the_reference():
    paths = sorted(require_data().rglob("*.obj"))
    assert len(paths) >= 3
    for path in paths:
        text = prepare_text(path.read_bytes())
        assert_same(parse_fast(text), parse_lines(path, text))


def polygon_sizes(mesh) -> np.ndarray:
    return np.diff(mesh_polygons(mesh)[2])


def test_female_generic_round_trip_keeps_its_quads(tmp_path):
    mesh = load_mesh(require_data(*FEMALE))
    assert mesh.metadata["n_polygons"] == 13866 and (polygon_sizes(mesh) == 4).all()
    out = tmp_path / "female.obj"
    export_uv_map(out, mesh, types.SimpleNamespace(corner_uvs=mesh.corner_uvs))
    faces = [line for line in out.read_text().splitlines() if line.startswith("f ")]
    assert len(faces) == 13866 and all(len(f.split()) == 5 for f in faces)
    back = load_mesh(out)
    sizes = polygon_sizes(back)
    assert len(sizes) == 13866 and (sizes == 4).all()
    assert np.array_equal(back.faces, mesh.faces)
    assert np.array_equal(back.uv_seams, mesh.uv_seams) and int(back.uv_seams.sum()) == 1114
    assert shell_labels(back, back.uv_seams)[0] == shell_labels(mesh, mesh.uv_seams)[0] == 9
    np.testing.assert_allclose(back.corner_uvs, mesh.corner_uvs, atol=1e-8)


def test_base_mesh_groups_survive_the_fast_parser():
    body = load_mesh(require_data(*BASE), group="body")
    assert body.n_vertices == 13380 and body.metadata["n_polygons"] == 13378
    whole = load_mesh(require_data(*BASE))
    # 172 `g` lines naming 139 groups, in order of first appearance.
    assert len(whole.group_names) == 139 and whole.group_names[:2] == ("body", "helper-tights")
    assert np.bincount(whole.face_group)[:2].tolist() == [26756, 5300]
    assert Path(whole.name).name == "base.obj"
