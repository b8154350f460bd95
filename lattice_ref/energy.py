"""Energy terms of the lattice (SI, J), for the balance W_ext + T_0 = T + E + D_diss.

- kinetic  T = 1/2 v^T M v;
- elastic  E = sum_k A_k L_k 1/2 s_k . eps_k, s = (1 - D) D_e eps (recoverable: unloading is
  secant to the origin, damage-law.md 2.5);
- dissipated, per accepted step: sum_k A_k L_k 1/2 eps_mid^T D_e eps_mid (D_new - D_old), the
  damage law's dissipation rate -dpsi/dD D' with psi = 1/2 (1 - D) eps^T D_e eps, at the step's
  midpoint strain eps_mid = (eps_old + eps_new)/2;
- external work, per step: the trapezoid 1/2 (r_old + r_new) . (q_p,new - q_p,old) of the
  reactions r at all prescribed DOFs.
"""
from __future__ import annotations

import numpy as np


def kinetic(mass, v: np.ndarray) -> float:
    """T = 1/2 v^T M v."""
    return 0.5 * float(v @ (mass @ v))


def elastic(law, weight: np.ndarray, eps: np.ndarray, facets) -> float:
    """E = sum_k A_k L_k psi_k with psi from ``law.elastic_energy_density``."""
    return float(weight @ law.elastic_energy_density(eps, facets))


def dissipation_increment(weight: np.ndarray, elastic_diag: np.ndarray, eps_old: np.ndarray,
                          eps_new: np.ndarray, damage_old: np.ndarray, damage_new: np.ndarray) -> float:
    """sum_k A_k L_k 1/2 eps_mid^T D_e eps_mid (D_new - D_old), eps_mid = (eps_old + eps_new)/2."""
    mid = 0.5 * (eps_old + eps_new)
    return float(weight @ (0.5 * np.sum(elastic_diag * mid * mid, axis=1) * (damage_new - damage_old)))


def work_increment(reaction_old: np.ndarray, reaction_new: np.ndarray, qp_old: np.ndarray,
                   qp_new: np.ndarray) -> float:
    """1/2 (r_old + r_new) . (q_p,new - q_p,old)."""
    return 0.5 * float((reaction_old + reaction_new) @ (qp_new - qp_old))
