# SPDX-License-Identifier: GPL-2.0-or-later
"""The YADE engine's kernel (yade_scripts/kernel.py) against lattice_ref, without YADE.

Oracle: lattice_ref.kinematics (B, B^T A L sigma at the nuclei) and the numpy path of
lattice_ref.material (law.stress), for the same small motion of every particle."""
import numpy as np
import pytest
import scipy.linalg

from lattice_ref.kinematics import FacetKinematics, mass_matrix
from lattice_ref.material import DamageLaw, ElasticLaw
from lattice_ref.mesh import regular_mesh
from lattice_ref.params import MATERIAL_DEFAULTS
from lattice_ref.materials import Materials
from yade_scripts.kernel import (FacetKernel, critical_time_step, principal_frames,
                                 quaternion_from_matrix, rotation_vectors)

RHO = MATERIAL_DEFAULTS["rho"]


def _quat_mul(p, q):
    w1, v1, w2, v2 = p[:, :1], p[:, 1:], q[:, :1], q[:, 1:]
    return np.hstack([w1 * w2 - np.sum(v1 * v2, 1, keepdims=True),
                      w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def _quat_of_rotvec(theta):
    angle = np.linalg.norm(theta, axis=1, keepdims=True)
    axis = theta / np.where(angle > 0, angle, 1.0)
    return np.hstack([np.cos(angle / 2), np.sin(angle / 2) * axis])


def _kernel(mesh, law, U, theta, kernel=None):
    """Kernel forces/moments about the centroids for centroid motion (U, theta); ``kernel``, the
    FacetKernel of a previous call, carries its facet state on (updated in place)."""
    kernel = kernel or FacetKernel(mesh, Materials.uniform(law, mesh), mesh.cell_centroid)
    energy = kernel(mesh.cell_centroid + U, np.ascontiguousarray(theta))
    return kernel.F.copy(), kernel.T.copy(), kernel, energy


def test_rotation_vectors_invert_the_orientation():
    """theta(0) of the YADE engine: log(q conj(q0)) in the global frame, for angles up to pi."""
    mesh = _mesh()
    rng = np.random.default_rng(3)
    q0 = principal_frames(mesh, RHO)[2]
    axis = rng.normal(size=(mesh.n_particles, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    theta = axis * rng.uniform(0, 3.1, size=(mesh.n_particles, 1))
    theta[0] = 0.0
    quat = _quat_mul(_quat_of_rotvec(theta), q0)
    quat[1] *= -1.0                                              # q and -q: the same rotation
    out = np.zeros_like(theta)
    rotation_vectors(quat, q0 * [1, -1, -1, -1], out)
    assert np.abs(out - theta).max() <= 1e-13


def _mesh():
    return regular_mesh((4, 3, 3), 0.02, jitter=0.2, seed=3)


@pytest.mark.parametrize("law", [ElasticLaw.from_macro(32.2e9, 0.18, RHO),
                                 DamageLaw.from_macro(**MATERIAL_DEFAULTS)], ids=["elastic", "damage"])
def test_kernel_equals_lattice_ref(law):
    mesh = _mesh()
    rng = np.random.default_rng(7)
    n = mesh.n_particles
    U = rng.normal(scale=4e-6, size=(n, 3))
    theta = rng.normal(scale=4e-4, size=(n, 3))
    F, T, kernel, (elastic, dissipated) = _kernel(mesh, law, U, theta)
    state, eps_k = kernel.state, kernel.eps.copy()
    # the same motion in lattice_ref's nucleus DOFs: u_i = U_i + theta_i x (x_i - X_i)
    kin = FacetKinematics(mesh)
    consts = law.facet_constants(mesh.facet_length)

    def reference(U, theta, committed):
        u = U + np.cross(theta, mesh.nucleus - mesh.cell_centroid)
        eps = kin.strain(np.hstack([u, theta]).ravel())
        sigma, trial = law.stress_reference(eps, committed, consts)
        return eps, sigma, trial, -kin.internal_force(sigma).reshape(n, 6)   # acting on particles

    eps, sigma, trial, f = reference(U, theta, law.initial_state(mesh.n_facets))
    M = T + np.cross(mesh.cell_centroid - mesh.nucleus, F)      # moments about the nuclei
    scale = np.abs(f).max()
    assert np.abs(F - f[:, :3]).max() <= 1e-10 * scale
    assert np.abs(M - f[:, 3:]).max() <= 1e-10 * scale
    np.testing.assert_allclose(state.damage, trial.damage, rtol=0, atol=1e-10)
    np.testing.assert_allclose(eps_k, eps, rtol=0, atol=1e-10 * np.abs(eps).max())
    weight = mesh.facet_area * mesh.facet_length
    assert elastic == pytest.approx(0.5 * np.sum(weight[:, None] * sigma * eps), rel=1e-12)
    assert dissipated == 0.0                                     # from eps = 0
    # a second step: the dissipation increment is the trapezoidal work minus the elastic change
    F2, T2, _, (elastic2, dissipated2) = _kernel(mesh, law, 1.5 * U, 1.5 * theta, kernel)
    per_facet = kernel.dissipated
    eps2, sigma2, trial2, f2 = reference(1.5 * U, 1.5 * theta, trial)
    assert np.abs(F2 - f2[:, :3]).max() <= 1e-10 * np.abs(f2).max()
    work = 0.5 * np.sum(weight[:, None] * (sigma + sigma2) * (eps2 - eps))
    assert elastic2 + dissipated2 - elastic == pytest.approx(work, rel=1e-10)
    assert per_facet.sum() == pytest.approx(dissipated + dissipated2, rel=1e-12, abs=1e-300)
    assert np.all(per_facet >= -1e-15 * max(dissipated2, 1e-300))   # damage only grows
    if isinstance(law, DamageLaw):
        assert 0.05 < np.mean(trial.damage > 0) < 0.95      # the damage branch was exercised
        assert np.any(trial2.damage > trial.damage) and dissipated2 > 0
    else:
        assert dissipated2 == 0.0


def test_kernel_rate_law_equals_lattice_ref():
    """With a rate law (docs/model.md 4.13) the kernel takes each facet's rate over its step dt
    from the previous strain and keeps the onset rate, as lattice_ref's law does over the same
    steps; and with the law's every DIF 1 the kernel's bits are those of the law without it."""
    from lattice_ref.material import ModelCodeRate
    mesh = _mesh()
    law = DamageLaw.from_macro(**MATERIAL_DEFAULTS, rate_law=ModelCodeRate())
    materials = Materials.uniform(law, mesh)
    n, dt = mesh.n_particles, 2e-6
    rng = np.random.default_rng(9)
    U = rng.normal(scale=4e-6, size=(n, 3))
    theta = rng.normal(scale=4e-4, size=(n, 3))
    kernel = FacetKernel(mesh, materials, mesh.cell_centroid, dt)
    kin = FacetKinematics(mesh)
    consts = materials.facet_constants(mesh.facet_length)
    state = materials.initial_state(mesh.n_facets)
    for factor in (0.5, 1.0, 1.6):
        kernel(mesh.cell_centroid + factor * U, np.ascontiguousarray(factor * theta))
        u = factor * (U + np.cross(theta, mesh.nucleus - mesh.cell_centroid))
        eps = kin.strain(np.hstack([u, factor * theta]).ravel())
        sigma, state = materials.stress_reference(eps, state, consts, dt)
        np.testing.assert_allclose(kernel.state.damage, state.damage, rtol=0, atol=1e-10)
        np.testing.assert_allclose(kernel.onset_rate, state.rate, rtol=1e-9)
        f = -kin.internal_force(sigma).reshape(n, 6)
        assert np.abs(kernel.F - f[:, :3]).max() <= 1e-10 * np.abs(f).max()
    assert 0.05 < np.mean(state.damage > 0) < 0.95 and state.rate.max() > 1.0
    one = ModelCodeRate(dif_t_ref=1e6, dif_c_ref=1e6, dif_t_switch=2e6, dif_c_switch=2e6,
                        dif_rate_max=2e6)
    with_one = DamageLaw.from_macro(**MATERIAL_DEFAULTS, rate_law=one)
    plain = DamageLaw.from_macro(**MATERIAL_DEFAULTS)
    a = FacetKernel(mesh, Materials.uniform(with_one, mesh), mesh.cell_centroid, dt)
    b = FacetKernel(mesh, Materials.uniform(plain, mesh), mesh.cell_centroid, dt)
    for factor in (0.5, 1.0, 1.6):
        ea = a(mesh.cell_centroid + factor * U, np.ascontiguousarray(factor * theta))
        eb = b(mesh.cell_centroid + factor * U, np.ascontiguousarray(factor * theta))
        assert ea == eb and np.array_equal(a.out, b.out)
        assert np.array_equal(a.facet_state[:, :7], b.facet_state[:, :7])


def test_rigid_motion_and_balance():
    mesh = _mesh()
    law = DamageLaw.from_macro(**MATERIAL_DEFAULTS)
    n = mesh.n_particles
    rng = np.random.default_rng(11)
    # small rigid motion about an arbitrary point (linear kinematics: U = t + theta x (X - p))
    theta = np.tile(rng.normal(scale=1e-3, size=3), (n, 1))
    U = rng.normal(scale=1e-4, size=3) + np.cross(theta, mesh.cell_centroid - [0.3, -0.1, 0.2])
    F, T, kernel, (elastic, _) = _kernel(mesh, law, U, theta)
    state = kernel.state
    force_scale = law.E0 * mesh.facet_area.max() * 1e-3      # the force of a strain |theta|
    assert np.abs(F).max() <= 1e-10 * force_scale
    assert np.abs(T).max() <= 1e-10 * force_scale * mesh.facet_length.max()
    assert elastic <= 1e-20 * force_scale * mesh.facet_length.max() and np.all(state.damage == 0)
    # arbitrary motion: sum of forces zero, moments about the origin balance
    U = rng.normal(scale=4e-6, size=(n, 3))
    theta = rng.normal(scale=4e-4, size=(n, 3))
    F, T, _, _ = _kernel(mesh, law, U, theta)
    scale = np.abs(F).max()
    assert np.abs(F.sum(0)).max() <= 1e-12 * scale * n
    assert np.abs((np.cross(mesh.cell_centroid, F) + T).sum(0)).max() <= 1e-12 * scale * n


def test_principal_frames_reproduce_the_tensor():
    mesh = _mesh()
    rng = np.random.default_rng(5)
    A = rng.normal(size=(mesh.n_particles, 3, 3))
    spd = np.einsum("kij,klj->kil", A, A) + 0.1 * np.eye(3)
    mesh = type(mesh)(**{**mesh.__dict__, "cell_inertia": spd * 1e-9})
    mass, moments, quats = principal_frames(mesh, RHO)
    R = np.stack([rotation_matrix(q) for q in quats])
    rebuilt = np.einsum("kij,kj,klj->kil", R, moments, R)
    target = RHO * mesh.cell_inertia
    assert np.abs(rebuilt - target).max() <= 1e-12 * np.abs(target).max()
    np.testing.assert_allclose(mass, RHO * mesh.cell_volume, rtol=1e-15)


def rotation_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_quaternion_from_matrix_all_branches():
    from scipy.spatial.transform import Rotation
    R = Rotation.random(200, random_state=4).as_matrix()
    R = np.concatenate([R, np.diag([1.0, -1, -1])[None], np.diag([-1.0, 1, -1])[None],
                        np.diag([-1.0, -1, 1])[None], np.eye(3)[None]])
    q = quaternion_from_matrix(R)
    assert np.abs(np.stack([rotation_matrix(x) for x in q]) - R).max() < 1e-14


def test_critical_time_step_equals_dense_eigenvalue():
    mesh = _mesh()
    law = ElasticLaw.from_macro(32.2e9, 0.18, RHO)
    fixed = np.concatenate([mesh.support, mesh.load])
    dt, omega = critical_time_step(mesh, Materials.uniform(law, mesh), fixed)
    kin = FacetKinematics(mesh)
    free = np.setdiff1d(np.arange(mesh.n_particles), fixed)
    dofs = (6 * free[:, None] + np.arange(6)).ravel()
    K = kin.stiffness(kin.elastic_diag(law)).toarray()[np.ix_(dofs, dofs)]
    M = mass_matrix(mesh, RHO).toarray()[np.ix_(dofs, dofs)]
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)[-1]
    assert omega == pytest.approx(np.sqrt(lam), rel=1e-9)
    assert dt == pytest.approx(2 / np.sqrt(lam), rel=1e-9)


def test_the_kernels_cache_is_keyed_on_the_law_core_too(tmp_path):
    """numba keys a cache on the defining file only: the kernels' cache lives in a folder named
    after the text of kernel.py and lattice_ref/material.py, so that a changed law core is never
    run from a cache compiled before the change (docs/yade.md 9)."""
    from lattice_ref import material
    from yade_scripts import kernel
    sources = [kernel.__file__, material.__file__]
    folder = kernel.cache_folder(sources)
    for dispatcher in (kernel.facet_forces, kernel.facet_forces_rate, kernel.rotation_vectors):
        assert dispatcher._cache._cache_path.startswith(folder + "/"), dispatcher
    copies = []
    for path in sources:
        copy = tmp_path / ("copy_" + path.rsplit("/", 1)[1])
        copy.write_bytes(open(path, "rb").read())
        copies.append(str(copy))
    assert kernel.cache_folder(copies) == folder
    with open(copies[1], "a") as f:             # the law core edited, kernel.py not
        f.write("\n# an edit\n")
    assert kernel.cache_folder(copies) != folder
