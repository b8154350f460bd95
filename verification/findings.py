"""The paper's qualitative findings, as checks over a table of runs.

Source: Květoň & Eliáš, "Simulations of concrete fracture at various strain rates: parametric
study" (text in ../shared/paper/). The paper's figures (and so its numbers) are not available to
this project, and no experimental numbers of Ožbolt et al. (2015) are stored here: only the
statements below, quoted from the text, are checked, on whatever runs exist.

Each check takes the summary table (verification.compare.summary_table, with an added
``crack_angle_deg`` column where available) and returns a dict with ``finding``, ``source``,
``status`` ("agrees", "disagrees" or "not enough runs") and ``evidence`` (numbers used).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

DYNAMIC_THRESHOLD_M_S = 0.01   # below this a rate counts as quasi-static (0.25 mm/s in the paper)


def _inelastic(table: pd.DataFrame) -> pd.DataFrame:
    return table[~table["elastic"].fillna(False).astype(bool)]


def peak_increases_with_rate(table: pd.DataFrame) -> dict:
    """Abstract and 3.4: "The peak loading force increases with increasing rate as well"."""
    out = {"finding": "peak load force increases with loading rate (inelastic runs)",
           "source": "abstract; section 3.4"}
    groups = []
    for key, group in _inelastic(table).groupby(["engine", "specimen", "l_min_m"], dropna=False):
        by_rate = group.groupby("rate_m_s")["peak_force_N"].mean().sort_index()
        if len(by_rate) >= 2:
            groups.append((key, by_rate))
    if not groups:
        return {**out, "status": "not enough runs", "evidence": "needs >= 2 rates of one engine"}
    evidence, agrees = [], True
    for key, by_rate in groups:
        increasing = bool(np.all(np.diff(by_rate.values) > 0))
        agrees &= increasing
        evidence.append(f"{key[0]}: " + ", ".join(f"{r:g} m/s -> {f / 1e3:.2f} kN"
                                                 for r, f in by_rate.items()))
    return {**out, "status": "agrees" if agrees else "disagrees", "evidence": "; ".join(evidence)}


def elastic_equals_inelastic_at_low_rate(table: pd.DataFrame, rate: float = 0.1,
                                         tolerance: float = 0.05) -> dict:
    """3.2: "for rate 0.1 m/s, the elastic and inelastic models behave the same" (first peak).

    ``tolerance`` is this project's reading of "the same" (relative difference of the peaks)."""
    out = {"finding": f"at {rate} m/s the elastic and inelastic first peaks agree "
                      f"(within {tolerance:.0%}, our reading)", "source": "section 3.2, Fig. 4"}
    at = table[np.isclose(table["rate_m_s"].astype(float), rate)]
    el = at[at["elastic"].fillna(False).astype(bool)]
    inel = _inelastic(at)
    if el.empty or inel.empty:
        return {**out, "status": "not enough runs", "evidence": "needs an elastic and an inelastic run"}
    pe, pi = el["peak_force_N"].mean(), inel["peak_force_N"].mean()
    rel = (pi - pe) / pe
    return {**out, "status": "agrees" if abs(rel) <= tolerance else "disagrees",
            "evidence": f"elastic {pe / 1e3:.2f} kN, inelastic {pi / 1e3:.2f} kN ({rel:+.1%})"}


def crack_turns_vertical_with_rate(table: pd.DataFrame) -> dict:
    """3.3: "For quasi-static loading, the crack propagates in horizontal direction. With
    increasing loading rate, crack changes its direction towards vertical"."""
    out = {"finding": "the crack turns from horizontal towards vertical as the rate increases",
           "source": "section 3.3, Fig. 5"}
    if "crack_angle_deg" not in table:
        return {**out, "status": "not enough runs", "evidence": "no crack angles"}
    runs = _inelastic(table).dropna(subset=["crack_angle_deg"])
    by_rate = runs.assign(abs_angle=runs["crack_angle_deg"].abs()).groupby("rate_m_s")["abs_angle"].mean()
    if len(by_rate) < 2:
        return {**out, "status": "not enough runs", "evidence": "needs >= 2 rates with a crack"}
    slowest, fastest = by_rate.iloc[0], by_rate.iloc[-1]
    agrees = fastest > slowest
    return {**out, "status": "agrees" if agrees else "disagrees",
            "evidence": ", ".join(f"{r:g} m/s: |angle| {a:.0f} deg" for r, a in by_rate.items())}


ALL_CHECKS = (peak_increases_with_rate, elastic_equals_inelastic_at_low_rate,
              crack_turns_vertical_with_rate)


def check_all(table: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame([check(table) for check in ALL_CHECKS])
