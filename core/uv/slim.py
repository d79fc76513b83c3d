"""SLIM refinement of flattened shells: the symmetric Dirichlet energy minimised from a flip-free start.

Shells whose start is flip-free (LSCM, Tutte) are refined together in one problem, by libigl's SLIM or ours
(:class:`core.uv.parametrize.Slim` on PARDISO, per-shell line searches; chosen by
:func:`core.uv.shell_maps.own_solver`). SLIM keeps every face's orientation; a shell that still comes out broken
keeps its start. The work is bounded by an iteration count, a relative energy tolerance, an optional deadline and
an optional size-aware budget (:func:`slim_cap`), and every result is normalized per shell like the start.
"""

from __future__ import annotations

import time

import igl
import numpy as np

from core.uv import parametrize
from core.uv.cut import CutMesh
from core.uv.shell_maps import (METHOD_SLIM, METHOD_TUTTE, FlattenResult, degenerate_faces, folded_faces,
                                inverted_shells, normalize_shells, own_solver, shell_submesh, symmetric_dirichlet)

SLIM_ITERATIONS = 30
"""Default most SLIM iterations of a final unwrap."""

SLIM_TOLERANCE = 5e-5
"""Default SLIM stop: the symmetric Dirichlet energy fell by less than this (relative) in one iteration.
(1e-3 stopped after about 9-12 iterations, far from converged: on the MH10000 test bodies the artist seams'
area distortion goes 0.095 -> 0.085 with this setting, for 0.3 s more per 10k-face body.)"""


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
    ok = ~start.needs_disc & ~has_degen & ~inverted_shells(cut, start.uv, degen)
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
                         seconds={"lscm": start.seconds["lscm"], "slim": time.perf_counter() - t1},
                         fallback=start.fallback)


def _slim(cut: CutMesh, uv: np.ndarray, shells: np.ndarray, iterations: int, tolerance: float, degen,
          deadline: float | None = None, extra: tuple[np.ndarray, int] | None = None):
    """SLIM on ``shells``; ``extra = (far (n_shells,) bool, k)``: after ``iterations`` (if the tolerance did not
    stop them), ``k`` more for the ``far`` shells only, in the same system when they hold most of its faces
    (our solver; the others are held) or in a system of their own."""
    if not len(shells) or iterations <= 0:
        return uv, 0
    verts, faces, fids = shell_submesh(cut, shells)
    start = uv.copy()
    own = own_solver(len(verts), parametrize.SLIM_PARDISO_MIN_UNKNOWNS)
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
    # Any shell that came out broken (inverted, or with more folded or zero-area faces) keeps its start.
    n = cut.n_shells
    before = np.bincount(cut.shell_of_face, weights=folded_faces(cut, start, degen), minlength=n)
    after = np.bincount(cut.shell_of_face, weights=folded_faces(cut, out, degen), minlength=n)
    broken = (inverted_shells(cut, out, degen) | (after > before)) & np.isin(np.arange(n), shells)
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
