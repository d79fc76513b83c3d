import numpy as np
import pytest

from core.uv.cut import cut_mesh
from core.uv.flatten import flatten
from core.uv.pack import PackOptions, pack, rotate_shells
from tests.core.learning_meshes import uv_cube


def _packed(n=3, **kw):
    cube = uv_cube(n)
    cut = cut_mesh(cube, cube.uv_seams)
    fr = flatten(cut, "preview")
    corner, util = pack(fr.uv, cut.faces, cut.shell_of_face, cut.shell_of_vertex, cut.n_shells, PackOptions(**kw))
    return cube, cut, fr, corner, util


def _area(c):
    a, b = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def test_pack_fits_unit_square_without_overlap_or_mirroring():
    cube, cut, fr, corner, util = _packed()
    assert corner.min() >= 0 and corner.max() <= 1
    assert (_area(corner) > 0).all()  # never mirrored
    # The six square charts do not overlap: their bounding boxes are disjoint.
    boxes = [(corner[cut.shell_of_face == s].reshape(-1, 2).min(0), corner[cut.shell_of_face == s].reshape(-1, 2).max(0))
             for s in range(6)]
    for i in range(6):
        for j in range(i + 1, 6):
            (lo1, hi1), (lo2, hi2) = boxes[i], boxes[j]
            assert (hi1 <= lo2 + 1e-9).any() or (hi2 <= lo1 + 1e-9).any()
    assert util == pytest.approx(_area(corner).sum())
    assert 0.3 < util <= 1


def test_uniform_texel_density_and_isotropic_scale():
    cube, cut, fr, corner, util = _packed()
    # Every shell scaled by the same factor: packed UV area / 3D area equal across shells.
    ratios = [_area(corner)[cut.shell_of_face == s].sum() / cube.face_areas[cut.shell_of_face == s].sum()
              for s in range(6)]
    assert np.ptp(ratios) < 1e-3 * np.mean(ratios)
    # Isotropic: lengths within a shell keep their ratios (no per-axis stretching).
    f0 = np.flatnonzero(cut.shell_of_face == 0)[0]
    before = fr.uv[cut.faces[f0]]
    after = corner[f0]
    lb = np.linalg.norm(before[[1, 2, 0]] - before, axis=1)
    la = np.linalg.norm(after[[1, 2, 0]] - after, axis=1)
    assert la / la[0] == pytest.approx(lb / lb[0], rel=1e-3)


def test_rotate_shells_is_a_rotation():
    rng = np.random.default_rng(0)
    uv = rng.normal(size=(30, 2)) * [5, 1]
    sv = np.repeat([0, 1], 15)
    out = rotate_shells(uv, sv, 2)
    for s in (0, 1):
        a, b = uv[sv == s], out[sv == s]
        assert np.linalg.norm(a[1:] - a[0], axis=1) == pytest.approx(np.linalg.norm(b[1:] - b[0], axis=1))
        # Determinant +1: orientation of any triangle preserved.
        t = lambda p: np.cross(p[1] - p[0], p[2] - p[0])
        assert np.sign(t(a)) == np.sign(t(b))
        ext = b.max(0) - b.min(0)
        assert ext[1] >= ext[0]


def test_shelf_pack_keeps_shapes_and_separates_shells():
    from core.uv.pack import shelf_pack
    cube = uv_cube(3)
    cut = cut_mesh(cube, cube.uv_seams)
    fr = flatten(cut, "preview")
    corner, util = shelf_pack(fr.uv, cut.faces, cut.shell_of_face, cut.shell_of_vertex, cut.n_shells)
    assert corner.min() >= 0 and corner.max() <= 1 and (_area(corner) > 0).all()
    ratios = _area(corner) / cube.face_areas
    assert np.ptp(ratios) < 1e-9 * ratios.mean()
    boxes = [(corner[cut.shell_of_face == s].reshape(-1, 2).min(0), corner[cut.shell_of_face == s].reshape(-1, 2).max(0))
             for s in range(6)]
    for i in range(6):
        for j in range(i + 1, 6):
            (lo1, hi1), (lo2, hi2) = boxes[i], boxes[j]
            assert (hi1 < lo2).any() or (hi2 < lo1).any()
    assert util > 0.3


def test_min_square_rotation_finds_the_smallest_bounding_square():
    from core.uv.pack import min_square_rotation

    rng = np.random.default_rng(3)
    pts = rng.normal(size=(60, 2)) * [3.0, 1.0]
    pts = pts @ np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]]).T
    rot, side = min_square_rotation(pts)
    assert np.linalg.det(rot) == pytest.approx(1.0) and rot @ rot.T == pytest.approx(np.eye(2))
    turned = pts @ rot.T
    assert (turned.max(0) - turned.min(0)).max() == pytest.approx(side)
    brute = min((q.max(0) - q.min(0)).max() for q in
                (pts @ np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]]).T
                 for t in np.linspace(0, np.pi / 2, 3601)))
    assert side <= brute + 1e-9


def _hexagon_and_squares():
    """A regular hexagon (its smallest bounding square is turned 15 degrees from its minimum-area rectangle)
    and four small squares, as per-corner UVs."""
    ang = np.arange(6) * np.pi / 3
    ring = np.stack([np.cos(ang), np.sin(ang)], 1) * 3.0
    tris = [np.stack([np.zeros(2), ring[i], ring[(i + 1) % 6]]) for i in range(6)]
    shell = [0] * 6
    for k in range(4):
        sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * 0.6 + [10 + 2 * k, 0]
        tris += [sq[[0, 1, 2]], sq[[0, 2, 3]]]
        shell += [k + 1, k + 1]
    corner = np.array(tris)
    sof = np.array(shell)
    return corner.reshape(-1, 2), np.arange(corner.shape[0] * 3).reshape(-1, 3), sof, np.repeat(sof, 3)


def test_square_turn_of_the_dominant_shell_packs_at_least_as_well_and_keeps_the_invariants():
    uv, faces, sof, sov = _hexagon_and_squares()
    plain, u_plain = pack(uv, faces, sof, sov, 5, PackOptions(square=False))
    corner, util = pack(uv, faces, sof, sov, 5, PackOptions())
    assert util > u_plain + 0.02  # the hexagon turned to its smallest square: a smaller atlas
    assert corner.min() >= 0 and corner.max() <= 1 and (_area(corner) > 0).all()  # inside, never mirrored
    ratios = _area(corner) / _area(uv[faces])
    assert np.ptp(ratios) < 1e-3 * ratios.mean()  # one scale for every shell
    # Lengths within the hexagon keep their ratios (a rotation and a scale, nothing else).
    hexagon = corner[sof == 0].reshape(-1, 2)
    d0 = np.linalg.norm(uv[faces][sof == 0].reshape(-1, 2)[1:] - uv[faces][sof == 0].reshape(-1, 2)[0], axis=1)
    d1 = np.linalg.norm(hexagon[1:] - hexagon[0], axis=1)
    assert d1 / d1.max() == pytest.approx(d0 / d0.max(), abs=1e-4)
