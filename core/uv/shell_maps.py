"""UV maps over the shells of a cut mesh: what every flattening step (LSCM, Tutte, SLIM) shares.

A map is ``uv (Vc, 2)`` float64 over the cut vertices of a :class:`~core.uv.cut.CutMesh`; shells are solved in
batches, so these helpers take a shell mask or id list and work on all of them at once: the sub-mesh of some shells,
signed UV areas, the fold test, the per-shell normalization (orientation, scale, centre), the result type with
its per-shell method codes, and the rule that picks our sparse solver over libigl's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from core import geometry
from core.uv.cut import CutMesh
from core.uv.distortion import ZERO_AREA, jacobian_terms
from core.uv.sparse_solve import PARDISO_MIN_UNKNOWNS, backend_for

METHOD_LSCM, METHOD_TUTTE, METHOD_SLIM = 0, 1, 2
METHOD_NAMES = ("lscm", "tutte", "slim")
FALLBACK_NONE, FALLBACK_FAILED, FALLBACK_FOLDED, FALLBACK_DEGENERATE = 0, 1, 2, 3
FALLBACK_REASONS = ("", "the LSCM solve failed or was not finite", "LSCM folded faces",
                    "the shell holds zero-area 3D faces")
"""Why a shell's start is a Tutte embedding instead of LSCM (``FlattenResult.fallback``)."""


@dataclass(frozen=True)
class FlattenResult:
    """``uv (Vc, 2)`` over cut vertices; per shell ``method (S,)`` int (METHOD_*), ``needs_disc (S,)`` bool
    (the shell has holes and would not flatten without flips: cut it into a disc and flatten again) and
    ``slim_iterations`` run; ``fallback (S,)`` int: FALLBACK_* code of shells whose start fell back from LSCM to
    Tutte (0: none; None means none anywhere)."""

    uv: np.ndarray
    method: np.ndarray
    needs_disc: np.ndarray
    slim_iterations: int
    seconds: dict
    fallback: np.ndarray | None = None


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


def zero_area_limit(a: np.ndarray, area3d: np.ndarray, shell: np.ndarray, n_shells: int,
                    exempt: np.ndarray | None = None) -> np.ndarray:
    """``(F,)`` the UV area at or below which each face counts as folded or zero-area: ``ZERO_AREA`` of its 3D
    area once its shell is scaled so its UV area equals its 3D area (the flips of ``core.uv.distortion``; never
    below 0). ``a``: signed UV areas; ``exempt`` faces (and non-finite ones) do not count towards the scale.
    Relative to each face's own 3D area, so a sliver mapped faithfully is never "folded", while a map that
    collapses most of a shell (LSCM of a nearly closed surface) is."""
    ok = np.isfinite(a) if exempt is None else np.isfinite(a) & ~exempt
    ua = np.bincount(shell, weights=np.where(ok, np.abs(a), 0.0), minlength=n_shells)
    A = np.bincount(shell, weights=np.where(ok, area3d, 0.0), minlength=n_shells)
    k = np.where(A > 0, ua / np.where(A > 0, A, 1.0), 0.0)[shell]
    return ZERO_AREA * area3d * k


def folded_faces(cut: CutMesh, uv: np.ndarray, bad_faces: np.ndarray) -> np.ndarray:
    """``(F,)`` bool: faces of ``uv`` that are folded, non-finite, or of zero UV area (:func:`zero_area_limit`).
    The faces flagged in ``bad_faces (F',)`` are excepted (faces past ``F'``, such as hole fans, are all
    excepted)."""
    if len(bad_faces) < len(cut.faces):
        bad_faces = np.r_[bad_faces, np.ones(len(cut.faces) - len(bad_faces), dtype=bool)]
    a = signed_areas(uv, cut.faces)
    area3d = geometry.face_areas(cut.vertices, cut.faces)
    low = a <= zero_area_limit(a, area3d, cut.shell_of_face, cut.n_shells, bad_faces)
    return ~np.isfinite(a) | (low & ~bad_faces) | ~np.isfinite(uv[cut.faces]).all(axis=(1, 2))


def flipped_shells(cut: CutMesh, uv: np.ndarray, bad_faces: np.ndarray) -> np.ndarray:
    """``(n_shells,)`` bool: shells of ``uv`` with a :func:`folded_faces` face (``bad_faces`` excepted)."""
    bad = folded_faces(cut, uv, bad_faces)
    return np.bincount(cut.shell_of_face, weights=bad, minlength=cut.n_shells) > 0


def inverted_shells(cut: CutMesh, uv: np.ndarray, bad_faces: np.ndarray) -> np.ndarray:
    """``(n_shells,)`` bool: shells of ``uv`` with a non-finite face or one of zero or negative signed area
    (strictly: tiny positive faces pass), ``bad_faces (F,)`` excepted. SLIM can start from any other map."""
    a = signed_areas(uv, cut.faces)
    bad = ~np.isfinite(a) | ((a <= 0) & ~bad_faces)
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


def carry_result(old: CutMesh, new: CutMesh, fr: FlattenResult) -> FlattenResult:
    """``fr``, a map of ``old``, moved onto ``new`` (a cut of the same mesh with more seams): the UVs as
    :func:`carry_uv`, and each new shell's per-shell entries from the old shell of its first face."""
    if np.array_equal(old.shell_of_face, new.shell_of_face):
        return replace(fr, uv=carry_uv(old, new, fr.uv))
    first = np.full(new.n_shells, len(new.faces), dtype=np.int64)
    np.minimum.at(first, new.shell_of_face, np.arange(len(new.faces)))
    was = old.shell_of_face[first]
    return replace(fr, uv=carry_uv(old, new, fr.uv), method=fr.method[was], needs_disc=fr.needs_disc[was],
                   fallback=None if fr.fallback is None else fr.fallback[was])


def symmetric_dirichlet(cut: CutMesh, uv: np.ndarray, fids: np.ndarray) -> float:
    """Area-weighted mean symmetric Dirichlet energy of faces ``fids`` (inf when a face is degenerate in UV)."""
    area, a_signed, s1, s2 = jacobian_terms(cut.vertices[cut.faces[fids]], uv[cut.faces[fids]])
    with np.errstate(divide="ignore", invalid="ignore"):
        e = s1 ** 2 + s2 ** 2 + s1 ** -2 + s2 ** -2
    if (a_signed <= 0).any() or not np.isfinite(e).all():
        return float("inf")
    return float((area * e).sum() / area.sum())
