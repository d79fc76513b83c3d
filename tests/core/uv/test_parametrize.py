"""Our LSCM / SLIM assembly (core.uv.parametrize) and the sparse SPD solvers (core.uv.sparse_solve), checked against
dense references and libigl."""

import igl
import numpy as np
import pytest
import scipy.sparse as sp

from core.uv import parametrize as P
from core.uv import sparse_solve
from core.uv.cut import cut_mesh, make_discs
from core.uv.distortion import distortion_report
from core.uv.flatten import fill_holes, flatten
from core.uv.flatten import lscm_pins as _pins
from core.uv.shell_maps import shell_submesh as _sub
from core.uv.shell_maps import signed_areas
from core.mesh import Mesh
from tests.core.learning_meshes import uv_cube
from tests.core.uv.test_cut import grid

HAS_PARDISO = sparse_solve._pardiso() is not None
BACKENDS = ["superlu"] + (["pardiso"] if HAS_PARDISO else [])


def _bumpy(n=12, amp=0.3):
    g = grid(n)
    v = g.vertices.copy()
    v[:, 2] = amp * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1])
    return Mesh(v, g.faces, name="bumpy")


def _lscm_problem(mesh, seams=None):
    cut = fill_holes(cut_mesh(mesh, np.zeros(mesh.n_edges, bool) if seams is None else seams))
    shells = np.arange(cut.n_shells)
    verts, faces, fids = _sub(cut, shells)
    a, b, d = _pins(cut, shells)
    pins = np.searchsorted(verts, np.r_[a, b])
    bc = np.zeros((2 * len(shells), 2))
    bc[len(shells):, 0] = d
    return cut.vertices[verts], faces, pins, bc, cut.shell_of_face[fids]


def test_face_system_matches_a_dense_assembly():
    rng = np.random.default_rng(3)
    mesh = _bumpy(5)
    n, faces = mesh.n_vertices, mesh.faces
    area, gx, gy = P.face_gradients(mesh.vertices, faces)
    fs = P.FaceSystem(n, faces, gx, gy, area)
    uu = rng.normal(size=(len(faces), 3, 3))
    uu = uu + np.swapaxes(uu, 1, 2)
    vv = rng.normal(size=(len(faces), 3, 3))
    vv = vv + np.swapaxes(vv, 1, 2)
    uv = rng.normal(size=(len(faces), 3, 3))
    dense = np.zeros((2 * n, 2 * n))
    for f, tri in enumerate(faces):
        for i in range(3):
            for j in range(3):
                dense[tri[i], tri[j]] += uu[f, i, j]
                dense[tri[i], n + tri[j]] += uv[f, i, j]
                dense[n + tri[i], n + tri[j]] += vv[f, i, j]
    upper = fs.matrix(uu, uv, vv)
    assert upper.has_sorted_indices
    assert np.allclose(upper.toarray(), np.triu(dense))
    full = np.triu(dense) + np.triu(dense, 1).T
    x = rng.normal(size=2 * n)
    assert np.allclose(P.symmetric_product(upper, x), full @ x)
    m = rng.normal(size=(len(faces), 3))
    G = fs.G * area[:, None, None]
    scaled = fs.scaled_matrix(m[:, 0], m[:, 1], m[:, 2]).toarray()
    ref = fs.matrix(G * m[:, 0, None, None], G * m[:, 1, None, None], G * m[:, 2, None, None]).toarray()
    assert np.allclose(scaled, ref)


def test_face_gradients_reproduce_linear_functions():
    mesh = _bumpy(6)
    area, gx, gy = P.face_gradients(mesh.vertices, mesh.faces)
    assert np.allclose(area, mesh.face_areas)
    # u = x-coordinate of a planar grid: |grad u| = 1 on every face; a constant has zero gradient.
    flat = grid(6)
    _, fx, fy = P.face_gradients(flat.vertices, flat.faces)
    u = flat.vertices[flat.faces, 0]
    assert np.allclose(np.hypot((fx * u).sum(1), (fy * u).sum(1)), 1.0)
    assert np.allclose(fx.sum(1), 0) and np.allclose(fy.sum(1), 0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_our_lscm_equals_libigl(backend, monkeypatch):
    monkeypatch.setenv("GRAPHSEAM_SOLVER", backend)
    cube = uv_cube(4)
    for mesh, seams in ((_bumpy(12), None), (cube, cube.uv_seams)):
        V, F, pins, bc, _ = _lscm_problem(mesh, seams)
        ours = P.lscm(V, F, pins, bc)
        ref, _ = igl.lscm(V, F, pins.astype(np.int64), bc)
        assert np.abs(ours - ref).max() <= 1e-8 * np.abs(ref).max()


def test_slim_first_iteration_equals_libigl_and_energy_falls_per_shell():
    s = _bumpy(14, amp=0.6)
    _, _, cut = make_discs(s, np.zeros(s.n_edges, bool))
    start = flatten(cut, "preview")
    faces = cut.faces
    slim = P.Slim(cut.vertices, faces, start.uv)
    e0 = slim.energy.copy()
    data = igl.slim_precompute(cut.vertices, faces.astype(np.int32), start.uv.copy(),
                               igl.MappingEnergyType.SYMMETRIC_DIRICHLET, np.zeros(0, np.int32), np.zeros((0, 2)), 0.0)
    ref = np.asarray(igl.slim_solve(data, 1))[:, :2]
    e1 = slim.iterate()
    ref_e = P.Slim(cut.vertices, faces, ref).energy
    assert e1[0] == pytest.approx(ref_e[0], rel=1e-4)
    previous = e1
    for _ in range(4):
        e = slim.iterate()
        assert (e <= previous + 1e-12).all()
        previous = e
    assert e[0] < e0[0] and (signed_areas(slim.uv, faces) > 0).all()


def test_slim_keeps_held_shells_and_gives_each_shell_its_own_line_search():
    cube = uv_cube(4)
    cut = cut_mesh(cube, cube.uv_seams)
    start = flatten(cut, "preview")
    slim = P.Slim(cut.vertices, cut.faces, start.uv, cut.shell_of_face)
    held = np.zeros(cut.n_shells, dtype=bool)
    held[0] = True
    before = slim.uv.copy()
    slim.iterate(held)
    still = cut.shell_of_vertex == 0
    assert np.array_equal(slim.uv[still], before[still])
    assert np.isfinite(slim.energy).all() and slim.total_energy() >= 4.0 - 1e-9


def test_both_backends_give_flip_free_maps_of_similar_quality(monkeypatch):
    s = _bumpy(16, amp=0.5)
    _, _, cut = make_discs(s, np.zeros(s.n_edges, bool))
    reports = {}
    for backend in BACKENDS:
        # superlu: flatten uses libigl's LSCM and SLIM; pardiso: ours (core.uv.parametrize) at any size.
        monkeypatch.setenv("GRAPHSEAM_SOLVER", backend)
        r = flatten(cut, "final", slim_iterations=8)
        assert (signed_areas(r.uv, cut.faces) > 0).all()
        reports[backend] = distortion_report((cut.vertices, cut.faces), r.uv[cut.faces])["symmetric_dirichlet"]
    if len(reports) == 2:
        assert reports["pardiso"] == pytest.approx(reports["superlu"], rel=0.05)


@pytest.mark.parametrize("backend", BACKENDS)
def test_spd_solver_solves_refactors_and_handles_many_right_hand_sides(backend):
    rng = np.random.default_rng(0)
    a = sp.random(300, 300, density=0.02, random_state=1)
    A = (a @ a.T + sp.eye(300)).tocsr()
    b = rng.normal(size=(300, 2))
    solver = sparse_solve.SPDSolver(A, backend=backend)
    assert np.allclose(A @ solver.solve(b), b)
    assert np.allclose(A @ solver.solve(b[:, 0]), b[:, 0])
    A2 = A.copy()
    A2.data *= 3.0
    solver.refactor(A2)
    assert np.allclose(A2 @ solver.solve(b), b)
    up = sparse_solve.SPDSolver(sp.triu(A, format="csr"), backend=backend, upper=True)
    assert np.allclose(A @ up.solve(b), b)
    solver.close()
    up.close()


@pytest.mark.skipif(not HAS_PARDISO, reason="pypardiso (MKL) is not installed")
def test_pardiso_falls_back_to_the_indefinite_factorization():
    A = sp.csr_matrix(np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 3.0]]))  # eigenvalues 3, -1, 3
    b = np.array([1.0, 2.0, 3.0])
    x = sparse_solve.SPDSolver(A, backend="pardiso").solve(b)
    assert np.allclose(A @ x, b)


def test_singular_matrix_is_a_runtime_error():
    A = sp.csr_matrix((np.ones(1), ([0], [0])), shape=(2, 2))
    for backend in BACKENDS:
        with pytest.raises(RuntimeError):
            sparse_solve.SPDSolver(A, backend=backend).solve(np.ones(2))


def test_backend_choice(monkeypatch):
    monkeypatch.setenv("GRAPHSEAM_SOLVER", "superlu")
    assert sparse_solve.backend_for(10 ** 7) == "superlu"
    monkeypatch.setenv("GRAPHSEAM_SOLVER", "bogus")
    with pytest.raises(ValueError, match="GRAPHSEAM_SOLVER"):
        sparse_solve.backend_for(10)
    monkeypatch.setenv("GRAPHSEAM_SOLVER", "auto")
    assert sparse_solve.backend_for(10) == "superlu"
    expected = "pardiso" if HAS_PARDISO else "superlu"
    assert sparse_solve.backend_for(sparse_solve.PARDISO_MIN_UNKNOWNS) == expected


@pytest.mark.data
@pytest.mark.skipif(not HAS_PARDISO, reason="pypardiso (MKL) is not installed")
def test_pardiso_unwrap_of_the_makehuman_body_matches_libigl(mh_body, monkeypatch):
    """The artist's seams of the real 26.8k-face body through the final unwrap, once with libigl and once with
    our LSCM and SLIM on PARDISO: both flip-free, the same shells, and area distortion within 10 %."""
    from core.uv.unwrap import UnwrapOptions, unwrap

    reports = {}
    for backend in ("superlu", "pardiso"):
        monkeypatch.setenv("GRAPHSEAM_SOLVER", backend)
        reports[backend] = unwrap(mh_body, mh_body.uv_seams, UnwrapOptions(quality="final")).report
    ours, ref = reports["pardiso"], reports["superlu"]
    assert ours["flips"] == 0 and ref["flips"] == 0 and ours["shells"] == ref["shells"]
    assert ours["area_distortion"] == pytest.approx(ref["area_distortion"], rel=0.10)
    assert ours["symmetric_dirichlet"] <= ref["symmetric_dirichlet"] * 1.05
