import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.cli import main as cli_main
from core.data.collapse import corner_wedges
from core.data.decimate import decimate, seam_preservation_problems
from core.data.demo import demo_character
from core.errors import GraphSeamError, MeshError
from core.io import load_mesh
from core.mesh import Mesh, shell_labels
from tests.conftest import require_data


def uv_flips(mesh):
    uv = mesh.corner_uvs
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    return int(((d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) <= 0).sum())


def grid_with_seam(n=12):
    """Flat n x n grid in the unit square, cut into two UV shells along the row y = 0.5."""
    xs = np.linspace(0, 1, n + 1)
    v = np.array([[x, y, 0.0] for y in xs for x in xs])
    idx = lambda i, j: j * (n + 1) + i  # noqa: E731
    faces = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            faces += [[a, b, c], [a, c, d]]
    faces = np.array(faces)
    uv = v[faces][:, :, :2].copy()
    top = v[faces][:, :, 1].mean(axis=1) > 0.5
    uv[top] += [0.0, 0.25]  # the upper shell sits higher in UV space
    return Mesh(v, faces, corner_uvs=uv, name="grid")


def test_wedges_of_grid():
    m = grid_with_seam(4)
    w = corner_wedges(m, m.uv_seams)
    # Seam vertices (on y = 0.5, away from the boundary ends) have two wedges, every other vertex one.
    n_w = np.bincount(np.unique(np.c_[m.faces.reshape(-1), w.reshape(-1)], axis=0)[:, 0])
    on_seam = np.isclose(m.vertices[:, 1], 0.5)
    assert (n_w[on_seam] == 2).all() and (n_w[~on_seam] == 1).all()


def test_grid_seam_stays_on_its_line():
    m = grid_with_seam(12)
    assert int(m.uv_seams.sum()) == 12  # the whole row y = 0.5; its two ends are on the boundary (locked)
    d = decimate(m, 60, seed=3)
    assert d.n_faces <= 60 and d.n_faces >= 58
    assert seam_preservation_problems(m, d) == []
    seam_v = d.vertices[d.edges[d.uv_seams]]
    assert np.allclose(seam_v[:, :, 1], 0.5)
    assert shell_labels(d, d.uv_seams)[0] == 2
    assert uv_flips(d) == 0
    # The seam still runs from one side of the grid to the other.
    xs = seam_v[:, :, 0]
    assert xs.min() == 0.0 and xs.max() == 1.0


@pytest.mark.parametrize("seed", [0, 1])
def test_demo_creature(seed):
    m = demo_character(4)
    d = decimate(m, 2500, seed=seed)
    assert 2498 <= d.n_faces <= 2500
    assert seam_preservation_problems(m, d) == []
    assert uv_flips(d) == 0
    topo = d.topology
    assert topo.boundary.sum() == 0 and topo.nonmanifold.sum() == 0
    assert d.n_vertices - d.n_edges + d.n_faces == 2
    src = d.metadata["source_vertex_ids"]
    assert np.array_equal(d.vertices, m.vertices[src])


def test_seed_changes_tessellation():
    m = demo_character(4)
    a, b = decimate(m, 3000, seed=0), decimate(m, 3000, seed=1)
    assert not np.array_equal(a.metadata["source_vertex_ids"], b.metadata["source_vertex_ids"])
    again = decimate(m, 3000, seed=0)
    assert np.array_equal(a.faces, again.faces)


def test_checker_catches_a_lost_seam():
    m = demo_character(4)
    d = decimate(m, 3000)
    merged = Mesh(d.vertices, d.faces, corner_uvs=np.zeros_like(d.corner_uvs), metadata=dict(d.metadata))
    problems = seam_preservation_problems(m, merged)
    assert any("shell count" in p for p in problems) and any("junction" in p for p in problems)


def test_makehuman_body_to_10000(mh_body):
    d = decimate(mh_body, 10000, seed=0)
    assert 9999 <= d.n_faces <= 10000
    assert seam_preservation_problems(mh_body, d) == []
    assert shell_labels(d, d.uv_seams)[0] == 9
    assert uv_flips(d) == uv_flips(mh_body) == 0
    assert d.topology.boundary.sum() == 0 and d.topology.nonmanifold.sum() == 0


def test_high_resolution_proxy_to_10000():
    m = load_mesh(require_data("makehuman", "proxymeshes", "female_generic.obj"))
    d = decimate(m, 10000, seed=5)
    assert 9999 <= d.n_faces <= 10000
    assert seam_preservation_problems(m, d) == []
    assert shell_labels(d, d.uv_seams)[0] == 9


def test_low_poly_proxy_with_boundary():
    m = load_mesh(require_data("makehuman", "proxymeshes", "female1605.obj"))
    d = decimate(m, 2000, seed=2)
    assert seam_preservation_problems(m, d) == []
    assert shell_labels(d, d.uv_seams)[0] == 11
    # Boundary loops survive as loops (no boundary vertex became interior or vice versa by accident).
    assert d.topology.boundary.sum() >= 3


def test_bad_input():
    m = demo_character(4)
    with pytest.raises(MeshError, match="no UV map"):
        decimate(m.without_uvs(), 1000)
    with pytest.raises(GraphSeamError, match="above the input"):
        decimate(m, m.n_faces + 1)
    with pytest.raises(GraphSeamError, match="below what the seams need"):
        decimate(m, 20)  # refused up front: fewer faces than the locked seam vertices need
    with pytest.raises(GraphSeamError, match="seams need about"):
        decimate(m, 30)  # above the bound, but the collapses run out first (at about 60 faces)


def test_cli_decimate(tmp_path, capsys):
    assert cli_main(["--quiet", "demo", "--out", str(tmp_path), "--count", "1"]) == 0
    src = tmp_path / "demo_000.obj"
    out = tmp_path / "small.obj"
    assert cli_main(["--quiet", "decimate", str(src), "--faces", "3000", "--out", str(out)]) == 0
    original, small = load_mesh(src), load_mesh(out)
    assert small.n_faces <= 3000
    assert shell_labels(small, small.uv_seams)[0] == shell_labels(original, original.uv_seams)[0]
    capsys.readouterr()
    assert cli_main(["--quiet", "decimate", str(src), "--faces", "999999", "--out", str(out)]) == 2
    assert "above the input" in capsys.readouterr().err


@settings(max_examples=4, deadline=None)
@given(creature=st.integers(0, 60), keep=st.floats(0.15, 0.9), seed=st.integers(0, 1000))
def test_property_any_demo_any_target(creature, keep, seed):
    m = demo_character(creature)
    target = int(m.n_faces * keep)
    d = decimate(m, target, seed=seed)
    assert target - 1 <= d.n_faces <= target
    assert seam_preservation_problems(m, d) == []
    assert uv_flips(d) == 0
    assert d.n_vertices - d.n_edges + d.n_faces == 2 and d.topology.nonmanifold.sum() == 0
