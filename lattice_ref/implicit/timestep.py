# SPDX-License-Identifier: GPL-2.0-or-later
"""Default step lengths of the implicit engine (the step is cut and grown by control.py)."""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from .linear import BLAS_THREADS

WAVE_FRACTION = 0.5            # dynamic dt <= WAVE_FRACTION l_min / c_p, c_p = sqrt(E0 / rho)
STEPS_TO_ELASTIC_LIMIT_DYNAMIC = 10   # dynamic dt <= (u_el / rate) / this
STEPS_TO_ELASTIC_LIMIT_STATIC = 20    # static du = u_el / this


def p_wave_speed(law, mesh=None) -> float:
    """c_p = sqrt(E0 / rho), the facet-level longitudinal wave speed of a law, or the largest of
    the Materials of ``mesh``."""
    if mesh is not None:
        return law.wave_speed(mesh)
    return math.sqrt(law.E0 / law.rho)


def unit_elastic_solution(problem) -> tuple[np.ndarray, float]:
    """The linear static solution for a unit load-point displacement: (q, load force), K q = r
    with K the undamaged stiffness, r zero on the free DOFs; the force is the stiffness F/u."""
    b = problem.boundary
    K = problem.kin.stiffness(problem.elastic_diag)
    q = np.zeros(b.n_dofs)
    q[b.prescribed] = b.prescribed_values(1.0)
    rhs = -(K @ q)[b.free]
    with threadpool_limits(limits=BLAS_THREADS, user_api="blas"):
        q[b.free] = spla.splu(problem.system.matrix(K, 0.0).tocsc(), permc_spec="COLAMD").solve(rhs)
    return q, b.load_force((K @ q)[b.prescribed])


def elastic_limit_displacement(problem, ft: float) -> float:
    """u_el: the load-point displacement at which the linear static solution first reaches
    E0 sqrt(eps_N^2 + alpha eps_T^2) = f_t on some facet that can damage (on any facet if none
    can; a step-size estimate only)."""
    q, _ = unit_elastic_solution(problem)
    eps = problem.kin.strain(q)
    E0, alpha = problem.law.E0(), problem.law.alpha()
    eq = E0 * np.sqrt(eps[:, 0] ** 2 + alpha * (eps[:, 1] ** 2 + eps[:, 2] ** 2))
    damaging = problem.law.strength() > 0
    return ft / float(eq[damaging].max() if damaging.any() else eq.max())


def default_time_step(problem, l_min: float, ft: float) -> float:
    """Dynamic: dt = min(WAVE_FRACTION l_min / c_p, (u_el / rate) / STEPS_TO_ELASTIC_LIMIT_DYNAMIC).
    Quasi-static: dt = (u_el / STEPS_TO_ELASTIC_LIMIT_STATIC) / rate (a displacement increment)."""
    u_el = elastic_limit_displacement(problem, ft)
    rate = problem.history.rate
    if problem.dynamic:
        return min(WAVE_FRACTION * l_min / p_wave_speed(problem.law, problem.mesh),
                   u_el / rate / STEPS_TO_ELASTIC_LIMIT_DYNAMIC)
    return u_el / STEPS_TO_ELASTIC_LIMIT_STATIC / rate
