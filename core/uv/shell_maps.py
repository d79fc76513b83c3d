"""UV maps over the shells of a cut mesh: what every flattening step (LSCM, Tutte, SLIM) shares.

A map is ``uv (Vc, 2)`` float64 over the cut vertices of a :class:`~core.uv.cut.CutMesh`; shells are solved in
batches, so these helpers take a shell mask or id list and work on all of them at once: the sub-mesh of some shells,
signed UV areas, the fold test, the per-shell normalization (orientation, scale, centre), the result type with
its per-shell method codes, and the rule that picks our sparse solver over libigl's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core import geometry
from core.uv.cut import CutMesh
from core.uv.distortion import jacobian_terms
from core.uv.sparse_solve import PARDISO_MIN_UNKNOWNS, backend_for

METHOD_LSCM, METHOD_TUTTE, METHOD_SLIM = 0, 1, 2
METHOD_NAMES = ("lscm", "tutte", "slim")


@dataclass(frozen=True)
class FlattenResult:
    """``uv (Vc, 2)`` over cut vertices; per shell ``method (S,)`` int (METHOD_*), ``needs_disc (S,)`` bool
    (the shell has holes and would not flatten without flips: cut it into a disc and flatten again) and
    ``slim_iterations`` run."""

    uv: np.ndarray
    method: np.ndarray
    needs_disc: np.ndarray
    slim_iterations: int
    seconds: dict


def signed_areas(uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F,)`` signed UV areas (positive = counter-clockwise)."""
    p = uv[faces]
    q1 = p[:, 1] - p[:, 0]
    q2 = p[:, 2] - p[:, 0]
    return 0.5 * (q1[:, 0] * q2[:, 1] - q1[:, 1] * q2[:, 0])


def degenerate_faces(cut: CutMesh) -> np.ndarray:
    """``(F,)`` bool: faces with (numerically) zero 3D area, which LSCM and SLIM cannot weigh."""
    a = geometry.face_areas(cut.vertices, cut.faces)
    return a <= 1e-14 * max(float(a.mean()) if len(a) else 0.0, 1e-300)


def shell_submesh(cut: CutMesh, shells: np.ndarray):
    """Faces and vertices of ``shells`` renumbered: ``(vertex ids (n,), local faces (m,3), face ids (m,))``."""
    fmask = np.isin(cut.shell_of_face, shells)
    fids = np.flatnonzero(fmask)
    verts, local = np.unique(cut.faces[fids], return_inverse=True)
    return verts, local.reshape(-1, 3), fids


def normalize_shells(cut: CutMesh, uv: np.ndarray, shells: np.ndarray | None = None) -> np.ndarray:
    """Per shell: mirror to positive total orientation, scale so UV area = 3D area, centre on the origin."""
    uv = uv.copy()
    n = cut.n_shells
    sf = cut.shell_of_face
    area3d = geometry.face_areas(cut.vertices, cut.faces)
    a = signed_areas(uv, cut.faces)
    tot = np.bincount(sf, weights=a, minlength=n)
    mirror = tot < 0
    sv = cut.shell_of_vertex
    sel = np.ones(n, bool) if shells is None else np.isin(np.arange(n), shells)
    m = mirror[sv] & sel[sv]
    uv[m, 0] *= -1
    A = np.bincount(sf, weights=area3d, minlength=n)
    au = np.abs(tot)
    scale = np.sqrt(np.where(au > 0, A / np.where(au > 0, au, 1.0), 1.0))
    uv[sel[sv]] *= scale[sv][sel[sv], None]
    cnt = np.maximum(np.bincount(sv, minlength=n), 1)
    centre = np.stack([np.bincount(sv, weights=uv[:, k], minlength=n) for k in range(2)], 1) / cnt[:, None]
    uv[sel[sv]] -= centre[sv][sel[sv]]
    return uv


def own_solver(n_vertices: int, min_unknowns: int = PARDISO_MIN_UNKNOWNS) -> bool:
    """Whether a 2-coordinate problem over ``n_vertices`` uses :mod:`core.uv.parametrize` (PARDISO) over libigl."""
    return backend_for(2 * n_vertices, min_unknowns) == "pardiso"


def fold_area(signed: np.ndarray) -> float:
    """The UV area at or below which a face counts as folded: 1e-9 of the mean finite face area (it would round
    to zero or below once the atlas is scaled). The mean, not the median: a map that collapses most of a shell
    (LSCM of a nearly closed surface) has a median area many orders below any usable one."""
    fin = np.isfinite(signed)
    return 1e-9 * float(np.abs(signed[fin]).mean()) if fin.any() else 0.0


def flipped_shells(cut: CutMesh, uv: np.ndarray, bad_faces: np.ndarray) -> np.ndarray:
    """``(n_shells,)`` bool: shells of ``uv`` with a folded, zero-area or non-finite face, the faces flagged in
    ``bad_faces (F',)`` excepted (faces past ``F'``, such as hole fans, are all excepted)."""
    if len(bad_faces) < len(cut.faces):
        bad_faces = np.r_[bad_faces, np.ones(len(cut.faces) - len(bad_faces), dtype=bool)]
    a = signed_areas(uv, cut.faces)
    fin = np.isfinite(a)
    eps = fold_area(a)
    bad = (~fin) | ((a <= eps) & ~bad_faces) | ~np.isfinite(uv[cut.faces]).all(axis=(1, 2))
    return np.bincount(cut.shell_of_face, weights=bad, minlength=cut.n_shells) > 0


def folded_shells(cut: CutMesh, uv: np.ndarray) -> np.ndarray:
    """``(n_shells,)`` bool: shells of ``uv`` (per cut vertex) with a folded or (numerically) zero-area face,
    zero-area 3D faces excepted."""
    return flipped_shells(cut, uv, degenerate_faces(cut))


def carry_uv(old: CutMesh, new: CutMesh, uv: np.ndarray) -> np.ndarray:
    """``uv`` over the cut vertices of ``old`` moved onto ``new``, a cut of the same mesh with more seams: each
    new cut vertex takes the UV of a face corner it holds (exact for every shell the extra seams did not touch)."""
    out = np.zeros((len(new.vertices), 2))
    out[new.faces.reshape(-1)] = uv[old.faces.reshape(-1)]
    return out


def symmetric_dirichlet(cut: CutMesh, uv: np.ndarray, fids: np.ndarray) -> float:
    """Area-weighted mean symmetric Dirichlet energy of faces ``fids`` (inf when a face is degenerate in UV)."""
    area, a_signed, s1, s2 = jacobian_terms(cut.vertices[cut.faces[fids]], uv[cut.faces[fids]])
    with np.errstate(divide="ignore", invalid="ignore"):
        e = s1 ** 2 + s2 ** 2 + s1 ** -2 + s2 ** -2
    if (a_signed <= 0).any() or not np.isfinite(e).all():
        return float("inf")
    return float((area * e).sum() / area.sum())
