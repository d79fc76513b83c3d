import numpy as np
import pytest
import trimesh

from core.uv.cut import cut_mesh, make_discs
from core.uv.distortion import distortion_report
from core.uv.flatten import flatten, tutte
from core.uv.shell_maps import METHOD_SLIM, METHOD_TUTTE, normalize_shells, signed_areas
from core.mesh import Mesh
from tests.core.learning_meshes import uv_cube
from tests.core.uv.test_cut import grid


def _bumpy_grid(n=10):
    g = grid(n)
    v = g.vertices.copy()
    v[:, 2] = 0.3 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1])
    return Mesh(v, g.faces, name="bumpy")


def test_planar_grid_is_flattened_isometrically():
    g = grid(5)
    cut = cut_mesh(g, np.zeros(g.n_edges, bool))
    for quality in ("preview", "final"):
        r = flatten(cut, quality)
        rep = distortion_report((cut.vertices, cut.faces), r.uv[cut.faces], cut.shell_of_face)
        assert rep["area_distortion"] < 1e-6 and rep["angle_distortion"] < 1e-6 and rep["flips"] == 0


def test_every_shell_normalized_positive_and_unit_area_ratio():
    cube = uv_cube(3)
    cut = cut_mesh(cube, cube.uv_seams)
    r = flatten(cut, "final")
    a = signed_areas(r.uv, cut.faces)
    assert (a > 0).all()
    area3d = cube.face_areas
    for s in range(cut.n_shells):
        m = cut.shell_of_face == s
        assert a[m].sum() == pytest.approx(area3d[m].sum())
        assert r.uv[cut.shell_of_vertex == s].mean(0) == pytest.approx([0, 0], abs=1e-9)


def test_slim_lowers_symmetric_dirichlet_without_flips():
    s = trimesh.creation.icosphere(3)
    m = Mesh(s.vertices, s.faces, name="sphere")
    # Cut the sphere open along a long seam path so LSCM has real area distortion to remove.
    _, _, cut = make_discs(m, np.zeros(m.n_edges, bool))
    lo = flatten(cut, "preview")
    hi = flatten(cut, "final", slim_iterations=10)
    e = [distortion_report((cut.vertices, cut.faces), x.uv[cut.faces])["symmetric_dirichlet"] for x in (lo, hi)]
    assert e[1] < e[0]
    assert (signed_areas(hi.uv, cut.faces) > 0).all()
    assert hi.method.tolist() == [METHOD_SLIM] and hi.slim_iterations >= 1


def test_tutte_is_injective_on_a_disc():
    g = _bumpy_grid(8)
    cut = cut_mesh(g, np.zeros(g.n_edges, bool))
    uv = tutte(cut, 0)
    assert uv is not None and np.isfinite(uv).all()
    assert (signed_areas(uv, cut.faces) * np.sign(signed_areas(uv, cut.faces).sum()) > 0).all()


def test_zero_area_faces_use_tutte_and_stay_finite():
    g = grid(4)
    v = g.vertices.copy()
    # Move vertex 6 onto the midpoint of 0-1: face (0, 6, 1) gets zero area.
    v[6] = 0.5 * (v[0] + v[1])
    m = Mesh(v, g.faces, name="degenerate")
    cut = cut_mesh(m, np.zeros(m.n_edges, bool))
    r = flatten(cut, "final")
    assert np.isfinite(r.uv).all()
    assert r.method.tolist() == [METHOD_TUTTE]
    assert (signed_areas(r.uv, cut.faces) > 0).all()


def test_normalize_mirrors_negative_shells():
    g = grid(2)
    cut = cut_mesh(g, np.zeros(g.n_edges, bool))
    uv = cut.vertices[:, :2] * [-3.0, 3.0]
    out = normalize_shells(cut, uv)
    assert (signed_areas(out, cut.faces) > 0).all()
    assert signed_areas(out, cut.faces).sum() == pytest.approx(1.0)


def test_slim_cap_is_size_aware():
    from core.uv.slim import slim_cap
    assert slim_cap(12, None, 10**7) == 12
    assert slim_cap(12, 2_500_000, 12_672) == 12
    assert slim_cap(12, 2_500_000, 1_026_432) == 2
    assert slim_cap(12, 2_500_000, 10**8) == 1
    assert slim_cap(0, 2_500_000, 100) == 0


def test_slim_budget_keeps_the_map_flip_free_and_reports_iterations():
    from core.uv.unwrap import UnwrapOptions, unwrap
    g = _bumpy_grid(10)
    seams = np.zeros(g.n_edges, bool)
    full = unwrap(g, seams, UnwrapOptions(slim_work=None))
    one = unwrap(g, seams, UnwrapOptions(slim_work=1))
    assert one.report["slim_iterations"] == 1 <= full.report["slim_iterations"]
    assert one.report["flips"] == full.report["flips"] == 0


def test_flatten_only_some_shells_keeps_the_others():
    from core.uv.shell_maps import carry_uv
    cube = uv_cube(3)
    cut = cut_mesh(cube, cube.uv_seams)
    base = flatten(cut, "preview")
    again = flatten(cut, "preview", shells=np.array([0]), keep=base)
    others = cut.shell_of_vertex != 0
    assert np.array_equal(again.uv[others], base.uv[others])
    assert np.allclose(again.uv, base.uv)
    assert np.array_equal(carry_uv(cut, cut, base.uv), base.uv)
