# SPDX-License-Identifier: GPL-2.0-or-later
"""Iteration matrices of the Newton steps, on the free DOFs (docs/model.md 5.1):

- secant:  (K_s(D) + c M)_ff, K_s = sum_k A L B_k^T max(1 - D_k, floor) D_e B_k, cached on (D, c),
  by the precomputed map of the facet diagonals to the matrix data (FacetKinematics.stiffness_map);
- tangent: (K_t + c M)_ff, K_t = sum_k A L B_k^T C_k B_k with C_k = d sigma_k / d eps_k, the
  consistent tangent of the trial stress (non-symmetric where damage grows), plus floor D_e.

c is the scheme's mass coefficient 1/(beta dt^2) (0 quasi-statically). Matrices are assembled on
fixed sparsity patterns (lattice_ref.kinematics; FreeSystem gathers the free-free block).
"""
from __future__ import annotations

import functools
import time

import numpy as np
import scipy.sparse as sp

TANGENT_STEP = 1e-7   # forward-difference step of the tangent, relative to max(|eps_k|, f_t/E_0)


class FreeSystem:
    """Free-free blocks of K + c M by gathering data on fixed patterns (no sparse slicing per
    iteration). Requires every particle to have a facet (M_ff inside the pattern of K_ff)."""

    def __init__(self, kin, mass, free: np.ndarray):
        n = kin.n_dofs
        self.kin = kin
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
        """(K + c M)_ff of a matrix K on the kinematics' pattern."""
        return self._with_mass(K.data[self.gather], mass_coefficient)

    def secant(self, diag: np.ndarray, mass_coefficient: float) -> sp.csr_matrix:
        """(K + c M)_ff of the facet diagonals ``diag`` (m, 3): ``matrix(kin.stiffness(diag), c)``
        by one sparse product with the free entries' stiffness map (built at the first call)."""
        return self._with_mass(self._secant_map @ diag.ravel(), mass_coefficient)

    @functools.cached_property
    def _secant_map(self) -> sp.csr_matrix:
        return self.kin.stiffness_map(self.gather)

    def _with_mass(self, data: np.ndarray, mass_coefficient: float) -> sp.csr_matrix:
        if mass_coefficient:
            data[self.mass_slot] += mass_coefficient * self.mass_data   # slots are unique
        return sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape)


class Assembly:
    """The iteration matrices of one problem, with the secant matrix cached on (D, c) (a modified
    Newton iteration asks for the same matrix many times) and assembly statistics."""

    def __init__(self, problem, floor: float):
        self.problem, self.floor = problem, floor
        self._key = self._matrix = None
        self._elastic_diagonal = None
        self.stats = {"assemblies": 0, "assembly_s": 0.0}

    def secant(self, damage: np.ndarray, mass_coefficient: float) -> sp.csr_matrix:
        """(K_s(D) + c M)_ff with the iteration floor max(1 - D, floor)."""
        if (self._key is not None and self._key[1] == mass_coefficient
                and np.array_equal(self._key[0], damage)):
            return self._matrix
        start = time.perf_counter()
        p = self.problem
        diag = np.maximum(1.0 - damage, self.floor)[:, None] * p.elastic_diag
        A = p.system.secant(diag, mass_coefficient)
        self._key, self._matrix = (damage.copy(), mass_coefficient), A
        self._count(start)
        return A

    def tangent(self, eps: np.ndarray, sigma: np.ndarray, facets,
                mass_coefficient: float, dt: float | None = None) -> sp.csr_matrix:
        """(K_t + c M)_ff with the consistent tangent of the trial stress ``sigma`` at ``eps`` from
        the committed ``facets`` over the step ``dt`` (a rate law's, docs/model.md 4.13), plus
        floor D_e (the iteration floor of the secant matrix)."""
        start = time.perf_counter()
        p = self.problem
        C = consistent_tangent(p.law, p.consts, eps, sigma, facets, dt)
        C[:, [0, 1, 2], [0, 1, 2]] += self.floor * p.elastic_diag
        A = p.system.matrix(p.kin.stiffness_full(C), mass_coefficient)
        self._count(start)
        return A

    def elastic_diagonal(self) -> np.ndarray:
        """Diagonal of the undamaged (K_e)_ff (the scale of the pseudo-transient shift)."""
        if self._elastic_diagonal is None:
            p = self.problem
            self._elastic_diagonal = p.system.matrix(p.kin.stiffness(p.elastic_diag), 0.0).diagonal()
        return self._elastic_diagonal

    def _count(self, start: float) -> None:
        self.stats["assemblies"] += 1
        self.stats["assembly_s"] += time.perf_counter() - start


def consistent_tangent(law, consts, eps: np.ndarray, sigma: np.ndarray, facets,
                       dt: float | None = None) -> np.ndarray:
    """C_k = d sigma_k / d eps_k (m, 3, 3) of the trial stress from the committed ``facets`` at the
    strains ``eps`` (stress ``sigma``), by forward differences: one vectorised ``law.stress`` per
    strain column, step h_k = TANGENT_STEP max(|eps_k|, f_t,k/E_0,k) (1e-4 for facets that never
    damage). Equal to the secant (1 - D) D_e where the damage does not grow; ``law``: Materials.
    With a rate law the differences are taken over the same step ``dt``, so the tangent holds the
    rate's term d sigma/d DIF d DIF/d eps of the facets about to damage (docs/model.md 4.13)."""
    ft = law.strength()
    scale = np.where(ft > 0, ft / law.E0(), 1e-4)
    h = TANGENT_STEP * np.maximum(np.linalg.norm(eps, axis=1), scale)
    C = np.empty((len(eps), 3, 3))
    for j in range(3):
        perturbed = eps.copy()
        perturbed[:, j] += h
        C[:, :, j] = (law.stress(perturbed, facets, consts, dt)[0] - sigma) / h[:, None]
    return C
