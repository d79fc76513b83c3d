"""Sparse symmetric positive definite solves for flattening (LSCM, SLIM, Tutte): factor once, solve many
right-hand sides, and factor again with new values on the same sparsity pattern (every SLIM iteration).

Backends, fastest first (measured side by side with libigl in ``bench/results/scaling.md``):

- ``pardiso``: Intel MKL PARDISO through ``pypardiso`` (nested-dissection ordering, threaded supernodal
  Cholesky; the ordering is kept when the pattern repeats). Used for large systems, and by SLIM at every
  size (its re-factorizations reuse the ordering).
- ``superlu``: SciPy's SuperLU (``splu``, COLAMD ordering as ``spsolve``), always available. Used for small
  systems, where PARDISO's fixed cost per call dominates, and wherever ``pypardiso`` cannot be imported.

``GRAPHSEAM_SOLVER`` (``auto``, ``pardiso`` or ``superlu``) overrides the choice.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

PARDISO_THREADS = max(1, min(8, os.cpu_count() or 1))
"""Threads for every PARDISO call, set per call: a process whose OpenMP runtime another library configured
(torch sets its thread count) would otherwise factor with another count, and the last bits of the result, then
SLIM's line-search decisions, would depend on which process ran it. A process that owns fewer cores (a batch
worker of one CPU) lowers it with :func:`limit_threads`."""


def limit_threads(n: int) -> None:
    """PARDISO calls of this process use ``n`` threads from now on (at most the machine's default)."""
    global PARDISO_THREADS
    PARDISO_THREADS = max(1, min(PARDISO_THREADS, int(n)))

PARDISO_MIN_UNKNOWNS = 40_000
"""``auto`` uses PARDISO from this many unknowns on (below it SuperLU is as fast or faster)."""

_pardiso_module = None


def _pardiso():
    """The ``pypardiso`` module, or None when it (or MKL) is not installed."""
    global _pardiso_module
    if _pardiso_module is None:
        # MKL's conditional numerical reproducibility: without it the last bits of a factorization depend on the
        # code path MKL picks at load (a process that loaded torch first differs by 5e-15), which can flip a SLIM
        # line-search decision, so the app's refined map and an export would differ by 3e-8.
        os.environ.setdefault("MKL_CBWR", "AUTO,STRICT")
        if not os.environ.get("PYPARDISO_MKL_RT"):
            # pypardiso otherwise searches the whole environment tree for MKL (about 1 s per process start).
            libs = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")), key=len)
            if libs:
                os.environ["PYPARDISO_MKL_RT"] = libs[0]
        try:
            import pypardiso  # noqa: F401  (optional: Linux/Windows x86-64 with MKL)

            _pardiso_module = pypardiso
        except (ImportError, OSError):
            _pardiso_module = False
    return _pardiso_module or None


def backend_for(n_unknowns: int, min_unknowns: int = PARDISO_MIN_UNKNOWNS) -> str:
    """The backend ``auto`` picks for a system of ``n_unknowns`` (PARDISO from ``min_unknowns`` on)."""
    choice = os.environ.get("GRAPHSEAM_SOLVER", "auto").strip().lower()
    if choice not in ("auto", "pardiso", "superlu"):
        raise ValueError(f"GRAPHSEAM_SOLVER must be auto, pardiso or superlu, got {choice!r}")
    if choice == "superlu" or (choice == "auto" and n_unknowns < min_unknowns):
        return "superlu"  # decided without loading MKL (a preview-only process never loads it)
    return "pardiso" if _pardiso() is not None else "superlu"


class SPDSolver:
    """A factorization of the symmetric positive definite ``matrix`` (scipy sparse: both triangles, or with
    ``upper=True`` its upper triangle only, as CSR with sorted indices).

    ``solve(b)`` takes ``(n,)`` or ``(n, k)``; ``refactor(matrix)`` takes new values on the same pattern (the
    PARDISO ordering is reused). Raises ``RuntimeError`` when the matrix is singular or not positive definite.
    """

    def __init__(self, matrix: sp.spmatrix, backend: str | None = None, upper: bool = False):
        self.n = matrix.shape[0]
        self.upper = upper
        self.backend = backend or backend_for(self.n)
        self._ps = None
        self._upper = None
        self._ia = self._ja = None
        self._lu = None
        self.refactor(matrix)

    def refactor(self, matrix: sp.spmatrix) -> None:
        if matrix.shape != (self.n, self.n):
            raise ValueError(f"refactor needs a {self.n}x{self.n} matrix, got {matrix.shape}")
        if self.backend == "pardiso":
            self._factor_pardiso(matrix if self.upper else sp.triu(matrix, format="csr"))
        else:
            if self.upper:
                matrix = matrix + sp.triu(matrix, k=1, format="csr").T
            try:
                # COLAMD, as scipy's spsolve: MMD on A^T + A was 100x slower on some disc-cut shells at 1M faces.
                self._lu = splu(sp.csc_matrix(matrix), permc_spec="COLAMD")
            except RuntimeError as err:
                raise RuntimeError(f"sparse factorization failed: {err}") from err

    def _factor_pardiso(self, upper: sp.csr_matrix) -> None:
        upper = sp.csr_matrix(upper)
        upper.sort_indices()
        if np.diff(upper.indptr).min(initial=1) == 0:
            raise RuntimeError("sparse factorization failed: the matrix has an empty row")
        same = self._ps is not None and self._upper is not None and upper.nnz == self._upper.nnz \
            and np.array_equal(upper.indices, self._upper.indices) and np.array_equal(upper.indptr, self._upper.indptr)
        if same:
            try:
                self._run_pardiso(upper, 22)  # numerical factorization only: the ordering is kept
                return
            except RuntimeError:
                pass
        # Cholesky first; a matrix that is positive definite only in exact arithmetic (SLIM weights of nearly
        # collapsed faces reach 1e12) gets PARDISO's pivoted symmetric-indefinite factorization instead.
        for mtype in (2, -2):
            self.close()
            self._ps = _pardiso().PyPardisoSolver(mtype=mtype)
            self._ps.set_statistical_info_off()
            try:
                self._run_pardiso(upper, 12)
                return
            except RuntimeError as err:
                error = err
        self.close()
        raise error

    def _run_pardiso(self, upper: sp.csr_matrix, phase: int) -> None:
        if phase != 22 or self._ia is None:
            # pypardiso converts the index arrays to 1-based int32 on every call (about 0.1 s at 1M faces);
            # here once per pattern (phase 22 keeps the pattern).
            self._ia = upper.indptr.astype(np.int32) + 1
            self._ja = upper.indices.astype(np.int32) + 1
        self._upper = upper
        self._call(phase, np.zeros((self.n, 1)), "sparse factorization failed")

    def _call(self, phase: int, b: np.ndarray, what: str) -> np.ndarray:
        """One ``pardiso`` call (the arguments as in pypardiso's ``_call_pardiso``) on the stored upper triangle,
        with ``PARDISO_THREADS`` threads."""
        ps = self._ps
        x = np.zeros_like(b)
        error = ctypes.c_int32(0)
        i32p, f64p = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_double)
        previous = ps.libmkl.MKL_Set_Num_Threads_Local(ctypes.c_int(PARDISO_THREADS))
        try:
            ps._mkl_pardiso(ps.pt.ctypes.data_as(ctypes.POINTER(ps._pt_type[0])), ctypes.byref(ctypes.c_int32(1)),
                            ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(ps.mtype)),
                            ctypes.byref(ctypes.c_int32(phase)), ctypes.byref(ctypes.c_int32(self.n)),
                            self._upper.data.ctypes.data_as(f64p), self._ia.ctypes.data_as(i32p),
                            self._ja.ctypes.data_as(i32p), ps.perm.ctypes.data_as(i32p),
                            ctypes.byref(ctypes.c_int32(b.shape[1])), ps.iparm.ctypes.data_as(i32p),
                            ctypes.byref(ctypes.c_int32(0)), b.ctypes.data_as(f64p), x.ctypes.data_as(f64p),
                            ctypes.byref(error))
        finally:
            ps.libmkl.MKL_Set_Num_Threads_Local(ctypes.c_int(previous))
        if error.value != 0:  # -4: not positive definite (zero pivot), -2: out of memory
            raise RuntimeError(f"{what}: PARDISO error {error.value}")
        return x

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=np.float64)
        if self.backend == "pardiso":
            x = self._call(33, np.asfortranarray(b.reshape(self.n, -1)), "sparse solve failed")
            x = np.ascontiguousarray(x).reshape(b.shape)
        else:
            x = self._lu.solve(b)
        if not np.isfinite(x).all():
            raise RuntimeError("sparse solve failed: the solution is not finite")
        return x

    def close(self) -> None:
        """Release PARDISO's memory (also done when the solver is garbage-collected)."""
        if self._ps is not None:
            try:
                self._ps.free_memory(everything=False)
            except Exception:
                pass
            self._ps = None
            self._upper = None
            self._ia = self._ja = None

    def __del__(self):
        self.close()


def solve_spd(matrix: sp.spmatrix, b: np.ndarray) -> np.ndarray:
    """One-off solve of a symmetric positive definite system."""
    solver = SPDSolver(matrix)
    try:
        return solver.solve(b)
    finally:
        solver.close()
