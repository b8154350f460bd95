# SPDX-License-Identifier: GPL-2.0-or-later
"""The YADE engine's numerics, free of YADE: body frames, the compiled facet kernel, the time step.

A YADE body sits at its cell centroid X_i with centroid displacement U_i = pos_i - X_i and the
rotation theta_i, the time integral of its (global) angular velocity: lattice_ref's rotational DOF,
whose rate is the angular velocity of the kinetic energy (facetlaw.FacetLawEngine integrates it;
``rotation_vectors`` gives the rotation vector of q_i (x) conj(q0_i), docs/yade.md 4, the same to
first order, for an initial state). The facet kinematics are those of lattice_ref (docs/model.md
3), written about the centroids: the jump at facet centroid c is

    Delta = [U_b + theta_b x (c - X_b)] - [U_a + theta_a x (c - X_a)],   eps = R Delta / L,

which equals lattice_ref's B q for the nucleus DOFs u_i = U_i + theta_i x (x_i - X_i) of the same
motion (linear in theta: small strain, initial facet frame R = [n; t1; t2]). The stress comes from
the shared core ``lattice_ref.material.facet_stress``. With f = A R^T s, b's share of lattice_ref's
internal force B^T A L s (docs/model.md 3.4), the forces *acting* on the bodies (what YADE adds)
are F_b = -f and F_a = +f (a facet in tension pulls b back towards a), with the moments about the
centroids T_b = -(c - X_b) x f and T_a = (c - X_a) x f: F and T are minus lattice_ref's internal
force moved from the nuclei to the centroids.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from typing import NamedTuple

import numba
import numpy as np
import scipy.sparse.linalg as spla

from lattice_ref import material
from lattice_ref.kinematics import FacetKinematics, mass_matrix
from lattice_ref.material import (P_ALPHA, P_DT, P_E0, FacetState, facet_stress,
                                  facet_stress_rate)
from lattice_ref.mesh import Mesh

STABILITY_LIMIT = 2.0   # leapfrog (translations and YADE's angular-momentum rotations): omega dt < 2


def cache_folder(sources) -> str:
    """The folder of the compiled kernels' on-disk cache: yade_scripts/__pycache__/numba-DIGEST,
    DIGEST the SHA-256 of the text of ``sources`` (the files whose code the kernels compile)."""
    digest = hashlib.sha256()
    for path in sources:
        with open(path, "rb") as f:
            digest.update(f.read())
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__",
                        "numba-" + digest.hexdigest()[:16])


def _writable_cache_folder() -> str | None:
    """``cache_folder`` of this file and the law core, created; None where it cannot be written."""
    folder = cache_folder([__file__, material.__file__])
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None


_CACHE_FOLDER = _writable_cache_folder()


def _jit(function):
    """numba.njit with numba's on-disk cache in ``cache_folder`` of this file and the law core
    (lattice_ref/material.py), so that a run loads the kernels compiled by an earlier run of the
    same code (3.5-5 s of compiling a run saved). numba keys a cache on the file that defines the
    function only: a cache beside this file would keep an old copy of the law core after the law
    changed (measured once: a stale cache ran the previous law, 95 instead of 33 ns/facet), hence
    the folder named after both texts. Where it cannot be written, every run compiles."""
    if _CACHE_FOLDER is None:
        return numba.njit(cache=False, fastmath=False)(function)
    saved, numba.config.CACHE_DIR = numba.config.CACHE_DIR, _CACHE_FOLDER   # read by numba's locator
    try:
        return numba.njit(cache=True, fastmath=False)(function)
    finally:
        numba.config.CACHE_DIR = saved


# The kernel's per-facet arrays, one row a facet (``facet_arrays``). Arrays, not tuples of arrays:
# numba types an array argument from its fingerprint in C, a tuple in Python at every call (measured
# on the 15 mm L: 250-300 us a call with the caches cold, as they are after a YADE step, against
# 20 us; 5 % of the step):
#   index (m, 3) int64: particle a, particle b, the facet's law (its row of the law table);
#   geometry (m, GEOMETRY_COLUMNS): the arms c - X_a and c - X_b [m] (3 each), the frame R, rows
#     n, t1, t2 (9), the area A [m^2], the length L [m], K_t [Pa] and n_t (law.facet_constants);
#   state (m, STATE_COLUMNS), updated by every step: damage D, eps_N,max, eps_T,max, the strain eps
#     (3: N, M, L), the energy the facet dissipated so far [J] and, with a rate law only (one more
#     column, RATE_STATE_COLUMNS), the rate its damage started at [1/s] (docs/model.md 4.13).
PARTICLE_A, PARTICLE_B, LAW = 0, 1, 2
ARM_A, ARM_B, FRAME, AREA, LENGTH, K_T, N_T = 0, 3, 6, 15, 16, 17, 18
GEOMETRY_COLUMNS = 19
DAMAGE, EPS_N_MAX, EPS_T_MAX, EPS, DISSIPATED, RATE = 0, 1, 2, 3, 6, 7
STATE_COLUMNS = 7
RATE_STATE_COLUMNS = 8


def facet_arrays(mesh: Mesh, materials) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's (index, geometry) arrays of the mesh's facets and the per-facet constants
    (docs/model.md 4.5) of ``materials`` (lattice_ref.materials.Materials)."""
    index = np.empty((mesh.n_facets, 3), dtype=np.int64)
    index[:, [PARTICLE_A, PARTICLE_B]] = mesh.facet_particles
    index[:, LAW] = materials.facet_law
    a, b = index[:, PARTICLE_A], index[:, PARTICLE_B]
    consts = materials.facet_constants(mesh.facet_length)
    geometry = np.empty((mesh.n_facets, GEOMETRY_COLUMNS))
    geometry[:, ARM_A:ARM_A + 3] = mesh.facet_centroid - mesh.cell_centroid[a]
    geometry[:, ARM_B:ARM_B + 3] = mesh.facet_centroid - mesh.cell_centroid[b]
    geometry[:, FRAME:FRAME + 9] = np.hstack([mesh.facet_normal, mesh.facet_tangent1,
                                              mesh.facet_tangent2])
    geometry[:, AREA], geometry[:, LENGTH] = mesh.facet_area, mesh.facet_length
    geometry[:, K_T], geometry[:, N_T] = consts.K_t, consts.n_t
    return index, geometry


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of proper rotation matrices R (n, 3, 3), v_global = R v_local
    (Shepperd's method: the largest of w, x, y, z is computed from the diagonal)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R, axis1=1, axis2=2)
    cand = np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    pick = np.argmax(cand, axis=1)
    q = np.empty((len(R), 4))
    for k in range(4):
        sel = pick == k
        r = R[sel]
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + tr[sel])
            q[sel] = np.stack([0.25 * s, (r[:, 2, 1] - r[:, 1, 2]) / s,
                               (r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 1, 0] - r[:, 0, 1]) / s], 1)
        else:
            i, j, l = k - 1, k % 3, (k + 1) % 3
            s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, l, l])
            comp = np.empty((sel.sum(), 4))
            comp[:, 0] = (r[:, l, j] - r[:, j, l]) / s
            comp[:, 1 + i] = 0.25 * s
            comp[:, 1 + j] = (r[:, j, i] + r[:, i, j]) / s
            comp[:, 1 + l] = (r[:, l, i] + r[:, i, l]) / s
            q[sel] = comp
    q /= np.linalg.norm(q, axis=1)[:, None]
    return q


def principal_frames(mesh: Mesh, rho):
    """Mass m_i = rho_i V_i, principal moments (n, 3) and principal frames (n, 4) quaternions of
    the central inertia tensors rho_i cell_inertia_i: I = R diag(moments) R^T (docs/yade.md 4);
    ``rho`` one density or one per particle."""
    density = np.broadcast_to(np.asarray(rho, dtype=float), (mesh.n_particles,))
    moments, V = np.linalg.eigh(density[:, None, None] * mesh.cell_inertia)
    V[np.linalg.det(V) < 0, :, 2] *= -1.0
    return density * mesh.cell_volume, moments, quaternion_from_matrix(V)


@_jit
def rotation_vectors(quat, ref_conj, theta):
    """theta (n, 3) <- the rotation vectors log(q (x) conj(q0)) of orientations ``quat`` (n, 4,
    w x y z) relative to the reference (``ref_conj``: conjugated reference orientations), in the
    global frame, angle in [0, pi]."""
    for i in range(quat.shape[0]):
        w1, x1, y1, z1 = quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3]
        w2, x2, y2, z2 = ref_conj[i, 0], ref_conj[i, 1], ref_conj[i, 2], ref_conj[i, 3]
        w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2            # q_rel = q (x) conj(q0)
        x = w1 * x2 + w2 * x1 + y1 * z2 - z1 * y2
        y = w1 * y2 + w2 * y1 + z1 * x2 - x1 * z2
        z = w1 * z2 + w2 * z1 + x1 * y2 - y1 * x2
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        s = math.sqrt(x * x + y * y + z * z)
        f = 2.0 * math.atan2(s, w) / s if s > 0.0 else 2.0
        theta[i, 0] = f * x
        theta[i, 1] = f * y
        theta[i, 2] = f * z


def _facet_forces(rate_law: bool):
    """The kernel compiled for materials with a rate law (``rate_law``: every facet through
    facet_stress_rate, docs/model.md 4.13) or without one (facet_stress): a constant of the
    closure, so that the kernel without a rate law holds no trace of it."""

    @_jit
    def facet_forces(pos, theta, ref_pos, index, geometry, table, state, out):
        """Forces F and moments T (n, 3) about the centroids acting on the bodies; updates the facet
        ``state`` in place (explicit dynamics: every step is committed).

        ``pos`` and ``theta`` (n, 3) are the bodies' current positions and rotations (theta the time
        integral of the angular velocity, global frame), ``ref_pos`` their initial positions;
        ``index``, ``geometry`` and ``state`` the per-facet arrays (``facet_arrays``; the strain
        columns of ``state`` hold the previous step's on entry); facet k has the law parameters
        ``table[index[k, LAW]]`` (lattice_ref.materials; the kernel of a rate law,
        ``facet_forces_rate``, calls ``facet_stress_rate`` with each facet's rate over the step
        p[P_DT] from its previous strain, docs/model.md 4.13); ``out`` (3, n, 3) receives U = pos -
        ref_pos, F and T. The jump is linear in (U, theta), so F and T are conjugate to their
        rates: with theta advanced by the angular velocity (d theta = w dt) the facet work is the
        force and torque work the integrator turns into kinetic energy. Returns (elastic energy 0.5 sum A L s.eps [J],
        dissipation increment sum A L 0.5 eps_old.D_e.eps_new (D_new - D_old) [J]). That increment is
        the trapezoidal work 0.5 (s_old + s_new).(eps_new - eps_old) A L minus the change of elastic
        energy, exactly (s = (1 - D) D_e eps), so that with the trapezoidal external work and
        leapfrog's kinetic energy the energy balance of a step closes to roundoff in translation.
        """
        U, F, T = out[0], out[1], out[2]
        n = pos.shape[0]
        for i in range(n):
            U[i, 0] = pos[i, 0] - ref_pos[i, 0]
            U[i, 1] = pos[i, 1] - ref_pos[i, 1]
            U[i, 2] = pos[i, 2] - ref_pos[i, 2]
            F[i, 0] = F[i, 1] = F[i, 2] = 0.0
            T[i, 0] = T[i, 1] = T[i, 2] = 0.0
        elastic = 0.0
        dissipated = 0.0
        for k in range(index.shape[0]):
            ia, ib = index[k, PARTICLE_A], index[k, PARTICLE_B]
            ra0, ra1, ra2 = geometry[k, ARM_A], geometry[k, ARM_A + 1], geometry[k, ARM_A + 2]
            rb0, rb1, rb2 = geometry[k, ARM_B], geometry[k, ARM_B + 1], geometry[k, ARM_B + 2]
            n0, n1, n2 = geometry[k, FRAME], geometry[k, FRAME + 1], geometry[k, FRAME + 2]  # R's rows
            m0, m1, m2 = geometry[k, FRAME + 3], geometry[k, FRAME + 4], geometry[k, FRAME + 5]
            l0, l1, l2 = geometry[k, FRAME + 6], geometry[k, FRAME + 7], geometry[k, FRAME + 8]
            ta0, ta1, ta2 = theta[ia, 0], theta[ia, 1], theta[ia, 2]
            tb0, tb1, tb2 = theta[ib, 0], theta[ib, 1], theta[ib, 2]
            d0 = U[ib, 0] + tb1 * rb2 - tb2 * rb1 - U[ia, 0] - ta1 * ra2 + ta2 * ra1
            d1 = U[ib, 1] + tb2 * rb0 - tb0 * rb2 - U[ia, 1] - ta2 * ra0 + ta0 * ra2
            d2 = U[ib, 2] + tb0 * rb1 - tb1 * rb0 - U[ia, 2] - ta0 * ra1 + ta1 * ra0
            inv_l = 1.0 / geometry[k, LENGTH]
            eN = (n0 * d0 + n1 * d1 + n2 * d2) * inv_l
            eM = (m0 * d0 + m1 * d1 + m2 * d2) * inv_l
            eL = (l0 * d0 + l1 * d1 + l2 * d2) * inv_l
            D_old = state[k, DAMAGE]
            p = table[index[k, LAW]]
            committed = (D_old, state[k, EPS_N_MAX], state[k, EPS_T_MAX])
            if rate_law:
                sN, sM, sL, D, eNm, eTm, state[k, RATE] = facet_stress_rate(
                    (eN, eM, eL), committed, geometry[k, K_T], geometry[k, N_T], p,
                    (state[k, EPS], state[k, EPS + 1], state[k, EPS + 2]), state[k, RATE])
            else:
                sN, sM, sL, D, eNm, eTm = facet_stress((eN, eM, eL), committed, geometry[k, K_T],
                                                       geometry[k, N_T], p)
            state[k, DAMAGE] = D
            state[k, EPS_N_MAX] = eNm
            state[k, EPS_T_MAX] = eTm
            vol = geometry[k, AREA] * geometry[k, LENGTH]
            elastic += 0.5 * vol * (sN * eN + sM * eM + sL * eL)
            increment = 0.5 * vol * p[P_E0] * (eN * state[k, EPS] + p[P_ALPHA] * (
                eM * state[k, EPS + 1] + eL * state[k, EPS + 2])) * (D - D_old)
            dissipated += increment
            state[k, DISSIPATED] += increment
            state[k, EPS] = eN
            state[k, EPS + 1] = eM
            state[k, EPS + 2] = eL
            A = geometry[k, AREA]
            f0 = A * (n0 * sN + m0 * sM + l0 * sL)
            f1 = A * (n1 * sN + m1 * sM + l1 * sL)
            f2 = A * (n2 * sN + m2 * sM + l2 * sL)
            F[ia, 0] += f0
            F[ia, 1] += f1
            F[ia, 2] += f2
            F[ib, 0] -= f0
            F[ib, 1] -= f1
            F[ib, 2] -= f2
            T[ia, 0] += ra1 * f2 - ra2 * f1
            T[ia, 1] += ra2 * f0 - ra0 * f2
            T[ia, 2] += ra0 * f1 - ra1 * f0
            T[ib, 0] -= rb1 * f2 - rb2 * f1
            T[ib, 1] -= rb2 * f0 - rb0 * f2
            T[ib, 2] -= rb0 * f1 - rb1 * f0
        return elastic, dissipated

    return facet_forces


facet_forces = _facet_forces(False)
facet_forces_rate = _facet_forces(True)


class FacetKernel:
    """The facet law on the bodies' current positions and rotations (``facet_forces`` with its
    arrays): the committed facet state ``state`` (FacetState, from the virgin state of
    docs/model.md 4.6, updated every call), the strains ``eps`` (m, 3), the energy each facet
    dissipated so far ``dissipated`` [J], the rate each facet's damage started at ``onset_rate``
    [1/s] (a rate law's, docs/model.md 4.13; 0 without) (views of the kernel's state array), and
    the forces ``F`` and moments ``T`` (n, 3) of the last call. ``dt`` is the time step in the
    true time of the model (a mass-scaled run's step times its time scale): a rate law's rates
    are per true second."""

    def __init__(self, mesh: Mesh, materials, ref_pos: np.ndarray, dt: float = 0.0):
        self.index, self.geometry = facet_arrays(mesh, materials)
        self.table = np.array(materials.table, dtype=float)
        self.table[:, P_DT] = dt
        self.rate_dependent = materials.rate_dependent
        columns = RATE_STATE_COLUMNS if self.rate_dependent else STATE_COLUMNS
        self.facet_state = np.zeros((mesh.n_facets, columns))
        self.state = FacetState(*(self.facet_state[:, j] for j in (DAMAGE, EPS_N_MAX, EPS_T_MAX)))
        self.eps = self.facet_state[:, EPS:EPS + 3]
        self.dissipated = self.facet_state[:, DISSIPATED]
        self.onset_rate = (self.facet_state[:, RATE] if self.rate_dependent
                           else np.zeros(mesh.n_facets))
        self.ref_pos = ref_pos
        self.out = np.zeros((3, mesh.n_particles, 3))
        self.U, self.F, self.T = self.out

    def __call__(self, pos: np.ndarray, theta: np.ndarray) -> tuple[float, float]:
        """(elastic energy, dissipation increment) at ``pos``, ``theta``; commits the facet state."""
        return self._evaluate(pos, theta, self.facet_state)

    def compile(self) -> None:
        """Compile the kernel (3.5-5 s, or load it from the cache, `_jit`) on a copy of the state, at
        the reference configuration."""
        self._evaluate(self.ref_pos, np.zeros_like(self.ref_pos), self.facet_state.copy())

    def _evaluate(self, pos, theta, state):
        kernel = facet_forces_rate if self.rate_dependent else facet_forces
        return kernel(pos, theta, self.ref_pos, self.index, self.geometry, self.table,
                            state, self.out)


class TimeStep(NamedTuple):
    """The time step of a run [s], the critical one 2/omega_max, omega_max [rad/s], the step
    as a fraction of the critical one, and the time scale of the run (true time per run time: a
    mass-scaled quasi-static run's sqrt of its mass scale; 1 otherwise)."""
    dt: float
    dt_crit: float
    omega_max: float
    safety: float
    time_scale: float = 1.0

    def describe(self) -> str:
        return (f"critical time step 2/omega_max = {self.dt_crit:.6g} s (omega_max = "
                f"{self.omega_max:.6g} rad/s); dt = {self.safety:g} x dt_crit = {self.dt:.6g} s")


@dataclasses.dataclass(frozen=True)
class StepSize:
    """The time step asked for: ``safety`` x dt_crit, or ``dt`` [s] if given (at most dt_crit);
    ``time_scale`` the run's true time per run time (TimeStep)."""
    safety: float
    dt: float | None = None
    time_scale: float = 1.0

    def __post_init__(self):
        if not 0 < self.safety:
            raise ValueError(f"dt_safety must be > 0, got {self.safety}")

    def resolve(self, dt_crit: float, omega_max: float) -> TimeStep:
        """The TimeStep of a mesh with this critical step (ValueError for a ``dt`` above it)."""
        if self.dt is None:
            return TimeStep(self.safety * dt_crit, dt_crit, omega_max, self.safety, self.time_scale)
        if not 0 < self.dt <= dt_crit:
            raise ValueError(f"--dt must be in (0, {dt_crit:.6g}] s (the critical time step "
                             f"2/omega_max of this mesh), got {self.dt:g}")
        return TimeStep(self.dt, dt_crit, omega_max, self.dt / dt_crit, self.time_scale)


def critical_time_step(mesh: Mesh, materials, fixed=()) -> tuple[float, float]:
    """(dt_crit, omega_max): omega_max^2 the largest eigenvalue of K v = omega^2 M v on the free
    DOFs (K: the undamaged elastic lattice, lattice_ref.kinematics; M: the full particle mass
    matrix, docs/model.md 5.2), dt_crit = 2/omega_max, the leapfrog stability limit. Damage only
    lowers the secant stiffness, so the undamaged K bounds omega_max for the whole run.
    ``materials``: lattice_ref.materials.Materials; ``fixed``: particles whose 6 DOFs are
    prescribed (supports, driven particles)."""
    kin = FacetKinematics(mesh)
    K = kin.stiffness(materials.elastic_diag())
    M = mass_matrix(mesh, materials.density)
    free = np.ones(mesh.n_particles, dtype=bool)
    free[np.asarray(fixed, dtype=np.int64)] = False
    dofs = (6 * np.flatnonzero(free)[:, None] + np.arange(6)).ravel()
    K, M = K[dofs][:, dofs].tocsc(), M[dofs][:, dofs].tocsc()
    lam = spla.eigsh(K, k=1, M=M, which="LA", tol=1e-10, return_eigenvectors=False)[0]
    omega = math.sqrt(lam)
    return STABILITY_LIMIT / omega, omega
