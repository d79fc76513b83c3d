import numpy as np
import pytest

from core.uv.distortion import distortion_report, face_distortion, figures, jacobian_terms, seam_length
from core.mesh import Mesh

TRI = np.array([[0, 0, 0], [2, 0, 0], [0, 1, 0]], float)
TRI2 = np.array([[0, 0, 0], [3, 0, 0], [0, 3, 0]], float)


def _vf(*tris):
    v = np.concatenate(tris)
    f = np.arange(len(v)).reshape(-1, 3)
    return v, f


def test_isometry_is_zero_distortion_even_rotated_and_in_3d():
    v, f = _vf(TRI)
    rot = np.array([[0, -1], [1, 0]], float)
    uv = (v[:, :2] @ rot.T)[f]
    tilted = v @ np.array([[1, 0, 0], [0, 0.6, 0.8], [0, -0.8, 0.6]])
    rep = distortion_report((tilted, f), uv)
    assert rep["area_distortion"] == pytest.approx(0, abs=1e-12)
    assert rep["log_area_distortion"] == pytest.approx(0, abs=1e-12)
    assert rep["angle_distortion"] == pytest.approx(0, abs=1e-12)
    assert rep["l2_stretch"] == pytest.approx(1)
    assert rep["symmetric_dirichlet"] == pytest.approx(4)
    assert rep["flips"] == 0


def test_per_shell_scale_removed_but_global_scale_kept():
    v, f = _vf(TRI, TRI2 + [10, 0, 0])
    uv = v[:, :2][f].copy()
    uv[1] *= 2.0  # the second shell is packed at twice the size
    shells = np.array([0, 1])
    per = face_distortion((v, f), uv, shells)
    assert per["r"] == pytest.approx([1, 1])
    glob = face_distortion((v, f), uv, shells, global_scale=True)
    # Areas 1 and 4.5; UV areas 1 and 18: global scale^2 = 5.5/19.
    k = 5.5 / 19
    assert glob["r"] == pytest.approx([k, 4 * k])
    g = figures(glob)
    assert g["area_distortion"] == pytest.approx((1 * abs(1 - k) + 4.5 * abs(1 - 4 * k)) / 5.5)
    assert g["log_area_distortion"] == pytest.approx((abs(np.log(k)) + 4.5 * abs(np.log(4 * k))) / 5.5)


def test_anisotropic_stretch_exact_figures():
    v, f = _vf(TRI)
    uv = (v[:, :2] * [2.0, 1.0])[f]  # s1 = 2, s2 = 1 before scaling; area ratio 2 -> scaled by 1/sqrt(2)
    rep = distortion_report((v, f), uv)
    s1, s2 = np.sqrt(2), 1 / np.sqrt(2)
    assert rep["area_distortion"] == pytest.approx(0, abs=1e-12)
    assert rep["angle_distortion"] == pytest.approx(s1 / s2 - 1)
    assert rep["l2_stretch"] == pytest.approx(np.sqrt((s1 ** 2 + s2 ** 2) / 2))
    assert rep["symmetric_dirichlet"] == pytest.approx(s1 ** 2 + s2 ** 2 + s1 ** -2 + s2 ** -2)


def test_area_distortion_two_faces_one_shell():
    # Two faces of one shell: UV of the second doubled in area; after scaling r = (2/3, 4/3) for equal areas.
    v, f = _vf(TRI, TRI + [5, 0, 0])
    uv = v[:, :2][f].copy()
    uv[1] = uv[1][0] + (uv[1] - uv[1][0]) * np.sqrt(2)
    per = face_distortion((v, f), uv)
    assert per["r"] == pytest.approx([2 / 3, 4 / 3])
    assert figures(per)["area_distortion"] == pytest.approx(1 / 3)


def test_flips_and_zero_area_faces():
    v, f = _vf(TRI, TRI + [5, 0, 0], TRI + [10, 0, 0], np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float))
    uv = v[:, :2][f].copy()
    uv[1] = uv[1][[0, 2, 1]]  # mirrored
    uv[2, 2] = uv[2, 0]       # zero UV area
    per = face_distortion((v, f), uv)
    # The zero-3D-area face (4th) has no orientation to compare and no weight.
    assert per["flipped"].tolist() == [False, True, True, False]
    assert per["weight"][3] == 0 and per["r"][3] == 1
    rep = figures(per)
    assert rep["flips"] == 2
    assert np.isfinite(list(rep.values())).all()


def test_jacobian_matches_numeric_svd():
    rng = np.random.default_rng(1)
    tri = rng.normal(size=(20, 3, 3))
    uv = rng.normal(size=(20, 3, 2))
    A, a, s1, s2 = jacobian_terms(tri, uv)
    for i in range(20):
        e1, e2 = tri[i, 1] - tri[i, 0], tri[i, 2] - tri[i, 0]
        x = e1 / np.linalg.norm(e1)
        y = np.cross(np.cross(e1, e2), x)
        y /= np.linalg.norm(y)
        P = np.array([[e1 @ x, e2 @ x], [e1 @ y, e2 @ y]])
        Q = np.stack([uv[i, 1] - uv[i, 0], uv[i, 2] - uv[i, 0]], 1)
        sv = np.linalg.svd(Q @ np.linalg.inv(P), compute_uv=False)
        assert [s1[i], s2[i]] == pytest.approx(sv)
        assert A[i] == pytest.approx(0.5 * np.linalg.norm(np.cross(e1, e2)))


def test_seam_length_normalization():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    m = Mesh(v, np.array([[0, 1, 2], [0, 2, 3]]))
    seams = np.zeros(m.n_edges, bool)
    seams[1] = True  # the diagonal (0,2), length sqrt(2); total area 1
    assert seam_length(m, seams) == pytest.approx(np.sqrt(2) / np.sqrt(1 / np.pi))
