# SPDX-License-Identifier: GPL-2.0-or-later
"""Are the four findings that fail in this model robust to what the paper leaves unstated? (the
study's group ``robustness``: verification/study-robustness.yaml, ``make verify-robustness``).

Each setting is a setup of the study (a load-strip width, lattice_ref's time step as a multiple of
its default, Newmark's gamma), and its runs are the reference, ft x1.5, Gt x1.5 and the elastic
model at the rates of the findings. A setting's runs are evaluated as the paper's study is: they
are given the groups the findings read (reference: rate_series, a parameter variant: parametric,
elastic: elastic) and each finding's check is applied to them, so a setting's verdict is the
finding's own reading. The base setting is the study's default setup (``defaults.setup``: today's
20 mm strip and time step; its runs are those of the rate series, parametric and elastic groups,
of the seeds the robustness runs of that engine have). Where a setting flips a finding, ``robustness_steps``
tells whether it is numerically sound: the step, the Newton iterations per step, and the peak
and the cracked facets of each run against the same case at the base step.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..folders import read_run
from ..measures import DAMAGE_THRESHOLD
from . import tables as tb
from .catalogue import FINDINGS, NOT_COMPARABLE, table
from .findings import FindingTables
from .findings.elastic import elastic_differs_at_high_rates, elastic_same_at_low_rate
from .findings.parameters import fracture_parameters_vanish, regain_with_loading_area_cracking

GROUP = "robustness"
BASE_GROUPS = ("rate_series", "parametric", "elastic")
# the findings that fail, and the check of each on one setting's runs
CHECKS = {
    "increased rates: ft, Gt almost vanish, rho takes their place": fracture_parameters_vanish,
    "rates >= 0.74 m/s: ft, Gt influential again, with cracking in the loading area":
        regain_with_loading_area_cracking,
    "0.1 m/s: elastic and inelastic behave the same": elastic_same_at_low_rate,
    "1.0 and 2.4 m/s: elastic and inelastic differ": elastic_differs_at_high_rates,
}
SHORT = {name: key for name, key in zip(CHECKS, ("vanish", "regain", "elastic_same", "elastic_differ"))}


def base_setup(plan) -> str:
    """The base setting: the study's default setup."""
    return (plan.study.get("defaults") or {}).get("setup", "paper")


def _settings(measures: pd.DataFrame, base: str) -> list:
    """(engine, setup) of every setting, the base first for each engine."""
    rob = tb.select(measures, GROUP, elastic=None)
    pairs = sorted(set(zip(rob["engine"], rob["setup"])))
    engines = sorted({e for e, _ in pairs})
    return [(e, s) for e in engines for s in [base] + sorted(s for e2, s in pairs
                                                             if e2 == e and s != base)]


def setting_runs(measures: pd.DataFrame, engine: str, setup: str, base: str) -> pd.DataFrame:
    """The runs of one setting, once each, regrouped into the groups the findings read: the
    robustness runs of the setup and, for the base setup, the study's runs of the base groups
    (of the seeds that the engine's robustness runs have)."""
    m = measures[(measures["engine"] == engine) & (measures["setup"] == setup)]
    rob = tb.select(m, GROUP, elastic=None)
    if setup == base:
        seeds = set(tb.select(measures[measures["engine"] == engine], GROUP, elastic=None)["seed"])
        base = tb.select(m, BASE_GROUPS, elastic=None)
        rob = pd.concat([rob, base[base["seed"].isin(seeds)]]).drop_duplicates("folder")
    group = np.where(rob["elastic"].astype(bool), "elastic",
                     np.where(rob["parameter"].notna(), "parametric", "rate_series"))
    return rob.assign(group=group)


def _describe(plan, setup: str) -> str:
    spec = plan.study["setups"].get(setup, {})
    words = [f"{k}={v:g}" for k, v in (spec.get("set") or {}).items()]
    words += [f"--{k} {v:g}" if isinstance(v, (int, float)) else f"--{k} {v}"
              for k, v in (spec.get("options") or {}).items()]
    return "; ".join(words) or "the study's setup"


def _table(name: str):
    def build(measures: pd.DataFrame, experiments: pd.DataFrame, plan) -> pd.DataFrame:
        rows, base = [], base_setup(plan)
        for engine, setup in _settings(measures, base):
            runs = setting_runs(measures, engine, setup, base)
            verdict = CHECKS[name](FindingTables(runs, experiments), engine)
            rows.append({"engine": engine, "setting": setup, "what": _describe(plan, setup),
                         "runs": len(runs), "status": verdict.status,
                         "missing": verdict.missing, "evidence": verdict.evidence})
        return pd.DataFrame(rows, columns=["engine", "setting", "what", "runs", "status",
                                           "missing", "evidence"])
    return build


def robustness_lines(t: pd.DataFrame) -> list[str]:
    """Per engine, against the base setting's verdict (the engine's first row): "robust to" the
    settings judged alike, "flips with" those judged otherwise (with their verdict), "not
    comparable at" those that lack what the reading needs, which are neither. A base setting that
    is NOT COMPARABLE gives no line, only each setting's verdict."""
    lines = []
    for engine, g in t.groupby("engine", sort=False):
        status, base, others = g["status"].iloc[0], g["setting"].iloc[0], g.iloc[1:]
        if status == NOT_COMPARABLE:
            verdicts = ", ".join(f"{r.setting} {r.status}" for r in others.itertuples())
            parts = ["nothing to be robust against" + (f"; {verdicts}" if verdicts else "")]
        else:
            flips = others[~others["status"].isin([status, NOT_COMPARABLE])]
            parts = [f"{words} {', '.join(items)}" for words, items in (
                ("robust to", list(others.loc[others["status"] == status, "setting"])),
                ("flips with", [f"{r.setting} ({r.status})" for r in flips.itertuples()]),
                ("not comparable at", list(others.loc[others["status"] == NOT_COMPARABLE, "setting"])))
                if items]
        lines.append(f"- {engine}: {status} in the base setting ({base}); "
                     + ("; ".join(parts) or "no other setting"))
    return lines + [""]


for _name in CHECKS:
    table(f"robustness_{SHORT[_name]}", f"Robustness: {_name} ({FINDINGS[_name].section})",
          "robustness", (GROUP,), reads=("measures", "experiments", "plan"),
          statements=robustness_lines)(_table(_name))


def _cracked(folder: str) -> np.ndarray:
    return read_run(folder)["facets"]["damage"] > DAMAGE_THRESHOLD


@table("robustness_steps", "Robustness: each run against the same case in the base setting",
       "robustness", (GROUP,), reads=("measures", "plan"))
def robustness_steps(measures: pd.DataFrame, plan) -> pd.DataFrame:
    """Every robustness run with its step (run.json dt_s), steps, Newton iterations per step
    (lattice_ref), peak and first peak, and against the same engine, rate, variant and seed in the
    base setting: the relative difference of the peak and the Jaccard index |A n B| / |A u B| of
    the cracked facets (D > DAMAGE_THRESHOLD; the same mesh: the settings change no mesh, except a
    strip width, whose mesh is the same nuclei with other load particles)."""
    rows, base, base_name = [], {}, base_setup(plan)
    for engine, setup in _settings(measures, base_name):
        for r in setting_runs(measures, engine, setup, base_name).itertuples():
            run = read_run(r.folder)["run"]
            key = (engine, r.rate_m_s, r.variant, r.seed)
            row = {"engine": engine, "setting": setup, "rate_m_s": r.rate_m_s,
                   "variant": r.variant, "seed": r.seed, "dt_s": run.get("dt_s"),
                   "steps": run.get("steps"),
                   "newton_per_step": (run["newton_iterations"] / run["steps"]
                                       if run.get("steps") and "newton_iterations" in run else np.nan),
                   "peak_N": r.peak_force_N, "first_peak_N": r.first_peak_force_N,
                   "peak_vs_base": np.nan, "cracked_jaccard_vs_base": np.nan, "folder": r.folder}
            if setup == base_name:
                base[key] = row
            elif key in base:
                b = base[key]
                a_set, b_set = _cracked(r.folder), _cracked(b["folder"])
                union = (a_set | b_set).sum()
                row["peak_vs_base"] = r.peak_force_N / b["peak_N"] - 1
                row["cracked_jaccard_vs_base"] = (a_set & b_set).sum() / union if union else np.nan
            rows.append(row)
    return pd.DataFrame(rows)
