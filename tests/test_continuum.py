# SPDX-License-Identifier: GPL-2.0-or-later
"""The plane-stress finite elements of verification/continuum.py (the elastic truth for Winkler's
panel) and the discrete model held to it."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_info, threadpool_limits

from lattice_ref import implicit
from lattice_ref.implicit.timestep import unit_elastic_solution
from lattice_ref.loading import LoadHistory
from lattice_ref.material import ElasticLaw
from lattice_ref.specimens import build_mesh, make_specimen
from verification.continuum import Panel, element_stiffness, panel_stiffness

E, NU = 25.85e9, 0.18
PANEL = dict(panel=Panel(width=0.5, depth=0.5, cutout_width=0.25, cutout_depth=0.25, thickness=0.1,
                         load_offset=0.03, load_width=0.02), E=E, nu=NU)


def test_the_element_has_three_rigid_modes_and_the_exact_energy_of_a_uniform_strain():
    h, t = 0.01, 0.1
    k = element_stiffness(h, E, NU, t)
    assert np.allclose(k, k.T, rtol=0, atol=1e-6 * np.abs(k).max())
    eigenvalues = np.linalg.eigvalsh(k)
    assert np.sum(np.abs(eigenvalues) < 1e-9 * eigenvalues.max()) == 3 and eigenvalues.min() > -1e-6 * eigenvalues.max()
    corners = np.array([[0, 0], [h, 0], [h, h], [0, h]])
    D = E / (1 - NU ** 2) * np.array([[1, NU, 0], [NU, 1, 0], [0, 0, (1 - NU) / 2]])
    for strain in ([1e-4, 0, 0], [0, -2e-4, 0], [3e-5, 1e-5, 4e-5]):
        ex, ey, gxy = strain
        u = np.column_stack([ex * corners[:, 0] + gxy / 2 * corners[:, 1],
                             gxy / 2 * corners[:, 0] + ey * corners[:, 1]]).ravel()
        assert 0.5 * u @ k @ u == pytest.approx(0.5 * t * h * h * np.array(strain) @ D @ strain,
                                                rel=1e-12)


def test_the_panel_stiffness_converges_and_holding_the_strip_stiffens_it():
    coarse, fine = (panel_stiffness(**PANEL, h=h) for h in (0.01, 0.005))
    assert abs(coarse / fine - 1) < 0.02 and fine < coarse          # stiffer on a coarser mesh
    assert panel_stiffness(**PANEL, h=0.01, hold_x=False) < coarse


def test_an_element_size_that_does_not_divide_the_panel_is_refused():
    with pytest.raises(ValueError, match="load strip"):
        panel_stiffness(**PANEL, h=0.0125)


def test_the_discrete_panel_is_within_15_percent_of_linear_elasticity():
    """The lattice's elastic stiffness of Winkler's panel at l_min 15 mm (seed 1; the model's
    rigid, non-rotating load platen) against the plane-stress continuum with the strip held in x:
    above it (rigid particles and a platen of whole particles wider than the strip constrain more)
    by less than 15 % (measured: 73.5 against 67.1 kN/mm; 96 at 30 mm). The experiment's 41.4
    kN/mm is 0.62 of it: the gap to the experiment is not the discrete model's."""
    l_min = 0.015
    mesh = build_mesh(make_specimen("lpanel"), l_min, 1)
    problem = implicit.make_problem(mesh, ElasticLaw.from_macro(E=E, nu=NU, rho=2400.0),
                                    LoadHistory(2.5e-4), implicit.QUASI_STATIC)
    _, lattice = unit_elastic_solution(problem)
    continuum = panel_stiffness(**PANEL, h=0.005)
    print(f"\nWinkler's panel, elastic stiffness: lattice (15 mm) {lattice / 1e6:.1f} kN/mm, "
          f"continuum {continuum / 1e6:.1f} kN/mm, ratio {lattice / continuum:.3f}")
    assert 1.0 < lattice / continuum < 1.15


def test_the_elastic_solve_runs_on_one_blas_thread(monkeypatch):
    """unit_elastic_solution (every lattice_ref run's default step) factorises on one BLAS thread
    whatever the caller allows: OpenBLAS threads that compete with other processes spin (the
    panel above: 695 s with 2 threads beside two other processes, 22 s with 1)."""
    seen, splu = [], spla.splu

    def spy(*args, **kwargs):
        seen.extend(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas")
        return splu(*args, **kwargs)

    monkeypatch.setattr(spla, "splu", spy)
    mesh = build_mesh(make_specimen("lspecimen", scale=0.4), 0.02, 1)
    problem = implicit.make_problem(mesh, ElasticLaw.from_macro(E=E, nu=NU, rho=2400.0),
                                    LoadHistory(2.5e-4), implicit.QUASI_STATIC)
    with threadpool_limits(limits=2, user_api="blas"):
        unit_elastic_solution(problem)
    assert seen and set(seen) == {1}
