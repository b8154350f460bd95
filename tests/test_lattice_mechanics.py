# SPDX-License-Identifier: GPL-2.0-or-later
"""Kinematics, assembly and mass of the implicit engine on Voronoi prisms (docs/model.md 3, 5.2)."""
import numpy as np
import pytest

from lattice_ref import implicit
from lattice_ref.boundary import Boundary, make_boundary, particle_dofs
from lattice_ref.kinematics import FacetKinematics, mass_matrix, rigid_motion
from lattice_ref.loading import LoadHistory
from lattice_ref.material import DamageLaw, ElasticLaw
from lattice_ref.params import MATERIAL_DEFAULTS
from lattice_ref.specimens import build_mesh, make_specimen

E, NU, RHO = MATERIAL_DEFAULTS["E"], MATERIAL_DEFAULTS["nu"], MATERIAL_DEFAULTS["rho"]
SIZE = (0.1, 0.1, 0.05)


@pytest.fixture(scope="module")
def prism():
    return build_mesh(make_specimen("prism", size_x=SIZE[0], size_y=SIZE[1], size_z=SIZE[2]), 0.01, 1)


@pytest.fixture(scope="module")
def damage_law():
    return DamageLaw.from_macro(**MATERIAL_DEFAULTS)


def test_rigid_motion_gives_no_strain_and_no_force(prism, damage_law):
    kin = FacetKinematics(prism)
    centre = prism.nucleus.mean(0)
    for translation, rotation in (([1e-3, -2e-3, 0.5e-3], [0, 0, 0]),
                                  ([0, 0, 0], [1e-4, -2e-4, 3e-4]),
                                  ([2e-4, 1e-4, -1e-4], [-1e-4, 5e-5, 2e-4])):
        q = rigid_motion(prism, translation, rotation, about=centre)
        eps = kin.strain(q)
        assert np.abs(eps).max() < 1e-15
        sigma, _ = damage_law.stress(eps, damage_law.initial_state(prism.n_facets),
                                     damage_law.facet_constants(prism.facet_length))
        f = kin.internal_force(sigma)
        assert np.abs(f).max() < 1e-6   # N; a 1e-3 strain would give ~1e4 N


def test_uniform_strain_gives_projected_facet_strains(prism):
    """q_i = (G x_i, w) for a displacement gradient G = eps + W (w the axial vector of W): the jump
    at the facet is (G - W) L n = eps L n, so every facet strain is R eps n, i.e. eps_N = n.eps.n,
    eps_M = t1.eps.n, eps_L = t2.eps.n (exact for rigid particles)."""
    rng = np.random.default_rng(3)
    G = 1e-4 * rng.standard_normal((3, 3))
    W = 0.5 * (G - G.T)
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    q = np.concatenate([prism.nucleus @ G.T, np.tile(w, (prism.n_particles, 1))], 1).ravel()
    eps = FacetKinematics(prism).strain(q)
    n, t1, t2 = prism.facet_normal, prism.facet_tangent1, prism.facet_tangent2
    gn = n @ (G - W).T
    expected = np.stack([np.sum(n * gn, 1), np.sum(t1 * gn, 1), np.sum(t2 * gn, 1)], 1)
    np.testing.assert_allclose(eps, expected, rtol=0, atol=1e-12 * np.abs(G).max())


def test_internal_force_equals_secant_stiffness_times_q(prism, damage_law):
    """Taylor test of the assembly: f_int(q) = K q exactly in the elastic range; f_int(q + h dq) -
    f_int(q) = h K dq for every h; and with damage f_int(q) = K_s(D(q)) q (secant law)."""
    kin = FacetKinematics(prism)
    consts = damage_law.facet_constants(prism.facet_length)
    virgin = damage_law.initial_state(prism.n_facets)
    K = kin.stiffness(kin.elastic_diag(damage_law))
    rng = np.random.default_rng(0)
    q = 1e-7 * rng.standard_normal(kin.n_dofs)
    dq = 1e-7 * rng.standard_normal(kin.n_dofs)
    assert np.abs(damage_law.stress(kin.strain(q + dq), virgin, consts)[1].damage).max() == 0
    f = lambda x: kin.internal_force(damage_law.stress(kin.strain(x), virgin, consts)[0])  # noqa: E731
    scale = np.linalg.norm(K @ q)
    assert np.linalg.norm(f(q) - K @ q) <= 1e-12 * scale
    for h in (1.0, 0.1, 0.01):
        assert np.linalg.norm(f(q + h * dq) - f(q) - h * (K @ dq)) <= 1e-12 * scale
    q_big = 3e-4 * rng.standard_normal(kin.n_dofs)          # far beyond the elastic limit
    sigma, trial = damage_law.stress(kin.strain(q_big), virgin, consts)
    assert (trial.damage > 0.1).mean() > 0.5
    K_s = kin.stiffness(damage_law.secant(trial))
    f_big = kin.internal_force(sigma)
    assert np.linalg.norm(f_big - K_s @ q_big) <= 1e-12 * np.linalg.norm(f_big)


def test_the_iteration_matrices_are_the_facet_sums(prism):
    """K x = sum_k A_k L_k B_k^T C_k B_k x, evaluated facet by facet through the strain operator B
    (an independent path), for the full per-facet matrices of ``stiffness_full`` and for the
    precomputed secant map of the free system: FreeSystem.secant(diag, c) = (K(diag) + c M)_ff."""
    from lattice_ref.implicit.assembly import FreeSystem
    kin = FacetKinematics(prism)
    rng = np.random.default_rng(3)
    m = prism.n_facets
    C = 1e10 * rng.standard_normal((m, 3, 3))
    diag = 1e10 * rng.uniform(0.1, 1.0, (m, 3))
    x = rng.standard_normal(kin.n_dofs)

    def facet_sum(per_facet, x):
        return kin.internal_force(np.einsum("kij,kj->ki", per_facet, kin.strain(x)))

    full = kin.stiffness_full(C) @ x
    np.testing.assert_allclose(full, facet_sum(C, x), rtol=0, atol=1e-12 * np.abs(full).max())
    M = mass_matrix(prism, RHO)
    free = make_boundary(prism).free
    system = FreeSystem(kin, M, free)
    c = 1e9
    expected = (kin.stiffness(diag) + c * M)[free][:, free]
    for got in (system.secant(diag, c), system.matrix(kin.stiffness(diag), c)):
        assert got.shape == expected.shape
        assert abs(got - expected).max() <= 1e-13 * abs(expected).max()
    x_free = np.zeros_like(x)
    x_free[free] = x[free]
    secant = system.secant(diag, 0.0) @ x[free]
    np.testing.assert_allclose(secant, facet_sum(diag[:, :, None] * np.eye(3), x_free)[free],
                               rtol=0, atol=1e-12 * np.abs(secant).max())


def test_block_jacobi_reuses_its_positions_for_the_same_pattern_only(prism):
    """The block-Jacobi preconditioner is the inverse of A's 6x6 diagonal blocks; the positions of
    those blocks are found once per sparsity pattern, not per matrix (every assembly makes new
    index arrays), and found anew for another pattern."""
    from lattice_ref.implicit.assembly import FreeSystem
    from lattice_ref.implicit.linear import BlockJacobiCG, SolverStats
    kin = FacetKinematics(prism)
    M = mass_matrix(prism, RHO)
    rng = np.random.default_rng(4)
    diag = 1e10 * rng.uniform(0.1, 1.0, (prism.n_facets, 3))
    cg = BlockJacobiCG(SolverStats())
    systems = [FreeSystem(kin, M, make_boundary(prism).free),
               FreeSystem(kin, M, np.arange(kin.n_dofs))]
    for system in systems:
        A1, A2 = system.secant(diag, 1e9), system.secant(0.5 * diag, 2e9)
        n = A1.shape[0] // 6
        P1 = cg._block_jacobi(A1)
        positions = cg._slots
        P2 = cg._block_jacobi(A2)
        assert cg._slots is positions
        for A, P in ((A1, P1), (A2, P2)):
            blocks = A.toarray().reshape(n, 6, n, 6)[np.arange(n), :, np.arange(n), :]
            np.testing.assert_allclose(P.toarray().reshape(n, 6, n, 6)[np.arange(n), :, np.arange(n), :],
                                       np.linalg.inv(blocks), rtol=1e-10)


def test_mass_and_inertia_about_the_centroid(prism):
    """Rigid motions about the box centre G: P^T M P = [[m I, 0], [0, J_G]] with m = rho V and
    the box tensor J_G = m/12 diag(b^2 + c^2, a^2 + c^2, a^2 + b^2)."""
    M = mass_matrix(prism, RHO)
    G = 0.5 * np.array(SIZE)
    basis = [rigid_motion(prism, e, [0, 0, 0], G) for e in np.eye(3)] + \
            [rigid_motion(prism, [0, 0, 0], e, G) for e in np.eye(3)]
    P = np.array(basis).T
    rigid = P.T @ (M @ P)
    a, b, c = SIZE
    m = RHO * a * b * c
    expected = np.zeros((6, 6))
    expected[:3, :3] = m * np.eye(3)
    expected[3:, 3:] = m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(np.trace(rigid[:3, :3]) / 3, m, rtol=1e-10)
    np.testing.assert_allclose(rigid[:3, :3], expected[:3, :3], rtol=0, atol=1e-10 * m)
    j = expected[3, 3]
    np.testing.assert_allclose(rigid[3:, 3:], expected[3:, 3:], rtol=0, atol=1e-9 * j)
    np.testing.assert_allclose(rigid[:3, 3:], 0, atol=1e-10 * m * a)
    assert (M != M.T).nnz == 0
    off = M.copy()
    off.setdiag(0)
    assert off.count_nonzero() > 0       # consistent, not lumped: rotation-translation coupling


def _uniaxial_boundary(mesh, u_direction=-1.0) -> Boundary:
    """Frictionless platens: bottom (support) and top (load) particles have prescribed u_y (0 and
    u) and zero rotations; their lateral translations are free, except x, z of one bottom particle
    and z of another (against rigid motion)."""
    bottom, top = np.asarray(mesh.support), np.asarray(mesh.load)
    n_dofs = 6 * mesh.n_particles
    fixed = [6 * p + k for p in bottom for k in (1, 3, 4, 5)] + [6 * p + k for p in top for k in (1, 3, 4, 5)]
    a = bottom[np.argmin(mesh.nucleus[bottom, 0])]
    b = bottom[np.argmax(mesh.nucleus[bottom, 0])]
    fixed += [6 * a, 6 * a + 2, 6 * b + 2]
    prescribed = np.unique(fixed)
    driven = np.zeros(len(prescribed))
    driven[np.isin(prescribed, 6 * top + 1)] = u_direction
    support_weight = np.zeros(len(prescribed))
    support_weight[np.isin(prescribed, 6 * bottom + 1)] = u_direction
    return Boundary(n_dofs=n_dofs, free=np.setdiff1d(np.arange(n_dofs), prescribed),
                    prescribed=prescribed, driven=driven, support_weight=support_weight,
                    direction=np.array([0.0, u_direction, 0.0]))


def test_static_compression_modulus_and_poisson_ratio(prism):
    """Uniaxial compression between frictionless platens: E_macro = (F/A)/(u/H) within 15 % of
    E = 32.2 GPa (E0, alpha from Eq. (3) hold for random Voronoi); nu from the lateral strain."""
    law = ElasticLaw.from_macro(E=E, nu=NU, rho=RHO)
    problem = implicit.make_problem(prism, law, LoadHistory(1.0), implicit.QUASI_STATIC, _uniaxial_boundary(prism))
    u = 1e-5
    state, its = implicit.static_stepper(problem)(implicit.init_state(problem), u)
    assert state is not None and its >= 1
    a, h, c = SIZE
    modulus = (state.force / (a * c)) / (u / h)
    disp = state.q.reshape(-1, 6)[:, :3]
    x = prism.nucleus - prism.nucleus.mean(0)
    grad = np.linalg.lstsq(np.c_[x, np.ones(len(x))], disp, rcond=None)[0][:3].T   # u = grad x + c
    eps_y = grad[1, 1]
    poisson = -0.5 * (grad[0, 0] + grad[2, 2]) / eps_y
    print(f"\nVoronoi prism {prism.n_particles} particles: E_macro = {modulus / 1e9:.3f} GPa "
          f"({modulus / E - 1:+.1%} vs {E / 1e9:g} GPa), nu = {poisson:.3f} (input {NU}); "
          f"fitted eps_y = {eps_y:.4e} vs u/H = {-u / h:.4e} (E from the fitted strain "
          f"{state.force / (a * c) / -eps_y / 1e9:.3f} GPa)")
    assert abs(modulus / E - 1) < 0.15
    assert 0.05 < poisson < 0.3


def test_boundary_partition(prism):
    b = make_boundary(prism)
    assert len(b.free) + len(b.prescribed) == b.n_dofs
    np.testing.assert_array_equal(np.sort(np.concatenate([b.free, b.prescribed])), np.arange(b.n_dofs))
    qp = b.prescribed_values(2e-3)
    load_y = np.isin(b.prescribed, particle_dofs(prism.load)[1::6])
    np.testing.assert_allclose(qp[load_y], 2e-3 * prism.info["load_direction"][1])
    assert np.count_nonzero(qp) == len(prism.load)


@pytest.mark.parametrize("bad", [-1, 4, 10])
def test_kinematics_refuses_facets_of_unknown_particles(bad):
    """A facet joining a particle outside the mesh (or a particle with itself) is a clear error
    naming facet_particles, not an IndexError from deep inside the assembly."""
    import dataclasses
    from lattice_ref.mesh import regular_mesh
    mesh = regular_mesh((2, 2, 1), 0.02)
    pairs = mesh.facet_particles.copy()
    pairs[0, 1] = bad if bad != 4 else pairs[0, 0]
    with pytest.raises(ValueError, match="facet_particles must be"):
        FacetKinematics(dataclasses.replace(mesh, facet_particles=pairs))
