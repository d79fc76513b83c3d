"""LSCM and SLIM on our own sparse assembly, solved by :mod:`core.uv.sparse_solve` (MKL PARDISO for large systems).

Both methods minimise a sum over faces of ``area * |row . [u; v]|^2`` where the rows are per-face gradient
operators in the triangle's own plane, so they share one sparsity pattern (every pair of vertices on a common
face, for u-u, u-v and v-v) and one assembly: :class:`FaceSystem` builds the pattern once and fills its values
with one ``bincount`` per solve.

- LSCM (Levy et al. 2002): the conformal energy ``|du/dx - dv/dy|^2 + |du/dy + dv/dx|^2``, two pinned vertices
  per shell. Same result as ``igl.lscm`` (checked in the tests to 1e-6 of the map's size).
- SLIM (Rabinovich et al. 2017) on the symmetric Dirichlet energy ``s1^2 + 1/s1^2 + s2^2 + 1/s2^2``: each
  iteration solves the reweighted proxy ``sum area |W (J - R)|^2`` (``R`` the closest rotation to the Jacobian
  ``J``, ``W = U diag(w) U^T`` with ``w^2 = (1 + s)(1 + s^2) / s^3``, the exact SLIM weight for this energy),
  then a flip-avoiding line search: the step never reaches a face's first zero of signed area (times 0.8), and
  is halved until the energy falls. Unlike libigl's single step for the whole mesh, each shell gets its own step
  size and its own energy test, so one hard shell does not hold the others back.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from core.uv.sparse_solve import SPDSolver, backend_for

PROXIMAL = 1e-5
"""Proximal weight that fixes each shell's translation in SLIM's proxy, relative to the mean diagonal of the
area-weighted Laplacian (a scale that the weights of a nearly degenerate face cannot blow up)."""
SLIM_PARDISO_MIN_UNKNOWNS = 0
"""Our SLIM runs on PARDISO at every size (``backend_for`` threshold): measured 2-2.4x faster than libigl's over a
final unwrap from 5.9k to 26.8k faces (``bench/results/unwrap.md``); SLIM re-factors one pattern, which SuperLU
cannot reuse. LSCM switches at ``sparse_solve.PARDISO_MIN_UNKNOWNS``, below which ``igl.lscm`` is faster."""
LINE_SEARCH_HALVINGS = 12
SINGULARITY_MARGIN = 0.8


def face_gradients(vertices: np.ndarray, faces: np.ndarray):
    """``(area (F,), gx (F,3), gy (F,3))``: the gradient of each corner's hat function in the face's own frame
    (x along the first edge, y in the plane), so ``du/dx = gx . u[faces]``. Zero for degenerate faces."""
    p0 = vertices[faces[:, 0]]
    e1 = vertices[faces[:, 1]] - p0
    e2 = vertices[faces[:, 2]] - p0
    nx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    ny = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    nz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    dbl = np.sqrt(nx * nx + ny * ny + nz * nz)
    l1 = np.sqrt((e1 * e1).sum(1))
    ok = (l1 > 0) & (dbl > 0)
    x2 = (e2 * e1).sum(1) / np.where(ok, l1, 1.0)
    y2 = dbl / np.where(ok, l1, 1.0)
    inv = np.where(ok, 1.0 / np.where(ok, dbl, 1.0), 0.0)
    # Local corners q0 = (0, 0), q1 = (l1, 0), q2 = (x2, y2); grad phi_i = perp(q_{i+2} - q_{i+1}) / (2 A).
    gx = np.stack([-y2, y2, np.zeros_like(y2)], 1) * inv[:, None]
    gy = np.stack([x2 - l1, -x2, l1], 1) * inv[:, None]
    return 0.5 * dbl, gx, gy


class FaceSystem:
    """The upper triangle of the ``2n x 2n`` matrix (unknowns ``u_0..u_{n-1}, v_0..v_{n-1}``) of an energy that
    couples the corners of each face, with its pattern and each face's entries located once, so that a new set of
    values costs three ``bincount`` calls and one gather.

    The vertex pattern ``P`` (every pair of vertices on a common face, diagonal included) is shared by the
    three blocks: row ``u_i`` holds ``P_i`` (columns >= i) and ``P_i + n`` (all of the u-v block); row ``v_i``
    holds ``P_i + n`` (columns >= i)."""

    def __init__(self, n: int, faces: np.ndarray, gx: np.ndarray, gy: np.ndarray, area: np.ndarray):
        self.n, self.faces, self.area = n, faces, area
        self._area_G = None
        self.G = np.empty((len(faces), 3, 3))
        for i in range(3):  # entry by entry: half the time of the broadcast outer products at 1M faces
            for j in range(3):
                self.G[:, i, j] = gx[:, i] * gx[:, j] + gy[:, i] * gy[:, j]
        f = faces.astype(np.int64)
        # Off-diagonal corner pairs (i, j) of the 3x3 face block, in row-major order; the diagonal comes separately.
        oi, oj = np.array([0, 0, 1, 1, 2, 2]), np.array([1, 2, 0, 2, 0, 1])
        # Vertex pattern from one sort of the (row, col) keys of the off-diagonal entries, the diagonal merged in:
        # key i*n+i precedes r*n+c exactly when i < r, or i == r < c.
        key = (f[:, oi] * n + f[:, oj]).reshape(-1)
        order = np.argsort(key)
        ks = key[order]
        first = np.ones(len(ks), dtype=bool)
        first[1:] = ks[1:] != ks[:-1]
        uk = ks[first]
        ur, uc = uk // n, uk % n
        off_final = np.arange(len(uk)) + ur + (uc > ur)
        pos_off = np.empty(len(key), dtype=np.int64)
        pos_off[order] = off_final[np.cumsum(first) - 1]
        diag = np.arange(n, dtype=np.int64)
        diag_final = np.searchsorted(uk, diag * n + diag) + diag
        self.p = len(uk) + n
        vrow = np.empty(self.p, dtype=np.int64)
        vcol = np.empty(self.p, dtype=np.int64)
        vrow[off_final], vcol[off_final] = ur, uc
        vrow[diag_final], vcol[diag_final] = diag, diag
        vpos = np.empty((len(faces), 9), dtype=np.int64)
        vpos[:, [0, 4, 8]] = diag_final[f]
        vpos[:, [1, 2, 3, 5, 6, 7]] = pos_off.reshape(-1, 6)
        self.vpos = vpos.reshape(-1)
        deg = np.bincount(ur, minlength=n).astype(np.int64) + 1
        v_indptr = np.r_[0, np.cumsum(deg)]
        upper = vcol >= vrow
        deg_up = np.bincount(vrow[upper], minlength=n)
        k_all = np.arange(self.p, dtype=np.int64)
        k_up = k_all[upper]
        # Gather index into the concatenated vertex-level data [uu (p), uv (p), vv (p)], row by row.
        u_len, v_len = deg_up + deg, deg_up
        self.indptr = np.r_[0, np.cumsum(np.r_[u_len, v_len])].astype(np.int64)
        self.nnz = int(self.indptr[-1])
        gather = np.empty(self.nnz, dtype=np.int64)
        cols = np.empty(self.nnz, dtype=np.int64)
        # u rows: their upper uu entries, then all their uv entries.
        u_start = self.indptr[:n]
        off_up = np.arange(len(k_up)) - np.repeat(np.r_[0, np.cumsum(deg_up)[:-1]], deg_up)
        dest = np.repeat(u_start, deg_up) + off_up
        gather[dest], cols[dest] = k_up, vcol[k_up]
        off_all = k_all - np.repeat(v_indptr[:-1], deg)
        dest = np.repeat(u_start + deg_up, deg) + off_all
        gather[dest], cols[dest] = self.p + k_all, vcol + n
        # v rows: their upper vv entries.
        dest = np.repeat(self.indptr[n:2 * n], deg_up) + off_up
        gather[dest], cols[dest] = 2 * self.p + k_up, vcol[k_up] + n
        self.gather, self.indices = gather, cols.astype(np.int32)
        # Every row starts with its diagonal (u rows: uu columns >= i; v rows: vv columns >= n + i).
        self.diag = self.indptr[:2 * n]

    def matrix(self, uu: np.ndarray, uv: np.ndarray, vv: np.ndarray) -> sp.csr_matrix:
        """Upper-triangular CSR of ``sum_f [[uu_f, uv_f], [uv_f^T, vv_f]]`` for per-face ``(F,3,3)`` blocks
        (``uu_f``, ``vv_f`` symmetric; entry ``(i, j)`` of a block couples corners ``i`` and ``j``)."""
        data = np.concatenate([np.bincount(self.vpos, weights=b.reshape(-1), minlength=self.p)
                               for b in (uu, uv, vv)])[self.gather]
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(2 * self.n, 2 * self.n))

    def scaled_matrix(self, m11: np.ndarray, m12: np.ndarray, m22: np.ndarray) -> sp.csr_matrix:
        """:meth:`matrix` of ``(m11 A G, m12 A G, m22 A G)`` per face (``A`` the face area, ``G`` the hat
        gradient products): one sparse product with a face-to-pattern matrix built on first use."""
        if self._area_G is None:
            cols = np.repeat(np.arange(len(self.faces)), 9)
            self._area_G = sp.csr_matrix(((self.G * self.area[:, None, None]).reshape(-1), (self.vpos, cols)),
                                         shape=(self.p, len(self.faces)))
        data = np.asarray(self._area_G @ np.stack([m11, m12, m22], 1)).T.reshape(-1)[self.gather]
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(2 * self.n, 2 * self.n))

    def scatter(self, per_corner_u: np.ndarray, per_corner_v: np.ndarray) -> np.ndarray:
        """``(2n,)`` right-hand side from per-face-corner contributions ``(F,3)`` to u and v."""
        f = self.faces.reshape(-1)
        return np.r_[np.bincount(f, weights=per_corner_u.reshape(-1), minlength=self.n),
                     np.bincount(f, weights=per_corner_v.reshape(-1), minlength=self.n)]


def symmetric_product(upper: sp.csr_matrix, x: np.ndarray) -> np.ndarray:
    """``A @ x`` for the symmetric ``A`` whose upper triangle is ``upper``."""
    return upper @ x + upper.T @ x - upper.diagonal() * x


def lscm(vertices: np.ndarray, faces: np.ndarray, pins: np.ndarray, pin_uv: np.ndarray) -> np.ndarray:
    """LSCM ``uv (n,2)`` of the mesh ``(vertices, faces)`` with ``pins (k,)`` held at ``pin_uv (k,2)`` (two per
    connected shell). Raises ``RuntimeError`` when the system is singular (a shell without two distinct pins)."""
    n = len(vertices)
    area, gx, gy = face_gradients(vertices, faces)
    system = FaceSystem(n, faces, gx, gy, area)
    a = area[:, None, None]
    G = system.G * a
    H = (gy[:, :, None] * gx[:, None, :] - gx[:, :, None] * gy[:, None, :]) * a
    L = system.matrix(G, H, G)
    x = np.zeros(2 * n)
    fixed = np.r_[pins, np.asarray(pins) + n]
    x[fixed] = np.r_[pin_uv[:, 0], pin_uv[:, 1]]
    rhs = -symmetric_product(L, x)
    # Pinned unknowns: identity rows and columns (their couplings moved to the right-hand side), pattern kept.
    is_fixed = np.zeros(2 * n, dtype=bool)
    is_fixed[fixed] = True
    L.data[np.repeat(is_fixed, np.diff(L.indptr)) | is_fixed[system.indices]] = 0.0
    L.data[system.diag[is_fixed]] = 1.0
    rhs[fixed] = x[fixed]
    solver = SPDSolver(L, upper=True)
    try:
        sol = solver.solve(rhs)
    finally:
        solver.close()
    return np.stack([sol[:n], sol[n:]], 1)


def _jacobians(gx, gy, faces, uv):
    """Per face ``(a, b, c, d)``: J = [[du/dx, du/dy], [dv/dx, dv/dy]]."""
    u, v = uv[faces, 0], uv[faces, 1]
    return ((gx * u).sum(1), (gy * u).sum(1), (gx * v).sum(1), (gy * v).sum(1))


def symmetric_dirichlet_per_face(gx, gy, faces, uv) -> np.ndarray:
    """``(F,)`` symmetric Dirichlet energy per face; ``inf`` where the face is flipped or degenerate in UV."""
    a, b, c, d = _jacobians(gx, gy, faces, uv)
    det = a * d - b * c
    fro = a * a + b * b + c * c + d * d
    with np.errstate(divide="ignore", invalid="ignore"):
        e = fro * (1.0 + 1.0 / (det * det))  # s1^2 + s2^2 + (s1^2 + s2^2) / (s1 s2)^2
    return np.where(det > 0, e, np.inf)


def _max_steps(uv, d, faces):
    """Per face: the smallest positive ``t`` where the signed area of ``uv + t d`` reaches zero (inf if none)."""
    u = uv[faces]
    v = d[faces]
    p1, p2 = u[:, 1] - u[:, 0], u[:, 2] - u[:, 0]
    q1, q2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    a = q1[:, 0] * q2[:, 1] - q1[:, 1] * q2[:, 0]
    b = p1[:, 0] * q2[:, 1] + q1[:, 0] * p2[:, 1] - p1[:, 1] * q2[:, 0] - q1[:, 1] * p2[:, 0]
    c = p1[:, 0] * p2[:, 1] - p1[:, 1] * p2[:, 0]
    t = np.full(len(faces), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - 4 * a * c
        sq = np.sqrt(np.where(disc >= 0, disc, 0.0))
        # Numerically stable roots: q = -(b + sign(b) sq) / 2, roots q / a and c / q.
        qv = -0.5 * (b + np.where(b >= 0, sq, -sq))
        r1 = np.where(a != 0, qv / np.where(a != 0, a, 1.0), np.inf)
        r2 = np.where(qv != 0, c / np.where(qv != 0, qv, 1.0), np.inf)
        lin = np.where(b != 0, -c / np.where(b != 0, b, 1.0), np.inf)
    quad = (a != 0) & (disc >= 0)
    for r in (r1, r2):
        t = np.where(quad & (r > 0) & (r < t), r, t)
    t = np.where((a == 0) & (lin > 0), np.minimum(t, lin), t)
    return t


class Slim:
    """SLIM on the symmetric Dirichlet energy for a flip-free start ``uv (n,2)`` over ``(vertices, faces)``;
    ``shell_of_face (F,)`` (default: one shell) gives each shell its own line search. ``iterate()`` runs one
    iteration and returns the per-shell energies (area-weighted means)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, uv: np.ndarray,
                 shell_of_face: np.ndarray | None = None):
        self.n = len(vertices)
        self.faces = faces
        self.area, self.gx, self.gy = face_gradients(vertices, faces)
        self.system = FaceSystem(self.n, faces, self.gx, self.gy, self.area)
        self.shell = np.zeros(len(faces), dtype=np.int64) if shell_of_face is None else shell_of_face
        self.n_shells = int(self.shell.max()) + 1 if len(faces) else 0
        self.shell_area = np.maximum(np.bincount(self.shell, weights=self.area, minlength=self.n_shells), 1e-300)
        # The shell of each vertex (faces reference every vertex of a shell).
        self.shell_of_vertex = np.zeros(self.n, dtype=np.int64)
        self.shell_of_vertex[faces.reshape(-1)] = np.repeat(self.shell, 3)
        self.uv = np.asarray(uv, dtype=np.float64).copy()
        self.energy = self.shell_energy(self.uv)
        self.solver: SPDSolver | None = None
        lap_diag = np.bincount(faces.reshape(-1), minlength=self.n,
                               weights=(self.area[:, None] * (self.gx ** 2 + self.gy ** 2)).reshape(-1))
        self.mu = PROXIMAL * float(lap_diag.mean()) if self.n else 0.0

    def shell_energy(self, uv: np.ndarray) -> np.ndarray:
        e = symmetric_dirichlet_per_face(self.gx, self.gy, self.faces, uv)
        with np.errstate(invalid="ignore"):
            return np.bincount(self.shell, weights=self.area * e, minlength=self.n_shells) / self.shell_area

    def _proxy_target(self):
        """The global step: minimiser of ``sum area |W (J - R)|^2`` (plus a small proximal term)."""
        a, b, c, d = _jacobians(self.gx, self.gy, self.faces, self.uv)
        # Singular values from the conformal (E, H) and anticonformal (F, G) parts; R = [[E, -H], [H, E]] / Q.
        E, F, G, H = (a + d) / 2, (a - d) / 2, (c + b) / 2, (c - b) / 2
        Q, Rr = np.hypot(E, H), np.hypot(F, G)
        s1, s2 = Q + Rr, np.maximum(Q - Rr, 1e-12)
        w1sq = (1 + s1) * (1 + s1 * s1) / s1 ** 3
        w2sq = (1 + s2) * (1 + s2 * s2) / s2 ** 3
        # W^2 = U diag(w1^2, w2^2) U^T shares its eigenvectors U with J J^T (eigenvalues s1^2, s2^2), so
        # W^2 = alpha I + beta J J^T: no angles needed. Nearly isotropic faces take W^2 = w1^2 I.
        iso = Rr <= 1e-6 * Q
        beta = np.where(iso, 0.0, (w1sq - w2sq) / np.where(iso, 1.0, s1 * s1 - s2 * s2))
        alpha = w1sq - beta * s1 * s1
        m11 = alpha + beta * (a * a + b * b)
        m12 = beta * (a * c + b * d)
        m22 = alpha + beta * (c * c + d * d)
        ca, sa = E / np.maximum(Q, 1e-300), H / np.maximum(Q, 1e-300)
        # P = W^2 R, R = [[ca, -sa], [sa, ca]].
        p11, p12 = m11 * ca + m12 * sa, -m11 * sa + m12 * ca
        p21, p22 = m12 * ca + m22 * sa, -m12 * sa + m22 * ca
        L = self.system.scaled_matrix(m11, m12, m22)
        ac = self.area[:, None]
        rhs = self.system.scatter(ac * (p11[:, None] * self.gx + p12[:, None] * self.gy),
                                  ac * (p21[:, None] * self.gx + p22[:, None] * self.gy))
        L.data[self.system.diag] += self.mu
        rhs += self.mu * np.r_[self.uv[:, 0], self.uv[:, 1]]
        if self.solver is None:
            self.solver = SPDSolver(L, upper=True, backend=backend_for(2 * self.n, SLIM_PARDISO_MIN_UNKNOWNS))
        else:
            self.solver.refactor(L)
        x = self.solver.solve(rhs)
        return np.stack([x[:self.n], x[self.n:]], 1)

    def _energy_of(self, uv: np.ndarray, shells: np.ndarray) -> np.ndarray:
        """Per-shell energies of ``uv``, computed on the faces of the ``shells`` mask only (others: inf)."""
        fm = shells[self.shell]
        if fm.all():
            return self.shell_energy(uv)
        e = symmetric_dirichlet_per_face(self.gx[fm], self.gy[fm], self.faces[fm], uv)
        with np.errstate(invalid="ignore"):
            out = np.bincount(self.shell[fm], weights=self.area[fm] * e, minlength=self.n_shells) / self.shell_area
        return np.where(shells, out, np.inf)

    def iterate(self, held: np.ndarray | None = None) -> np.ndarray:
        """One SLIM iteration (``held (n_shells,)`` bool: shells that keep their map); returns the per-shell
        energies."""
        d = self._proxy_target() - self.uv
        t_face = _max_steps(self.uv, d, self.faces)
        t_shell = np.full(self.n_shells, np.inf)
        np.minimum.at(t_shell, self.shell, t_face)
        step = np.minimum(1.0, SINGULARITY_MARGIN * t_shell)
        pending = np.isfinite(self.energy) & (step > 0)
        if held is not None:
            pending &= ~held
        for _ in range(LINE_SEARCH_HALVINGS):
            if not pending.any():
                break
            trial = self.uv + (step * pending)[self.shell_of_vertex, None] * d
            e = self._energy_of(trial, pending)
            better = pending & (e < self.energy)
            if better.any():
                m = better[self.shell_of_vertex]
                self.uv[m] = trial[m]
                self.energy = np.where(better, e, self.energy)
            pending &= ~better
            step = np.where(pending, step / 2, step)
        return self.energy

    def total_energy(self, shells: np.ndarray | None = None) -> float:
        """Area-weighted mean energy over all shells (or the ``shells`` mask)."""
        sel = np.ones(self.n_shells, dtype=bool) if shells is None else shells
        return float((self.energy[sel] * self.shell_area[sel]).sum() / self.shell_area[sel].sum())

    def close(self) -> None:
        if self.solver is not None:
            self.solver.close()
            self.solver = None
