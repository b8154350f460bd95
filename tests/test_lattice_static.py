"""Quasi-static tension of a small Voronoi prism to failure with the implicit engine."""
import numpy as np
import pytest

from lattice_ref import solver
from lattice_ref.loading import LoadHistory
from lattice_ref.material import DamageLaw
from lattice_ref.params import MATERIAL_DEFAULTS
from lattice_ref.specimens import build_mesh, make_specimen

SIZE = (0.05, 0.1, 0.03)
L_MIN = 0.01


@pytest.fixture(scope="module")
def tension():
    mesh = build_mesh(make_specimen("prism", size_x=SIZE[0], size_y=SIZE[1], size_z=SIZE[2]), L_MIN, 1)
    law = DamageLaw.from_macro(**MATERIAL_DEFAULTS)
    problem = solver.make_problem(mesh, law, LoadHistory(2.5e-4), None)
    dt = solver.default_time_step(problem, L_MIN, law.ft)
    result = solver.run(problem, solver.init_state(problem),
                        solver.Controls(dt=dt, u_end=1e-3, drop_fraction=0.05))
    return mesh, law, result


def test_static_tension_localizes_into_one_crack(tension):
    """The open facets (D > 0.99) cut the whole cross-section (their area projected on the
    crack plane is at least the section) and lie in one band a few l_min wide, far narrower
    than the specimen: a single localized crack (diffuse pre-peak damage D < 0.99 is spread
    over the height)."""
    mesh, law, result = tension
    assert result.complete and result.stop_reason.startswith("load force below")
    damage = result.state.facets.damage
    open_ = damage > 0.99
    projected = np.sum(mesh.facet_area[open_] * np.abs(mesh.facet_normal[open_, 1]))
    y = mesh.facet_centroid[open_, 1]
    band = np.percentile(y, 95) - np.percentile(y, 5)
    print(f"\nstatic tension: {np.count_nonzero(open_)} open facets (D > 0.99), projected area "
          f"{projected / (SIZE[0] * SIZE[2]):.2f} x the section, 5-95 % band {1e3 * band:.1f} mm "
          f"(specimen height {1e3 * SIZE[1]:g} mm), centre y = {1e3 * np.median(y):.1f} mm")
    assert projected >= SIZE[0] * SIZE[2]
    assert band < 4 * L_MIN


def test_static_tension_dissipates_about_gt_times_the_crack_area(tension):
    """Dissipated energy / (G_t x cross-section): at least 1 (a crack through the section
    dissipates no less than a plane one) and within a factor of 3 (tortuosity, distributed
    damage, shear)."""
    mesh, law, result = tension
    r = result.response
    ratio = result.state.dissipated / (law.Gt * SIZE[0] * SIZE[2])
    k = int(np.argmax(r["force_N"]))
    print(f"\nstatic tension: peak {r['force_N'][k]:.1f} N at {1e6 * r['displacement_m'][k]:.2f} um "
          f"(nominal strength {r['force_N'][k] / (SIZE[0] * SIZE[2]) / 1e6:.3f} MPa), "
          f"D_diss = {result.state.dissipated:.4g} J, ratio to G_t A = {ratio:.3f}, "
          f"energy balance {result.energy_balance_relative():.2%}, {len(result.iterations)} steps, "
          f"{result.iterations.sum()} Newton iterations, {result.rejected} rejected, "
          f"{result.wall_s:.1f} s")
    assert np.all(r["kinetic_J"] == 0)
    assert 1.0 <= ratio <= 3.0
    assert result.energy_balance_relative() < 0.01
