# SPDX-License-Identifier: GPL-2.0-or-later
"""Linear solvers of the Newton iterations, interchangeable callables of one signature:

    solve(matrix, b) -> (x, refreshed)

``matrix()`` builds the iteration matrix A (only when the solver needs it); ``refreshed`` is True
when a lagged solver has just replaced the operator it applies (a modified Newton iteration then
restarts its acceleration); solvers that solve with the current A always return False.

- ``BlockJacobiCG``: conjugate gradients preconditioned with the inverse 6x6 diagonal blocks of A
  (dynamic steps, where M/(beta dt^2) makes A well conditioned); a direct solve where CG fails.
- ``LaggedLU``: modified Newton, a SuperLU factorisation (``symmetric_lu``) of an earlier matrix
  reused for ``reuse`` solves, then refreshed from the current one (quasi-static secant steps).
- ``LUPreconditionedCG``: the current A solved by CG preconditioned with that same factorisation,
  refactored when CG needs more than ``reuse`` iterations (robust secant steps).
- ``LaggedLUGMRES``: the (non-symmetric) consistent tangent solved by GMRES preconditioned with
  the last tangent factorisation (the tangent changes only at the damaging facets), refactored when
  GMRES needs more than ``krylov`` iterations.

All solvers count into one ``SolverStats`` (factorizations, solves and their times, Krylov
iterations).
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


# One BLAS thread per process (run.py's loop, timestep.py's elastic solve): SuperLU's dense kernels
# gain nothing from a second OpenBLAS thread on the matrices of these meshes (factorisation at 15
# mm: 0.48 s with 2 threads, 0.47 s with 1), and OpenBLAS threads that compete with another process
# for the cores spin: 82 s of system time in a 15 mm quasi-static run (1 thread: 11 s), and the
# COLAMD factorisation of Winkler's panel at 15 mm took 695 s beside two other processes on 2 cores
# (1 thread: 22 s). The study runs one simulation per core.
BLAS_THREADS = 1
GMRES_ACCEPT = 10.0     # a GMRES result whose true residual is within this x its tolerance is kept


class SolverStats(dict):
    """Counters of the linear solves of a run (run.json ``linear_solver``)."""

    def __init__(self):
        super().__init__(factorizations=0, factor_s=0.0, solves=0, solve_s=0.0, cg_iterations=0,
                         gmres_iterations=0, pivoting_factorizations=0)

    def factorize(self, A, **options):
        start = time.perf_counter()
        lu = spla.splu(A.tocsc(), **options)
        self["factorizations"] += 1
        self["factor_s"] += time.perf_counter() - start
        return lu


def symmetric_lu(A, stats: SolverStats):
    """SuperLU in symmetric mode (the pattern is symmetric: minimum degree on A + A^T, diagonal
    pivots), checked by the residual of one solve and redone with COLAMD and partial pivoting when
    inaccurate. On the L-specimen at 15 mm (10,560 free DOFs) it fills 6.5x against COLAMD's 12.3x:
    0.47 against 1.03 s a factorisation, 9 against 17 ms a solve."""
    lu = stats.factorize(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                         options={"SymmetricMode": True})
    probe = np.ones(A.shape[0])
    x = lu.solve(probe)
    if not (np.all(np.isfinite(x)) and np.linalg.norm(A @ x - probe) <= 1e-8 * np.linalg.norm(probe)):
        lu = stats.factorize(A, permc_spec="COLAMD")
        stats["pivoting_factorizations"] += 1
    return lu


class Factorization:
    """A SuperLU factorisation shared by the secant solvers of one run, with the matrix it was
    computed from and the solves done with it since."""

    def __init__(self, stats: SolverStats):
        self.stats, self.lu, self.matrix, self.uses = stats, None, None, 0

    def refactor(self, A) -> None:
        self.lu, self.matrix = symmetric_lu(A, self.stats), A


def _timed(solve):
    """Count a solve and its time."""
    def wrapper(self, matrix, b):
        start = time.perf_counter()
        out = solve(self, matrix, b)
        self.stats["solves"] += 1
        self.stats["solve_s"] += time.perf_counter() - start
        return out
    return wrapper


def _cg(A, b, preconditioner, rtol, maxiter, stats):
    count = [0]

    def callback(_):
        count[0] += 1
    x, info = spla.cg(A, b, tol=rtol, atol=0.0, M=preconditioner, maxiter=maxiter, callback=callback)
    stats["cg_iterations"] += count[0]
    return x, info == 0 and np.all(np.isfinite(x))


class BlockJacobiCG:
    def __init__(self, stats: SolverStats, rtol: float = 1e-12, maxiter: int = 500):
        self.stats, self.rtol, self.maxiter = stats, rtol, maxiter
        self.factorization = Factorization(stats)
        self._slots = None

    @_timed
    def __call__(self, matrix, b):
        A = matrix()
        x, ok = _cg(A, b, self._block_jacobi(A), self.rtol, self.maxiter, self.stats)
        if not ok:
            self.factorization.refactor(A)
            x = self.factorization.lu.solve(b)
        return x, False

    def _block_jacobi(self, A):
        """Inverse 6x6 diagonal blocks of A (a BSR matrix); their positions are cached per pattern
        (compared by value: every assembly makes new index arrays)."""
        if self._slots is None or not (np.array_equal(self._slots[0], A.indptr)
                                       and np.array_equal(self._slots[1], A.indices)):
            rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
            own = np.flatnonzero(rows // 6 == A.indices // 6)
            order = np.lexsort((A.indices[own], rows[own]))
            if len(own) != 6 * A.shape[0]:
                raise ValueError("the matrix lacks full 6x6 diagonal blocks")
            self._slots = (A.indptr.copy(), A.indices.copy(), own[order])
        n = A.shape[0] // 6
        inverse = np.linalg.inv(A.data[self._slots[2]].reshape(n, 6, 6))
        return sp.bsr_matrix((inverse, np.arange(n), np.arange(n + 1)), shape=A.shape)


class LaggedLU:
    def __init__(self, factorization: Factorization, reuse: int = 10):
        self.factorization, self.stats, self.reuse = factorization, factorization.stats, reuse

    @_timed
    def __call__(self, matrix, b):
        f = self.factorization
        refreshed = False
        if f.lu is None or f.uses >= self.reuse:
            A = matrix()
            if A is not f.matrix:
                f.refactor(A)
                refreshed = True
            f.uses = 0
        f.uses += 1
        return f.lu.solve(b), refreshed


class LUPreconditionedCG:
    def __init__(self, factorization: Factorization, rtol: float = 1e-12, reuse: int = 10):
        self.factorization, self.stats = factorization, factorization.stats
        self.rtol, self.reuse = rtol, reuse

    @_timed
    def __call__(self, matrix, b):
        f = self.factorization
        A = matrix()
        ok = False
        if f.lu is not None:
            x, ok = _cg(A, b, spla.LinearOperator(A.shape, f.lu.solve), self.rtol, self.reuse,
                        self.stats)
        if not ok:
            f.refactor(A)
            x = f.lu.solve(b)
        return x, False


class LaggedLUGMRES:
    def __init__(self, stats: SolverStats, rtol: float = 1e-10, krylov: int = 20):
        self.stats, self.rtol, self.krylov = stats, rtol, krylov
        self._lu = None

    @_timed
    def __call__(self, matrix, b):
        """The factorisation: ``symmetric_lu``."""
        A = matrix()
        x, ok = None, False
        if self._lu is not None and self._lu[1] == A.shape:
            count = [0]

            def callback(_):
                count[0] += 1
            x, info = spla.gmres(A, b, tol=self.rtol, atol=0.0, restart=self.krylov, maxiter=1,
                                 M=spla.LinearOperator(A.shape, self._lu[0].solve),
                                 callback=callback, callback_type="pr_norm")
            self.stats["gmres_iterations"] += count[0]
            # scipy's GMRES reports failure (info > 0) when its residual estimate met the tolerance
            # but the true residual ends a little above it (measured: 1e-10 asked, 1.6e-10 got, in
            # 37 % of the solves, each then refactored); the true residual decides
            ok = bool(np.all(np.isfinite(x))) and (
                info == 0 or np.linalg.norm(A @ x - b) <= GMRES_ACCEPT * self.rtol * np.linalg.norm(b))
        if not ok:
            lu = symmetric_lu(A, self.stats)
            x = lu.solve(b)
            self._lu = (lu, A.shape)
        return x, False
