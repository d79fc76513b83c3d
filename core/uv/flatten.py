"""Flattening the shells of a cut mesh: LSCM for a fast conformal start, SLIM (symmetric Dirichlet) for a
low-distortion refinement, and a Tutte embedding as the flip-free fallback.

All shells are solved together: one LSCM solve with two pinned vertices per shell and one SLIM problem over all
shells. libigl holds the GIL, so threads over shells gain nothing (measured: 4 LSCM solves took 0.31 s serially
and 0.37 s on two threads); batching the shells into one sparse system is the parallelism that pays.

Two implementations of LSCM and SLIM: libigl's (Eigen's sparse Cholesky) and ours in :mod:`core.uv.parametrize` on
MKL PARDISO (threaded, nested dissection, ordering reused across SLIM iterations). LSCM is chosen by system size
(:func:`core.uv.sparse_solve.backend_for`: ``igl.lscm`` is faster below 40k unknowns, so the live preview uses it);
SLIM is ours at every size when PARDISO is installed (2-2.4x faster than libigl's from 5.9k faces up, and
3-6x at 100k-1M). Both give the same LSCM map; our SLIM runs a line search per shell.

Every result is normalized per shell: positive orientation, UV area equal to 3D area, centred on the origin.
This module holds the start (LSCM of all shells, local flip repair, Tutte, hole filling) and :func:`flatten`;
the SLIM step is :mod:`core.uv.slim` and the helpers both share are :mod:`core.uv.shell_maps`.
"""

from __future__ import annotations

import time

import igl
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from core import geometry
from core.arrays import unique, unique_pairs
from core.uv import parametrize
from core.uv.cut import CutMesh
from core.uv.shell_maps import (FALLBACK_DEGENERATE, FALLBACK_FAILED, FALLBACK_FOLDED, FALLBACK_NONE, METHOD_LSCM,
                                METHOD_TUTTE, FlattenResult, degenerate_faces, flipped_shells, normalize_shells,
                                own_solver, shell_submesh, signed_areas, zero_area_limit)
from core.uv.slim import SLIM_ITERATIONS, SLIM_TOLERANCE, refine
from core.uv.sparse_solve import solve_spd

HOLE_COMPACTNESS = 0.2
"""Boundary loops at least this compact (4 pi area / length^2) are filled for LSCM; slits are not."""


def _argmax_per_group(values: np.ndarray, group: np.ndarray, n: int) -> np.ndarray:
    order = np.lexsort((values, group))
    last = np.searchsorted(group[order], np.arange(n), side="right") - 1
    return order[last]


def lscm_pins(cut: CutMesh, shells: np.ndarray):
    """Two far-apart pinned boundary vertices per shell: the boundary vertex farthest from the shell's
    centroid, then the boundary vertex farthest from that (interior vertices when a shell has no boundary)."""
    sv = cut.shell_of_vertex
    n = cut.n_shells
    v = cut.vertices
    topo = cut.topology
    on_b = np.zeros(len(v), dtype=bool)
    on_b[topo.edges[topo.boundary].reshape(-1)] = True
    has_b = np.bincount(sv, weights=on_b, minlength=n) > 0
    usable = on_b | ~has_b[sv]
    cnt = np.maximum(np.bincount(sv, minlength=n), 1)
    centre = np.stack([np.bincount(sv, weights=v[:, k], minlength=n) for k in range(3)], 1) / cnt[:, None]
    d0 = np.where(usable, np.linalg.norm(v - centre[sv], axis=1), -1.0)
    a = _argmax_per_group(d0, sv, n)
    d1 = np.where(usable, np.linalg.norm(v - v[a][sv], axis=1), -1.0)
    b = _argmax_per_group(d1, sv, n)
    a, b = a[shells], b[shells]
    d = np.linalg.norm(v[a] - v[b], axis=1)
    return a, b, d


def lscm_shells(cut: CutMesh, shells: np.ndarray) -> np.ndarray:
    """LSCM of ``shells`` in one solve; returns ``uv (Vc, 2)`` (zeros elsewhere; NaN rows for a shell whose solve
    failed, which the caller replaces). If the batched solve fails, the shells are solved one by one."""
    uv = np.zeros((len(cut.vertices), 2))
    shells = np.asarray(shells, dtype=np.int64)
    if not len(shells):
        return uv
    try:
        return _lscm_solve(cut, shells, uv)
    except RuntimeError:
        if len(shells) == 1:
            verts, _, _ = shell_submesh(cut, shells)
            uv[verts] = np.nan
            return uv
    for s in shells.tolist():
        uv = _lscm_or_nan(cut, s, uv)
    return uv


def _lscm_or_nan(cut: CutMesh, shell: int, uv: np.ndarray) -> np.ndarray:
    try:
        return _lscm_solve(cut, np.array([shell]), uv)
    except RuntimeError:
        verts, _, _ = shell_submesh(cut, np.array([shell]))
        uv[verts] = np.nan
        return uv


def _lscm_solve(cut: CutMesh, shells: np.ndarray, uv: np.ndarray) -> np.ndarray:
    a, b, d = lscm_pins(cut, shells)
    same = (a == b) | (d <= 0)
    out = uv.copy()
    if same.any():
        # No two distinct pins (all of the shell's vertices coincide): leave it to the fallback.
        out[np.isin(cut.shell_of_vertex, shells[same])] = np.nan
        shells, a, b, d = shells[~same], a[~same], b[~same], d[~same]
        if not len(shells):
            return out
    verts, faces, _ = shell_submesh(cut, shells)
    loc = np.searchsorted(verts, np.r_[a, b])
    bc = np.zeros((2 * len(shells), 2))
    bc[len(shells):, 0] = np.maximum(d, 1e-9)
    with np.errstate(all="ignore"):
        if own_solver(len(verts)):
            sol = parametrize.lscm(cut.vertices[verts], faces, loc.astype(np.int64), bc)
        else:
            sol, _ = igl.lscm(cut.vertices[verts], faces, loc.astype(np.int64), bc)
    out[verts] = sol
    return out


def tutte(cut: CutMesh, shell: int) -> np.ndarray | None:
    """Uniform-weight Tutte embedding of a disc shell with its boundary on a circle (by arc length): injective
    for any disc whose boundary has at least three vertices. Returns ``uv (n, 2)`` for the shell's vertices in
    ``np.unique`` order, or None when the shell is not a disc."""
    verts, faces, _ = shell_submesh(cut, np.array([shell]))
    loops = igl.boundary_loop_all(faces) if hasattr(igl, "boundary_loop_all") else [igl.boundary_loop(faces)]
    loops = [np.asarray(l, dtype=np.int64) for l in loops if len(l)]
    if len(loops) != 1 or len(loops[0]) < 3:
        return None
    bnd = loops[0]
    n = len(verts)
    p = cut.vertices[verts]
    seg = np.linalg.norm(p[np.roll(bnd, -1)] - p[bnd], axis=1)
    seg = np.maximum(seg, 1e-12 * max(seg.max(), 1e-300))
    t = np.r_[0.0, np.cumsum(seg)[:-1]] / seg.sum() * 2 * np.pi
    uv = np.zeros((n, 2))
    uv[bnd] = np.stack([np.cos(t), np.sin(t)], 1)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = unique_pairs(np.sort(e, axis=1))
    adj = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                        shape=(n, n)).tocsr()
    lap = sp.diags(np.asarray(adj.sum(1)).ravel()) - adj
    free = np.ones(n, bool)
    free[bnd] = False
    fi = np.flatnonzero(free)
    if len(fi):
        lff = lap[fi][:, fi].tocsc()
        rhs = -lap[fi][:, bnd] @ uv[bnd]
        uv[fi] = solve_spd(lff, rhs).reshape(len(fi), 2)
    return uv


def repair_flips(cut: CutMesh, uv: np.ndarray, shell: int, rings: int) -> np.ndarray | None:
    """Untangle a few flipped faces of one shell in place: the vertices within ``rings`` rings of the flipped
    faces are re-placed as the uniform average of their neighbours (a local Tutte solve) with the vertices
    around them held. Returns the new ``uv (Vc,2)`` or None when the shell still has a flipped face."""
    fids = np.flatnonzero(cut.shell_of_face == shell)
    faces = cut.faces[fids]
    a = signed_areas(uv, faces)
    area3d = geometry.face_areas(cut.vertices, faces)
    one = np.zeros(len(faces), dtype=np.int64)
    eps = zero_area_limit(a, area3d, one, 1, area3d <= 0)
    region = np.zeros(len(cut.vertices), dtype=bool)
    region[faces[~(a > eps)].reshape(-1)] = True
    for _ in range(rings):
        region[faces[region[faces].any(1)].reshape(-1)] = True
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = e[region[e].any(1)]
    verts = unique(e)
    free = region[verts]
    if free.all():
        return None
    loc = np.searchsorted(verts, e)
    n = len(verts)
    adj = sp.coo_matrix((np.ones(2 * len(loc)), (np.r_[loc[:, 0], loc[:, 1]], np.r_[loc[:, 1], loc[:, 0]])),
                        shape=(n, n)).tocsr()
    adj.data[:] = 1.0
    lap = (sp.diags(np.asarray(adj.sum(1)).ravel()) - adj).tocsr()
    fi, ci = np.flatnonzero(free), np.flatnonzero(~free)
    out = uv.copy()
    try:
        sol = solve_spd(lap[fi][:, fi].tocsr(), -lap[fi][:, ci] @ uv[verts[ci]])
    except RuntimeError:
        return None
    out[verts[fi]] = np.asarray(sol).reshape(len(fi), 2)
    if not np.isfinite(out).all() or (signed_areas(out, faces) <= eps).any():
        return None
    return out


def fill_holes(cut: CutMesh) -> CutMesh:
    """The cut mesh with every hole-like boundary loop (see HOLE_COMPACTNESS) but the longest of each shell
    closed by a fan of faces around a new vertex at the loop's centroid, so each shell becomes a disc for LSCM and
    Tutte (the classic way to flatten a shell with holes without cutting it). Real vertices and faces keep their
    ids; the fans come after them."""

    topo = cut.topology
    bnd = np.flatnonzero(topo.boundary)
    if not len(bnd):
        return cut
    inc = topo.incidence_ptr[bnd]
    f, k = topo.incidence_face[inc], topo.incidence_corner[inc]
    a, b = cut.faces[f, k], cut.faces[f, (k + 1) % 3]
    n_v = len(cut.vertices)
    g = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(n_v, n_v)).tocsr()
    _, lab = connected_components(g, directed=False)
    loop = lab[a]
    loops, loop = np.unique(loop, return_inverse=True)
    length = np.bincount(loop, weights=np.linalg.norm(cut.vertices[a] - cut.vertices[b], axis=1))
    loop_shell = np.zeros(len(loops), dtype=np.int64)
    loop_shell[loop] = cut.shell_of_vertex[a]
    order = np.lexsort((-length, loop_shell))
    first = np.r_[True, loop_shell[order][1:] != loop_shell[order][:-1]]
    fill = np.ones(len(loops), dtype=bool)
    fill[order[first]] = False
    # Only hole-like loops are filled: a slit (a dangling seam opened up) encloses almost no area, and a fan
    # over it would fold; compactness 4 pi |vector area| / length^2 is 1 for a circle and ~0 for a slit.
    cnt0 = np.maximum(np.bincount(loop, minlength=len(loops)), 1)
    c0 = np.stack([np.bincount(loop, weights=cut.vertices[a][:, j], minlength=len(loops)) for j in range(3)],
                  1) / cnt0[:, None]
    cross = np.cross(cut.vertices[a] - c0[loop], cut.vertices[b] - c0[loop])
    varea = 0.5 * np.linalg.norm(np.stack([np.bincount(loop, weights=cross[:, j], minlength=len(loops))
                                           for j in range(3)], 1), axis=1)
    fill &= 4 * np.pi * varea >= HOLE_COMPACTNESS * np.maximum(length, 1e-300) ** 2
    if not fill.any():
        return cut
    filled = np.flatnonzero(fill)
    new_id = np.full(len(loops), -1, dtype=np.int64)
    new_id[filled] = n_v + np.arange(len(filled))
    cnt = np.bincount(loop, minlength=len(loops))
    centre = np.stack([np.bincount(loop, weights=cut.vertices[a][:, j], minlength=len(loops)) for j in range(3)],
                      1) / np.maximum(cnt, 1)[:, None]
    sel = fill[loop]
    fan = np.stack([b[sel], a[sel], new_id[loop[sel]]], 1)
    verts = np.r_[cut.vertices, centre[filled]]
    faces = np.r_[cut.faces, fan]
    return CutMesh(vertices=verts, faces=faces, source_vertex=np.r_[cut.source_vertex, np.full(len(filled), -1)],
                   shell_of_face=np.r_[cut.shell_of_face, loop_shell[loop[sel]]],
                   shell_of_vertex=np.r_[cut.shell_of_vertex, loop_shell[filled]], n_shells=cut.n_shells,
                   edge_to_source=np.zeros(0, dtype=np.int64))


def flatten(cut: CutMesh, quality: str = "final", slim_iterations: int = SLIM_ITERATIONS,
            slim_tolerance: float = SLIM_TOLERANCE, slim_seconds: float | None = None, shells: np.ndarray | None = None,
            keep: FlattenResult | None = None, slim_work: int | None = None) -> FlattenResult:
    """Flatten every shell of ``cut`` (or only ``shells``, the others keeping their map from ``keep``, a result
    over the same cut: see :func:`core.uv.shell_maps.carry_uv`; used when a few shells were re-cut, so the rest is
    not solved again).

    ``quality="preview"``: LSCM, with Tutte for shells where LSCM fails, is not finite or flips a face (or that
    contain zero-area faces); ``FlattenResult.fallback`` says which and why. ``quality="final"``: the same start,
    then SLIM on the symmetric Dirichlet energy for up to ``slim_iterations`` iterations, stopping when the energy
    falls by less than ``slim_tolerance`` (relative). SLIM keeps every face's orientation, so the result has no
    flips; a shell SLIM would break keeps its start. ``slim_work`` caps the SLIM work in face-iterations (see
    :func:`core.uv.slim.slim_cap`). When a shell ``needs_disc`` the SLIM step is skipped (the caller cuts it and
    flattens again).
    """
    if quality not in ("preview", "final"):
        raise ValueError(f"quality must be 'preview' or 'final', got {quality!r}")
    t0 = time.perf_counter()
    n = cut.n_shells
    sel = np.ones(n, dtype=bool)
    if shells is not None:
        sel[:] = False
        sel[np.asarray(shells, dtype=np.int64)] = True
    degen = degenerate_faces(cut)
    has_degen = np.bincount(cut.shell_of_face, weights=degen, minlength=n) > 0
    method = np.full(n, METHOD_LSCM, dtype=np.int64) if keep is None else keep.method.copy()
    needs_disc = np.zeros(n, dtype=bool) if keep is None else keep.needs_disc.copy()
    fallback = np.zeros(n, dtype=np.int8)
    if keep is not None and keep.fallback is not None:
        fallback[:] = keep.fallback
    method[sel] = METHOD_LSCM
    needs_disc[sel] = False
    fallback[sel] = FALLBACK_NONE
    # Shells with holes are flattened as discs: each hole closed by a fan that is dropped afterwards.
    work = fill_holes(cut)
    uv = lscm_shells(work, np.flatnonzero(~has_degen & sel))
    failed = np.bincount(work.shell_of_vertex, weights=~np.isfinite(uv).all(1), minlength=n) > 0
    uv = normalize_shells(work, uv, None if shells is None else np.flatnonzero(sel))
    bad = (flipped_shells(work, uv, degen) | has_degen) & sel
    warm = None
    if keep is not None:
        # A re-cut shell whose previous map is still unfolded on the new cut (a slit added to it, say) starts
        # from that map where LSCM folds, rather than from a Tutte embedding.
        warm_ok = ~flipped_shells(cut, keep.uv, degen) & sel & ~has_degen
        warm = (keep.uv, warm_ok) if warm_ok.any() else None
    uv, bad = _repair_or_tutte(cut, work, uv, bad, has_degen, method, needs_disc, warm)
    fallback[bad & sel] = np.where(has_degen, FALLBACK_DEGENERATE,
                                   np.where(failed, FALLBACK_FAILED, FALLBACK_FOLDED))[bad & sel]
    uv = normalize_shells(cut, uv[:len(cut.vertices)], None if shells is None else np.flatnonzero(sel))
    if keep is not None:
        mine = sel[cut.shell_of_vertex]
        uv[~mine] = keep.uv[~mine]
    start = FlattenResult(uv=uv, method=method, needs_disc=needs_disc, slim_iterations=0,
                          seconds={"lscm": time.perf_counter() - t0, "slim": 0.0}, fallback=fallback)
    if quality == "final" and not needs_disc.any():
        return refine(cut, start, slim_iterations, slim_tolerance, slim_seconds, shells, slim_work)
    return start


def _repair_or_tutte(cut: CutMesh, work: CutMesh, uv: np.ndarray, bad: np.ndarray, has_degen: np.ndarray,
                     method: np.ndarray, needs_disc: np.ndarray, warm=None):
    """The ``bad`` shells of the LSCM map ``uv`` over ``work`` (``cut`` with its holes filled): a few folded
    faces are untangled locally (:func:`repair_flips`), shells with a usable ``warm = (uv over cut, (S,) mask)``
    start take it, the rest get a Tutte embedding (``method`` set), or ``needs_disc`` when they are not discs.
    Returns ``(uv, shells that fell back to Tutte or need a disc)``."""
    loops = work.shell_stats["boundary_loops"]
    holes = cut.shell_stats["boundary_loops"] > 1
    for s in np.flatnonzero(bad & ~has_degen).tolist():
        # A few folded faces (LSCM's free boundary can fold a sharp corner): untangle them locally first.
        for rings in (2, 5):
            fixed = repair_flips(work, uv, s, rings)
            if fixed is not None:
                uv = fixed
                bad[s] = False
                break
        if bad[s] and warm is not None and warm[1][s]:
            mine = cut.shell_of_vertex == s
            uv[:len(cut.vertices)][mine] = warm[0][mine]
            bad[s] = False
    for s in np.flatnonzero(bad).tolist():
        # A shell with holes that still folds is better cut into a disc (the caller does) than Tutte-mapped.
        t = tutte(work, s) if loops[s] == 1 and not (holes[s] and not has_degen[s]) else None
        if t is None:
            needs_disc[s] = True
            continue
        verts, _, _ = shell_submesh(work, np.array([s]))
        uv[verts] = t
        method[s] = METHOD_TUTTE
    return uv, bad
