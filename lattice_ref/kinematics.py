# SPDX-License-Identifier: GPL-2.0-or-later
"""Facet kinematics at the nuclei (docs/model.md 3) and the sparse matrices of the lattice.

Generalised coordinates: ``q[6i:6i+3]`` is the translation u_i of particle i's nucleus x_i and
``q[6i+3:6i+6]`` its small rotation theta_i. The displacement of a point y of particle i is
u_i + theta_i x (y - x_i) = A_i(y) q_i with A_i = [I | -[y - x_i]_x]  (3.1).

Facet k between particles a and b, with centroid c, frame R = [n; t1; t2] and length L, has
the strain (3.2)

    eps_k = R (A_b(c) q_b - A_a(c) q_a) / L = B_k q,
    B_k = (1/L) [ -R,  R [c - x_a]_x,  R,  -R [c - x_b]_x ]      (3 x 12, columns q_a, q_b),

and the element force and secant stiffness f_k = A L B_k^T s, K_k = A L B_k^T diag(d) B_k (3.4).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .mesh import Mesh, nucleus_mass_blocks, skew


class FacetKinematics:
    """B (3m x 6n, CSR), strains, internal forces and the secant stiffness on a fixed pattern.

    ``stiffness(diag)`` refreshes only the data array of a CSR matrix whose sparsity pattern was
    built once (the 12 x 12 facet blocks scattered into the global pattern)."""

    def __init__(self, mesh: Mesh):
        self.mesh = mesh
        m, n = mesh.n_facets, mesh.n_particles
        pairs = np.asarray(mesh.facet_particles)
        if pairs.shape != (m, 2) or (m and (pairs.min() < 0 or pairs.max() >= n)) or \
                np.any(pairs[:, 0] == pairs[:, 1]):
            raise ValueError(f"facet_particles must be (m, 2) pairs of distinct particles in [0, {n})")
        a, b = pairs[:, 0], pairs[:, 1]
        frame = np.stack([mesh.facet_normal, mesh.facet_tangent1, mesh.facet_tangent2], axis=1)
        c = mesh.facet_centroid
        block = np.empty((m, 3, 12))
        block[:, :, 0:3] = -frame
        block[:, :, 3:6] = frame @ skew(c - mesh.nucleus[a])
        block[:, :, 6:9] = frame
        block[:, :, 9:12] = -frame @ skew(c - mesh.nucleus[b])
        block /= mesh.facet_length[:, None, None]
        self.block = block                                   # (m, 3, 12): B_k
        self.dofs = np.concatenate([6 * a[:, None] + np.arange(6), 6 * b[:, None] + np.arange(6)], 1)
        self.weight = mesh.facet_area * mesh.facet_length    # A L, the facet "volume" weight
        rows = np.repeat(np.arange(3 * m), 12)
        cols = np.repeat(self.dofs[:, None, :], 3, axis=1).ravel()
        self.B = sp.csr_matrix((block.ravel(), (rows, cols)), shape=(3 * m, 6 * n))
        self.BT = self.B.T.tocsr()
        # stiffness pattern: entry (k, r, s) of block k goes to K[dofs[k, r], dofs[k, s]]
        k_rows = np.repeat(self.dofs, 12, axis=1).ravel()
        k_cols = np.tile(self.dofs, (1, 12)).ravel()
        pattern = sp.csr_matrix((np.arange(1, len(k_rows) + 1, dtype=float), (k_rows, k_cols)),
                                shape=(6 * n, 6 * n))
        pattern.sum_duplicates()
        pattern.sort_indices()
        self._pattern = pattern
        # position of each block entry in pattern.data
        keys = k_rows.astype(np.int64) * (6 * n) + k_cols
        pattern_coo = pattern.tocoo()
        pattern_keys = pattern_coo.row.astype(np.int64) * (6 * n) + pattern_coo.col
        self._slot = np.searchsorted(pattern_keys, keys)
        if not np.array_equal(pattern_keys[self._slot], keys):
            raise RuntimeError("the stiffness pattern lacks entries of the facet blocks")

    @property
    def n_dofs(self) -> int:
        return 6 * self.mesh.n_particles

    def strain(self, q: np.ndarray) -> np.ndarray:
        """Facet strains (m, 3), columns (N, M, L): eps = B q."""
        return (self.B @ q).reshape(-1, 3)

    def internal_force(self, sigma: np.ndarray) -> np.ndarray:
        """f = sum_k A_k L_k B_k^T s_k (6n,): forces and moments about the nuclei."""
        return self.BT @ (self.weight[:, None] * sigma).ravel()

    def stiffness(self, diag: np.ndarray) -> sp.csr_matrix:
        """K = sum_k A_k L_k B_k^T diag(d_k) B_k for per-facet diagonals ``diag`` (m, 3)."""
        c = self.weight[:, None] * diag
        values = np.einsum("kja,kj,kjb->kab", self.block, c, self.block, optimize=True).ravel()
        data = np.bincount(self._slot, weights=values, minlength=self._pattern.nnz)
        return sp.csr_matrix((data, self._pattern.indices, self._pattern.indptr),
                             shape=self._pattern.shape)

    def stiffness_full(self, C: np.ndarray) -> sp.csr_matrix:
        """K = sum_k A_k L_k B_k^T C_k B_k for full per-facet 3x3 matrices ``C`` (m, 3, 3), e.g. the
        consistent tangent d sigma_k / d eps_k; non-symmetric where C is. Same pattern as
        ``stiffness``."""
        CB = (self.weight[:, None, None] * C) @ self.block
        values = (self.block.transpose(0, 2, 1) @ CB).ravel()
        data = np.bincount(self._slot, weights=values, minlength=self._pattern.nnz)
        return sp.csr_matrix((data, self._pattern.indices, self._pattern.indptr),
                             shape=self._pattern.shape)

    def stiffness_map(self, entries: np.ndarray) -> sp.csr_matrix:
        """The linear map S from the facet diagonals to the ``entries`` of K.data (indices into the
        pattern's data, in their order): ``stiffness(diag).data[entries] = S @ diag.ravel()`` with
        S[e, 3k + j] = A_k L_k (B_k)_ja (B_k)_jb for the entry e at (a, b) of block k. Precomputed,
        the secant matrix of an iteration costs one sparse product instead of the block products
        and their scatter (15 mm L: 10 against 40 ms)."""
        m = self.mesh.n_facets
        products = self.weight[:, None, None, None] * self.block[:, :, :, None] \
            * self.block[:, :, None, :]                                   # (m, 3, 12, 12)
        row_of_slot = np.full(self._pattern.nnz, -1, dtype=np.int64)
        row_of_slot[entries] = np.arange(len(entries))
        rows = np.broadcast_to(row_of_slot[self._slot].reshape(m, 1, 144), (m, 3, 144))
        cols = np.broadcast_to(np.arange(3 * m).reshape(m, 3, 1), (m, 3, 144))
        kept = rows >= 0
        S = sp.csr_matrix((products.reshape(m, 3, 144)[kept], (rows[kept], cols[kept])),
                          shape=(len(entries), 3 * m))
        S.sort_indices()
        return S

    def elastic_diag(self, law) -> np.ndarray:
        """The undamaged facet diagonal diag(E0, alpha E0, alpha E0) for every facet (m, 3)."""
        return np.tile([law.E0, law.alpha * law.E0, law.alpha * law.E0], (self.mesh.n_facets, 1))


def mass_matrix(mesh: Mesh, rho: float) -> sp.csr_matrix:
    """The block-diagonal, non-diagonal (consistent) particle mass matrix at the nuclei (5.2)."""
    blocks = nucleus_mass_blocks(mesh, rho)
    n = len(blocks)
    return sp.bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(6 * n, 6 * n)).tocsr()


def rigid_motion(mesh: Mesh, translation, rotation, about=None) -> np.ndarray:
    """q of a small rigid-body motion of the whole specimen: u(y) = t + theta x (y - about)."""
    about = np.zeros(3) if about is None else np.asarray(about, dtype=float)
    theta = np.asarray(rotation, dtype=float)
    u = np.asarray(translation, dtype=float) + np.cross(theta, mesh.nucleus - about)
    return np.concatenate([u, np.broadcast_to(theta, u.shape)], axis=1).ravel()
