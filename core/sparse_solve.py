"""Sparse symmetric positive definite solves for flattening (LSCM, SLIM, Tutte): factor once, solve many
right-hand sides, and factor again with new values on the same sparsity pattern (every SLIM iteration).

Backends, fastest first (measured in ``bench/bench_solvers.py``):

- ``pardiso``: Intel MKL PARDISO through ``pypardiso`` (nested-dissection ordering, threaded supernodal
  Cholesky; the ordering is kept when the pattern repeats). Used for large systems.
- ``superlu``: SciPy's SuperLU (``splu``), always available. Used for small systems, where PARDISO's fixed
  cost per call dominates, and wherever ``pypardiso`` cannot be imported.

``GRAPHSEAM_SOLVER`` (``auto``, ``pardiso`` or ``superlu``) overrides the choice.
"""

from __future__ import annotations

import glob
import os
import sys

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

PARDISO_MIN_UNKNOWNS = 40_000
"""``auto`` uses PARDISO from this many unknowns on (below it SuperLU is as fast or faster)."""

_pardiso_module = None


def _pardiso():
    """The ``pypardiso`` module, or None when it (or MKL) is not installed."""
    global _pardiso_module
    if _pardiso_module is None:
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


def backend_for(n_unknowns: int) -> str:
    """The backend ``auto`` picks for a system of ``n_unknowns``."""
    choice = os.environ.get("GRAPHSEAM_SOLVER", "auto").strip().lower()
    if choice not in ("auto", "pardiso", "superlu"):
        raise ValueError(f"GRAPHSEAM_SOLVER must be auto, pardiso or superlu, got {choice!r}")
    if choice == "superlu" or _pardiso() is None:
        return "superlu"
    if choice == "pardiso" or n_unknowns >= PARDISO_MIN_UNKNOWNS:
        return "pardiso"
    return "superlu"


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
                self._lu = splu(sp.csc_matrix(matrix), permc_spec="MMD_AT_PLUS_A",
                                options={"SymmetricMode": True})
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
        self._upper = upper
        self._ps.set_phase(phase)
        try:
            self._ps._call_pardiso(upper, np.zeros((self.n, 1)))
        except Exception as err:  # pypardiso.PyPardisoError: not positive definite (-4), out of memory (-2)
            raise RuntimeError(f"sparse factorization failed: {err}") from err

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=np.float64)
        if self.backend == "pardiso":
            self._ps.set_phase(33)
            x = self._ps._call_pardiso(self._upper, np.asfortranarray(b.reshape(self.n, -1)))
            x = x.reshape(b.shape)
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

    def __del__(self):
        self.close()


def solve_spd(matrix: sp.spmatrix, b: np.ndarray) -> np.ndarray:
    """One-off solve of a symmetric positive definite system."""
    solver = SPDSolver(matrix)
    try:
        return solver.solve(b)
    finally:
        solver.close()
