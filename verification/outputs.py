"""The study's outputs, one Snakemake rule each (verification/Snakefile): the measures table, the
tables (CSV), the figures (PNG) and report.md, from the runs' results folders.

    python3 -m verification.outputs NAME --study FILE --out PATH [--experiments CSV]

NAME is ``measures`` (every run's measures: verification.measures.measures_table over the runs
table of verification.study), a table or figure of OUTPUTS, or ``report``. Tables and figures read
the measures CSV (``<report>/tables/measures.csv``) and, where they need curves or meshes, the
results folders it names. ``planned(plan)`` lists the outputs a study plans: those whose groups
it has (the remedy table only with the remedy group enabled).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time

import numpy as np
import pandas as pd

from lattice_ref.runconfig import QUASI_STATIC_RATE

from . import study as st
from . import tables as tb

PROG = "python3 -m verification.outputs"


@dataclasses.dataclass(frozen=True)
class Output:
    name: str
    kind: str               # "table" (CSV) or "figure" (PNG)
    title: str
    groups: tuple           # the study groups it reads: planned when the study has one of them
    needs: tuple = ()       # other outputs it reads
    experiments: bool = False   # reads the experiments table (EXPERIMENTS=)
    calibrations: bool = False  # reads the calibrations' output

    def path(self, report: str) -> str:
        folder, ext = ("tables", "csv") if self.kind == "table" else ("figures", "png")
        return os.path.join(report, folder, f"{self.name}.{ext}")


OUTPUTS = {o.name: o for o in (
    Output("summary", "table", "Runs planned, done, incomplete; cost per group", ("*",)),
    Output("peaks", "table", "Peak load per rate and engine (Fig. 6)",
           ("rate_series", "elastic"), experiments=True),
    Output("engine_ratio", "table", "YADE / lattice_ref per rate", ("rate_series",), ("peaks",)),
    Output("sensitivity", "table", "Change of the peak load for parameters x1.5 (Fig. 3)",
           ("parametric",)),
    Output("cracks", "table", "Crack direction, branches, loading-area share (Fig. 5)",
           ("rate_series",)),
    Output("t0", "table", "Smooth loading start, Eq. (8) (Fig. 7 upper)", ("ramp",)),
    Output("particle_size", "table", "Particle size (Fig. 7 lower)", ("particle_size",)),
    Output("remedy", "table", "Remedies of the loading-area cracking", ("remedy",)),
    Output("remedy_elastic", "table", "The elastic model's first peak under a remedy",
           ("remedy",)),
    Output("remedy_sensitivity", "table", "Change of the peak load for ft, Gt x1.5 under a remedy",
           ("remedy",)),
    Output("crosscheck", "table", "YADE against lattice_ref on the same mesh", ("crosscheck",)),
    Output("scaling_check", "table", "Scaling F_lambda(u) = lambda F_1(u / lambda), checked",
           ("scaling_check",)),
    Output("calibration", "table", "Winkler: ft and Gt identified on the experiment",
           ("winkler", "winkler_size"), calibrations=True),
    Output("winkler", "table", "Winkler: prediction against the experiment",
           ("winkler", "winkler_size"), experiments=True, calibrations=True),
    Output("findings", "table", "The paper's findings", ("*",), experiments=True),
    Output("fig2_force_displacement", "figure", "Force-displacement per rate (Fig. 2)",
           ("rate_series",)),
    Output("fig3_sensitivity", "figure", "Parameter sensitivity (Fig. 3)", ("parametric",),
           ("sensitivity",)),
    Output("fig4_elastic_inelastic", "figure", "Elastic against inelastic (Fig. 4)", ("elastic",)),
    Output("fig5_crack_patterns", "figure", "Crack patterns (Fig. 5)", ("rate_series",)),
    Output("fig6_peak_vs_rate", "figure", "Peak load against rate (Fig. 6)", ("rate_series",),
           ("peaks",)),
    Output("fig7_ramp_particle_size", "figure", "Smooth start and particle size (Fig. 7)",
           ("ramp", "particle_size")),
    Output("damaged_facets", "figure", "Damaged facets against time", ("rate_series",)),
    Output("remedy_crack_patterns", "figure", "Crack patterns under a remedy", ("remedy",)),
    Output("crosscheck_curves", "figure", "Cross-check: histories and difference against dt",
           ("crosscheck",), ("crosscheck",)),
    Output("scaling_check_curves", "figure", "Scaling check: F_b against lambda F_a(u / lambda)",
           ("scaling_check",)),
    Output("calibration_fit", "figure", "Winkler calibration: evaluations and objective",
           ("winkler", "winkler_size"), calibrations=True, experiments=True),
    Output("winkler_curve", "figure", "Winkler: predicted curves against the experiment",
           ("winkler",), experiments=True),
)}


def planned(plan: st.Plan) -> dict:
    """The outputs of OUTPUTS that ``plan`` has groups for (``*``: always)."""
    have = set(plan.groups)
    out = {}
    for name, o in OUTPUTS.items():
        if "*" in o.groups or have & set(o.groups):
            if o.calibrations and not plan.calibrations:
                continue
            out[name] = o
    return out


def measures_path(plan: st.Plan) -> str:
    return os.path.join(plan.paths["report"], "tables", "measures.csv")


def report_path(plan: st.Plan) -> str:
    return os.path.join(plan.paths["report"], "report.md")


# ---------------------------------------------------------------------------------------------
# Context: what the outputs read

class Context:
    def __init__(self, plan: st.Plan, experiments_csv: str | None = None):
        self.plan = plan
        self.report = plan.paths["report"]
        self.experiments_csv = experiments_csv
        self._measures = None

    @property
    def measures(self) -> pd.DataFrame:
        if self._measures is None:
            self._measures = pd.read_csv(measures_path(self.plan), keep_default_na=True)
            for column in ("elastic", "complete"):
                if column in self._measures:
                    self._measures[column] = self._measures[column].map(_bool)
        return self._measures

    def experiments(self) -> pd.DataFrame:
        from .experiments import read_experiments
        return read_experiments(extra=self.experiments_csv)

    def winkler_curve(self) -> pd.DataFrame:
        from .experiments import read_winkler
        return read_winkler()["curve"]

    def table(self, name: str) -> pd.DataFrame:
        return pd.read_csv(OUTPUTS[name].path(self.report))

    def calibration(self, name: str) -> dict | None:
        cal = self.plan.calibrations.get(name)
        path = None if cal is None else os.path.join(cal.folder, "calibration.json")
        if path is None or not os.path.exists(path):
            return None
        with open(path, encoding="utf-8") as f:
            return json.load(f)


def _bool(v):
    if isinstance(v, str):
        return v.strip().lower() == "true"
    return bool(v) if not (isinstance(v, float) and math.isnan(v)) else False


# ---------------------------------------------------------------------------------------------
# Tables

def measures(plan: st.Plan) -> pd.DataFrame:
    """The runs table with every run's measures (one row per run and group)."""
    from .measures import measures_table
    return measures_table(st.runs_table(plan))


def _benchmark_s(path: str) -> float:
    try:
        return float(pd.read_csv(path, sep="\t")["s"].iloc[0])
    except (OSError, KeyError, IndexError, ValueError, pd.errors.EmptyDataError):
        return math.nan


def _run_json(folder: str) -> dict:
    try:
        with open(os.path.join(folder, "run.json"), encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def _folder_bytes(folder: str) -> int:
    total = 0
    for here, _, files in os.walk(folder):
        total += sum(os.path.getsize(os.path.join(here, f)) for f in files)
    return total


def summary_table(ctx: Context) -> pd.DataFrame:
    """Per group: runs planned, done (a results folder), incomplete ("complete": false),
    missing; the estimated core seconds, the jobs' wall time (Snakemake's benchmark of each job,
    one core each; run.json wall_s where there is none) and the results' size; each run counted
    in every group that lists it, and once in the total."""
    plan = ctx.plan
    est = {r.id: r.cost_s for r in plan.runs.values()}
    rows = []

    def row(name, runs, cal=None):
        done = [r for r in runs if os.path.exists(os.path.join(r.folder, "run.json"))]
        infos = {r.id: _run_json(r.folder) for r in done}
        incomplete = [r for r in done if infos[r.id].get("complete") is False]
        measured = []
        for r in done:
            s = _benchmark_s(r.benchmark)
            measured.append(s if np.isfinite(s) else float(infos[r.id].get("wall_s") or math.nan))
        return {"group": name, "planned": len(runs), "done": len(done),
                "incomplete": len(incomplete), "missing": len(runs) - len(done),
                "estimated_core_s": sum(est.get(r.id, math.nan) for r in runs),
                "job_wall_s": float(np.nansum(measured)) if measured else 0.0,
                "results_MB": sum(_folder_bytes(r.folder) for r in done) / 1e6,
                "incomplete_ids": " ".join(r.id for r in incomplete)}

    for group, members in plan.groups.items():
        rows.append(row(group, [plan.runs[i] for i in members]))
    for cal in plan.calibrations.values():
        done = os.path.exists(os.path.join(cal.folder, "calibration.json"))
        rows.append({"group": cal.id, "planned": 1, "done": int(done), "incomplete": 0,
                     "missing": int(not done), "estimated_core_s": cal.cost_s,
                     "job_wall_s": _benchmark_s(cal.benchmark) if done else 0.0,
                     "results_MB": _folder_bytes(cal.folder) / 1e6 if done else 0.0,
                     "incomplete_ids": ""})
    total = row("all runs (each once)", list(plan.runs.values()))
    cal_rows = [r for r in rows if r["group"].startswith("calibration/")]
    for key in ("planned", "done", "missing", "estimated_core_s", "job_wall_s", "results_MB"):
        total[key] += sum(r[key] for r in cal_rows if np.isfinite(r[key]))
    rows.append(total)
    return pd.DataFrame(rows)


def crosscheck_table(ctx: Context) -> pd.DataFrame:
    """The cross-check pairs (verification.report.engine_pairs on group crosscheck): the two
    engines' load-force histories on the same mesh at the same dt, and the quasi-static pair."""
    from .report import engine_pairs
    m = tb.select(ctx.measures, "crosscheck", elastic=None)
    rows = []
    for _, r in m.iterrows():
        info = _run_json(r["folder"])
        rows.append({"specimen": f"{r['specimen']} {r['setup']}", "rate_m_s": r["rate_m_s"],
                     "elastic": bool(r["elastic"]), "seed": r["seed"], "l_min_m": r["l_min_m"],
                     "dt_s": info.get("dt_s") if r["rate_m_s"] >= QUASI_STATIC_RATE else np.nan,
                     "dt_safety": r["dt_safety"], "engine": r["engine"], "folder": r["folder"]})
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    pairs = engine_pairs(table.drop(columns=["dt_safety"]))      # same case, same dt (NaN:
    if not pairs.empty:                                              # quasi-static, no common dt)
        on_dt = pairs["dt_s"].notna()
        quasi = pairs[~on_dt]
        if not quasi.empty:     # no common time axis: compare on the displacement
            from lattice_ref.results import read_results

            from .compare import compare_histories
            for i, p in quasi.iterrows():
                d = compare_histories(read_results(p["yade"])["response"],
                                      read_results(p["lattice_ref"])["response"],
                                      "force_N", "displacement_m")
                for k, v in d.items():
                    if k != "range":
                        pairs.loc[i, k] = v
        pairs["compared_on"] = np.where(on_dt, "time", "displacement")
    return pairs


def scaling_pairs(ctx: Context) -> list:
    """(engine, folder a, folder b, lambda, u_work) of the scaling_check group: per engine the
    two variants, b's ft over a's as lambda."""
    m = tb.select(ctx.measures, "scaling_check", elastic=None)
    out = []
    for engine, g in m.groupby("engine"):
        if len(g) != 2:
            continue
        infos = [(_run_json(f), f) for f in g["folder"]]
        infos.sort(key=lambda x: x[0]["material"]["ft"])
        (a, fa), (b, fb) = infos
        lam = b["material"]["ft"] / a["material"]["ft"]
        out.append((engine, fa, fb, lam))
    return out


def scaling_check_table(ctx: Context) -> pd.DataFrame:
    from lattice_ref.results import read_results

    from .calibration import scaling_agreement
    rows = []
    u_work = _winkler_work_displacement(ctx)
    for engine, a, b, lam in scaling_pairs(ctx):
        ra, rb = (read_results(f)["response"] for f in (a, b))
        ia, ib = _run_json(a), _run_json(b)
        ratio_gt = ib["material"]["Gt"] / ia["material"]["Gt"]
        rows.append({"engine": engine, "Gt_ratio": ratio_gt, "lambda_squared": lam ** 2,
                     **scaling_agreement(ra, rb, lam, lam * u_work),
                     "complete_a": ia.get("complete"), "complete_b": ib.get("complete"),
                     "a": a, "b": b})
    return pd.DataFrame(rows)


def _winkler_work_displacement(ctx: Context) -> float:
    for cal in ctx.plan.calibrations.values():
        return cal.settings["work_displacement"]
    return 0.45e-3


def calibration_table(ctx: Context) -> pd.DataFrame:
    """Each calibration's result (one row) and, after it, its evaluations."""
    rows = []
    for name, cal in ctx.plan.calibrations.items():
        fit = ctx.calibration(name)
        if fit is None:
            continue
        t = fit["targets"]
        rows.append({"calibration": name, "row": "fit", "engine": fit["engine"],
                     "ft_Pa": fit["ft"], "Gt_J_m2": fit["Gt"], "lambda": fit["lambda"],
                     "l_t_m": fit["l_t_m"], "ft0_Pa": fit["ft0"], "Gt0_J_m2": fit["Gt0"],
                     "peak_target_N": t["peak_N"], "peak_model_N": fit["model_peak_N"],
                     "peak_residual": fit["peak_residual"],
                     "work_u_m": t["work_displacement_m"], "work_target_J": t["work_J"],
                     "work_model_J": fit["model_work_J"], "work_residual": fit["work_residual"],
                     "objective": fit["objective"], "evaluations": len(fit["evaluations"]),
                     "converged": fit["converged"], "l_t_at_bound": fit["l_t_at_bound"],
                     "lambda_at_bound": fit["lambda_at_bound"], "wall_s": fit.get("wall_s")})
        for e in fit["evaluations"]:
            rows.append({"calibration": name, "row": f"evaluation {e['k']}",
                         "engine": fit["engine"], "lambda": e.get("lambda"), "l_t_m": e["l_t_m"],
                         "ft0_Pa": e["ft0_Pa"], "Gt0_J_m2": e["Gt0_J_m2"],
                         "ft_Pa": e.get("lambda", math.nan) * e["ft0_Pa"],
                         "Gt_J_m2": e.get("lambda", math.nan) ** 2 * e["Gt0_J_m2"],
                         "peak_model_N": e.get("peak_N"), "peak_residual": e.get("peak_residual"),
                         "work_model_J": e.get("work_J"), "work_residual": e.get("work_residual"),
                         "objective": e["objective"]})
    return pd.DataFrame(rows)


WINKLER_EXTRA = ("crack_direction_deg",)


# the element size of continuum_stiffness: 67.06 kN/mm at 5 mm, 66.58 at 2.5 mm, 68.02 at 10 mm
# (Winkler's panel, E 25.85 GPa, nu 0.18): 0.7 % above the 2.5 mm value
CONTINUUM_ELEMENT_M = 0.005


def winkler_prediction_table(ctx: Context) -> pd.DataFrame:
    """tables.winkler_table for the predictions (group winkler: the other seeds at the fit's
    l_min) and for each l_min of group winkler_size (seed 1; the fit's own l_min is the
    calibrated case), with the crack inclination at the corner (no experimental value here);
    ``agrees``: |ratio - 1| <= 10 % (findings.REASONABLE_MATCH_PCT). On the initial-stiffness
    rows ``continuum`` is the panel's linear-elastic stiffness (continuum_stiffness) and the
    model's and the experiment's stiffness are given over it: the elastic truth both are held to."""
    from .findings import REASONABLE_MATCH_PCT
    m = ctx.measures
    experiments, curve = ctx.experiments(), ctx.winkler_curve()
    cases = [("prediction: seeds " + ", ".join(str(int(s)) for s in sorted(
        tb.select(m, "winkler")["seed"].unique())), tb.select(m, "winkler"))]
    size = tb.select(m, "winkler_size")
    for l_min, g in size.groupby("l_min_m"):
        cases.append((f"l_min {1e3 * l_min:g} mm, seed " + ", ".join(
            str(int(s)) for s in sorted(g["seed"].unique())), g))
    frames = []
    for case, runs in cases:
        if runs.empty:
            continue
        t = tb.winkler_table(runs.assign(group="winkler"), experiments, curve)
        for measure in WINKLER_EXTRA:
            for engine, g in runs.groupby("engine"):
                v = g[measure].dropna()
                t = pd.concat([t, pd.DataFrame([{
                    "measure": measure, "engine": engine, "u_m": t["u_m"].iloc[0] if len(t) else np.nan,
                    "model_mean": v.mean() if len(v) else np.nan,
                    "model_std": v.std(ddof=1) if len(v) > 1 else np.nan, "model_n": len(v),
                    "experiment": np.nan, "ratio": np.nan}])], ignore_index=True)
        t.insert(0, "case", case)
        t.insert(1, "l_min_m", runs["l_min_m"].iloc[0])
        frames.append(t)
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if not table.empty:
        table["agrees"] = np.where(table["ratio"].notna(),
                                   (table["ratio"] - 1).abs() <= REASONABLE_MATCH_PCT / 100, None)
        stiffness = table["measure"] == "initial_stiffness_N_m"
        table["continuum"] = np.where(stiffness, continuum_stiffness(
            _run_json(tb.select(m, ["winkler", "winkler_size"])["folder"].iloc[0])), np.nan)
        table["model_over_continuum"] = table["model_mean"] / table["continuum"]
        table["experiment_over_continuum"] = table["experiment"] / table["continuum"]
    return table


def continuum_stiffness(run: dict, h: float = CONTINUUM_ELEMENT_M) -> float:
    """The elastic stiffness of a run's panel (its run.json: specimen and material E, nu) by
    plane-stress finite elements (verification.continuum.panel_stiffness) with the load strip
    held in x like the model's rigid platen."""
    from .continuum import panel_stiffness
    s, material = run["specimen"], run["material"]
    geometry = {k: s["scale"] * s[k] for k in ("width", "depth", "cutout_width", "cutout_depth",
                                               "thickness", "load_offset", "load_width")}
    return panel_stiffness(**geometry, E=material["E"], nu=material["nu"], h=h, hold_x=True)


def table(name: str, ctx: Context) -> pd.DataFrame:
    m = ctx.measures
    if name == "summary":
        return summary_table(ctx)
    if name == "peaks":
        return tb.peak_table(m, ctx.experiments())
    if name == "engine_ratio":
        return tb.engine_ratio_table(ctx.table("peaks"))
    if name == "sensitivity":
        return tb.sensitivity_table(m)
    if name == "cracks":
        return tb.crack_table(m)
    if name == "t0":
        return tb.t0_table(m)
    if name == "particle_size":
        return tb.particle_size_table(m)
    if name == "remedy":
        return tb.remedy_table(m)
    if name == "remedy_elastic":
        return tb.remedy_elastic_table(m)
    if name == "remedy_sensitivity":
        return tb.remedy_sensitivity_table(m)
    if name == "crosscheck":
        return crosscheck_table(ctx)
    if name == "scaling_check":
        return scaling_check_table(ctx)
    if name == "calibration":
        return calibration_table(ctx)
    if name == "winkler":
        return winkler_prediction_table(ctx)
    if name == "findings":
        from .findings import check_all
        planned = {(r.engine, g) for r in ctx.plan.runs.values() for g in r.groups}
        return check_all(m, ctx.experiments(), planned)
    raise KeyError(name)


# ---------------------------------------------------------------------------------------------
# Figures

def figure(name: str, ctx: Context, path: str) -> None:
    from . import figures as fg
    m = ctx.measures
    if name == "fig2_force_displacement":
        fg.force_displacement_by_rate(m, path)
    elif name == "fig3_sensitivity":
        fg.sensitivity_bars(ctx.table("sensitivity"), path)
    elif name == "fig4_elastic_inelastic":
        fg.elastic_vs_inelastic(m, path)
    elif name == "fig5_crack_patterns":
        fg.crack_patterns(m, path)
    elif name == "fig6_peak_vs_rate":
        fg.peak_vs_rate(ctx.table("peaks"), path)
    elif name == "fig7_ramp_particle_size":
        fg.ramp_and_particle_size_curves(m, path)
    elif name == "damaged_facets":
        fg.damaged_facet_count(m, path)
    elif name == "remedy_crack_patterns":
        fg.remedy_crack_patterns(m, path)
    elif name == "crosscheck_curves":
        from .report import plot_engine_pairs
        pairs = ctx.table("crosscheck")
        plot_engine_pairs(path, pairs[pairs["compared_on"] == "time"])
    elif name == "scaling_check_curves":
        fg.scaling_check(scaling_pairs(ctx), path)
    elif name == "calibration_fit":
        import matplotlib.pyplot as plt
        fits = [(n, ctx.calibration(n)) for n in ctx.plan.calibrations]
        fits = [(n, f) for n, f in fits if f is not None]
        if not fits:
            fig = plt.figure()
            fig.savefig(path)
            return
        name_, fit = fits[0]
        fg.calibration_fit(pd.DataFrame(fit["evaluations"]), ctx.winkler_curve(), fit, path)
    elif name == "winkler_curve":
        fg.winkler_curve(m, ctx.winkler_curve(), path)
    else:
        raise KeyError(name)


# ---------------------------------------------------------------------------------------------
# Report

def _md(df: pd.DataFrame, drop=()) -> str:
    return tb.markdown(df.drop(columns=[c for c in drop if c in df.columns]))


def _rel(path: str, report: str) -> str:
    return os.path.relpath(path, report)


def winkler_statements(winkler: pd.DataFrame) -> list[str]:
    """One line per measure of the prediction with an experimental value: model mean ± std (n)
    against the experiment, the ratio, and AGREES / DISAGREES (|ratio - 1| <= 10 %)."""
    units = {"peak_force_N": (1e-3, "kN"), "disp_at_peak_m": (1e3, "mm"),
             "initial_stiffness_N_m": (1e-6, "kN/mm"), "work_to_u_J": (1.0, "J"),
             "dissipated_to_u_J": (1.0, "J"), "crack_direction_deg": (1.0, "deg")}
    lines = []
    for _, r in winkler.iterrows():
        scale, unit = units.get(r["measure"], (1.0, ""))
        std = "" if pd.isna(r["model_std"]) else f" ± {scale * r['model_std']:.4g}"
        model = f"{scale * r['model_mean']:.4g}{std} {unit} (n {int(r['model_n'])})"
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


def report(ctx: Context, path: str) -> None:
    """report.md: summary, findings, every planned table (Markdown, with its CSV) and figure."""
    plan, report_dir = ctx.plan, ctx.report
    outs = planned(plan)
    t = {n: ctx.table(n) for n, o in outs.items() if o.kind == "table"}
    s = t["summary"]
    total = s.iloc[-1]
    lines = [f"# Verification report: {plan.study.get('title', plan.study.get('study'))}", "",
             f"Study file `{plan.study['file']}`; runs in `{plan.paths['runs']}`; written "
             f"{time.strftime('%Y-%m-%d %H:%M:%S')} by `make verify` (verification/Snakefile).", "",
             "## Summary", "",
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
                  drop=("estimated_core_s", "job_wall_s", "incomplete_ids"))]
    incomplete = " ".join(str(x) for x in s["incomplete_ids"].fillna("") if str(x))
    if incomplete:
        lines += ["", f"Incomplete runs (their results are used, marked here): "
                      f"{' '.join(sorted(set(incomplete.split())))}"]
    lines += ["", f"CSV: [{_rel(OUTPUTS['summary'].path(report_dir), report_dir)}]"
                  f"({_rel(OUTPUTS['summary'].path(report_dir), report_dir)}); every run's "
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
            csv = _rel(OUTPUTS[n].path(report_dir), report_dir)
            lines += [f"### {OUTPUTS[n].title}", "", f"CSV: [{csv}]({csv})", "", _md(t[n], drop)]
            if n == "winkler" and not t[n].empty:
                lines += ["Against the experiment (a disagreement is stated, not tuned away):", "",
                          *winkler_statements(t[n]), ""]
        for n in figs:
            png = _rel(OUTPUTS[n].path(report_dir), report_dir)
            lines += [f"![{OUTPUTS[n].title}]({png})", ""]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


# ---------------------------------------------------------------------------------------------

def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog=PROG, allow_abbrev=False)
    p.add_argument("name", help="measures, report, or a table or figure of OUTPUTS")
    p.add_argument("--study", default=st.STUDY_YAML)
    p.add_argument("--out", required=True)
    p.add_argument("--experiments", help="a user's experiments CSV merged into the project's")
    args = p.parse_args(argv)
    plan = st.load_plan(args.study)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    ctx = Context(plan, args.experiments)
    tmp = args.out + ".tmp"
    if args.name == "measures":
        measures(plan).to_csv(tmp, index=False)
    elif args.name == "report":
        report(ctx, tmp)
    elif args.name in OUTPUTS and OUTPUTS[args.name].kind == "table":
        table(args.name, ctx).to_csv(tmp, index=False)
    elif args.name in OUTPUTS:
        tmp = args.out[:-4] + ".tmp.png"
        figure(args.name, ctx, tmp)
    else:
        print(f"{PROG}: error: unknown output {args.name!r} (valid: measures, report, "
              f"{', '.join(OUTPUTS)})", file=sys.stderr)
        return 2
    os.replace(tmp, args.out)
    print(f"{PROG}: {args.name} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
