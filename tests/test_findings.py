# SPDX-License-Identifier: GPL-2.0-or-later
"""The paper's findings (verification/findings.py) on hand-made measures tables that should PASS,
FAIL and be NOT COMPARABLE."""
import os

import numpy as np
import pandas as pd
import pytest

from verification.analysis import findings as fd
from verification.analysis.catalogue import (FAIL, FINDINGS, MISSING_EXPERIMENT, MISSING_RUNS,
                                             NOT_COMPARABLE, NOT_PLANNED, PASS)
from verification.analysis.findings.readings import PAPER_RATES_M_S, REGAIN_RATE_M_S
from verification.analysis.findings.remedies import REMEDIES
from verification.experiments import COLUMNS, OZBOLT_SERIES, read_experiments

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = [p for p in (os.path.join(ROOT, "..", "shared", "paper"), "/work/shared/paper")
         if os.path.exists(os.path.join(p, "kveton-elias-strain-rates-parametric-study.txt"))]

RATES = PAPER_RATES_M_S
PEAK = dict(zip(RATES, (10e3, 12e3, 15e3, 20e3, 24e3, 35e3)))
# percent change of the peak for x1.5, as the paper describes it
CHANGE = {"E": dict.fromkeys(RATES, 15.0),
          "ft": dict(zip(RATES, (20.0, 0.5, 1.0, 8.0, 9.0, 10.0))),
          "Gt": dict(zip(RATES, (12.0, 0.3, 0.8, 6.0, 7.0, 8.0))),
          "rho": dict(zip(RATES, (0.1, 10.0, 15.0, 18.0, 20.0, 22.0)))}
ELASTIC = {0.1: 1.01, 1.0: 1.3, 2.4: 1.3}              # elastic first peak / inelastic peak
DIRECTION = dict(zip(RATES, (5.0, 30.0, 50.0, 60.0, 70.0, 75.0)))
BRANCHES = dict(zip(RATES, (1, 1, 1, 2, 2, 3)))
SHARE = dict(zip(RATES, (0.01, 0.02, 0.05, 0.15, 0.2, 0.3)))
SIZE = {0.0075: 0.9, 0.03: 1.1}                           # peak / reference at 2.4 m/s
SEEDS = (1, 2, 3)
# remedies (group "remedy"): loading-area share, peak / reference, and the changes under a remedy
REMEDY_SHARE = dict(zip(RATES, (0.0, 0.0, 0.01, 0.01, 0.02, 0.02)))
REMEDY_PEAK = dict(zip(RATES, (1.005, 1.0, 1.02, 1.05, 1.1, 1.2)))
REMEDY_CHANGE = {"ft": {1.0: 0.5, 2.4: 0.8}, "Gt": {1.0: 0.3, 2.4: -0.6}}


def _run(engine, group, rate, seed, peak, **tags):
    row = {"id": f"{engine}-{group}-{rate:g}-{seed}-{tags.get('variant', 'reference')}-"
                 f"{tags.get('l_min_m', 0.015)}", "group": group, "engine": engine,
           "specimen": "lspecimen", "rate_m_s": rate, "seed": seed, "l_min_m": 0.015,
           "elastic": False, "variant": "reference", "parameter": None, "factor": 1.0,
           "ramp_t0_s": 0.0, "peak_force_N": peak, "disp_at_peak_m": 1e-4 * rate ** 0.1,
           "time_at_peak_s": 1e-4 / rate, "first_peak_force_N": peak, "crack_direction_deg": np.nan,
           "crack_branches": np.nan, "loading_area_share": np.nan, "n_damaged_final": 100}
    row.update(tags)
    row["folder"] = "/results/" + row["id"]
    return row


def _remedy_runs(engine, rate, seed, p0, share, ratio, change):
    """One seed's remedy runs at a rate: each remedy alone and, where ``change`` has the rate,
    with ft or Gt x1.5; ``share``/``ratio``/``change`` keyed by remedy first."""
    rows = []
    for remedy in REMEDIES:
        p = p0 * ratio.get((remedy, rate), REMEDY_PEAK[rate])
        rows.append(_run(engine, REMEDIES[remedy], rate, seed, p, variant=remedy, remedy=remedy,
                         loading_area_share=share.get((remedy, rate), REMEDY_SHARE[rate])))
        for parameter, by_rate in REMEDY_CHANGE.items():
            if rate in by_rate:
                c = change.get((remedy, parameter, rate), by_rate[rate]) + 0.1 * (seed - 2)
                rows.append(_run(engine, REMEDIES[remedy], rate, seed, p * (1 + c / 100),
                                 variant=f"{remedy} + {parameter} x1.5", remedy=remedy,
                                 parameter=parameter, factor=1.5))
    return rows


def study(engine="yade", change=None, elastic=None, direction=None, branches=None, share=None,
          size=None, peak=None, drop=(), remedy_share=None, remedy_peak=None, remedy_change=None):
    """A measures table that agrees with every finding; the arguments override the paper-like
    values ({rate: value} dicts, change: {parameter: {rate: %}}; remedy_share and remedy_peak
    {(remedy, rate): value}, remedy_change {(remedy, parameter, rate): %}); ``drop``: groups
    left out."""
    change = {p: {**CHANGE[p], **(change or {}).get(p, {})} for p in CHANGE}
    elastic, peak = {**ELASTIC, **(elastic or {})}, {**PEAK, **(peak or {})}
    direction, branches = {**DIRECTION, **(direction or {})}, {**BRANCHES, **(branches or {})}
    share, size = {**SHARE, **(share or {})}, {**SIZE, **(size or {})}
    rows = []
    for seed in SEEDS:
        jitter = 1 + 0.01 * (seed - 2)
        for rate in RATES:
            p0 = peak[rate] * jitter
            rows.append(_run(engine, "rate_series", rate, seed, p0,
                             crack_direction_deg=direction[rate] + seed - 2,
                             crack_branches=branches[rate], loading_area_share=share[rate]))
            for parameter, by_rate in change.items():
                rows.append(_run(engine, "parametric", rate, seed,
                                 p0 * (1 + (by_rate[rate] + 0.1 * (seed - 2)) / 100),
                                 variant=f"{parameter} x1.5", parameter=parameter, factor=1.5))
            first = p0 * elastic[rate] if rate in elastic else np.nan
            rows.append(_run(engine, "elastic", rate, seed, 3 * p0, elastic=True,
                             first_peak_force_N=first))
            rows += _remedy_runs(engine, rate, seed, p0, remedy_share or {}, remedy_peak or {},
                                 remedy_change or {})
        for l_min, ratio in size.items():
            rows.append(_run(engine, "particle_size", 2.4, seed, peak[2.4] * jitter * ratio,
                             l_min_m=l_min))
    table = pd.DataFrame(rows)
    return table[~table["group"].isin(drop)].reset_index(drop=True)


def _status(table, experiments=None):
    result = fd.check_all(table, experiments)
    return dict(zip(result["finding"], result["status"])), result


def _name(prefix):
    hits = [f.name for f in FINDINGS.values() if f.name.startswith(prefix)]
    assert len(hits) == 1, prefix
    return hits[0]


def test_paper_like_study_passes():
    status, result = _status(study())
    experimental = {_name("quasi-static: model"), _name("model over")}
    for name, s in status.items():
        assert s == (NOT_COMPARABLE if name in experimental else PASS), (name, result)
    assert "not available" in result.set_index("finding").loc[_name("model over"), "evidence"]
    assert len(result) == len(FINDINGS) and (result["engine"] == "yade").all()


@pytest.mark.parametrize("prefix, kwargs", [
    ("peak grows", dict(peak={0.74: 14e3})),
    ("quasi-static: no effect", dict(change={"rho": {0.25e-3: 1.5}})),
    ("quasi-static: E0", dict(change={"Gt": {0.25e-3: 3.0}})),
    ("increased rates", dict(change={"ft": {0.35: 2.5}})),
    ("increased rates", dict(change={"rho": {0.1: 4.0}})),
    ("rates >= 0.74", dict(change={"Gt": {1.0: 3.0}})),
    ("rates >= 0.74", dict(share={2.4: 0.05})),
    ("E0 strongly", dict(change={"E": {0.35: 8.0}})),
    ("0.1 m/s", dict(elastic={0.1: 1.08})),
    ("0.1 m/s", dict(elastic={0.1: np.nan})),
    ("1.0 and 2.4", dict(elastic={2.4: 1.03})),
    ("quasi-static crack", dict(direction={0.25e-3: 30.0})),
    ("crack turns", dict(direction={r: 10.0 for r in RATES})),
    ("crack branches", dict(branches={2.4: 1})),
    ("finer mesh", dict(size={0.0075: 1.02})),
    ("platen: no cracking", dict(remedy_share={("platen", 0.74): 0.06})),
    ("elastic zone: no cracking", dict(remedy_share={("elastic zone", 2.4): 0.3})),
    ("platen: quasi-static", dict(remedy_peak={("platen", 0.25e-3): 0.97})),
    ("elastic zone: quasi-static", dict(remedy_peak={("elastic zone", 0.25e-3): 1.025})),
    ("platen: ft and Gt", dict(remedy_change={("platen", "Gt", 1.0): -2.5})),
    ("elastic zone: ft and Gt", dict(remedy_change={("elastic zone", "ft", 2.4): 6.0})),
])
def test_each_finding_can_fail(prefix, kwargs):
    status, result = _status(study(**kwargs))
    assert status[_name(prefix)] == FAIL, result.set_index("finding").loc[_name(prefix)].to_dict()
    assert not {n: s for n, s in status.items() if n != _name(prefix) and s == FAIL}


@pytest.mark.parametrize("prefix, drop, missing", [
    ("quasi-static: no effect", ("parametric",), "rho x1.5 at 0.00025 m/s"),
    ("E0 strongly", ("parametric",), "E x1.5 at 2.4 m/s"),
    ("0.1 m/s", ("elastic",), "elastic and inelastic runs at 0.1 m/s"),
    ("1.0 and 2.4", ("elastic",), "at 2.4 m/s"),
    ("finer mesh", ("particle_size",), "finer and a coarser particle-size run with the reference "
                                       "at a rate >= 0.74 m/s"),
    ("peak grows", ("rate_series",), "rate series"),
    ("crack branches", ("rate_series",), "crack measures at the quasi-static rate"),
    ("platen: no cracking", ("remedy",), "platen runs at rates >= 0.74 m/s"),
    ("elastic zone: quasi-static", ("remedy",), "quasi-static elastic zone runs"),
    ("platen: ft and Gt", ("remedy",), "platen runs with ft or Gt x1.5 at 1 or 2.4 m/s"),
])
def test_not_comparable_names_what_is_missing(prefix, drop, missing):
    status, result = _status(study(drop=drop))
    row = result.set_index("finding").loc[_name(prefix)]
    assert row["status"] == NOT_COMPARABLE and missing in row["evidence"], row.to_dict()


def test_missing_loading_area_share_is_not_comparable():
    status, result = _status(study(share={1.0: np.nan}))
    row = result.set_index("finding").loc[_name("rates >= 0.74")]
    assert row["status"] == NOT_COMPARABLE and "dissipated_J" in row["evidence"]
    status, _ = _status(study(share={1.0: np.nan}, change={"ft": {2.4: 1.0}}))
    assert status[_name("rates >= 0.74")] == FAIL       # the parameter part fails anyway


def test_experiment_findings_with_user_numbers(tmp_path):
    def experiments(values):
        path = tmp_path / "exp.csv"
        path.write_text(",".join(COLUMNS) + "\n" + "".join(
            f"{OZBOLT_SERIES},lab,{r},{v},,,,table,\n" for r, v in values.items()))
        return read_experiments(extra=str(path))
    mean = {r: PEAK[r] for r in RATES}                       # seed jitter averages out
    good = experiments({0.25e-3: 1.05 * mean[0.25e-3], 0.35: 0.9 * mean[0.35],
                        0.74: 0.9 * mean[0.74], 1.0: 1.1 * mean[1.0], 2.4: 1.2 * mean[2.4]})
    status, result = _status(study(), good)
    assert status[_name("quasi-static: model")] == PASS
    assert status[_name("model over")] == PASS
    qs = result.set_index("finding").loc[_name("quasi-static: model"), "evidence"]
    assert "model / experiment 0.95" in qs
    bad = experiments({0.25e-3: 1.2 * mean[0.25e-3], 0.35: 1.1 * mean[0.35],
                       0.74: 0.9 * mean[0.74], 1.0: 1.1 * mean[1.0], 2.4: 1.2 * mean[2.4]})
    status, _ = _status(study(), bad)
    assert status[_name("quasi-static: model")] == FAIL and status[_name("model over")] == FAIL


def test_two_engines_are_checked_separately():
    both = pd.concat([study("yade"), study("lattice_ref", change={"rho": {0.25e-3: 3.0}})])
    result = fd.check_all(both)
    rho = result[result["finding"] == _name("quasi-static: no effect")].set_index("engine")["status"]
    assert rho.to_dict() == {"yade": PASS, "lattice_ref": FAIL}


def test_evidence_carries_the_numbers():
    _, result = _status(study(change={"rho": {0.25e-3: 0.4}}))
    evidence = result.set_index("finding").loc[_name("quasi-static: no effect"), "evidence"]
    assert "rho +0.4 ± 0.1 % (n 3)" in evidence


def test_untagged_table_is_not_comparable():
    """A table of runs without study tags (the old summary table) compares nothing."""
    table = pd.DataFrame({"engine": ["yade"], "rate_m_s": [2.4], "peak_force_N": [1e4],
                          "folder": ["x"], "specimen": ["lspecimen"], "seed": [1], "l_min_m": [0.015]})
    result = fd.check_all(table)
    assert (result["status"] == NOT_COMPARABLE).all()


@pytest.mark.skipif(not PAPER, reason="the paper's text is not on this machine")
def test_quotes_are_verbatim():
    text = open(os.path.join(PAPER[0], "kveton-elias-strain-rates-parametric-study.txt"),
                encoding="utf-8").read()
    for finding in FINDINGS.values():
        for fragment in finding.quote:
            assert fragment in text, (finding.name, fragment)


def test_not_comparable_says_whether_runs_or_experimental_data_are_missing():
    """The Ožbolt et al. rows are empty by design: those findings lack experimental data (also
    where runs lack: runs cannot make them comparable); a finding whose runs are missing says
    runs; an engine the study runs none of a finding's groups with: not planned."""
    table = study()
    table = table[~((table["group"] == "elastic") & (table["rate_m_s"] == 0.1))]
    _, result = _status(table)
    by = result.set_index("finding")
    assert by.loc[_name("quasi-static: model"), "missing"] == MISSING_EXPERIMENT
    assert by.loc[_name("model over"), "missing"] == MISSING_EXPERIMENT
    assert by.loc[_name("0.1 m/s"), "missing"] == MISSING_RUNS
    assert (by.loc[by["status"] != NOT_COMPARABLE, "missing"] == "").all()
    _, result = _status(study(drop=("rate_series",)))
    row = result.set_index("finding").loc[_name("model over")]
    assert row["missing"] == MISSING_EXPERIMENT and "also missing runs: model peak" in row["evidence"]
    both = pd.concat([study("yade"), study("lattice_ref", drop=("parametric", "particle_size"))])
    result = fd.check_all(both, planned=both)
    rows = result[result["engine"] == "lattice_ref"].set_index("finding")
    assert rows.loc[_name("E0 strongly"), "missing"] == NOT_PLANNED
    assert "no lattice_ref runs in parametric" in rows.loc[_name("E0 strongly"), "evidence"]
    assert rows.loc[_name("finer mesh"), "missing"] == NOT_PLANNED
    assert rows.loc[_name("peak grows"), "status"] == PASS


def test_a_remedy_planned_for_one_finding_has_the_others_not_planned():
    """The rate law's cross-check: lattice_ref runs the law at the fast rates only, so its
    quasi-static and ft, Gt findings are not planned for it (not missing runs), while the share
    is judged; a planned run that is not done yet is missing runs."""
    lattice = study("lattice_ref", drop=("parametric", "particle_size"))
    under_law = lattice["remedy"] == "rate law"
    fast_law = under_law & (lattice["rate_m_s"] >= REGAIN_RATE_M_S) & lattice["parameter"].isna()
    lattice = lattice[~under_law | fast_law]
    both = pd.concat([study("yade"), lattice])
    rows = fd.check_all(both, planned=both)
    rows = rows[rows["engine"] == "lattice_ref"].set_index("finding")
    for prefix in ("rate law: quasi-static", "rate law: ft and Gt"):
        assert rows.loc[_name(prefix), "missing"] == NOT_PLANNED, prefix
        assert "that it reads" in rows.loc[_name(prefix), "evidence"]
    assert rows.loc[_name("rate law: no cracking"), "status"] in (PASS, FAIL)
    assert rows.loc[_name("platen: no cracking"), "status"] in (PASS, FAIL)
    quasi_static_law = study("lattice_ref").query("remedy == 'rate law' and rate_m_s < 0.01")
    planned = pd.concat([both, quasi_static_law])
    rows = fd.check_all(both, planned=planned).set_index(["finding", "engine"])
    assert rows.loc[(_name("rate law: quasi-static"), "lattice_ref"), "missing"] == MISSING_RUNS

def test_remedy_findings_read_their_own_reference():
    """Under a remedy, ft's change is measured against the remedy alone (same seed), not against
    the plain reference: a remedy that raises every high-rate peak by 20 % still has ft's change
    at 0.8 %; the evidence gives the loading-area share without a remedy beside it."""
    _, result = _status(study())
    by = result.set_index("finding")
    assert "ft +0.8 ± 0.1 % (n 3) (without a remedy +10.0 %)" in by.loc[_name("platen: ft"), "evidence"]
    assert "2.4 m/s: 2.0% (n 3; without a remedy 30.0%)" in by.loc[_name("platen: no cracking"), "evidence"]
    assert "+0.50 %" in by.loc[_name("elastic zone: quasi-static"), "evidence"]


def test_regain_evidence_says_where_the_cracking_starts():
    """The crack origins (measures.crack_origin) are evidence beside the reading, not part of it:
    the status is the same with and without them."""
    table = study()
    fast = table["rate_m_s"] >= REGAIN_RATE_M_S
    table = table.assign(crack_origin_corner_m=np.where(fast, 0.2, 0.005),
                         crack_origin_strip_m=np.where(fast, 0.01, 0.2))
    status, result = _status(table)
    name = _name("rates >= 0.74")
    evidence = result.set_index("finding").loc[name, "evidence"]
    assert "starts at the corner, not under the load: 0.00025 m/s 3 of 3" in evidence
    assert "0.74 m/s 0 of 3" in evidence and "2.4 m/s 0 of 3" in evidence
    assert status[name] == _status(study())[0][name]


def test_elastic_evidence_gives_the_inelastic_first_peak():
    """Where the inelastic maximum comes after an inertial first peak that the elastic run
    shares, the reading (elastic first peak against the inelastic maximum) still fails, and the
    evidence gives the inelastic first peak beside it."""
    table = study(elastic={0.1: 1 / 1.1})
    slow = (table["group"] == "rate_series") & (table["rate_m_s"] == 0.1)
    table.loc[slow, "first_peak_force_N"] = table.loc[slow, "peak_force_N"] / 1.1
    status, result = _status(table)
    name = _name("0.1 m/s")
    assert status[name] == FAIL
    evidence = result.set_index("finding").loc[name, "evidence"]
    assert "inelastic peak" in evidence and "-9.1%" in evidence
    assert "inelastic first peak" in evidence and "elastic +0.0% of it" in evidence


def test_branching_is_counted_from_the_quasi_static_rate():
    """Without the quasi-static runs, branching is not judged on the dynamic rates alone (their
    slowest may branch as much as the fastest: judged from 0.1 m/s this study would fail)."""
    table = study(branches={0.1: 3, 0.35: 3, 0.74: 3})
    assert _status(table)[0][_name("crack branches")] == PASS
    dynamic = table[~((table["group"] == "rate_series") & (table["rate_m_s"] < 0.01))]
    status, result = _status(dynamic)
    row = result.set_index("finding").loc[_name("crack branches")]
    assert row["status"] == NOT_COMPARABLE and "quasi-static rate" in row["evidence"]


def test_particle_size_is_judged_where_the_loading_area_cracks():
    """At a slow rate the crack is localized (the crack band: no mesh dependence expected), so a
    finer mesh's higher peak there is shown, not judged; at 2.4 m/s it is judged."""
    table = study()
    slow = [_run("yade", "particle_size", 0.1, seed, PEAK[0.1] * (1 + 0.01 * (seed - 2)) * ratio,
                 l_min_m=l_min) for seed in SEEDS for l_min, ratio in ((0.0075, 1.02), (0.03, 1.1))]
    table = pd.concat([table, pd.DataFrame(slow)], ignore_index=True)
    status, result = _status(table)
    assert status[_name("finer mesh")] == PASS
    evidence = result.set_index("finding").loc[_name("finer mesh"), "evidence"]
    assert "(not part of the reading: a localized crack) 0.1 m/s: l_min 7.5 mm" in evidence
    assert _status(study(size={0.0075: 1.02}))[0][_name("finer mesh")] == FAIL


def test_the_robustness_line_counts_only_judged_settings_as_flips():
    """A setting that lacks runs is neither robust nor a flip; a base setting that cannot be
    judged gives no line (the report said "flips with dt4-g0.55 (NOT COMPARABLE)" before)."""
    from verification.analysis.robustness import robustness_lines
    t = pd.DataFrame({"engine": ["lattice_ref"] * 4 + ["yade"] * 2,
                      "setting": ["paper", "dt4", "dt16", "dt4-g0.55", "paper", "strip10"],
                      "status": [FAIL, FAIL, PASS, NOT_COMPARABLE, NOT_COMPARABLE, FAIL]})
    lattice, yade, end = robustness_lines(t)
    assert lattice == ("- lattice_ref: FAIL in the base setting (paper); robust to dt4; "
                       "flips with dt16 (PASS); not comparable at dt4-g0.55")
    assert yade == ("- yade: NOT COMPARABLE in the base setting (paper); nothing to be robust against; "
                    "strip10 FAIL")
    assert end == ""
    assert robustness_lines(t.iloc[:1]) == ["- lattice_ref: FAIL in the base setting (paper); no other setting", ""]
