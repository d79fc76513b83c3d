"""UV distortion figures, exactly as defined in ``../shared/docs/metrics.md``.

Per face ``f`` with 3D area ``A_f`` and UV area ``a_f`` (after scaling each shell so its UV area equals its 3D
area): ``r_f = a_f / A_f`` (the paper's ``D_f``) and the singular values ``s1 >= s2`` of the 3D-to-UV Jacobian.
Totals are ``A_f``-weighted means (see :func:`distortion_report`). A "global" variant scales all shells together.

Conventions for cases the definitions leave open (stated here once):
- a face with zero 3D area (``A_f <= 1e-14 * mean A``) carries no weight, gets ``r_f = 1`` and ``s1 = s2 = 1``,
  and is not counted as a flip (it has no orientation to compare);
- flips: faces whose signed UV area is zero or has the opposite sign to the majority (by face count) of their
  shell; ``r_f`` uses ``|a_f|``. "Zero" is numerical: a face whose UV area after the per-shell scaling is at most
  ``ZERO_AREA`` (1e-8) times its 3D area counts as a flip too (such a face has no texels: it rounds to nothing in a
  float32 atlas), so a map that collapses faces is never reported flip-free;
- ``r_f`` and ``s2`` are floored at ``1e-12`` so that ``|ln r_f|`` and the symmetric Dirichlet energy stay finite
  for degenerate UV triangles (such a face already counts as a flip).
"""

from __future__ import annotations

import numpy as np

FLOOR = 1e-12
ZERO_AREA = 1e-8
"""A face whose UV area (after the per-shell scaling) is at most this fraction of its 3D area is a zero-area UV
face, counted as a flip."""
FIGURES = ("area_distortion", "log_area_distortion", "angle_distortion", "l2_stretch", "symmetric_dirichlet")


def _vf(mesh_or_vf):
    if isinstance(mesh_or_vf, tuple):
        v, f = mesh_or_vf
        return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)
    return mesh_or_vf.vertices, mesh_or_vf.faces


def jacobian_terms(tri3d: np.ndarray, tri_uv: np.ndarray):
    """For triangles ``tri3d (F,3,3)`` and their UVs ``tri_uv (F,3,2)``: ``(A (F,), a_signed (F,), s1 (F,),
    s2 (F,))`` with ``s1 >= s2 >= 0`` the singular values of the linear map from the triangle's plane to UV."""
    e1 = tri3d[:, 1] - tri3d[:, 0]
    e2 = tri3d[:, 2] - tri3d[:, 0]
    n = np.cross(e1, e2)
    dbl = np.linalg.norm(n, axis=1)
    area3d = 0.5 * dbl
    l1 = np.linalg.norm(e1, axis=1)
    safe_l1 = np.where(l1 > 0, l1, 1.0)
    x = e1 / safe_l1[:, None]
    y = np.cross(n / np.where(dbl > 0, dbl, 1.0)[:, None], x)
    # Local 2D coordinates of the triangle: p0 = 0, p1 = (l1, 0), p2 = (x2, y2).
    x2 = np.einsum("ij,ij->i", e2, x)
    y2 = np.einsum("ij,ij->i", e2, y)
    q1 = tri_uv[:, 1] - tri_uv[:, 0]
    q2 = tri_uv[:, 2] - tri_uv[:, 0]
    a_signed = 0.5 * (q1[:, 0] * q2[:, 1] - q1[:, 1] * q2[:, 0])
    # J = [q1 q2] @ inv([[l1, x2], [0, y2]]); inv = [[1/l1, -x2/(l1 y2)], [0, 1/y2]].
    ok = (l1 > 0) & (np.abs(y2) > 0)
    il1 = np.where(ok, 1.0 / np.where(ok, l1, 1.0), 0.0)
    iy2 = np.where(ok, 1.0 / np.where(ok, y2, 1.0), 0.0)
    a = q1[:, 0] * il1
    c = q1[:, 1] * il1
    b = (q2[:, 0] - a * x2) * iy2
    d = (q2[:, 1] - c * x2) * iy2
    s = np.sqrt((a + d) ** 2 + (b - c) ** 2)
    t = np.sqrt((a - d) ** 2 + (b + c) ** 2)
    s1 = 0.5 * (s + t)
    s2 = 0.5 * np.abs(s - t)
    return area3d, a_signed, s1, s2


def _shell_scale(area3d, area_uv_abs, shell, n_shells):
    A = np.bincount(shell, weights=area3d, minlength=n_shells)
    a = np.bincount(shell, weights=area_uv_abs, minlength=n_shells)
    return np.sqrt(np.where(a > 0, A / np.where(a > 0, a, 1.0), 1.0))


def face_distortion(mesh_or_vf, corner_uvs: np.ndarray, shell_of_face: np.ndarray | None = None,
                    global_scale: bool = False) -> dict:
    """Per-face figures of a UV map.

    Args:
        mesh_or_vf: a :class:`~core.mesh.Mesh` or a tuple ``(V (n,3), F (F,3))``.
        corner_uvs: ``(F, 3, 2)`` UV of each face corner.
        shell_of_face: ``(F,)`` shell ids (default: one shell).
        global_scale: scale all shells together instead of one by one.

    Returns a dict of ``(F,)`` arrays: ``area3d`` (A_f), ``area_uv`` (|a_f| after scaling), ``r`` (r_f),
    ``sigma1``, ``sigma2``, ``flipped`` (bool), ``weight`` (A_f, 0 for zero-area faces), ``scale`` (the UV scale
    applied to each face's shell).
    """
    v, f = _vf(mesh_or_vf)
    corner_uvs = np.asarray(corner_uvs, dtype=np.float64)
    if corner_uvs.shape != (len(f), 3, 2):
        raise ValueError(f"corner_uvs must have shape ({len(f)}, 3, 2), got {corner_uvs.shape}")
    shell = np.zeros(len(f), np.int64) if shell_of_face is None else np.asarray(shell_of_face, dtype=np.int64)
    n_shells = int(shell.max()) + 1 if len(shell) else 0
    area3d, a_signed, s1, s2 = jacobian_terms(v[f], corner_uvs)
    mean_a = float(area3d.mean()) if len(area3d) else 0.0
    degenerate = area3d <= 1e-14 * max(mean_a, 1e-300)
    group = np.zeros_like(shell) if global_scale else shell
    n_groups = 1 if global_scale else n_shells
    scale = _shell_scale(np.where(degenerate, 0.0, area3d), np.where(degenerate, 0.0, np.abs(a_signed)),
                         group, n_groups)[group]
    area_uv = np.abs(a_signed) * scale ** 2
    s1 = s1 * scale
    s2 = s2 * scale
    # Majority orientation per shell by face count (ties count as positive).
    pos = np.bincount(shell, weights=(a_signed > 0) & ~degenerate, minlength=n_shells)
    neg = np.bincount(shell, weights=(a_signed < 0) & ~degenerate, minlength=n_shells)
    major = np.where(neg > pos, -1.0, 1.0)[shell]
    flipped = ((a_signed * major <= 0) | (area_uv <= ZERO_AREA * area3d)) & ~degenerate
    r = np.where(degenerate, 1.0, np.maximum(area_uv / np.where(degenerate, 1.0, area3d), FLOOR))
    s1 = np.where(degenerate, 1.0, s1)
    s2 = np.where(degenerate, 1.0, np.maximum(s2, FLOOR))
    s1 = np.maximum(s1, s2)
    return {"area3d": area3d, "area_uv": area_uv, "r": r, "sigma1": s1, "sigma2": s2, "flipped": flipped,
            "weight": np.where(degenerate, 0.0, area3d), "scale": scale}


def figures(per_face: dict, mask: np.ndarray | None = None) -> dict:
    """The weighted totals of per-face figures (optionally over ``mask`` faces): every name in FIGURES + flips."""
    w = per_face["weight"]
    sel = slice(None) if mask is None else mask
    w = w[sel]
    r = per_face["r"][sel]
    s1 = per_face["sigma1"][sel]
    s2 = per_face["sigma2"][sel]
    total = float(w.sum())
    if total <= 0:
        return {"area_distortion": 0.0, "log_area_distortion": 0.0, "angle_distortion": 0.0,
                "l2_stretch": 1.0, "symmetric_dirichlet": 4.0, "flips": int(per_face["flipped"][sel].sum())}

    def mean(x):
        return float((w * x).sum() / total)

    return {
        "area_distortion": mean(np.abs(1.0 - r)),
        "log_area_distortion": mean(np.abs(np.log(r))),
        "angle_distortion": mean(s1 / s2 - 1.0),
        "l2_stretch": float(np.sqrt(mean(0.5 * (s1 ** 2 + s2 ** 2)))),
        "symmetric_dirichlet": mean(s1 ** 2 + s2 ** 2 + s1 ** -2 + s2 ** -2),
        "flips": int(per_face["flipped"][sel].sum()),
    }


def seam_length(mesh, seams: np.ndarray) -> float:
    """Σ 3D length of seam edges / sqrt(total 3D area / π) (OptCuts' scale-free normalization)."""
    total = float(mesh.face_areas.sum())
    if total <= 0:
        return 0.0
    return float(mesh.edge_lengths[np.asarray(seams, dtype=bool)].sum() / np.sqrt(total / np.pi))


def distortion_report(mesh_or_vf, corner_uvs: np.ndarray, shell_of_face: np.ndarray | None = None) -> dict:
    """Totals per metrics.md: the five figures and ``flips`` with per-shell scaling, a ``global`` dict with the
    same figures scaled globally, ``per_shell``: a list of the figures for each shell (with ``faces``), and
    ``per_face``: the arrays of :func:`face_distortion`."""
    shell = (np.zeros(len(_vf(mesh_or_vf)[1]), np.int64) if shell_of_face is None
             else np.asarray(shell_of_face, dtype=np.int64))
    per = face_distortion(mesh_or_vf, corner_uvs, shell)
    out = figures(per)
    out["global"] = figures(face_distortion(mesh_or_vf, corner_uvs, shell, global_scale=True))
    out["per_shell"] = shell_figures(per, shell)
    out["per_face"] = per
    return out


def shell_figures(per_face: dict, shell_of_face: np.ndarray) -> list[dict]:
    """The figures of :func:`figures` for every shell at once (bincount sums), each with its face count."""
    shell = np.asarray(shell_of_face, dtype=np.int64)
    n = int(shell.max()) + 1 if len(shell) else 0
    w = per_face["weight"]
    r, s1, s2 = per_face["r"], per_face["sigma1"], per_face["sigma2"]
    tw = np.bincount(shell, weights=w, minlength=n)
    ok = tw > 0
    den = np.where(ok, tw, 1.0)

    def mean(x, empty):
        return np.where(ok, np.bincount(shell, weights=w * x, minlength=n) / den, empty)

    cols = {
        "area_distortion": mean(np.abs(1.0 - r), 0.0),
        "log_area_distortion": mean(np.abs(np.log(r)), 0.0),
        "angle_distortion": mean(s1 / s2 - 1.0, 0.0),
        "l2_stretch": np.sqrt(mean(0.5 * (s1 ** 2 + s2 ** 2), 1.0)),
        "symmetric_dirichlet": mean(s1 ** 2 + s2 ** 2 + s1 ** -2 + s2 ** -2, 4.0),
    }
    flips = np.bincount(shell, weights=per_face["flipped"], minlength=n).astype(np.int64)
    faces = np.bincount(shell, minlength=n)
    return [{**{k: float(v[i]) for k, v in cols.items()}, "flips": int(flips[i]), "faces": int(faces[i])}
            for i in range(n)]
