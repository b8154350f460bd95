"""The paper's findings as checks over the study: each prints PASS, FAIL or NOT COMPARABLE with
its numbers, per engine.

Source: Květoň & Eliáš, "Simulations of concrete fracture at various strain rates: parametric
study" (text in ../shared/paper/); each Finding quotes its sentences verbatim (fragments joined
by " [...] " where a figure caption interrupts the text). Each quantitative reading of a
qualitative sentence is a module constant below, with its justification. A FAIL is a result:
the constants are readings of the text, never tuned to the runs. NOT COMPARABLE names what is
missing, and the ``missing`` column whether that is runs (the study lacks them) or experimental
data (the Ožbolt et al. rows are empty by design). The checks read the tables of
verification.tables, built from the measures table (verification.measures.measures_table)."""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np
import pandas as pd

from . import measures as ms
from .experiments import OZBOLT_SERIES, experiment_at, read_experiments
from .tables import (STUDY_TAGS, crack_table, particle_size_table, peak_table, remedy_sensitivity_table,
                     remedy_table, sensitivity_table)

PASS, FAIL, NOT_COMPARABLE = "PASS", "FAIL", "NOT COMPARABLE"

# Rates (the paper's numbers, not readings). Below 0.01 m/s a rate is quasi-static (the paper's
# 0.25 mm/s; the engines run such rates quasi-statically or mass-scaled, README).
DYNAMIC_THRESHOLD_M_S = 0.01
PAPER_RATES_M_S = (0.25e-3, 0.1, 0.35, 0.74, 1.0, 2.4)
REGAIN_RATE_M_S = 0.74           # "for rates larger or equal to 0.74 m/s"
SAME_RATE_M_S = 0.1              # "for rate 0.1 m/s, the elastic and inelastic models behave the same"
DIFFER_RATES_M_S = (1.0, 2.4)    # "But for rates 1.0 m/s and 2.4 m/s, the cracking effect appears"
SENSITIVITY_FACTOR = 1.5         # "calculated with 1.5x increased parameters"

# Readings of the parameter-influence words, as |mean per-seed change of the peak load| for a
# parameter times 1.5 (the change is measured against the same seed's reference, so mesh scatter
# largely cancels):
# "no effect": below 1 %, a fiftieth of the 50 % parameter change, four times the mass-scaling
# error of the quasi-static YADE runs (0.25 %, README).
NO_EFFECT_PCT = 1.0
# "almost disappear": below 2 %, twice "no effect" (a small residual is allowed) and well below
# "influential".
ALMOST_DISAPPEAR_PCT = 2.0
# "influential", "mainly influenced by", "takes their place", "appears again" (re-appearance
# "among the influential material parameters", section 3.2): at least 5 %, a tenth of the 50 %
# parameter change.
INFLUENTIAL_PCT = 5.0
# "strongly influential": at least 10 %, twice "influential" (a fifth of the parameter change).
STRONGLY_INFLUENTIAL_PCT = 10.0

# "cracking in the area of applied load": at least 10 % of all the dissipated energy is
# dissipated within measures.LOADING_AREA_RADIUS_M of the load strip, a zone of 2.6 % of the
# panel's area, so four times its area share.
LOADING_AREA_CRACKING_SHARE = 0.10

# "behave the same" (elastic first peak vs inelastic peak): within 5 % of each other, about the
# seed-to-seed scatter of a peak load; "the cracking effect appears": more than that apart.
SAME_PCT = 5.0

# Crack inclination at the corner (measures.crack_direction_near_corner, 0 = horizontal):
# "horizontal": at most 22.5 deg, closer to horizontal than to the diagonal (45 deg).
HORIZONTAL_MAX_DEG = 22.5
# "changes its direction towards vertical": the inclination grows by at least 22.5 deg, out of
# the horizontal sector, at some dynamic rate.
TURN_MIN_DEG = 22.5
# "multiple cracking and crack branching": the median number of branches (measures.
# crack_branches) over the seeds at the fastest rate is at least 2, and above the quasi-static
# rate's.
BRANCHED = 2

# Particle size: the paper expects "strong dependence on discretization density" where "the
# cracking in the loading area is highly distributed", and none where the crack is localized (its
# crack band). The reading is judged at the rates with cracking in the loading area (from
# REGAIN_RATE_M_S); at slower rates the crack is localized at the corner and the peaks are shown,
# not judged.
SIZE_JUDGED_FROM_M_S = REGAIN_RATE_M_S

# "Reasonable match" of model and experiment at the quasi-static rate: within 10 %.
REASONABLE_MATCH_PCT = 10.0

# Remedies of the loading-area cracking (the study's group "remedy"; the paper's conclusion: "If
# one can eliminate cracking from the loading area ..."). The variants named as the remedies.
REMEDIES = ("platen", "elastic zone")
# "eliminate cracking from the loading area": below 5 % of the dissipated energy within
# measures.LOADING_AREA_RADIUS_M of the load strip (of an elastic zone's edge, where the load enters
# the concrete that can crack: measures.loading_area_share), half the share read as "cracking in
# the area of applied load", at each rate >= 0.74 m/s the remedy group has.
REMEDIED_SHARE = 0.05
# A remedy changes only the loading, not the quasi-static strength: its mean quasi-static peak
# within 2 % of the reference's (the target of the remedies' issue, twice "no effect").
REMEDY_QS_PEAK_PCT = 2.0
# The paper's explanation: "local cracking in the loading area brings back the influence of
# nonlinear material parameters for very high loading rates". With the cracking removed, ft and
# Gt x1.5 should again "almost disappear" (ALMOST_DISAPPEAR_PCT) at 1.0 and 2.4 m/s (those of
# them the remedy group has).
REMEDY_SENSITIVITY_RATES_M_S = (1.0, 2.4)


@dataclasses.dataclass(frozen=True)
class Finding:
    name: str
    section: str
    quote: tuple            # verbatim fragments of the paper's text
    reading: str            # the quantitative reading checked
    check: Callable         # (Study, engine) -> (status, evidence)
    groups: tuple = ("rate_series",)  # the study groups an engine needs runs in to be checked


class Study:
    """The tables the checks read, built once from the measures table."""

    def __init__(self, table: pd.DataFrame, experiments: pd.DataFrame):
        table = table.reindex(columns=[*table.columns, *(t for t in STUDY_TAGS if t not in table)])
        self.engines = sorted(table["engine"].dropna().unique())
        self.experiments = experiments
        self.peaks = peak_table(table, experiments)
        self.sensitivity = sensitivity_table(table)
        self.cracks = crack_table(table)
        self.particle_size = particle_size_table(table)
        self.remedies = remedy_table(table)
        self.remedy_sensitivity = remedy_sensitivity_table(table)

    def remedy_rows(self, engine: str, variant: str) -> pd.DataFrame:
        """Rows of the remedy table of ``variant`` (or "reference") for the engine, by rate."""
        r = self.remedies
        return r[(r["engine"] == engine) & (r["variant"] == variant)].set_index("rate_m_s")

    def rates(self, engine: str) -> list:
        """The rates of the engine's rate series."""
        p = self.peaks[(self.peaks["engine"] == engine) & (self.peaks["peak_N_n"] > 0)]
        return sorted(p["rate_m_s"])

    def peak_row(self, engine: str, rate: float):
        p = self.peaks
        p = p[(p["engine"] == engine) & np.isclose(p["rate_m_s"].astype(float), rate)]
        return None if p.empty else p.iloc[0]

    def changes(self, engine: str, parameters, rates) -> tuple[dict, list]:
        """{(parameter, rate): sensitivity row} and the list of the missing ones."""
        s = self.sensitivity
        s = s[(s["engine"] == engine) & np.isclose(s["factor"].astype(float), SENSITIVITY_FACTOR)]
        found, missing = {}, []
        for rate in rates:
            for parameter in parameters:
                hit = s[(s["parameter"] == parameter) & np.isclose(s["rate_m_s"].astype(float), rate)]
                if hit.empty:
                    missing.append(f"{parameter} x{SENSITIVITY_FACTOR:g} at {rate:g} m/s")
                else:
                    found[parameter, rate] = hit.iloc[0]
        return found, missing


def _change(row) -> str:
    std = "" if np.isnan(row["change_pct_std"]) else f" ± {row['change_pct_std']:.1f}"
    return f"{row['change_pct_mean']:+.1f}{std} % (n {row['change_pct_n']})"


# What a NOT COMPARABLE lacks: runs (a study that should have them), experimental data (the
# Ožbolt et al. rows are empty by design: that paper is not available; runs cannot make such a
# finding comparable, so this kind wins where both lack), or nothing the study meant to have: it
# runs none of the finding's groups with that engine (the parametric study is YADE's only).
MISSING_RUNS, MISSING_EXPERIMENT, NOT_PLANNED = "runs", "experimental data", "not planned"


def _missing(what, kind: str = MISSING_RUNS, also=()) -> tuple[str, str]:
    text = f"missing {kind}: " + "; ".join(what)
    return NOT_COMPARABLE, text + ("; also missing runs: " + "; ".join(also) if also else "")


def missing_kind(status: str, evidence: str) -> str:
    """MISSING_RUNS, MISSING_EXPERIMENT or NOT_PLANNED for a NOT COMPARABLE check, else ""."""
    if status != NOT_COMPARABLE:
        return ""
    for kind in (MISSING_EXPERIMENT, NOT_PLANNED):
        if evidence.startswith(f"missing {kind}:") or evidence.startswith(f"{kind}:"):
            return kind
    return MISSING_RUNS


def _verdict(ok: bool, evidence) -> tuple[str, str]:
    return (PASS if ok else FAIL), "; ".join(evidence)


def _quasi_static(rates) -> list:
    return [r for r in rates if r < DYNAMIC_THRESHOLD_M_S]


def _parameter_check(study, engine, parameters, rates, passes) -> tuple[str, str]:
    """Common form: the changes of ``parameters`` at ``rates``; ``passes(parameter, |change|)``."""
    if not rates:
        return _missing(["rate-series runs at the rates this finding is about"])
    found, missing = study.changes(engine, parameters, rates)
    if missing:
        return _missing(missing)
    evidence = [f"{r:g} m/s: " + ", ".join(f"{p} {_change(found[p, r])}" for p in parameters)
                for r in rates]
    ok = all(passes(p, abs(found[p, r]["change_pct_mean"])) for p in parameters for r in rates)
    return _verdict(ok, evidence)


def check_peak_grows(study, engine):
    rates = study.rates(engine)
    if len(rates) < 2:
        return _missing([f"the rate series at >= 2 rates (has {len(rates)})"])
    peaks = [study.peak_row(engine, r)["peak_N_mean"] for r in rates]
    evidence = [", ".join(f"{r:g} m/s {p / 1e3:.2f} kN" for r, p in zip(rates, peaks))]
    absent = [f"{r:g}" for r in PAPER_RATES_M_S if not np.isclose(rates, r).any()]
    if absent:
        evidence.append(f"paper rates not run: {', '.join(absent)} m/s")
    return _verdict(bool(np.all(np.diff(peaks) > 0)), evidence)


def check_qs_rho_no_effect(study, engine):
    return _parameter_check(study, engine, ["rho"], _quasi_static(study.rates(engine)),
                            lambda p, c: c < NO_EFFECT_PCT)


def check_qs_fracture_and_stiffness(study, engine):
    return _parameter_check(study, engine, ["E", "ft", "Gt"], _quasi_static(study.rates(engine)),
                            lambda p, c: c >= INFLUENTIAL_PCT)


def check_intermediate_rates(study, engine):
    rates = [r for r in study.rates(engine) if DYNAMIC_THRESHOLD_M_S <= r < REGAIN_RATE_M_S]
    return _parameter_check(study, engine, ["ft", "Gt", "rho"], rates,
                            lambda p, c: c >= INFLUENTIAL_PCT if p == "rho" else c < ALMOST_DISAPPEAR_PCT)


def check_E_all_rates(study, engine):
    return _parameter_check(study, engine, ["E"], study.rates(engine),
                            lambda p, c: c >= STRONGLY_INFLUENTIAL_PCT)


def check_regain_with_loading_area_cracking(study, engine):
    rates = [r for r in study.rates(engine) if r >= REGAIN_RATE_M_S]
    status, evidence = _parameter_check(study, engine, ["ft", "Gt"], rates,
                                        lambda p, c: c >= INFLUENTIAL_PCT)
    if status == NOT_COMPARABLE:
        return status, evidence
    c = study.cracks[study.cracks["engine"] == engine]
    shares = {r: c.loc[np.isclose(c["rate_m_s"], r), "loading_area_share_mean"].iloc[0]
              for r in rates}
    if status == PASS and any(np.isnan(v) for v in shares.values()):
        return _missing([f"loading-area share (facets.npz dissipated_J) at {r:g} m/s"
                         for r, v in shares.items() if np.isnan(v)])
    share_text = ", ".join(f"{r:g} m/s {v:.0%}" for r, v in shares.items())
    ok = status == PASS and all(v >= LOADING_AREA_CRACKING_SHARE for v in shares.values())
    origins = ", ".join(f"{r.rate_m_s:g} m/s {r.origin_at_corner_n} of {r.crack_origin_corner_m_n}"
                        for r in c.itertuples() if r.crack_origin_corner_m_n > 0)
    return _verdict(ok, [evidence, f"loading-area share of the dissipated energy: {share_text}",
                         f"(not part of the reading) runs whose cracking starts at the corner, "
                         f"not under the load: {origins or 'none with a crack'}"])


def _elastic_vs_inelastic(study, engine, rate):
    """(relative difference or NaN when the elastic runs have no first peak, text) or None."""
    row = study.peak_row(engine, rate)
    if row is None or row["peak_N_n"] == 0 or row["elastic_runs"] == 0:
        return None
    if row["elastic_first_peak_N_n"] == 0:
        return np.nan, f"{rate:g} m/s: no first peak in the {row['elastic_runs']} elastic runs"
    rel = row["elastic_first_peak_N_mean"] / row["peak_N_mean"] - 1
    text = (f"{rate:g} m/s: elastic first peak {row['elastic_first_peak_N_mean'] / 1e3:.2f} kN "
            f"(n {row['elastic_first_peak_N_n']}), inelastic peak "
            f"{row['peak_N_mean'] / 1e3:.2f} kN (n {row['peak_N_n']}): {rel:+.1%}")
    if row["first_peak_N_n"] > 0:               # where the maximum comes after the first peak
        first = row["elastic_first_peak_N_mean"] / row["first_peak_N_mean"] - 1
        text += (f" (not part of the reading: inelastic first peak "
                 f"{row['first_peak_N_mean'] / 1e3:.2f} kN, elastic {first:+.1%} of it)")
    return rel, text


def check_elastic_same_at_low_rate(study, engine):
    got = _elastic_vs_inelastic(study, engine, SAME_RATE_M_S)
    if got is None:
        return _missing([f"elastic and inelastic runs at {SAME_RATE_M_S:g} m/s"])
    rel, text = got
    return _verdict(abs(rel) <= SAME_PCT / 100, [text])


def check_elastic_differs_at_high_rates(study, engine):
    got = {r: _elastic_vs_inelastic(study, engine, r) for r in DIFFER_RATES_M_S}
    if any(v is None for v in got.values()):
        return _missing([f"elastic and inelastic runs at {r:g} m/s" for r, v in got.items() if v is None])
    ok = all(np.isnan(rel) or abs(rel) > SAME_PCT / 100 for rel, _ in got.values())
    return _verdict(ok, [text for _, text in got.values()])


def _crack_rows(study, engine):
    return study.cracks[study.cracks["engine"] == engine].sort_values("rate_m_s")


def check_crack_horizontal(study, engine):
    c = _crack_rows(study, engine)
    qs = c[c["rate_m_s"] < DYNAMIC_THRESHOLD_M_S]
    if qs.empty:
        return _missing(["quasi-static rate-series runs"])
    evidence = [f"{r.rate_m_s:g} m/s: inclination {r.crack_direction_deg_mean:.0f} deg "
                f"(a crack at the corner in {r.crack_direction_deg_n} runs)"
                for r in qs.itertuples()]
    ok = all(r.crack_direction_deg_n > 0 and r.crack_direction_deg_mean <= HORIZONTAL_MAX_DEG
             for r in qs.itertuples())
    return _verdict(ok, evidence)


def check_crack_turns_vertical(study, engine):
    c = _crack_rows(study, engine).dropna(subset=["crack_direction_deg_mean"])
    qs, dyn = c[c["rate_m_s"] < DYNAMIC_THRESHOLD_M_S], c[c["rate_m_s"] >= DYNAMIC_THRESHOLD_M_S]
    if qs.empty or dyn.empty:
        return _missing(["a crack at the corner at the quasi-static rate and at a dynamic rate"])
    evidence = [", ".join(f"{r.rate_m_s:g} m/s {r.crack_direction_deg_mean:.0f} deg"
                          for r in c.itertuples())]
    turn = dyn["crack_direction_deg_mean"].max() - qs["crack_direction_deg_mean"].iloc[0]
    return _verdict(turn >= TURN_MIN_DEG, evidence + [f"largest turn {turn:+.0f} deg"])


def check_crack_branches(study, engine):
    c = _crack_rows(study, engine).dropna(subset=["crack_branches_median"])
    qs, dyn = c[c["rate_m_s"] < DYNAMIC_THRESHOLD_M_S], c[c["rate_m_s"] >= DYNAMIC_THRESHOLD_M_S]
    if qs.empty or dyn.empty:      # "as the rate grows": from the quasi-static rate, as the turn
        return _missing(["crack measures at the quasi-static rate and at a dynamic rate"])
    slow, fast = qs.iloc[0], dyn.iloc[-1]
    evidence = [", ".join(f"{r.rate_m_s:g} m/s median {r.crack_branches_median:g} "
                          f"(min {r.crack_branches_min:g}, max {r.crack_branches_max:g})"
                          for r in c.itertuples())]
    ok = fast["crack_branches_median"] >= BRANCHED \
        and fast["crack_branches_median"] > slow["crack_branches_median"]
    return _verdict(ok, evidence)


def check_particle_size(study, engine):
    t = study.particle_size[study.particle_size["engine"] == engine]
    evidence, ok, compared = [], True, False
    for rate, g in t.groupby("rate_m_s"):
        ref = g[g["is_reference"]]
        if ref.empty:
            continue
        ref_l, ref_p = ref["l_min_m"].iloc[0], ref["peak_N_mean"].iloc[0]
        finer, coarser = g[g["l_min_m"] < ref_l], g[g["l_min_m"] > ref_l]
        if finer.empty or coarser.empty:
            continue
        judged = rate >= SIZE_JUDGED_FROM_M_S
        if judged:
            compared = True
            ok &= bool((finer["peak_N_mean"] < ref_p).all()
                       and (coarser["peak_N_mean"] > ref_p).all())
        evidence.append(("" if judged else "(not part of the reading: a localized crack) ")
                        + f"{rate:g} m/s: " + ", ".join(
            f"l_min {1e3 * r.l_min_m:g} mm {r.peak_N_mean / 1e3:.2f} kN (n {r.peak_N_n})"
            for r in g.sort_values("l_min_m").itertuples()))
    if not compared:
        return _missing([f"a finer and a coarser particle-size run with the reference at a rate "
                         f">= {SIZE_JUDGED_FROM_M_S:g} m/s"])
    return _verdict(ok, evidence)


def _experiment_ratios(study, engine, rates) -> tuple[dict, list, list]:
    """{rate: mean peak / experimental peak}, the experimental peaks and the model peaks
    missing."""
    ratios, runs, data = {}, [], []
    for rate in rates:
        row = study.peak_row(engine, rate)
        exp = experiment_at(study.experiments, OZBOLT_SERIES, rate) or {}
        if np.isnan(exp.get("peak_force_N", np.nan)):
            data.append(f"experimental peak at {rate:g} m/s "
                        f"({exp.get('how_obtained', 'not in the experiments table')})")
        if row is None or row["peak_N_n"] == 0:
            runs.append(f"model peak at {rate:g} m/s")
        elif not np.isnan(exp.get("peak_force_N", np.nan)):
            ratios[rate] = row["peak_over_experiment"]
    return ratios, data, runs


def _missing_comparison(data, runs) -> tuple[str, str]:
    return _missing(data, MISSING_EXPERIMENT, also=runs) if data else _missing(runs)


def check_quasi_static_match(study, engine):
    rates = _quasi_static(study.rates(engine)) or [PAPER_RATES_M_S[0]]
    ratios, data, runs = _experiment_ratios(study, engine, rates)
    if data or runs:
        return _missing_comparison(data, runs)
    return _verdict(all(abs(q - 1) <= REASONABLE_MATCH_PCT / 100 for q in ratios.values()),
                    [f"{r:g} m/s: model / experiment {q:.2f}" for r, q in ratios.items()])


def check_over_and_underestimate(study, engine):
    over, under = (0.35, 0.74), DIFFER_RATES_M_S
    ratios, data, runs = _experiment_ratios(study, engine, over + under)
    if data or runs:
        return _missing_comparison(data, runs)
    ok = all(ratios[r] > 1 for r in over) and all(ratios[r] < 1 for r in under)
    return _verdict(ok, [f"{r:g} m/s: model / experiment {q:.2f}" for r, q in ratios.items()])


def _remedy_removes(remedy):
    def check(study, engine):
        rows, ref = study.remedy_rows(engine, remedy), study.remedy_rows(engine, "reference")
        rates = sorted(r for r in rows.index if r >= REGAIN_RATE_M_S)
        if not rates:
            return _missing([f"{remedy} runs at rates >= {REGAIN_RATE_M_S:g} m/s"])
        shares = {r: rows.loc[r, "loading_area_share_mean"] for r in rates}
        if any(np.isnan(v) for v in shares.values()):
            return _missing([f"loading-area share of the {remedy} runs at {r:g} m/s"
                             for r, v in shares.items() if np.isnan(v)])
        before = {r: ref.loc[r, "loading_area_share_mean"] if r in ref.index else np.nan for r in rates}
        evidence = [f"{r:g} m/s: {shares[r]:.1%} (n {rows.loc[r, 'loading_area_share_n']}; "
                    f"without a remedy {before[r]:.1%})" for r in rates]
        return _verdict(all(v < REMEDIED_SHARE for v in shares.values()), evidence)
    return check


def _remedy_qs_peak(remedy):
    def check(study, engine):
        rows, ref = study.remedy_rows(engine, remedy), study.remedy_rows(engine, "reference")
        rates = [r for r in _quasi_static(rows.index) if r in ref.index]
        if not rates:
            return _missing([f"quasi-static {remedy} runs and their reference"])
        change = {r: rows.loc[r, "change_of_means_pct"] for r in rates}
        evidence = [f"{r:g} m/s: mean peak {rows.loc[r, 'peak_N_mean'] / 1e3:.2f} kN against "
                    f"{ref.loc[r, 'peak_N_mean'] / 1e3:.2f} kN, {change[r]:+.2f} %" for r in rates]
        return _verdict(all(abs(c) < REMEDY_QS_PEAK_PCT for c in change.values()), evidence)
    return check


def _remedy_sensitivity(remedy):
    def check(study, engine):
        s = study.remedy_sensitivity
        s = s[(s["engine"] == engine) & (s["remedy"] == remedy)
              & np.isclose(s["factor"].astype(float), SENSITIVITY_FACTOR)]
        rates = [r for r in REMEDY_SENSITIVITY_RATES_M_S
                 if np.isclose(s["rate_m_s"].astype(float), r).any()]
        if not rates:
            return _missing([f"{remedy} runs with ft or Gt x{SENSITIVITY_FACTOR:g} at "
                             + " or ".join(f"{r:g}" for r in REMEDY_SENSITIVITY_RATES_M_S) + " m/s"])
        found, missing = {}, []
        for r in rates:
            for p in ("ft", "Gt"):
                hit = s[(s["parameter"] == p) & np.isclose(s["rate_m_s"].astype(float), r)]
                if hit.empty:
                    missing.append(f"{remedy} + {p} x{SENSITIVITY_FACTOR:g} at {r:g} m/s")
                else:
                    found[p, r] = hit.iloc[0]
        if missing:
            return _missing(missing)
        plain = study.sensitivity[study.sensitivity["engine"] == engine]

        def without(p, r):
            hit = plain[(plain["parameter"] == p) & np.isclose(plain["rate_m_s"].astype(float), r)
                        & np.isclose(plain["factor"].astype(float), SENSITIVITY_FACTOR)]
            return "n/a" if hit.empty else f"{hit.iloc[0]['change_pct_mean']:+.1f} %"
        evidence = [f"{r:g} m/s: " + ", ".join(f"{p} {_change(found[p, r])} (without a remedy "
                                               f"{without(p, r)})" for p in ("ft", "Gt"))
                    for r in rates]
        ok = all(abs(row["change_pct_mean"]) < ALMOST_DISAPPEAR_PCT for row in found.values())
        return _verdict(ok, evidence)
    return check


CONCLUSION_QUOTE = ("If one can eliminate cracking from the loading area, the agreement between "
                    "the model and experiment would be reasonable.",)
REMEDY_FINDINGS = tuple(f for remedy in REMEDIES for f in (
    Finding(f"{remedy}: no cracking in the loading area at >= 0.74 m/s", "3.4 (remedy)",
            CONCLUSION_QUOTE,
            f"with the {remedy}, the mean loading-area share of the dissipated energy < "
            f"{REMEDIED_SHARE:.0%} at each rate >= {REGAIN_RATE_M_S:g} m/s",
            _remedy_removes(remedy), ("remedy",)),
    Finding(f"{remedy}: quasi-static peak unchanged", "3.4 (remedy)", CONCLUSION_QUOTE,
            f"with the {remedy}, the mean quasi-static peak within {REMEDY_QS_PEAK_PCT:g} % of the "
            "reference's", _remedy_qs_peak(remedy), ("remedy",)),
    Finding(f"{remedy}: ft and Gt lose their high-rate influence", "4 (remedy)",
            ("However, local cracking in the loading area brings back the influence of nonlinear "
             "material parameters for very high loading rates.",),
            f"with the {remedy}, |change of peak| < {ALMOST_DISAPPEAR_PCT:g} % for ft and Gt "
            f"x{SENSITIVITY_FACTOR:g} (against the {remedy} alone, per seed) at "
            + " and ".join(f"{r:g}" for r in REMEDY_SENSITIVITY_RATES_M_S)
            + " m/s (those the study has)", _remedy_sensitivity(remedy), ("remedy",))))


FINDINGS = (
    Finding("peak grows with rate", "abstract; 3.4, Fig. 6",
            ("The peak loading force increases with increasing rate as well.",),
            "the mean peak load of the rate series increases strictly from each rate to the next",
            check_peak_grows),
    Finding("quasi-static: no effect of rho", "3.2, Fig. 3",
            ("There is no effect of material density, ρ .",),
            f"at the quasi-static rate |change of peak| for rho x1.5 < {NO_EFFECT_PCT:g} %",
            check_qs_rho_no_effect, ("parametric",)),
    Finding("quasi-static: E0, ft, Gt influential", "3.2, Fig. 3",
            ("For static loading, both the elastic and fracture material characteristics plays a "
             "crucial role.", "The maximum loading force is mainly influenced by the stiffness "
             "parameter E_0 , tensile strength f_t and meso-scopic fracture energy G_f ."),
            f"at the quasi-static rate |change| >= {INFLUENTIAL_PCT:g} % for each of E, ft, Gt x1.5",
            check_qs_fracture_and_stiffness, ("parametric",)),
    Finding("increased rates: ft, Gt almost vanish, rho takes their place", "3.2, Fig. 3",
            ("With increasing loading rate, the effect of fracture parameters diminish, the most "
             "important material parameters become E_0 and ρ .",
             "The influence of tensile strength f_t and fracture energy G_f at increased loading "
             "rate almost disappear, while the influence of material density ρ takes their place."),
            f"at each dynamic rate below {REGAIN_RATE_M_S:g} m/s: |change| < "
            f"{ALMOST_DISAPPEAR_PCT:g} % for ft and Gt, >= {INFLUENTIAL_PCT:g} % for rho",
            check_intermediate_rates, ("parametric",)),
    Finding("rates >= 0.74 m/s: ft, Gt influential again, with cracking in the loading area",
            "3.2, Figs. 3 and 5",
            ("However, the influence of the fracture parameters appears again for rates larger or "
             "equal to 0.74 m/s . This is caused by cracking in the area of applied load (Fig. 5), "
             "which was not observed experimentally in [12].",),
            f"at each rate >= {REGAIN_RATE_M_S:g} m/s: |change| >= {INFLUENTIAL_PCT:g} % for ft "
            f"and Gt, and >= {LOADING_AREA_CRACKING_SHARE:.0%} of the dissipated energy within "
            f"{ms.LOADING_AREA_RADIUS_M:g} m of the load strip",
            check_regain_with_loading_area_cracking, ("parametric",)),
    Finding("E0 strongly influential at all rates", "3.2, Fig. 3",
            ("The elastic modulus E_0 is strongly influential for all displacement rates.",),
            f"at every rate of the rate series |change| >= {STRONGLY_INFLUENTIAL_PCT:g} % for E x1.5",
            check_E_all_rates, ("parametric",)),
    Finding("0.1 m/s: elastic and inelastic behave the same", "3.2, Fig. 4",
            ("One can see that for rate 0.1 m/s , the elastic and inelastic models behave",
             "the same. The cracking does not have any effect on loading force."),
            f"at {SAME_RATE_M_S:g} m/s the mean elastic first peak is within {SAME_PCT:g} % of the "
            "mean inelastic peak",
            check_elastic_same_at_low_rate, ("elastic",)),
    Finding("1.0 and 2.4 m/s: elastic and inelastic differ", "3.2, Fig. 4",
            ("But for rates 1.0 m/s and 2.4 m/s, the cracking effect appears.",),
            f"at 1.0 and 2.4 m/s the mean elastic first peak differs from the mean inelastic peak "
            f"by more than {SAME_PCT:g} % (or the elastic runs have no first peak)",
            check_elastic_differs_at_high_rates, ("elastic",)),
    Finding("quasi-static crack horizontal", "3.3, Fig. 5",
            ("For quasi-static loading, the crack propagates in horizontal direction.",),
            f"mean crack inclination within {ms.CORNER_RADIUS_M:g} m of the corner <= "
            f"{HORIZONTAL_MAX_DEG:g} deg at the quasi-static rate",
            check_crack_horizontal),
    Finding("crack turns towards vertical with rate", "3.3, Fig. 5",
            ("With increasing loading rate, crack changes its direction towards vertical.",),
            f"the mean inclination at some dynamic rate exceeds the quasi-static one by >= "
            f"{TURN_MIN_DEG:g} deg",
            check_crack_turns_vertical),
    Finding("crack branches at high rates", "abstract; 3.3, Fig. 5",
            ("With increasing strain rate, the amount of energy accumulated in the specimen body is "
             "not consumed by one crack only and crack branching occurs.",
             "When the velocity of applied load is increased further, multiple cracking and crack "
             "branching occur."),
            f"median branch count at the fastest rate >= {BRANCHED} and above the quasi-static "
            "rate's",
            check_crack_branches),
    Finding("finer mesh lower, coarser mesh higher peak", "3.4, Fig. 7",
            ("The finer (coarser) discretization yields lower (higher) peak loads than the reference "
             "simulation, respectively.",
             "the cracking in the loading area is highly distributed and strong dependence on "
             "discretization density is expected"),
            "mean peak: every finer l_min < reference l_min < every coarser l_min, at the same "
            f"rate, at each rate >= {SIZE_JUDGED_FROM_M_S:g} m/s (cracking in the loading area)",
            check_particle_size, ("particle_size",)),
    Finding("quasi-static: model matches the experiment", "3.4, Fig. 6",
            ("Reasonable match is for quasi-static rate, where the material parameters were "
             "identified.",),
            f"|mean peak / experimental peak - 1| <= {REASONABLE_MATCH_PCT:g} % at the quasi-static rate",
            check_quasi_static_match),
    Finding("model over- then underestimates the experiment", "3.4, Fig. 6",
            ("For rates 0.35 and 0.74 m/s, the model overestimates the maximum loads, while for rate "
             "1.0 and 2.4 m/s, the experimental response yields higher peak loads.",),
            "mean peak / experimental peak > 1 at 0.35 and 0.74 m/s, < 1 at 1.0 and 2.4 m/s",
            check_over_and_underestimate),
) + REMEDY_FINDINGS


def check_all(table: pd.DataFrame, experiments: pd.DataFrame | None = None,
              planned=None) -> pd.DataFrame:
    """Every finding for every engine of the measures table: columns finding, engine, status,
    missing (for NOT COMPARABLE: MISSING_RUNS, MISSING_EXPERIMENT or NOT_PLANNED, else ""), evidence,
    reading, quote (fragments joined by " [...] "), section. ``experiments``:
    verification.experiments.read_experiments() by default. ``planned``: the (engine, group)
    pairs the study planned (verification.study); a finding none of whose groups the study
    planned with an engine is NOT COMPARABLE, NOT_PLANNED, for it (not a lack of runs); every
    planned engine has its rows, also one with no run done yet (an interim report)."""
    study = Study(table, read_experiments() if experiments is None else experiments)
    planned = None if planned is None else set(planned)
    engines = study.engines if planned is None else sorted({e for e, _ in planned}
                                                           | set(study.engines))
    rows = []
    for finding in FINDINGS:
        for engine in engines:
            if planned is not None and not any((engine, g) in planned for g in finding.groups):
                status, evidence = NOT_COMPARABLE, (f"{NOT_PLANNED}: the study has no {engine} runs "
                                                    f"in {' or '.join(finding.groups)}")
            else:
                status, evidence = finding.check(study, engine)
            rows.append({"finding": finding.name, "engine": engine, "status": status,
                         "missing": missing_kind(status, evidence),
                         "evidence": evidence, "reading": finding.reading,
                         "quote": " [...] ".join(finding.quote), "section": finding.section})
    return pd.DataFrame(rows, columns=["finding", "engine", "status", "missing", "evidence",
                                       "reading", "quote", "section"])
