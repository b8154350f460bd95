"""report.md of the study (make verify): the summary, the paper's findings, and every planned
table (Markdown, with a link to its CSV) and figure, in the order of the paper's sections."""
from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from . import tables as tb

if TYPE_CHECKING:
    from .outputs import Context


def _md(df: pd.DataFrame, drop=()) -> str:
    return tb.markdown(df.drop(columns=[c for c in drop if c in df.columns]))


def _rel(path: str, report: str) -> str:
    return os.path.relpath(path, report)


def winkler_statements(winkler: pd.DataFrame) -> list[str]:
    """One line per measure of the prediction with an experimental value: model mean ± std (n)
    against the experiment, the ratio, and AGREES / DISAGREES (|ratio - 1| <= 10 %)."""
    units = {"peak_force_N": (1e-3, "kN"), "disp_at_peak_m": (1e3, "mm"),
             "initial_stiffness_N_m": (1e-6, "kN/mm"), "work_to_u_J": (1.0, "J"),
             "dissipated_to_u_J": (1.0, "J"), "crack_direction_deg": (1.0, "deg"),
             "crack_origin_corner_m": (1e3, "mm from the re-entrant corner")}
    lines = []
    for _, r in winkler.iterrows():
        scale, unit = units.get(r["measure"], (1.0, ""))
        std = "" if pd.isna(r["model_std"]) else f" ± {scale * r['model_std']:.4g}"
        model = f"{scale * r['model_mean']:.4g}{std} {unit} (n {int(r['model_n'])})"
        if r["measure"] == "crack_origin_at_corner":
            n = int(r["model_n"])
            lines.append(f"- {r['case']}, {r['engine']}, where the cracking starts: nearer the "
                         f"re-entrant corner than the load strip in {round(r['model_mean'] * n)} "
                         f"of {n} runs; Winkler's crack starts at the corner (described; no "
                         "position in the data)")
            continue
        if pd.isna(r["experiment"]):
            lines.append(f"- {r['case']}, {r['engine']}, {r['measure']}: model {model}; no "
                         "experimental value")
            continue
        verdict = "agrees" if bool(r["agrees"]) else "**DISAGREES**"
        lines.append(f"- {r['case']}, {r['engine']}, {r['measure']}: model {model} against the "
                     f"experiment's {scale * r['experiment']:.4g} {unit}: ratio {r['ratio']:.3f}, "
                     f"{verdict} (within 10 %: {'yes' if bool(r['agrees']) else 'no'})")
        if pd.notna(r.get("continuum", np.nan)):
            lines.append(f"  - linear elasticity (plane-stress finite elements of the same L, E, "
                         f"nu, supports and load strip): {scale * r['continuum']:.4g} {unit}; "
                         f"model / elastic {r['model_over_continuum']:.3f}, experiment / elastic "
                         f"{r['experiment_over_continuum']:.3f}")
    return lines


INTERIM_NOTE = ("**Interim report** (`make verify-interim`): built on the runs done so far, "
                "without running anything. Every table, figure and finding covers only these runs "
                "(a finding that lacks runs says so); the runs still missing are counted below. "
                "The report of the whole study is `make verify`'s.")


def _heading(plan, interim: bool) -> list[str]:
    """The title, what wrote the report and when, and the interim note."""
    by = ("`make verify-interim` (verification.outputs interim)" if interim
          else "`make verify` (verification/Snakefile)")
    return [f"# Verification report: {plan.study.get('title', plan.study.get('study'))}"
            f"{' (interim)' if interim else ''}", "",
            f"Study file `{plan.study['file']}`; runs in `{plan.paths['runs']}`; written "
            f"{time.strftime('%Y-%m-%d %H:%M:%S')} by {by}.", "",
            *([INTERIM_NOTE, ""] if interim else [])]


def report(ctx: Context, outs: dict, path: str, interim: bool = False) -> None:
    """report.md at ``path``: summary, findings, every table (Markdown, with its CSV) and figure of
    ``outs`` (the study's planned outputs, verification.outputs.planned; the tables written);
    ``interim``: on the runs done so far (verification.outputs.interim), said at the top."""
    plan, report_dir = ctx.plan, ctx.report
    t = {n: ctx.table(n) for n, o in outs.items() if o.kind == "table"}
    s = t["summary"]
    total = s.iloc[-1]
    lines = [*_heading(plan, interim), "## Summary", "",
             f"Runs planned {int(total['planned'])}, done {int(total['done'])}, incomplete "
             f"{int(total['incomplete'])} (kept, marked \"complete\": false), missing "
             f"{int(total['missing'])}; the jobs ran {total['job_wall_s'] / 3600:.2f} h in all, one "
             f"core each (estimated {total['estimated_core_s'] / 3600:.2f} core hours); results "
             f"{total['results_MB']:.0f} MB.", ""]
    f = t["findings"]
    counts = f["status"].value_counts()
    lacking = f[f["missing"].fillna("") == "runs"]
    kinds = f["missing"].fillna("")
    lines += [f"Findings (per engine): {counts.get('PASS', 0)} PASS, {counts.get('FAIL', 0)} FAIL, "
              f"{counts.get('NOT COMPARABLE', 0)} NOT COMPARABLE ({len(lacking)} for lack of runs, "
              f"{int((kinds == 'experimental data').sum())} for lack of experimental data, "
              f"{int((kinds == 'not planned').sum())} not planned for that engine).", ""]
    lines += [_md(s.assign(estimated_core_h=s["estimated_core_s"] / 3600,
                           job_wall_h=s["job_wall_s"] / 3600),
                  drop=("estimated_core_s", "done_estimated_core_s", "missing_estimated_core_s",
                        "job_wall_s", "incomplete_ids"))]
    incomplete = " ".join(str(x) for x in s["incomplete_ids"].fillna("") if str(x))
    if incomplete:
        lines += ["", f"Incomplete runs (their results are used, marked here): "
                      f"{' '.join(sorted(set(incomplete.split())))}"]
    lines += ["", f"CSV: [{_rel(outs['summary'].path(report_dir), report_dir)}]"
                  f"({_rel(outs['summary'].path(report_dir), report_dir)}); every run's "
                  f"measures: [tables/measures.csv](tables/measures.csv).", ""]
    lines += ["## The paper's findings", "",
              "Each finding as the paper states it (quote), the reading checked, the status per "
              "engine and the numbers (verification/findings.py).", ""]
    for name, g in f.groupby("finding", sort=False):
        first = g.iloc[0]
        lines += [f"### {name} ({first['section']})", "", f"> {first['quote']}", "",
                  f"Reading: {first['reading']}.", ""]
        for _, r in g.iterrows():
            why = f" (missing {r['missing']})" if isinstance(r["missing"], str) and r["missing"] else ""
            lines.append(f"- **{r['engine']}: {r['status']}**{why}: {r['evidence']}")
        lines.append("")
    sections = [("Peak loads (Fig. 6)", ["peaks", "engine_ratio"], ["fig6_peak_vs_rate",
                                                                     "fig2_force_displacement"]),
                ("Material parameters (section 3.2, Fig. 3)", ["sensitivity"], ["fig3_sensitivity"]),
                ("Elastic against inelastic (Fig. 4)", [], ["fig4_elastic_inelastic"]),
                ("Crack patterns (section 3.3, Fig. 5)", ["cracks"], ["fig5_crack_patterns",
                                                                      "damaged_facets"]),
                ("Smooth start and particle size (Fig. 7)", ["t0", "particle_size"],
                 ["fig7_ramp_particle_size"]),
                ("Remedies of the loading-area cracking", ["remedy", "remedy_elastic",
                                                          "remedy_sensitivity"],
                 ["remedy_crack_patterns"]),
                ("Engine cross-check", ["crosscheck"], ["crosscheck_curves"]),
                ("Winkler's L-panel: calibration", ["calibration", "scaling_check"],
                 ["calibration_fit", "scaling_check_curves"]),
                ("Winkler's L-panel: prediction", ["winkler"], ["winkler_curve"])]
    drop = ("folder", "yade", "lattice_ref", "a", "b", "quote", "reading", "incomplete_ids")
    for title, names, figs in sections:
        names = [n for n in names if n in t]
        figs = [n for n in figs if n in outs]
        if not names and not figs:
            continue
        lines += [f"## {title}", ""]
        for n in names:
            csv = _rel(outs[n].path(report_dir), report_dir)
            lines += [f"### {outs[n].title}", "", f"CSV: [{csv}]({csv})", "", _md(t[n], drop)]
            if n == "winkler" and not t[n].empty:
                lines += ["Against the experiment (a disagreement is stated, not tuned away):", "",
                          *winkler_statements(t[n]), ""]
        for n in figs:
            png = _rel(outs[n].path(report_dir), report_dir)
            lines += [f"![{outs[n].title}]({png})", ""]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")

