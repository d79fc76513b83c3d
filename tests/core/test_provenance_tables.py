"""Every file in the shared data's PROVENANCE tables loads with the listed seam, boundary and shell counts."""

import warnings

import pytest

from core.cli.info import mesh_info
from core.io import load_mesh
from tests.conftest import DATA
from tests.provenance import expected_counts, provenance_rows

ROWS = list(provenance_rows(DATA)) if DATA.exists() else []


def test_tables_found():
    if not DATA.exists():
        pytest.skip("needs ../shared/data (absent here)")
    assert len(ROWS) >= 40


@pytest.mark.parametrize("path,group,row", ROWS, ids=[f"{p.parent.name}/{p.name}{'[' + g + ']' if g else ''}"
                                                     for p, g, _ in ROWS])
def test_counts_match_provenance(path, group, row):
    exp = expected_counts(row)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        info = mesh_info(load_mesh(path, group=group))
    assert info["seam_edges"] == exp["seam_edges"]
    assert info["boundary_edges"] == exp["boundary_edges"]
    assert info["shells"] == exp["shells"]
    assert info["edges"] == exp["polygon_edges"]
    assert info["nonmanifold_edges"] == exp["nonmanifold_edges"]
    assert info["components"] == exp["components"]


def test_makehuman_body_triangulated(mh_body):
    assert mh_body.n_vertices == 13380
    assert mh_body.n_edges == 40134 and mh_body.n_polygon_edges == 26756
    assert int(mh_body.uv_seams.sum()) == 1133
    assert not (mh_body.uv_seams & mh_body.diagonal_edges).any()
