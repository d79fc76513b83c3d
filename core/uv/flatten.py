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
"""

from __future__ import annotations

from dataclasses import dataclass

import time

import igl
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from core.uv import parametrize
from core.arrays import unique, unique_pairs
from core.uv.cut import CutMesh
from core.uv.distortion import jacobian_terms
from core.uv.sparse_solve import PARDISO_MIN_UNKNOWNS, backend_for, solve_spd

METHOD_LSCM, METHOD_TUTTE, METHOD_SLIM = 0, 1, 2
METHOD_NAMES = ("lscm", "tutte", "slim")
HOLE_COMPACTNESS = 0.2
"""Boundary loops at least this compact (4 pi area / length^2) are filled for LSCM; slits are not."""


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


SLIM_ITERATIONS = 30
"""Default most SLIM iterations of a final unwrap."""

SLIM_TOLERANCE = 5e-5
"""Default SLIM stop: the symmetric Dirichlet energy fell by less than this (relative) in one iteration.
(1e-3 stopped after about 9-12 iterations, far from converged: on the MH10000 test bodies the artist seams'
area distortion goes 0.095 -> 0.085 with this setting, for 0.3 s more per 10k-face body.)"""


def signed_areas(uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(F,)`` signed UV areas (positive = counter-clockwise)."""
    p = uv[faces]
    q1 = p[:, 1] - p[:, 0]
    q2 = p[:, 2] - p[:, 0]
    return 0.5 * (q1[:, 0] * q2[:, 1] - q1[:, 1] * q2[:, 0])


def degenerate_faces(cut: CutMesh) -> np.ndarray:
    """``(F,)`` bool: faces with (numerically) zero 3D area, which LSCM and SLIM cannot weigh."""
    v = cut.vertices[cut.faces]
    a = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    return a <= 1e-14 * max(float(a.mean()) if len(a) else 0.0, 1e-300)


def _argmax_per_group(values: np.ndarray, group: np.ndarray, n: int) -> np.ndarray:
    order = np.lexsort((values, group))
    last = np.searchsorted(group[order], np.arange(n), side="right") - 1
    return order[last]


def _pins(cut: CutMesh, shells: np.ndarray):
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


def normalize_shells(cut: CutMesh, uv: np.ndarray, shells: np.ndarray | None = None) -> np.ndarray:
    """Per shell: mirror to positive total orientation, scale so UV area = 3D area, centre on the origin."""
    uv = uv.copy()
    n = cut.n_shells
    sf = cut.shell_of_face
    area3d = 0.5 * np.linalg.norm(np.cross(*(cut.vertices[cut.faces[:, k]] - cut.vertices[cut.faces[:, 0]]
                                            for k in (1, 2))), axis=1)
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


def _sub(cut: CutMesh, shells: np.ndarray):
    """Faces and vertices of ``shells`` renumbered: ``(vertex ids (n,), local faces (m,3), face ids (m,))``."""
    fmask = np.isin(cut.shell_of_face, shells)
    fids = np.flatnonzero(fmask)
    verts, local = np.unique(cut.faces[fids], return_inverse=True)
    return verts, local.reshape(-1, 3), fids


def lscm(cut: CutMesh, shells: np.ndarray) -> np.ndarray:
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
            verts, _, _ = _sub(cut, shells)
            uv[verts] = np.nan
            return uv
    for s in shells.tolist():
        uv = _lscm_or_nan(cut, s, uv)
    return uv


def _lscm_or_nan(cut: CutMesh, shell: int, uv: np.ndarray) -> np.ndarray:
    try:
        return _lscm_solve(cut, np.array([shell]), uv)
    except RuntimeError:
        verts, _, _ = _sub(cut, np.array([shell]))
        uv[verts] = np.nan
        return uv


def _lscm_solve(cut: CutMesh, shells: np.ndarray, uv: np.ndarray) -> np.ndarray:
    a, b, d = _pins(cut, shells)
    same = (a == b) | (d <= 0)
    out = uv.copy()
    if same.any():
        # No two distinct pins (all of the shell's vertices coincide): leave it to the fallback.
        out[np.isin(cut.shell_of_vertex, shells[same])] = np.nan
        shells, a, b, d = shells[~same], a[~same], b[~same], d[~same]
        if not len(shells):
            return out
    verts, faces, _ = _sub(cut, shells)
    loc = np.searchsorted(verts, np.r_[a, b])
    bc = np.zeros((2 * len(shells), 2))
    bc[len(shells):, 0] = np.maximum(d, 1e-9)
    with np.errstate(all="ignore"):
        if _own_solver(len(verts)):
            sol = parametrize.lscm(cut.vertices[verts], faces, loc.astype(np.int64), bc)
        else:
            sol, _ = igl.lscm(cut.vertices[verts], faces, loc.astype(np.int64), bc)
    out[verts] = sol
    return out


def _own_solver(n_vertices: int, min_unknowns: int = PARDISO_MIN_UNKNOWNS) -> bool:
    """Whether a 2-coordinate problem over ``n_vertices`` uses :mod:`core.uv.parametrize` (PARDISO) over libigl."""
    return backend_for(2 * n_vertices, min_unknowns) == "pardiso"


def tutte(cut: CutMesh, shell: int) -> np.ndarray | None:
    """Uniform-weight Tutte embedding of a disc shell with its boundary on a circle (by arc length): injective
    for any disc whose boundary has at least three vertices. Returns ``uv (n, 2)`` for the shell's vertices in
    ``np.unique`` order, or None when the shell is not a disc."""
    verts, faces, _ = _sub(cut, np.array([shell]))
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
    eps = _fold_area(a)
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
    closed by a fan of faces around a new vertex at the loop's centroid, so each shell becomes a disc for LSCM and Tutte (the classic way to flatten a
    shell with holes without cutting it). Real vertices and faces keep their ids; the fans come after them."""
    from core.uv.cut import CutMesh as _CutMesh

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
    return _CutMesh(vertices=verts, faces=faces, source_vertex=np.r_[cut.source_vertex, np.full(len(filled), -1)],
                    shell_of_face=np.r_[cut.shell_of_face, loop_shell[loop[sel]]],
                    shell_of_vertex=np.r_[cut.shell_of_vertex, loop_shell[filled]], n_shells=cut.n_shells,
                    edge_to_source=np.zeros(0, dtype=np.int64))


def symmetric_dirichlet(cut: CutMesh, uv: np.ndarray, fids: np.ndarray) -> float:
    """Area-weighted mean symmetric Dirichlet energy of faces ``fids`` (inf when a face is degenerate in UV)."""
    area, a_signed, s1, s2 = jacobian_terms(cut.vertices[cut.faces[fids]], uv[cut.faces[fids]])
    with np.errstate(divide="ignore", invalid="ignore"):
        e = s1 ** 2 + s2 ** 2 + s1 ** -2 + s2 ** -2
    if (a_signed <= 0).any() or not np.isfinite(e).all():
        return float("inf")
    return float((area * e).sum() / area.sum())


def _fold_area(signed: np.ndarray) -> float:
    """The UV area at or below which a face counts as folded: 1e-9 of the mean finite face area (it would round
    to zero or below once the atlas is scaled). The mean, not the median: a map that collapses most of a shell
    (LSCM of a nearly closed surface) has a median area many orders below any usable one."""
    fin = np.isfinite(signed)
    return 1e-9 * float(np.abs(signed[fin]).mean()) if fin.any() else 0.0


def _flipped_shells(cut: CutMesh, uv: np.ndarray, bad_faces: np.ndarray) -> np.ndarray:
    if len(bad_faces) < len(cut.faces):
        bad_faces = np.r_[bad_faces, np.ones(len(cut.faces) - len(bad_faces), dtype=bool)]
    a = signed_areas(uv, cut.faces)
    fin = np.isfinite(a)
    eps = _fold_area(a)
    bad = (~fin) | ((a <= eps) & ~bad_faces) | ~np.isfinite(uv[cut.faces]).all(axis=(1, 2))
    return np.bincount(cut.shell_of_face, weights=bad, minlength=cut.n_shells) > 0


def folded_shells(cut: CutMesh, uv: np.ndarray) -> np.ndarray:
    """``(n_shells,)`` bool: shells of ``uv`` (per cut vertex) with a folded or (numerically) zero-area face,
    zero-area 3D faces excepted."""
    return _flipped_shells(cut, uv, degenerate_faces(cut))


def carry_uv(old: CutMesh, new: CutMesh, uv: np.ndarray) -> np.ndarray:
    """``uv`` over the cut vertices of ``old`` moved onto ``new``, a cut of the same mesh with more seams: each
    new cut vertex takes the UV of a face corner it holds (exact for every shell the extra seams did not touch)."""
    out = np.zeros((len(new.vertices), 2))
    out[new.faces.reshape(-1)] = uv[old.faces.reshape(-1)]
    return out


def flatten(cut: CutMesh, quality: str = "final", slim_iterations: int = SLIM_ITERATIONS,
            slim_tolerance: float = SLIM_TOLERANCE, slim_seconds: float | None = None, shells: np.ndarray | None = None,
            keep: FlattenResult | None = None, slim_work: int | None = None) -> FlattenResult:
    """Flatten every shell of ``cut`` (or only ``shells``, the others keeping their map from ``keep``, a result
    over the same cut: see :func:`carry_uv`; used when a few shells were re-cut, so the rest is not solved again).

    ``quality="preview"``: LSCM, with Tutte for shells where LSCM flips a face (or that contain zero-area
    faces). ``quality="final"``: the same start, then SLIM on the symmetric Dirichlet energy for up to
    ``slim_iterations`` iterations, stopping when the energy falls by less than ``slim_tolerance`` (relative).
    SLIM keeps every face's orientation, so the result has no flips; a shell SLIM would break keeps its start.
    ``slim_work`` caps the SLIM work in face-iterations (see :func:`slim_cap`). When a shell ``needs_disc`` the
    SLIM step is skipped (the caller cuts it and flattens again).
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
    method[sel] = METHOD_LSCM
    needs_disc[sel] = False
    lscm_shells = np.flatnonzero(~has_degen & sel)
    # Shells with holes are flattened as discs: each hole closed by a fan that is dropped afterwards.
    work = fill_holes(cut)
    n_real = len(cut.vertices)
    uv = lscm(work, lscm_shells)
    uv = normalize_shells(work, uv, None if shells is None else np.flatnonzero(sel))
    bad = _flipped_shells(work, uv, degen)
    bad = (bad | has_degen) & sel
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
    for s in np.flatnonzero(bad).tolist():
        # A shell with holes that still folds is better cut into a disc (the caller does) than Tutte-mapped.
        t = tutte(work, s) if loops[s] == 1 and not (holes[s] and not has_degen[s]) else None
        if t is None:
            needs_disc[s] = True
            continue
        verts, _, _ = _sub(work, np.array([s]))
        uv[verts] = t
        method[s] = METHOD_TUTTE
    uv = normalize_shells(cut, uv[:n_real], None if shells is None else np.flatnonzero(sel))
    if keep is not None:
        mine = sel[cut.shell_of_vertex]
        uv[~mine] = keep.uv[~mine]
    start = FlattenResult(uv=uv, method=method, needs_disc=needs_disc, slim_iterations=0,
                          seconds={"lscm": time.perf_counter() - t0, "slim": 0.0})
    if quality == "final" and not needs_disc.any():
        return refine(cut, start, slim_iterations, slim_tolerance, slim_seconds, shells, slim_work)
    return start


def slim_cap(slim_iterations: int, slim_work: int | None, n_faces: int) -> int:
    """SLIM iterations for one solve over ``n_faces`` faces: ``slim_iterations``, or fewer when a work budget
    ``slim_work`` (face-iterations; None: none) is given: ``max(1, slim_work // n_faces)``. One SLIM iteration is
    a sparse solve over all the faces, so this bounds SLIM's time by the mesh size, deterministically (unlike a
    time limit, the same input always gives the same map). A size-aware quality: small meshes get every
    iteration, a huge one at least one."""
    if slim_work is None or n_faces <= 0 or slim_iterations <= 0:
        return slim_iterations
    return int(min(slim_iterations, max(1, slim_work // n_faces)))


def refine(cut: CutMesh, start: FlattenResult, slim_iterations: int = SLIM_ITERATIONS,
           slim_tolerance: float = SLIM_TOLERANCE, slim_seconds: float | None = None,
           shells: np.ndarray | None = None, slim_work: int | None = None) -> FlattenResult:
    """SLIM refinement of a flip-free start (shells that need a disc or hold zero-area faces are kept).
    ``slim_seconds``: stop iterating once this much time has gone (None: no limit); ``shells``: refine only
    these (default all); ``slim_work``: see :func:`slim_cap`."""
    t1 = time.perf_counter()
    degen = degenerate_faces(cut)
    has_degen = np.bincount(cut.shell_of_face, weights=degen, minlength=cut.n_shells) > 0
    ok = ~start.needs_disc & ~has_degen & ~_flipped_shells(cut, start.uv, degen)
    if shells is not None:
        ok &= np.isin(np.arange(cut.n_shells), shells)
    deadline = None if slim_seconds is None else t1 + slim_seconds
    n_faces = np.bincount(cut.shell_of_face, minlength=cut.n_shells)
    cap = slim_cap(slim_iterations, slim_work, int(n_faces[ok].sum()))
    # A Tutte start is far from the optimum: those shells get as many iterations again once the others stop.
    far = ok & (start.method == METHOD_TUTTE)
    extra = (far, slim_cap(slim_iterations, slim_work, int(n_faces[far].sum()))) if far.any() else None
    uv, iters = _slim(cut, start.uv, np.flatnonzero(ok), cap, slim_tolerance, degen, deadline, extra)
    method = start.method.copy()
    method[ok & (iters > 0)] = METHOD_SLIM
    return FlattenResult(uv=uv, method=method, needs_disc=start.needs_disc, slim_iterations=iters,
                         seconds={"lscm": start.seconds["lscm"], "slim": time.perf_counter() - t1})


def _slim(cut: CutMesh, uv: np.ndarray, shells: np.ndarray, iterations: int, tolerance: float, degen,
          deadline: float | None = None, extra: tuple[np.ndarray, int] | None = None):
    """SLIM on ``shells``; ``extra = (far (n_shells,) bool, k)``: after ``iterations`` (if the tolerance did not
    stop them), ``k`` more for the ``far`` shells only, in the same system when they hold most of its faces
    (our solver; the others are held) or in a system of their own."""
    if not len(shells) or iterations <= 0:
        return uv, 0
    verts, faces, fids = _sub(cut, shells)
    start = uv.copy()
    own = _own_solver(len(verts), parametrize.SLIM_PARDISO_MIN_UNKNOWNS)
    step = _slim_own(cut, verts, faces, fids, uv) if own else _slim_igl(cut, verts, faces, fids, uv)
    out, done, converged = _slim_loop(out=uv.copy(), verts=verts, step=step, iterations=iterations,
                                      tolerance=tolerance, energy=symmetric_dirichlet(cut, uv, fids),
                                      deadline=deadline)
    if extra is not None and not converged and extra[1] > 0:
        far, more = extra
        far_faces = far[cut.shell_of_face[fids]]
        if own and far_faces.mean() >= 0.5:
            # Each of these iterations still solves the whole system, so the size-aware budget of the whole
            # system (``iterations``) applies, not that of the far shells alone.
            out, k, _ = _slim_loop(out=out, verts=verts, step=lambda: step(held=~far),
                                   iterations=min(more, iterations), tolerance=tolerance,
                                   energy=symmetric_dirichlet(cut, out, fids[far_faces]), deadline=deadline,
                                   energy_of=lambda: step.energy(far))
            done += k
        else:
            out, k = _slim(cut, out, np.flatnonzero(far), more, tolerance, degen, deadline)
            done += k
    # Any shell that came out broken keeps its start.
    broken = _flipped_shells(cut, out, degen) & np.isin(np.arange(cut.n_shells), shells)
    if broken.any():
        m = broken[cut.shell_of_vertex]
        out[m] = start[m]
    out = normalize_shells(cut, out, shells)
    return out, done


def _slim_loop(out, verts, step, iterations, tolerance, energy, deadline, energy_of=None):
    """Run ``step()`` (returning new UVs of ``verts`` and the energy) until ``iterations``, the deadline or a
    relative energy drop below ``tolerance``. Returns ``(uv, iterations run, stopped by the tolerance)``."""
    done = 0
    for _ in range(iterations):
        if deadline is not None and time.perf_counter() > deadline:
            break
        try:
            sol, e = step()
        except RuntimeError:  # a singular proxy system: keep the last good iterate
            break
        if energy_of is not None:
            e = energy_of()
        done += 1
        if not np.isfinite(e):
            break
        out = out.copy()
        out[verts] = sol
        if energy - e < tolerance * energy:
            return out, done, True
        energy = e
    return out, done, False


def _slim_igl(cut: CutMesh, verts, faces, fids, uv):
    """One libigl SLIM iteration per call, returning the new UVs of ``verts`` and the energy."""
    data = igl.slim_precompute(np.asfortranarray(cut.vertices[verts]), np.asfortranarray(faces.astype(np.int32)),
                               np.asfortranarray(uv[verts]), igl.MappingEnergyType.SYMMETRIC_DIRICHLET,
                               np.zeros(0, np.int32), np.zeros((0, 2)), 0.0)
    full = uv.copy()

    def step():
        sol = np.asarray(igl.slim_solve(data, 1))[:, :2]
        full[verts] = sol
        return sol, symmetric_dirichlet(cut, full, fids)
    return step


def _slim_own(cut: CutMesh, verts, faces, fids, uv):
    """One :class:`core.uv.parametrize.Slim` iteration per call (shells keep separate line searches)."""
    ids, shell = np.unique(cut.shell_of_face[fids], return_inverse=True)
    slim = parametrize.Slim(cut.vertices[verts], faces, uv[verts], shell)

    class Step:
        """Shell masks are over the cut's shells; ``slim`` numbers its shells ``ids``."""

        def __call__(self, held=None):
            slim.iterate(None if held is None else held[ids])
            return slim.uv.copy(), slim.total_energy()

        def energy(self, shells):
            return slim.total_energy(shells[ids])
    return Step()
