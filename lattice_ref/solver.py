"""Implicit reference engine: Newmark time stepping and its quasi-static limit, with Newton
iterations on the secant matrix (damage-law.md sections 3 and 5; paper section 2.2).

Data plus pure functions, in the init/step style: ``make_problem`` gathers the fixed data,
``init_state`` builds the state at t = 0, ``step`` advances one accepted step (or reports
non-convergence), ``run`` drives ``step`` with adaptive step length and stop criteria. A
``LinearSolver`` carries the only mutable data: the cached matrix and factorisation.

Dynamic step (Newmark, paper Eqs. (5)-(7), no damping), unknown q = q_{n+1} at the free DOFs:

    a(q) = (q - q_n)/(beta dt^2) - v_n/(beta dt) - (1/(2 beta) - 1) a_n
    R(q) = f_int(q) + M a(q) = 0 at the free DOFs
    Newton: (K_s + M/(beta dt^2))_ff dq = -R_f,   K_s the secant matrix at the trial damage
    v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})

Quasi-static step: the same with the inertia dropped, R(q) = f_int(q), matrix (K_s)_ff. By default
(``Tolerances.tangent``) quasi-static steps use full Newton on the consistent tangent instead:
K_t = sum_k A L B_k^T C_k B_k, C_k = d sigma_k / d eps_k of the trial stress by forward
differences (non-symmetric where damage grows; GMRES with a lagged SuperLU preconditioner), with
a backtracking line search on ||R_f|| and, where the line search stalls (a fold of the static
path at the imposed displacement: abrupt crack advance), pseudo-transient continuation (shift
s diag(K_e), s -> 0 as ||R_f|| falls). Only the iteration path differs: a converged step satisfies
the same R_f = 0 and tests; the secant iteration remains the fallback where the tangent Newton
fails (a nearly separated specimen). The secant matrix alone crawls after the peak. Where a
quasi-static step fails even when cut small (a fold of the static path: the specimen snaps), ``run``
takes dynamic steps (physical mass, dissipative Newmark) until a static step converges again easily.
Prescribed DOFs follow the load history exactly (q_p, v_p, a_p from ``LoadHistory``); each
particle is entirely free or entirely prescribed, so M (block-diagonal) never couples them.
The reaction is r_p = R(q)_p (inertia included). Damage is committed only after convergence:
``law.stress`` is evaluated from the committed state, so a step's solution does not depend on the
iteration path.

Convergence (both required): ||R_f|| <= tol.force (||f_int|| + ||M a||) + tol.force_abs and
|dq . R_f(q + dq)| <= tol.energy |dq_1 . R_f,0| (energy norm relative to the first iteration,
Bathe 1996, 8.4).
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import energy
from .boundary import Boundary, make_boundary
from .kinematics import FacetKinematics, mass_matrix
from .loading import LoadHistory
from .mesh import Mesh
from .stopping import PostPeakStop

WAVE_FRACTION = 0.5            # dynamic dt <= WAVE_FRACTION l_min / c_p, c_p = sqrt(E0 / rho)
STEPS_TO_ELASTIC_LIMIT_DYNAMIC = 10   # dynamic dt <= (u_el / rate) / this
STEPS_TO_ELASTIC_LIMIT_STATIC = 20    # static du = u_el / this
# Dynamic fallback of quasi-static runs (``run``): at a fold of the displacement-controlled static
# path there is no nearby static equilibrium (the specimen snaps), so a quasi-static step that fails
# below Controls.dynamic_below x the nominal step is taken as implicit dynamic steps with the
# physical mass. gamma > 1/2 with beta = (gamma + 1/2)^2 / 4 is the dissipative Newmark member of
# maximal high-frequency dissipation for that gamma (second-order accuracy is lost, O(gamma - 1/2)):
# it damps the high frequencies released by the snap, so the motion settles onto the static path.
FALLBACK_NEWMARK_GAMMA = 0.6
STATIC_RATE_THRESHOLD = 0.01   # m/s: slower rates run quasi-statically by default (as the YADE
                               # engine's QUASI_STATIC_RATE; 0.25 mm/s would take ~1e5 steps/mm)


@dataclasses.dataclass(frozen=True)
class Newmark:
    """Newmark parameters; unconditionally stable when 2 beta >= gamma >= 1/2 (paper, Sec. 2.2)."""
    beta: float = 0.25
    gamma: float = 0.5

    def __post_init__(self):
        if not (math.isfinite(self.beta) and math.isfinite(self.gamma)
                and 2.0 * self.beta >= self.gamma >= 0.5):
            raise ValueError(f"Newmark parameters need 2 beta >= gamma >= 1/2 (unconditional "
                             f"stability); got beta = {self.beta:g}, gamma = {self.gamma:g}")


FALLBACK_NEWMARK = Newmark(beta=(FALLBACK_NEWMARK_GAMMA + 0.5) ** 2 / 4.0, gamma=FALLBACK_NEWMARK_GAMMA)


def dynamic_twin(problem: Problem, newmark: Newmark = FALLBACK_NEWMARK) -> Problem:
    """The same problem (mesh, law, boundary, load history) with the physical mass and ``newmark``."""
    mass = mass_matrix(problem.mesh, problem.law.rho)
    return dataclasses.replace(problem, newmark=newmark, mass=mass, fallback=True,
                               system=_FreeSystem(problem.kin, mass, problem.boundary.free))


@dataclasses.dataclass(frozen=True)
class Tolerances:
    force: float = 1e-6          # relative force-residual norm
    energy: float = 1e-10        # relative energy norm |dq . R|
    force_abs: float = 1e-8      # N, absolute floor of the force criterion
    max_iterations: int = 40     # Newton iterations before the step is cut
    robust_factor: int = 10      # robust retries: exact secant, no acceleration, this x iterations
    linear: float = 1e-12        # relative residual of the preconditioned CG solves
    stiffness_floor: float = 1e-6  # iteration matrix uses max(1 - D, floor) (damage-law.md 3)
    anderson: int = 5            # depth of the Anderson acceleration of the secant iteration (0: off)
    tangent: str = "tangent"     # quasi-static steps: "secant" (secant iteration only), "tangent"
                                 # (full Newton on the consistent tangent, the secant iteration as
                                 # fallback), "auto" (secant first, the tangent Newton from the
                                 # predictor after tangent_after secant iterations)
    tangent_after: int = 10      # "auto": secant iterations before the switch to the tangent
    line_search: int = 10        # tangent Newton: halvings of the step length at most

    def __post_init__(self):
        if self.tangent not in ("secant", "tangent", "auto"):
            raise ValueError(f"tangent must be 'secant', 'tangent' or 'auto', got {self.tangent!r}")


@dataclasses.dataclass(frozen=True)
class Problem:
    mesh: Mesh
    law: object
    consts: object
    kin: FacetKinematics
    boundary: Boundary
    history: LoadHistory
    newmark: Newmark | None      # None: quasi-static
    mass: sp.csr_matrix | None   # (6n, 6n), None when quasi-static
    elastic_diag: np.ndarray     # (m, 3) diag(E0, alpha E0, alpha E0)
    system: "_FreeSystem"
    fallback: bool = False       # the dynamic twin of a quasi-static problem (``dynamic_twin``):
                                 # its steps use the quasi-static iteration (tangent Newton)

    @property
    def dynamic(self) -> bool:
        return self.newmark is not None


@dataclasses.dataclass(frozen=True)
class State:
    t: float
    u: float                  # imposed load-point displacement
    q: np.ndarray             # (6n,)
    v: np.ndarray             # (6n,) velocity (quasi-static: last increment / dt, for the predictor)
    a: np.ndarray             # (6n,) acceleration (zero when quasi-static)
    facets: object            # committed FacetState
    eps: np.ndarray           # (m, 3) facet strains at q
    reaction: np.ndarray      # (np,) r_p
    force: float              # load force along the load direction
    support_force: float
    kinetic: float
    elastic: float
    dissipated: float
    external_work: float


class _FreeSystem:
    """Free-free blocks of K + c M by gathering data on fixed patterns (no sparse slicing per
    iteration). Requires every particle to have a facet (M_ff inside the pattern of K_ff)."""

    def __init__(self, kin: FacetKinematics, mass, free: np.ndarray):
        n = kin.n_dofs
        probe = kin.stiffness(np.ones((kin.mesh.n_facets, 3)))
        index = sp.csr_matrix((np.arange(1, probe.nnz + 1, dtype=float), probe.indices, probe.indptr),
                              shape=probe.shape)[free][:, free]
        index.sort_indices()
        self.gather = index.data.astype(np.int64) - 1
        self.indices, self.indptr = index.indices, index.indptr
        self.shape = index.shape
        self.mass_data = self.mass_slot = None
        if mass is not None:
            m_ff = mass[free][:, free].tocoo()
            keys = np.repeat(np.arange(self.shape[0], dtype=np.int64), np.diff(self.indptr)) * n \
                + self.indices
            m_keys = m_ff.row.astype(np.int64) * n + m_ff.col
            slot = np.minimum(np.searchsorted(keys, m_keys), len(keys) - 1)
            if not np.array_equal(keys[slot], m_keys):
                raise ValueError("a free particle has no facet: its mass block lies outside K's pattern")
            self.mass_data, self.mass_slot = m_ff.data, slot

    def matrix(self, K: sp.csr_matrix, mass_coefficient: float) -> sp.csr_matrix:
        data = K.data[self.gather]
        if mass_coefficient:
            data[self.mass_slot] += mass_coefficient * self.mass_data   # slots are unique
        return sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape)


class LinearSolver:
    """Linear solves of the Newton iterations on the SPD free-free effective matrix A.

    ``kind="cg"``: exact secant solves by conjugate gradients with the inverse 6x6 diagonal blocks
    of A as preconditioner (dynamic steps, where M/(beta dt^2) makes A well conditioned; a CG that
    fails is replaced by a direct solve). ``kind="modified"``: modified Newton, a SuperLU
    factorisation of an earlier secant matrix reused for ``reuse_iterations`` solves, then
    refreshed from the current one (quasi-static steps, where each factorisation is expensive).
    ``solve(build, b)`` calls ``build()`` for A only when it needs it and returns
    (x, True when the iteration matrix differs from the previous solve's).
    """

    def __init__(self, kind: str = "cg", rtol: float = 1e-12, reuse_iterations: int = 10,
                 cg_iterations: int = 500):
        if kind not in ("cg", "modified"):
            raise ValueError(f"unknown linear solver {kind!r}")
        self.kind, self.rtol = kind, rtol
        self.reuse_iterations, self.cg_iterations = reuse_iterations, cg_iterations
        self._lu, self._factored, self._uses = None, None, 0
        self._key = self._matrix = None
        self._jacobi_slots = None
        self._tangent_lu = None
        self.tangent_rtol, self.tangent_krylov = 1e-10, 20
        self.stats = {"factorizations": 0, "factor_s": 0.0, "solves": 0, "solve_s": 0.0,
                      "cg_iterations": 0, "assemblies": 0, "assembly_s": 0.0}

    def matrix(self, problem: Problem, damage: np.ndarray, mass_coefficient: float,
               floor: float) -> sp.csr_matrix:
        """(K_s(D) + c M)_ff with the iteration floor max(1 - D, floor), cached on (D, c)."""
        if (self._key is not None and self._key[1] == mass_coefficient
                and np.array_equal(self._key[0], damage)):
            return self._matrix
        start = time.perf_counter()
        diag = np.maximum(1.0 - damage, floor)[:, None] * problem.elastic_diag
        A = problem.system.matrix(problem.kin.stiffness(diag), mass_coefficient)
        self._key, self._matrix = (damage.copy(), mass_coefficient), A
        self.stats["assemblies"] += 1
        self.stats["assembly_s"] += time.perf_counter() - start
        return A

    def solve(self, build, b: np.ndarray, exact: bool = False) -> tuple[np.ndarray, bool]:
        """``exact`` (modified kind): solve with the current A by CG preconditioned with the cached
        factorisation, refactored when CG needs more than ``reuse_iterations``."""
        start, assembly = time.perf_counter(), self.stats["assembly_s"]
        changed = True
        if self.kind == "modified" and exact:
            A = build()
            ok = False
            if self._lu is not None:
                x, ok = self._cg(A, b, spla.LinearOperator(A.shape, self._lu.solve),
                                 self.reuse_iterations)
            if not ok:
                self._factor(A)
                x = self._lu.solve(b)
        elif self.kind == "cg":
            A = build()
            x, ok = self._cg(A, b, self._block_jacobi(A), self.cg_iterations)
            if not ok:
                self._factor(A)
                x = self._lu.solve(b)
        else:
            if self._lu is None or self._uses >= self.reuse_iterations:
                A = build()
                if A is not self._factored:
                    self._factor(A)
                else:
                    changed = False
                self._uses = 0
            else:
                changed = False
            self._uses += 1
            x = self._lu.solve(b)
        self.stats["solves"] += 1
        self.stats["solve_s"] += time.perf_counter() - start - (self.stats["assembly_s"] - assembly)
        return x, changed

    def solve_tangent(self, A, b: np.ndarray) -> np.ndarray:
        """Solve with the (possibly non-symmetric) tangent A: GMRES preconditioned with the last
        tangent factorisation (the tangent changes only at the damaging facets), a fresh
        factorisation when GMRES needs more than ``tangent_krylov`` iterations. The factorisation is
        SuperLU in symmetric mode (the pattern is symmetric; minimum degree on A + A^T, diagonal
        pivots), checked by its residual and redone with COLAMD and partial pivoting when
        inaccurate. The factorisation of the modified Newton iteration is left alone."""
        start = time.perf_counter()
        x, ok = None, False
        if self._tangent_lu is not None and self._tangent_lu[1] == A.shape:
            count = [0]

            def callback(_):
                count[0] += 1
            x, info = spla.gmres(A, b, tol=self.tangent_rtol, atol=0.0, restart=self.tangent_krylov,
                                 maxiter=1, M=spla.LinearOperator(A.shape, self._tangent_lu[0].solve),
                                 callback=callback, callback_type="pr_norm")
            self.stats["gmres_iterations"] = self.stats.get("gmres_iterations", 0) + count[0]
            ok = info == 0 and np.all(np.isfinite(x))
        if not ok:
            f_start = time.perf_counter()
            A_csc = A.tocsc()
            lu = spla.splu(A_csc, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
            x = lu.solve(b)
            b_norm = np.linalg.norm(b)
            if not (np.all(np.isfinite(x)) and np.linalg.norm(A @ x - b) <= 1e-8 * b_norm):
                lu = spla.splu(A_csc, permc_spec="COLAMD")
                x = lu.solve(b)
                self.stats["pivoting_factorizations"] = self.stats.get("pivoting_factorizations", 0) + 1
            self._tangent_lu = (lu, A.shape)
            self.stats["factorizations"] += 1
            self.stats["factor_s"] += time.perf_counter() - f_start
        self.stats["solves"] += 1
        self.stats["solve_s"] += time.perf_counter() - start
        return x

    def elastic_diagonal(self, problem: Problem) -> np.ndarray:
        """Diagonal of the undamaged (K_e)_ff (the scale of the pseudo-transient shift), cached."""
        if getattr(self, "_elastic_diagonal", None) is None:
            K = problem.system.matrix(problem.kin.stiffness(problem.elastic_diag), 0.0)
            self._elastic_diagonal = K.diagonal()
        return self._elastic_diagonal

    def tangent_matrix(self, problem: Problem, eps: np.ndarray, sigma: np.ndarray, facets,
                       mass_coefficient: float, floor: float) -> sp.csr_matrix:
        """(K_t + c M)_ff, K_t = sum_k A L B_k^T C_k B_k with the consistent tangent C_k (3x3,
        non-symmetric where damage grows) of the trial stress at ``eps`` from the committed
        ``facets``, by forward differences through ``law.stress``; ``floor`` D_e is added (the
        iteration floor of the secant matrix)."""
        start = time.perf_counter()
        C = consistent_tangent(problem.law, problem.consts, eps, sigma, facets)
        C[:, [0, 1, 2], [0, 1, 2]] += floor * problem.elastic_diag
        A = problem.system.matrix(problem.kin.stiffness_full(C), mass_coefficient)
        self.stats["assemblies"] += 1
        self.stats["assembly_s"] += time.perf_counter() - start
        return A

    def _factor(self, A):
        start = time.perf_counter()
        self._lu, self._factored = spla.splu(A.tocsc(), permc_spec="COLAMD"), A
        self.stats["factorizations"] += 1
        self.stats["factor_s"] += time.perf_counter() - start

    def _cg(self, A, b, preconditioner, maxiter):
        count = [0]

        def callback(_):
            count[0] += 1
        x, info = spla.cg(A, b, tol=self.rtol, atol=0.0, M=preconditioner, maxiter=maxiter,
                          callback=callback)
        self.stats["cg_iterations"] += count[0]
        return x, info == 0 and np.all(np.isfinite(x))

    def _block_jacobi(self, A):
        """Inverse 6x6 diagonal blocks of A (a BSR matrix); their positions are cached per pattern."""
        if self._jacobi_slots is None or self._jacobi_slots[0] is not A.indices:
            rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
            own = np.flatnonzero(rows // 6 == A.indices // 6)
            order = np.lexsort((A.indices[own], rows[own]))
            if len(own) != 6 * A.shape[0]:
                raise ValueError("the matrix lacks full 6x6 diagonal blocks")
            self._jacobi_slots = (A.indices, own[order])
        n = A.shape[0] // 6
        inverse = np.linalg.inv(A.data[self._jacobi_slots[1]].reshape(n, 6, 6))
        return sp.bsr_matrix((inverse, np.arange(n), np.arange(n + 1)), shape=A.shape)


class _Anderson:
    """Anderson acceleration (type II, Walker & Ni 2011) of the fixed-point iteration
    x -> g(x) = x + c(x), c the secant Newton correction: with the last ``depth`` differences
    dF of c and dG of g, x_new = g_k - dG gamma, gamma = argmin |c_k - dF gamma|. It only
    changes the iteration path; a converged step still solves R = 0 with the law's damage.
    The history restarts when the correction grows (a new facet set starts to damage)."""

    def __init__(self, depth: int):
        self.depth, self.x, self.c, self.best = depth, [], [], math.inf

    def update(self, x: np.ndarray, c: np.ndarray, restart: bool = False) -> np.ndarray:
        """The increment x_new - x; ``restart`` drops the history (the map g has changed)."""
        size = np.linalg.norm(c)
        if self.depth == 0:
            return c
        if restart or size > 2.0 * self.best:
            self.x, self.c = [], []
        self.best = min(self.best, size)
        self.x.append(x.copy())
        self.c.append(c.copy())
        if len(self.c) > self.depth + 1:
            self.x.pop(0)
            self.c.pop(0)
        if len(self.c) == 1:
            return c
        dF = np.diff(np.array(self.c), axis=0).T
        dG = dF + np.diff(np.array(self.x), axis=0).T
        gamma = np.linalg.lstsq(dF, c, rcond=None)[0]
        return c - dG @ gamma


PTC_START, PTC_OFF = 1e-2, 1e-6   # tangent Newton: pseudo-transient shift, start and switch-off
TANGENT_STEP = 1e-7   # forward-difference step of the tangent, relative to max(|eps_k|, f_t/E_0)


def consistent_tangent(law, consts, eps: np.ndarray, sigma: np.ndarray, facets) -> np.ndarray:
    """C_k = d sigma_k / d eps_k (m, 3, 3) of the trial stress from the committed ``facets`` at the
    strains ``eps`` (stress ``sigma``), by forward differences: one vectorised ``law.stress`` per
    strain column, step h_k = TANGENT_STEP max(|eps_k|, f_t/E_0). Equal to the secant (1 - D) D_e
    where the damage does not grow."""
    ft = getattr(law, "ft", None)
    scale = ft / law.E0 if ft else 1e-4
    h = TANGENT_STEP * np.maximum(np.linalg.norm(eps, axis=1), scale)
    C = np.empty((len(eps), 3, 3))
    for j in range(3):
        perturbed = eps.copy()
        perturbed[:, j] += h
        C[:, :, j] = (law.stress(perturbed, facets, consts)[0] - sigma) / h[:, None]
    return C


def _secant_newton(problem, state, q, residual, c0, tol, linear, robust, max_iterations):
    """Secant (modified) Newton iteration with Anderson acceleration from the predictor ``q``:
    (q, eps, trial, R, iterations, converged)."""
    free = problem.boundary.free
    eps, trial, R, scale = residual(q)
    energy_0, dq, anderson = None, None, _Anderson(0 if robust else tol.anderson)
    converged = False
    for iteration in range(max_iterations + 1):
        r_norm, converged = _residual_check(R[free], scale, dq, energy_0, tol)
        if converged or not np.isfinite(r_norm):
            break
        if iteration == max_iterations:
            break
        correction, changed = linear.solve(
            lambda: linear.matrix(problem, trial.damage, c0, tol.stiffness_floor), -R[free], robust)
        if energy_0 is None:
            energy_0 = abs(correction @ R[free])
        dq = anderson.update(q[free], correction, restart=changed and linear.kind == "modified")
        q[free] += dq
        eps, trial, R, scale = residual(q)
    return q, eps, trial, R, iteration, converged


def _residual_check(R_free, scale, dq, energy_0, tol):
    """(||R_f||, converged): the force residual within tol.force * scale + tol.force_abs and,
    after the first correction, the energy norm |dq . R_f| within tol.energy * energy_0."""
    r_norm = np.linalg.norm(R_free)
    converged = bool(np.isfinite(r_norm) and r_norm <= tol.force * scale + tol.force_abs
                     and (energy_0 is None or abs(dq @ R_free) <= tol.energy * energy_0))
    return r_norm, converged


def _tangent_newton(problem, state, q, residual, c0, tol, linear, max_iterations):
    """Full Newton on the consistent tangent (``LinearSolver.tangent_matrix``, direct solves) from
    the predictor ``q``, with a backtracking line search on ||R_f|| (Armijo; the best trial length
    when none decreases it: the softening tangent is indefinite and the law only piecewise
    smooth). Same convergence test as the secant iteration: (q, eps, trial, R, iterations,
    converged)."""
    free = problem.boundary.free
    law, consts = problem.law, problem.consts
    eps, trial, R, scale = residual(q)
    energy_0, dq, shift = None, None, 0.0
    converged = False
    for iteration in range(max_iterations + 1):
        r_norm, converged = _residual_check(R[free], scale, dq, energy_0, tol)
        if converged or not np.isfinite(r_norm):
            break
        if iteration == max_iterations:
            break
        sigma = law.stress(eps, state.facets, consts)[0]
        A = linear.tangent_matrix(problem, eps, sigma, state.facets, c0, tol.stiffness_floor)
        if shift > 0:
            A = A + sp.diags(shift * linear.elastic_diagonal(problem))
        direction = linear.solve_tangent(A, -R[free])
        if not np.all(np.isfinite(direction)):
            break
        if energy_0 is None:
            energy_0 = abs(direction @ R[free])
        base = q[free].copy()
        best = None
        length, armijo = 1.0, False
        for _ in range(tol.line_search + 1):
            q[free] = base + length * direction
            trial_values = residual(q)
            norm = np.linalg.norm(trial_values[2][free])
            if best is None or norm < best[0]:
                best = (norm, length, trial_values)
            if norm <= (1.0 - 1e-4 * length) * r_norm:
                armijo = True
                break
            length *= 0.5
        norm, length, (eps, trial, R, scale) = best
        dq = length * direction
        q[free] = base + dq
        # pseudo-transient continuation: a stalled line search (a fold of the static path at this
        # load-point displacement, e.g. an abrupt crack advance) switches on the shift s diag(K_e);
        # switched evolution relaxation s <- s ||R_new|| / ||R_old|| returns to Newton
        if shift > 0:
            shift *= min(max(norm / r_norm, 0.1), 10.0) if armijo else 10.0
            if shift < PTC_OFF:
                shift = 0.0
        elif not armijo or length < 0.1:
            shift = PTC_START
    return q, eps, trial, R, iteration, converged


def make_problem(mesh: Mesh, law, history: LoadHistory, newmark: Newmark | None = Newmark(),
                 boundary: Boundary | None = None) -> Problem:
    """Fixed data of a run: kinematics, mass (dynamic only), facet constants, DOF partition."""
    kin = FacetKinematics(mesh)
    boundary = make_boundary(mesh) if boundary is None else boundary
    mass = mass_matrix(mesh, law.rho) if newmark is not None else None
    return Problem(mesh=mesh, law=law, consts=law.facet_constants(mesh.facet_length), kin=kin,
                   boundary=boundary, history=history, newmark=newmark, mass=mass,
                   elastic_diag=kin.elastic_diag(law),
                   system=_FreeSystem(kin, mass, boundary.free))


def _forces(problem: Problem, q: np.ndarray, a: np.ndarray | None, facets):
    """Strain, trial state, internal force and residual R = f_int + M a (all DOFs)."""
    eps = problem.kin.strain(q)
    sigma, trial = problem.law.stress(eps, facets, problem.consts)
    f_int = problem.kin.internal_force(sigma)
    inertia = problem.mass @ a if a is not None else np.zeros_like(f_int)
    return eps, trial, f_int + inertia, np.linalg.norm(f_int) + np.linalg.norm(inertia)


def init_state(problem: Problem, q0: np.ndarray | None = None, v0: np.ndarray | None = None) -> State:
    """State at t = 0: q0 and v0 at the free DOFs (default 0), the history at the prescribed ones,
    and (dynamic) the free accelerations from M_ff a_f = -R_f(q0, a_f = 0)."""
    b, h = problem.boundary, problem.history
    q = np.zeros(b.n_dofs) if q0 is None else np.array(q0, dtype=float)
    v = np.zeros(b.n_dofs) if v0 is None else np.array(v0, dtype=float)
    a = np.zeros(b.n_dofs)
    q[b.prescribed] = b.prescribed_values(float(h.displacement(0.0)))
    facets = problem.law.initial_state(problem.mesh.n_facets)
    if problem.dynamic:
        v[b.prescribed] = b.prescribed_values(float(h.velocity(0.0)))
        a[b.prescribed] = b.prescribed_values(float(h.acceleration(0.0)))
        _, _, R, _ = _forces(problem, q, a, facets)
        if len(b.free):
            m_ff = problem.mass[b.free][:, b.free].tocsc()
            a[b.free] = spla.spsolve(m_ff, -R[b.free])
    eps, facets, R, _ = _forces(problem, q, a if problem.dynamic else None, facets)
    r_p = R[b.prescribed]
    kinetic = energy.kinetic(problem.mass, v) if problem.dynamic else 0.0
    return State(t=0.0, u=float(h.displacement(0.0)), q=q, v=v, a=a, facets=facets, eps=eps,
                 reaction=r_p, force=b.load_force(r_p), support_force=b.support_force(r_p),
                 kinetic=kinetic, elastic=energy.elastic(problem.law, problem.kin.weight, eps, facets),
                 dissipated=0.0, external_work=0.0)


def step(problem: Problem, state: State, dt: float, tol: Tolerances, linear: LinearSolver,
         robust: bool = False) -> tuple[State | None, int]:
    """One step of length dt: (new state, Newton iterations), or (None, iterations) when Newton
    does not converge within ``tol.max_iterations`` (nothing is committed). ``robust``: the plain
    secant iteration with exact solves for ``robust_factor`` times as many iterations (it passes
    the abrupt crack advances where the accelerated modified Newton iteration stalls)."""
    b, h, nm = problem.boundary, problem.history, problem.newmark
    free = b.free
    t1 = state.t + dt
    u1 = float(h.displacement(t1))
    q = state.q + dt * state.v
    if problem.dynamic:
        q += 0.5 * dt * dt * state.a
        c0, c1, c2 = 1.0 / (nm.beta * dt * dt), 1.0 / (nm.beta * dt), 0.5 / nm.beta - 1.0
        a = np.empty_like(q)
        a[b.prescribed] = b.prescribed_values(float(h.acceleration(t1)))
    else:
        c0 = 0.0
    q[b.prescribed] = b.prescribed_values(u1)

    def residual(q):
        if problem.dynamic:
            a[free] = c0 * (q[free] - state.q[free]) - c1 * state.v[free] - c2 * state.a[free]
        return _forces(problem, q, a if problem.dynamic else None, state.facets)

    use_tangent = tol.tangent != "secant" and (not problem.dynamic or problem.fallback)
    if use_tangent and (tol.tangent == "tangent" or robust):
        q_start = q.copy()
        q, eps, trial, R, iteration, converged = _tangent_newton(
            problem, state, q, residual, c0, tol, linear, tol.max_iterations)
        if not converged:   # e.g. a nearly separated specimen: the secant iteration as fallback
            q, eps, trial, R, more, converged = _secant_newton(
                problem, state, q_start, residual, c0, tol, linear, robust,
                tol.max_iterations * (tol.robust_factor if robust else 1))
            iteration += more
    else:
        q_start = q.copy()
        max_iterations = tol.max_iterations * (tol.robust_factor if robust else 1)
        if use_tangent:
            max_iterations = min(max_iterations, tol.tangent_after)
        q, eps, trial, R, iteration, converged = _secant_newton(
            problem, state, q, residual, c0, tol, linear, robust, max_iterations)
        if not converged and use_tangent:
            q, eps, trial, R, more, converged = _tangent_newton(
                problem, state, q_start, residual, c0, tol, linear, tol.max_iterations)
            iteration += more
    if not converged:
        return None, iteration

    r_p = R[b.prescribed]
    if problem.dynamic:
        v = state.v + dt * ((1.0 - nm.gamma) * state.a + nm.gamma * a)
        v[b.prescribed] = b.prescribed_values(float(h.velocity(t1)))
        kinetic = energy.kinetic(problem.mass, v)
    else:
        v, a, kinetic = (q - state.q) / dt, np.zeros_like(q), 0.0
    w = problem.kin.weight
    dissipated = state.dissipated + energy.dissipation_increment(
        w, problem.elastic_diag, state.eps, eps, state.facets.damage, trial.damage)
    work = state.external_work + energy.work_increment(
        state.reaction, r_p, state.q[b.prescribed], q[b.prescribed])
    return State(t=t1, u=u1, q=q, v=v, a=a, facets=trial, eps=eps, reaction=r_p,
                 force=b.load_force(r_p), support_force=b.support_force(r_p), kinetic=kinetic,
                 elastic=energy.elastic(problem.law, w, eps, trial), dissipated=dissipated,
                 external_work=work), iteration


# --- driver ----------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Controls:
    dt: float                         # nominal step length [s]
    t_end: float = math.inf           # stop time [s]
    u_end: float = math.inf           # stop displacement [m]
    drop_fraction: float | None = None  # post-peak stop (lattice_ref.stopping.PostPeakStop) ...
    drop_window: float = 0.0          # ... over this load-point travel [m]
    dt_min_fraction: float = 1e-4     # give up below dt_min_fraction * dt
    cut: float = 0.5                  # step factor after non-convergence
    grow: float = 1.25                # step factor after an easy step, up to dt
    robust_after: int = 3             # steps this many cuts below dt are taken robustly
    easy_iterations: int = 10
    max_steps: int | None = None
    n_snapshots: int = 4              # damage snapshots at t_stop k/n (k = 1..n-1), plus peak, end
    dynamic_below: float | None = 1.0 / 16   # quasi-static: a step failing when cut below this x dt
                                      # is taken dynamically (FALLBACK_NEWMARK); None: never
    dynamic_static_every: int = 5     # dynamic fallback: try a static step every this many steps
    dynamic_dt_min: float = 1e-9      # dynamic fallback: give up below this step [s]

    def __post_init__(self):
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"time step must be > 0 s, got {self.dt}")
        if not (self.t_end > 0 and self.u_end > 0):
            raise ValueError(f"t_end and u_end must be > 0, got {self.t_end}, {self.u_end}")
        if math.isinf(self.t_end) and math.isinf(self.u_end):
            raise ValueError("give an end time or an end displacement")
        if self.drop_fraction is not None:
            PostPeakStop(self.drop_fraction, self.drop_window)   # validates both


RESPONSE_FIELDS = {"time_s": "t", "displacement_m": "u", "force_N": "force",
                   "support_force_N": "support_force", "kinetic_J": "kinetic",
                   "elastic_J": "elastic", "dissipated_J": "dissipated",
                   "external_work_J": "external_work"}


@dataclasses.dataclass
class RunResult:
    state: State
    response: dict            # RESPONSE_FIELDS columns (arrays), one row per accepted step + t = 0
    iterations: np.ndarray    # Newton iterations of each accepted step
    dt: np.ndarray            # length of each accepted step
    rejected: int             # steps cut for non-convergence
    stop_reason: str
    complete: bool
    snapshot_time: np.ndarray
    snapshot_damage: np.ndarray
    wall_s: float
    dynamic_steps: int = 0            # quasi-static runs: steps taken by the dynamic fallback
    dynamic_episodes: int = 0         # ... in this many episodes (a static step converging ends one)
    kinetic_dropped: float = 0.0      # J: kinetic energy dropped on returning to static steps
    newmark_dissipated: float = 0.0   # J: numerical (Newmark) dissipation during the dynamic steps
    numerical_J: np.ndarray | None = None  # per response row: cumulative numerical dissipation
                                      # (kinetic dropped - kinetic injected at the switch to dynamics
                                      # + Newmark dissipation), part of the energy balance

    def energy_balance(self) -> np.ndarray:
        """W_ext - (T - T_0 + E + D + N), per recorded step [J]; N (``numerical_J``, 0 without
        dynamic fallback) the numerical dissipation of the dynamic fallback."""
        r = self.response
        numerical = 0.0 if self.numerical_J is None else self.numerical_J
        return r["external_work_J"] - (r["kinetic_J"] - r["kinetic_J"][0] + r["elastic_J"]
                                       + r["dissipated_J"] + numerical)

    def energy_balance_relative(self) -> float:
        """max |balance| / max(W_ext + T_0), 0 when no work has been done."""
        r = self.response
        scale = np.max(np.abs(r["external_work_J"] + r["kinetic_J"][0]))
        return float(np.max(np.abs(self.energy_balance())) / scale) if scale > 0 else 0.0


def run(problem: Problem, state: State, controls: Controls, tol: Tolerances = Tolerances(),
        linear: LinearSolver | None = None, observer=None) -> RunResult:
    """Step from ``state`` until u_end / t_end, the post-peak drop, or failure.

    The step is cut by ``controls.cut`` on non-convergence (steps ``robust_after`` cuts below dt
    or more are taken with ``step(robust=True)``) and grown back by ``controls.grow`` after a step with
    at most ``easy_iterations``; below ``dt_min_fraction * dt`` the run stops with
    ``complete=False``. ``observer(state, info)`` is called after every accepted step (progress).
    The post-peak stop is the rule both engines share (lattice_ref.stopping.PostPeakStop).

    Dynamic fallback (quasi-static problems, ``controls.dynamic_below`` not None): a static step
    that fails once cut below ``dynamic_below * dt`` meets a fold of the static path (the specimen
    snaps). The run then continues with implicit dynamic steps of ``dynamic_twin(problem)`` (physical
    mass, dissipative FALLBACK_NEWMARK) from the static state at rest (free v = a = 0, the load points
    at the load rate), starting at dt = WAVE_FRACTION median(L) / c_p and growing by ``grow`` after
    easy steps up to the step that failed statically (at least ``dynamic_below * dt``). Every
    ``dynamic_static_every`` dynamic steps one static step is tried from the current state at rest;
    when it converges within ``easy_iterations`` it is accepted and static stepping resumes, the
    kinetic energy being dropped. Dropped kinetic energy (less the load points' kinetic energy
    injected at the switch) and the Newmark dissipation of the dynamic steps are recorded
    (``kinetic_dropped``, ``newmark_dissipated``, per row ``numerical_J``, part of
    ``energy_balance``) and summarised in ``stop_reason``; ``dynamic_steps`` counts the dynamic steps.
    Damage is committed only by converged (static or dynamic) steps.
    Ctrl-C stops the run and returns what was computed (incomplete)."""
    start = time.perf_counter()
    linear = linear or LinearSolver("cg" if problem.dynamic else "modified", rtol=tol.linear)
    t_stop = min(controls.t_end, problem.history.time_at_displacement(controls.u_end)
                 if math.isfinite(controls.u_end) else math.inf)
    snap_times = [t_stop * k / controls.n_snapshots for k in range(1, controls.n_snapshots)]
    snapshots = []
    rows = [state]
    iterations, steps_dt = [], []
    peak = (state.force, state.facets.damage.copy(), state.t, state.u)
    dt, rejected = controls.dt, 0
    robust_below = controls.dt * controls.cut ** controls.robust_after * (1 + 1e-9)
    stop_reason, complete = None, False
    stopper = (PostPeakStop(controls.drop_fraction, controls.drop_window)
               if controls.drop_fraction is not None else None)
    # dynamic fallback (quasi-static runs): see FALLBACK_NEWMARK
    fallback = (not problem.dynamic and controls.dynamic_below is not None)
    dyn_problem = dyn_linear = None
    dynamic, dyn_dt, dyn_dt_max, since_static, dt_static = False, 0.0, 0.0, 0, 0.0
    dynamic_steps, episodes, dropped, newmark_loss, numerical = 0, 0, 0.0, 0.0, 0.0
    numerical_rows = [0.0]

    def accept(new, its, dt_try, is_dynamic):
        nonlocal state, peak, stop_reason, complete
        state = new
        rows.append(state)
        numerical_rows.append(numerical)
        iterations.append(its)
        steps_dt.append(dt_try)
        while snap_times and state.t >= snap_times[0]:
            snap_times.pop(0)
            snapshots.append((state.t, state.facets.damage.copy()))
        if state.force > peak[0]:
            peak = (state.force, state.facets.damage.copy(), state.t, state.u)
        if stopper is not None and stopper.update(state.u, state.force):
            stop_reason, complete = stopper.reason, True
        if observer is not None:
            observer(state, {"step": len(iterations), "iterations": its, "dt": dt_try,
                             "t_stop": t_stop, "peak_force": peak[0], "dynamic": is_dynamic})

    try:
        while stop_reason is None:
            if state.t >= t_stop * (1 - 1e-12):
                stop_reason, complete = ("end time" if t_stop == controls.t_end
                                         else "end displacement"), True
                break
            if controls.max_steps is not None and len(iterations) >= controls.max_steps:
                stop_reason = "max steps"
                break
            if dynamic:
                dt_try = min(dyn_dt, t_stop - state.t)
                new, its = step(dyn_problem, state, dt_try, tol, dyn_linear)
                if new is None:
                    rejected += 1
                    dyn_dt = dt_try * controls.cut
                    if dyn_dt < controls.dynamic_dt_min:
                        stop_reason = (f"no convergence of the dynamic fallback at t = {state.t:.6g} s "
                                       f"with dt = {dt_try:.3g} s")
                    continue
                dynamic_steps += 1
                loss = ((new.external_work - state.external_work) - (new.kinetic - state.kinetic)
                        - (new.elastic - state.elastic) - (new.dissipated - state.dissipated))
                newmark_loss += loss
                numerical += loss
                if its <= controls.easy_iterations and dt_try == dyn_dt:
                    dyn_dt = min(dyn_dt * controls.grow, dyn_dt_max)
                accept(new, its, dt_try, True)
                since_static += 1
                if stop_reason is not None or since_static < controls.dynamic_static_every:
                    continue
                since_static = 0
                # back to statics when a static step converges easily from here (at rest)
                v = np.zeros_like(state.v)
                v[problem.boundary.prescribed] = state.v[problem.boundary.prescribed]
                rest = dataclasses.replace(state, v=v, a=np.zeros_like(state.a), kinetic=0.0)
                dt_try = min(dt_static, t_stop - state.t)
                new, its = step(problem, rest, dt_try, tol, linear)
                if new is not None and its <= controls.easy_iterations:
                    dropped += state.kinetic
                    numerical += state.kinetic
                    dynamic, dt = False, dt_static
                    accept(new, its, dt_try, False)
                continue

            dt_try = min(dt, t_stop - state.t)
            robust = dt <= robust_below
            new, its = step(problem, state, dt_try, tol, linear, robust=robust)
            if new is None:
                rejected += 1
                dt = dt_try * controls.cut
                if fallback and dt < controls.dynamic_below * controls.dt:
                    # a fold of the static path: continue dynamically from the static state at rest
                    if dyn_problem is None:
                        dyn_problem = dynamic_twin(problem)
                        dyn_linear = LinearSolver("modified", rtol=tol.linear)
                    b = problem.boundary
                    v = np.zeros_like(state.v)
                    v[b.prescribed] = b.prescribed_values(float(problem.history.velocity(state.t)))
                    a = np.zeros_like(state.a)
                    a[b.prescribed] = b.prescribed_values(float(problem.history.acceleration(state.t)))
                    kinetic = energy.kinetic(dyn_problem.mass, v)
                    numerical -= kinetic        # the load points' kinetic energy is injected
                    state = dataclasses.replace(state, v=v, a=a, kinetic=kinetic)
                    dynamic, episodes, since_static = True, episodes + 1, 0
                    dt_static = max(dt_try, controls.dynamic_below * controls.dt)
                    dyn_dt_max = dt_static
                    dyn_dt = min(dt_static, WAVE_FRACTION * float(np.median(problem.mesh.facet_length))
                                 / p_wave_speed(problem.law))
                    continue
                if dt < controls.dt_min_fraction * controls.dt:
                    stop_reason = (f"no convergence at t = {state.t:.6g} s with dt = {dt_try:.3g} s "
                                   f"(minimum {controls.dt_min_fraction * controls.dt:.3g} s)")
                continue
            easy = controls.easy_iterations * (tol.robust_factor if robust else 1)
            if its <= easy and dt_try == dt:
                dt = min(dt * controls.grow, controls.dt)
            accept(new, its, dt_try, False)
    except KeyboardInterrupt:
        stop_reason, complete = "interrupted", False
    if dynamic_steps:
        stop_reason = (f"{stop_reason}; dynamic fallback: {dynamic_steps} dynamic steps in {episodes} "
                       f"episode(s){' (ended dynamic)' if dynamic else ''}, kinetic energy dropped "
                       f"{dropped:.4g} J, Newmark dissipation {newmark_loss:.4g} J")
    if peak[2] > 0:
        snapshots.append((peak[2], peak[1]))
    snapshots.append((state.t, state.facets.damage.copy()))
    snapshots.sort(key=lambda s: s[0])
    response = {col: np.array([getattr(s, name) for s in rows]) for col, name in RESPONSE_FIELDS.items()}
    return RunResult(state=state, response=response, iterations=np.array(iterations, dtype=int),
                     dt=np.array(steps_dt), rejected=rejected, stop_reason=stop_reason,
                     complete=complete, snapshot_time=np.array([s[0] for s in snapshots]),
                     snapshot_damage=np.array([s[1] for s in snapshots]),
                     wall_s=time.perf_counter() - start, dynamic_steps=dynamic_steps,
                     dynamic_episodes=episodes, kinetic_dropped=dropped,
                     newmark_dissipated=newmark_loss, numerical_J=np.array(numerical_rows))


# --- time-step rules ---------------------------------------------------------------------------------

def p_wave_speed(law) -> float:
    """c_p = sqrt(E0 / rho), the facet-level longitudinal wave speed."""
    return math.sqrt(law.E0 / law.rho)


def elastic_limit_displacement(problem: Problem, ft: float) -> float:
    """u_el: the load-point displacement at which the linear static solution first reaches
    E0 sqrt(eps_N^2 + alpha eps_T^2) = f_t on some facet (a step-size estimate only)."""
    b, kin = problem.boundary, problem.kin
    K = kin.stiffness(problem.elastic_diag)
    q = np.zeros(b.n_dofs)
    q[b.prescribed] = b.prescribed_values(1.0)
    rhs = -(K @ q)[b.free]
    q[b.free] = spla.splu(problem.system.matrix(K, 0.0).tocsc(), permc_spec="COLAMD").solve(rhs)
    eps = kin.strain(q)
    eq = problem.law.E0 * np.sqrt(eps[:, 0] ** 2 + problem.law.alpha * (eps[:, 1] ** 2 + eps[:, 2] ** 2))
    return ft / float(eq.max())


def default_time_step(problem: Problem, l_min: float, ft: float) -> float:
    """Dynamic: dt = min(WAVE_FRACTION l_min / c_p, (u_el / rate) / STEPS_TO_ELASTIC_LIMIT_DYNAMIC).
    Quasi-static: dt = (u_el / STEPS_TO_ELASTIC_LIMIT_STATIC) / rate (a displacement increment)."""
    u_el = elastic_limit_displacement(problem, ft)
    rate = problem.history.rate
    if problem.dynamic:
        return min(WAVE_FRACTION * l_min / p_wave_speed(problem.law),
                   u_el / rate / STEPS_TO_ELASTIC_LIMIT_DYNAMIC)
    return u_el / STEPS_TO_ELASTIC_LIMIT_STATIC / rate
