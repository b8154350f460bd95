# SPDX-License-Identifier: GPL-2.0-or-later
"""The rate-dependent facet strength (docs/model.md 4.13, ``--rate-law model-code``): the Model
Code DIF, a single facet at constant strain rates (peak, the scaled response, the dissipated
energy), the onset rate, the compiled core against its numpy oracle, the option's record, that the
option off (or a DIF of 1) changes nothing, and both engines with the law on."""
import json
import math
import os
import subprocess

import numpy as np
import pytest

from lattice_ref import runconfig as rc
from lattice_ref.material import (P_DIF_C, P_DIF_T, P_RATE, DamageLaw, ElasticLaw, FacetState,
                                  ModelCodeRate, RateFacetState, _dif_nb, make_rate_law)
from lattice_ref.materials import Materials
from lattice_ref.mesh import regular_mesh
from lattice_ref.params import MATERIAL_DEFAULTS, RATE_PARAMETERS, make_law

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STATIC = DamageLaw.from_macro(**MATERIAL_DEFAULTS)
RATE = ModelCodeRate()
LAW = DamageLaw.from_macro(**MATERIAL_DEFAULTS, rate_law=RATE)
EPS0 = STATIC.ft / STATIC.E0
RATES = (1e-4, 0.1, 1.0, 10.0, 100.0, 250.0)       # 1/s: both branches of both DIFs


# --- the Model Code DIF ------------------------------------------------------------------------------

def model_code_tension(rate):
    """fib MC2010 5.1.11.2, tension: (r/1e-6)^0.018 up to 10 1/s, 0.0062 (r/1e-6)^(1/3) above."""
    r = min(rate, 300.0)
    return max(1.0, (r / 1e-6) ** 0.018 if r <= 10.0 else 0.0062 * (r / 1e-6) ** (1 / 3))


def model_code_compression(rate):
    """... compression: (r/30e-6)^0.014 up to 30 1/s, 0.012 (r/30e-6)^(1/3) above (both at
    least 1: below its reference rate the static strength)."""
    r = min(rate, 300.0)
    return max(1.0, (r / 30e-6) ** 0.014 if r <= 30.0 else 0.012 * (r / 30e-6) ** (1 / 3))


def test_dif_is_the_model_code_form():
    for rate in (2e-6, 1e-3, 1.0, 9.9, 10.1, 29.0, 31.0, 160.0, 299.0):
        assert RATE.dif_tension(rate) == pytest.approx(model_code_tension(rate), rel=1e-14)
        assert RATE.dif_compression(rate) == pytest.approx(model_code_compression(rate), rel=1e-14)
    # at and below the reference rates the static strength; above 300 1/s that of 300 1/s
    assert RATE.dif_tension([0.0, -5.0, 1e-7, 1e-6]).tolist() == [1.0] * 4
    assert RATE.dif_compression(30e-6) == 1.0 and RATE.dif_compression(1e-5) == 1.0
    assert RATE.dif_tension(1e4) == RATE.dif_tension(300.0)
    # the issue's figure: about 3.4 at v / l_min = 2.4 / 0.015 = 160 1/s (tension); 2.1 compression
    assert RATE.dif_tension(160.0) == pytest.approx(3.366, abs=1e-3)
    assert RATE.dif_compression(160.0) == pytest.approx(2.097, abs=1e-3)
    # the two branches meet (to the code's rounding) at the switch rates
    assert RATE.dif_tension(10.0) == pytest.approx(0.0062 * 1e7 ** (1 / 3), rel=1e-3)
    assert RATE.dif_compression(30.0) == pytest.approx(0.012 * 1e6 ** (1 / 3), rel=0.012)


def test_dif_relative_to_a_static_rate():
    """dif_static_rate R: the input strengths hold at R, DIF = max(1, F(r) / F(R))."""
    law = ModelCodeRate(dif_static_rate=1e-3)
    for rate in (1e-4, 1e-3, 2e-3, 1.0, 100.0):
        assert law.dif_tension(rate) == pytest.approx(
            max(1.0, model_code_tension(rate) / model_code_tension(1e-3)), rel=1e-14)
        assert law.dif_compression(rate) == pytest.approx(
            max(1.0, model_code_compression(rate) / model_code_compression(1e-3)), rel=1e-14)
    p = DamageLaw.from_macro(**MATERIAL_DEFAULTS, rate_law=law).kernel_params()
    rates = np.logspace(-6, 3, 100)
    np.testing.assert_allclose([_dif_nb(r, p, P_DIF_T) for r in rates], law.dif_tension(rates),
                               rtol=1e-15)


def test_compiled_dif_equals_numpy():
    p = LAW.kernel_params()
    rates = np.concatenate([[0.0, 1e-6, 30e-6, 10.0, 30.0, 300.0, 1e5], np.logspace(-8, 4, 200)])
    for first, dif in ((P_DIF_T, RATE.dif_tension), (P_DIF_C, RATE.dif_compression)):
        compiled = np.array([_dif_nb(r, p, first) for r in rates])
        np.testing.assert_allclose(compiled, dif(rates), rtol=1e-15)
    assert p[P_RATE] == 1.0 and STATIC.kernel_params()[P_RATE] == 0.0


# --- a single facet at a constant strain rate --------------------------------------------------------

def constant_rate(law, direction, rate, strains, length=0.01, reference=False):
    """Drive one facet along ``direction`` (a strain vector of equivalent norm 1) through the
    equivalent strains ``strains`` at the constant equivalent strain rate ``rate``: each step's
    dt = increment / rate. Returns (stress history (n, 3), strain path (n, 3), final state)."""
    consts = law.facet_constants(np.array([length]))
    stress = law.stress_reference if reference else law.stress
    state = law.initial_state(1)
    path = np.outer(strains, direction)
    sigmas, previous = [], 0.0
    for t, eps in zip(strains, path):
        dt = (t - previous) / rate if law.rate_law is not None else None
        previous = t
        sigma, state = stress(eps[None, :], state, consts, dt)
        sigmas.append(sigma[0])
    return np.array(sigmas), path, state


def direction(omega):
    """The strain direction of angle omega (docs/model.md 4.3), unit equivalent norm."""
    return np.array([math.sin(omega), math.cos(omega) / math.sqrt(STATIC.alpha), 0.0])


@pytest.mark.parametrize("rate", RATES)
def test_peak_of_a_facet_at_a_constant_rate_is_the_dif_times_the_strength(rate):
    """Tension: the peak is DIF_t f_t; pure shear: DIF_t f_s; compression: damage starts at
    DIF_c f_c (it hardens beyond), each within 1 % (a fine step: exact to 1e-4)."""
    dif_t, dif_c = float(RATE.dif_tension(rate)), float(RATE.dif_compression(rate))
    strains = np.linspace(0.0, 3.0, 3001)
    s, _, _ = constant_rate(LAW, direction(math.pi / 2), rate, strains * dif_t * EPS0)
    assert s[:, 0].max() == pytest.approx(dif_t * STATIC.ft, rel=2e-3)
    shear_limit = STATIC.fs / (math.sqrt(STATIC.alpha) * STATIC.E0)       # eps_eq at f_s
    s, _, _ = constant_rate(LAW, direction(0.0), rate, strains * dif_t * shear_limit)
    assert np.abs(s[:, 1]).max() == pytest.approx(dif_t * STATIC.fs, rel=2e-3)
    cap = STATIC.fc / STATIC.E0
    sc, path, _ = constant_rate(LAW, direction(-math.pi / 2), rate, strains * dif_c * cap)
    elastic = np.isclose(sc[:, 0], STATIC.E0 * path[:, 0], rtol=1e-12)
    onset = np.argmin(elastic)
    assert -sc[onset - 1, 0] == pytest.approx(dif_c * STATIC.fc, rel=2e-3)
    assert -sc[onset - 1, 0] <= dif_c * STATIC.fc * (1 + 1e-12) < -STATIC.E0 * path[onset, 0]


@pytest.mark.parametrize("omega_deg", [90.0, 45.0, 0.0, -15.0, -60.0, -90.0])
def test_constant_rate_response_is_the_static_law_scaled(omega_deg):
    """With m = 2 the law at a constant rate is s(eps) = DIF s_static(eps / DIF) (4.13), along any
    direction: through the peak, the softening or hardening and to near failure."""
    omega = math.radians(omega_deg)
    rate = 50.0
    cap = omega < STATIC.omega0
    dif = float(RATE.dif_compression(rate) if cap else RATE.dif_tension(rate))
    limit = STATIC.envelope(omega) / STATIC.E0
    strains = np.concatenate([np.linspace(0, 1, 21)[1:], np.geomspace(1, 200, 400)[1:]]) * limit
    s, path, state = constant_rate(LAW, direction(omega), rate, dif * strains)
    s0, _, state0 = constant_rate(STATIC, direction(omega), rate, strains)
    np.testing.assert_allclose(s, dif * s0, rtol=1e-9, atol=1e-9 * dif * STATIC.ft)
    np.testing.assert_allclose(state.damage, state0.damage, rtol=1e-9)
    assert state.rate[0] == pytest.approx(rate, rel=1e-9)           # the onset rate, committed
    assert state0.damage[0] > (0.0 if cap else 0.3)


def dissipated(sigma, path, state, law, length):
    """L [int s . d eps - 0.5 s . eps at the end] (trapezoid) per area [J/m^2] (docs/model.md 4.8)."""
    work = np.sum(0.5 * (sigma[1:] + sigma[:-1]) * np.diff(path, axis=0))
    return length * (work - 0.5 * np.sum((1 - state.damage[0]) * law.elastic_stiffness()
                                         * path[-1] ** 2))


@pytest.mark.parametrize("m", [2.0, 1.0])
@pytest.mark.parametrize("rate", [1e-3, 10.0, 160.0])
def test_dissipated_energy_in_tension_is_dif_to_the_m_times_Gt(m, rate):
    """Pure tension at a constant rate to failure dissipates DIF^m G_t (l_t x DIF^(m - 2)), for the
    default m = 2 and for m = 1 (within 1 %)."""
    law = DamageLaw.from_macro(**MATERIAL_DEFAULTS, rate_law=ModelCodeRate(dif_energy_exponent=m))
    length = 0.01
    dif = float(RATE.dif_tension(rate))
    K_t = 2 * law.E0 / (law.l_t * dif ** (m - 2) / length - 1)
    peak = dif * EPS0
    strains = np.concatenate([np.linspace(0, peak, 11),
                              peak + np.linspace(0, 12 * dif * law.ft / K_t, 6001)[1:]])
    s, path, state = constant_rate(law, direction(math.pi / 2), rate, strains, length)
    assert state.damage[0] > 0.999 and s[:, 0].max() == pytest.approx(dif * law.ft, rel=1e-9)
    analytic = length * (dif * law.ft) ** 2 * (1 / (2 * law.E0) + 1 / K_t)
    assert analytic == pytest.approx(dif ** m * law.Gt, rel=1e-9)
    assert dissipated(s, path, state, law, length) == pytest.approx(dif ** m * law.Gt, rel=1e-2)


def test_the_rate_is_frozen_when_damage_starts():
    """A facet damaged fast keeps its onset rate: unloading at any speed adds no damage and slow
    reloading follows the fast boundary, DIF s_static(eps / DIF)."""
    consts = LAW.facet_constants(np.array([0.01]))
    dif = float(RATE.dif_tension(100.0))
    state = LAW.initial_state(1)
    up = np.linspace(0, 3, 31)[1:] * dif * EPS0
    for a, b in zip(np.concatenate([[0.0], up[:-1]]), up):
        _, state = LAW.stress(np.array([[b, 0, 0]]), state, consts, (b - a) / 100.0)
    damaged = state.damage[0]
    assert damaged > 0 and state.rate[0] == pytest.approx(100.0)
    for eps, dt in ((1.5 * dif * EPS0, 1e-9), (0.2 * dif * EPS0, 1e3)):     # unload fast, slowly
        _, state = LAW.stress(np.array([[eps, 0, 0]]), state, consts, dt)
        assert state.damage[0] == damaged and state.rate[0] == pytest.approx(100.0)
    s, state = LAW.stress(np.array([[6 * dif * EPS0, 0, 0]]), state, consts, 1e3)   # slow reload
    s0, _ = STATIC.stress(np.array([[6 * EPS0, 0, 0]]), STATIC.initial_state(1), consts)
    assert s[0, 0] == pytest.approx(dif * s0[0, 0], rel=1e-12)


def test_the_rate_of_an_undamaged_facet_is_that_of_its_strain_vector():
    """||eps - eps_old||_eq / dt: a shear strain turning round has a rate; the rate is
    committed only with the damage it started."""
    consts = LAW.facet_constants(np.array([0.01]))
    e = 0.9 * STATIC.fs / (STATIC.alpha * STATIC.E0)            # below the shear strength
    state = LAW.initial_state(1)
    _, state = LAW.stress(np.array([[0.0, e, 0.0]]), state, consts, 1.0)
    turned = np.array([[0.0, 0.0, 1.2 * e]])                       # 8 % past f_s (static)
    assert STATIC.stress(turned, STATIC.initial_state(1), consts)[1].damage[0] > 0
    distance = math.sqrt(STATIC.alpha * ((1.2 * e) ** 2 + e ** 2))
    _, fast = LAW.stress(turned, state, consts, distance / 1.0)     # 1 1/s: DIF 1.28 > 1.08
    assert fast.damage[0] == 0 and fast.rate[0] == 0               # undamaged: nothing committed
    _, slow = LAW.stress(turned, state, consts, distance / 5e-7)    # below 1e-6 1/s: DIF 1
    assert slow.damage[0] > 0 and slow.rate[0] == pytest.approx(5e-7, rel=1e-12)


# --- quasi-static rates, the oracle, snap-back ---------------------------------------------------------

def random_paths(n_steps, m, seed):
    rng = np.random.default_rng(seed)
    scale = EPS0 * np.array([1.0, 1.0 / math.sqrt(STATIC.alpha), 1.0 / math.sqrt(STATIC.alpha)])
    steps = 0.5 * rng.normal(size=(m, 3)) * scale + rng.normal(size=(n_steps, m, 3)) * scale
    return np.cumsum(steps, axis=0), rng.uniform(2e-3, 20e-3, m)


def test_at_and_below_the_reference_rates_the_law_is_todays_exactly():
    """Rates <= 1e-6 1/s (and 30e-6 1/s in compression): DIF 1, the static law bit for bit."""
    path, lengths = random_paths(60, 3000, seed=4)
    consts = STATIC.facet_constants(lengths)
    state0, state = STATIC.initial_state(3000), LAW.initial_state(3000)
    assert isinstance(state0, FacetState) and isinstance(state, RateFacetState)
    step = np.abs(np.diff(path, axis=0, prepend=0)).max() * 10
    for eps in path:
        s0, state0 = STATIC.stress(eps, state0, consts)
        s, state = LAW.stress(eps, state, consts, step / 1e-6)       # rates < 1e-6 1/s
        assert np.array_equal(s, s0) and np.array_equal(state.damage, state0.damage)
        assert np.array_equal(state.eps_n_max, state0.eps_n_max)
    assert np.mean(state.damage > 0.5) > 0.2 and np.all(state.rate <= 1e-6)


@pytest.mark.parametrize("m", [2.0, 1.0])
def test_compiled_rate_core_equals_the_numpy_reference(m):
    """Random strain paths with random step lengths (rates 1e-4 to 1e4 1/s): every regime, onset,
    the frozen rate; the compiled core and the independent numpy law agree (1e-12), also per
    facet material (an elastic zone)."""
    law = DamageLaw.from_macro(**MATERIAL_DEFAULTS, rate_law=ModelCodeRate(dif_energy_exponent=m))
    path, lengths = random_paths(80, 4000, seed=5)
    consts = law.facet_constants(lengths)
    rng = np.random.default_rng(6)
    state = state_nb = law.initial_state(4000)
    for eps in path:
        dt = 10 ** rng.uniform(-4, 4) * EPS0
        sigma, trial = law.stress_reference(eps, state, consts, dt)
        sigma_nb, trial_nb = law.stress(eps, state_nb, consts, dt)
        for a, b in zip(trial_nb, trial):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)
        assert np.all(np.abs(sigma_nb - sigma) <= 1e-12 * np.abs(eps) * law.elastic_stiffness())
        assert np.all(trial.damage >= state.damage)
        state, state_nb = trial, trial_nb
    damaged = state.damage > 0
    assert np.mean(state.damage > 0.5) > 0.2 and np.ptp(np.log10(state.rate[damaged])) > 4
    mesh = regular_mesh((4, 3, 3), 0.01, jitter=0.2, seed=3)      # L < 21 mm for m = 1
    materials = Materials((law, ElasticLaw(law.E0, law.alpha, law.rho)),
                          np.arange(mesh.n_facets) % 2, np.full(mesh.n_particles, law.rho), {})
    assert materials.rate_dependent
    consts = materials.facet_constants(mesh.facet_length)
    eps = path[10, :mesh.n_facets]
    s_nb, t_nb = materials.stress(eps, materials.initial_state(mesh.n_facets), consts, 1e-6)
    s, t = materials.stress_reference(eps, materials.initial_state(mesh.n_facets), consts, 1e-6)
    np.testing.assert_allclose(s_nb, s, rtol=1e-12, atol=1e-3)
    for a, b in zip(t_nb, t):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)


def test_a_rate_law_that_would_snap_back_is_refused():
    """m < 2 shortens l_t and l_s by DIF^(m - 2): facets longer than the shortened l_s at the
    largest DIF (that of dif_rate_max) are refused before any work, as the static law refuses."""
    law = DamageLaw.from_macro(**MATERIAL_DEFAULTS, rate_law=ModelCodeRate(dif_energy_exponent=0))
    limit = STATIC.l_s / float(RATE.dif_tension(300.0)) ** 2           # 8.9 mm
    law.facet_constants(np.array([0.5 * limit]))       # (K_t > K_s up to 5.1 mm, linear in scale)
    with pytest.raises(ValueError, match=r"1 of 2 facets would snap back .* largest DIF 4\.15"):
        law.facet_constants(np.array([0.5 * limit, 1.05 * limit]))
    LAW.facet_constants(np.array([0.03]))                   # m = 2: no limit of its own


# --- the option and its record -----------------------------------------------------------------------

def test_parameters_record_and_round_trip():
    record = LAW.parameters()
    assert record["rate_law"]["law"] == "model-code" and record["rate_law"]["dif_t_exp"] == 0.018
    assert "rate_law" not in STATIC.parameters()               # the record of today's law
    back = DamageLaw.from_dict(json.loads(json.dumps(record)))
    assert back == LAW and DamageLaw.from_dict(STATIC.parameters()) == STATIC
    assert set(RATE_PARAMETERS) == {f for f in ModelCodeRate().parameters() if f.startswith("dif_")}


def test_make_law_and_the_option_values():
    material = dict(MATERIAL_DEFAULTS, dif_t_exp=0.02, dif_rate_max=200.0)
    law = make_law(material, rate_law="model-code")
    assert law.rate_law == ModelCodeRate(dif_t_exp=0.02, dif_rate_max=200.0)
    assert make_law(MATERIAL_DEFAULTS).rate_law is None
    with pytest.raises(ValueError, match="dif_t_exp.*need --rate-law model-code"):
        make_law(material)
    with pytest.raises(ValueError, match="--elastic facets have no strength"):
        make_law(MATERIAL_DEFAULTS, elastic=True, rate_law="model-code")
    with pytest.raises(ValueError, match="dif_c_switch must exceed dif_c_ref"):
        make_rate_law("model-code", {"dif_c_switch": 1e-6})
    assert rc.case_values({})["rate_law"] == "none"
    with pytest.raises(rc.BadInput, match="--rate-law must be one of none, model-code"):
        rc.case_values({"rate_law": "cusatis"})


def _run(*args, timeout=900):
    proc = subprocess.run(["/usr/bin/python3", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)
    return proc.returncode, proc.stdout + proc.stderr


SMALL = ("--specimen", "lspecimen", "--set", "scale=0.4", "--lmin", "0.01", "--seed", "1")


def test_bad_rate_law_options_exit_2_naming_the_option(tmp_path):
    for args, message in ((["--rate-law", "fast"], "--rate-law: invalid choice"),
                          (["--set", "dif_t_exp=0.02"], "need --rate-law model-code"),
                          (["--rate-law", "model-code", "--set", "dif_t_ref=-1"],
                           "dif_t_ref must be a finite number > 0")):
        code, out = _run("-m", "lattice_ref", "run", *SMALL, "--out", str(tmp_path / "x"), *args)
        assert code == 2 and message in out, out
        assert not (tmp_path / "x").exists()


# --- the engines --------------------------------------------------------------------------------------

def _files(folder):
    out = {}
    for name in ("response.csv", "facets.npz", "crack.vtp"):
        with open(os.path.join(folder, name), "rb") as f:
            out[name] = f.read()
    run = json.load(open(os.path.join(folder, "run.json")))
    return out, run


@pytest.mark.yade
@pytest.mark.parametrize("engine", ["yade", "lattice_ref"])
def test_option_off_and_a_dif_of_one_change_nothing(tmp_path, engine):
    """--rate-law none is the option absent, bit for bit (files and run.json but its command and
    timings); and the rate law with every DIF 1 (reference rates above any rate) runs the rate
    path to the same bits: the rate path adds nothing where the DIF is 1."""
    script = (["yade_scripts/lspecimen.py"] if engine == "yade"
              else ["-m", "lattice_ref", "run", "--no-figures", "--dt", "1.5e-6"])
    base = [*script, *SMALL, "--rate", "2.4", "--u-end", "2e-4"]
    variants = {"absent": [], "none": ["--rate-law", "none"],
                "one": ["--rate-law", "model-code", "--set", "dif_t_ref=1e6", "--set",
                        "dif_c_ref=1e6", "--set", "dif_t_switch=2e6", "--set", "dif_c_switch=2e6",
                        "--set", "dif_rate_max=2e6"]}
    results = {}
    for name, extra in variants.items():
        code, out = _run(*base, *extra, "--out", str(tmp_path / name))
        assert code == 0, out
        results[name] = _files(tmp_path / name)
    drop = ("command", "wall_s", "solve_s", "timing_per_step_s", "linear_solver", "build_s",
            "look", "versions", "material", "law", "materials", "rate_law", "rate_law_onset")
    for name in ("none", "one"):
        assert results[name][0] == results["absent"][0], name
    a, b, c = ({k: v for k, v in r[1].items() if k not in drop} for r in results.values())
    assert a == b and a == c
    assert results["none"][1]["law"] == results["absent"][1]["law"]
    assert "rate_law" not in results["absent"][1] and "rate_law" not in results["none"][1]
    one = results["one"][1]
    assert one["rate_law"]["law"] == "model-code" and one["rate_law_onset"]["damaged_facets"] > 100
    assert one["rate_law_onset"]["dif_tension"]["max"] == 1.0


FAST = (*SMALL, "--rate", "2.4", "--u-end", "4e-4")      # the small L at 2.4 m/s to 0.4 mm


def _yade(tmp_path, name, safety, *extra):
    """YADE on ``FAST``, step ``safety`` dt_crit: the quick study's cross-check run
    (verification/study-quick.yaml, group crosscheck) with ``extra``: its folder."""
    ya = tmp_path / f"yade_{name}"
    code, out = _run("yade_scripts/lspecimen.py", *FAST, *extra, "--dt-safety", str(safety),
                     "--out", str(ya))
    assert code == 0, out
    return ya


def _pair(tmp_path, name, safety, *extra):
    """YADE (``_yade``) and lattice_ref at YADE's dt on the same case: their results."""
    from lattice_ref.results import read_results
    ya, lr = _yade(tmp_path, name, safety, *extra), tmp_path / f"lr_{name}"
    dt = json.load(open(ya / "run.json"))["dt_s"]
    code, out = _run("-m", "lattice_ref", "run", *FAST, *extra, "--dt", repr(dt), "--no-figures",
                     "--out", str(lr))
    assert code == 0, out
    return read_results(str(ya)), read_results(str(lr))


@pytest.mark.yade
@pytest.mark.slow
def test_engines_agree_with_the_rate_law(tmp_path):
    """The cross-check of tests/test_crosscheck.py with --rate-law model-code and its tolerances:
    at the finer step the load histories within 2 % (relative L2) and the peaks within 2 %,
    halving dt cuts the difference by 0.6 or more, the cracked facets' Jaccard index >= 0.95, the
    dissipated energies within 0.5 %, the onset rates alike; and the law raises the peak over the
    rate-independent one. The steps are 0.4 and 0.2 dt_crit (the cross-check's 0.8 and 0.4 one
    level finer): a facet's rate is that of one step, whose difference between the integrators
    is O(dt) (5-95 % of the per-facet onset-rate ratios 0.72-1.40 at 0.4 dt_crit, 0.87-1.15 at
    0.2), so the set of facets past D = 0.5 agrees to 0.92 at 0.4 dt_crit, 0.97 at 0.2 (0.97 at
    0.4 without the law)."""
    from lattice_ref.results import read_results
    from verification.analysis.compare import compare_histories
    law = ("--rate-law", "model-code")
    coarse = compare_histories(*(r["response"] for r in _pair(tmp_path, "c", 0.4, *law)),
                               "force_N", "time_s")
    a, b = _pair(tmp_path, "f", 0.2, *law)
    fine = compare_histories(a["response"], b["response"], "force_N", "time_s")
    ca, cb = a["facets"]["damage"] > 0.5, b["facets"]["damage"] > 0.5
    jaccard = (ca & cb).sum() / (ca | cb).sum()
    da, db = (r["response"]["dissipated_J"].iloc[-1] for r in (a, b))
    ra, rb = (r["run"]["rate_law_onset"]["rate_1_s"]["p50"] for r in (a, b))
    off = read_results(str(_yade(tmp_path, "off", 0.2)))
    print(f"\nrate law: rel L2 {coarse['rel_l2_diff']:.4f} -> {fine['rel_l2_diff']:.4f}, peak "
          f"{fine['peak_rel_diff']:+.4f}; {ca.sum()} / {cb.sum()} cracked, Jaccard {jaccard:.3f}; "
          f"dissipated {da / db - 1:+.3%}; onset rates p50 {ra:.4g} / {rb:.4g} 1/s; peak "
          f"{a['run']['peak_force_N']:.1f} N, without the law {off['run']['peak_force_N']:.1f} N")
    assert fine["rel_l2_diff"] < 0.02 and abs(fine["peak_rel_diff"]) < 0.02
    assert fine["rel_l2_diff"] < 0.6 * coarse["rel_l2_diff"]
    assert cb.sum() > 100 and jaccard >= 0.95
    assert da / db - 1 == pytest.approx(0, abs=5e-3)
    assert ra / rb - 1 == pytest.approx(0, abs=0.05)
    assert a["run"]["peak_force_N"] > 1.03 * off["run"]["peak_force_N"]


@pytest.mark.yade
@pytest.mark.slow
def test_quasi_static_engines_agree_with_the_rate_law(tmp_path):
    """0.25 mm/s with the law on: YADE's mass-scaled run takes its rates in the true time (its
    step times the time scale), so its peak is lattice_ref's static one within 1 % (the
    cross-check's tolerance), and the law's onset rates are those of the true loading. The runs
    end at 0.15 mm, twice the peak's displacement (0.076 mm): the peaks are those of runs to
    0.4 mm bit for bit, at 45 % of the cost."""
    from lattice_ref.results import read_results
    runs = {}
    for engine, script in (("yade", ["yade_scripts/lspecimen.py"]),
                           ("lr", ["-m", "lattice_ref", "run", "--no-figures"])):
        out = tmp_path / engine
        code, text = _run(*script, *SMALL, "--rate", "2.5e-4", "--u-end", "1.5e-4", "--rate-law",
                          "model-code", "--out", str(out))
        assert code == 0, text
        runs[engine] = read_results(str(out))["run"]
    pa, pb = runs["yade"]["peak_force_N"], runs["lr"]["peak_force_N"]
    print(f"\nquasi-static with the rate law: YADE {pa:.2f} N, lattice_ref {pb:.2f} N "
          f"({pa / pb - 1:+.3%}); onset rates p50 {runs['yade']['rate_law_onset']['rate_1_s']}")
    assert abs(pa / pb - 1) <= 0.01
    ra, rb = (runs[e]["rate_law_onset"]["rate_1_s"]["p50"] for e in ("yade", "lr"))
    assert 0.5 < ra / rb < 2 and rb < 1e-2
