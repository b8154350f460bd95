"""The study's tables that read the runs' own files besides the measures table: run.json,
Snakemake's benchmark of each job, the response histories and the calibrations' calibration.json
(summary, cross-check, scaling check, calibration, Winkler prediction). Each takes the output
context (verification.outputs.Context: the plan, the measures table, the experiments)."""
from __future__ import annotations

import json
import math
import os
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from lattice_ref.runconfig import QUASI_STATIC_RATE

from . import study as st
from . import tables as tb

if TYPE_CHECKING:
    from .outputs import Context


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


def is_done(folder: str) -> bool:
    """A run is done when its results folder holds run.json (the engines write their folder
    whole or not at all; a run stopped early is done, marked "complete": false)."""
    return os.path.exists(os.path.join(folder, "run.json"))


def _folder_bytes(folder: str) -> int:
    total = 0
    for here, _, files in os.walk(folder):
        total += sum(os.path.getsize(os.path.join(here, f)) for f in files)
    return total


def summary_table(plan: st.Plan) -> pd.DataFrame:
    """Per group: runs planned, done (a results folder), incomplete ("complete": false),
    missing; the estimated core seconds (of all, of the done and of the missing runs), the jobs'
    wall time (Snakemake's benchmark of each job, one core each; run.json wall_s where there is
    none) and the results' size; each run counted in every group that lists it, and once in the
    total. The done runs' estimate against their wall time is the cost model's error; the
    missing runs' estimate is what is left of the study."""
    rows = []

    def row(name, runs):
        done = [r for r in runs if is_done(r.folder)]
        infos = {r.id: _run_json(r.folder) for r in done}
        incomplete = [r for r in done if infos[r.id].get("complete") is False]
        measured = []
        for r in done:
            s = _benchmark_s(r.benchmark)
            measured.append(s if np.isfinite(s) else float(infos[r.id].get("wall_s") or math.nan))
        estimate, done_estimate = sum(r.cost_s for r in runs), sum(r.cost_s for r in done)
        return {"group": name, "planned": len(runs), "done": len(done),
                "incomplete": len(incomplete), "missing": len(runs) - len(done),
                "estimated_core_s": estimate, "done_estimated_core_s": done_estimate,
                "missing_estimated_core_s": estimate - done_estimate,
                "job_wall_s": float(np.nansum(measured)) if measured else 0.0,
                "results_MB": sum(_folder_bytes(r.folder) for r in done) / 1e6,
                "incomplete_ids": " ".join(r.id for r in incomplete)}

    for group, members in plan.groups.items():
        rows.append(row(group, [plan.runs[i] for i in members]))
    for cal in plan.calibrations.values():
        done = os.path.exists(os.path.join(cal.folder, "calibration.json"))
        rows.append({"group": cal.id, "planned": 1, "done": int(done), "incomplete": 0,
                     "missing": int(not done), "estimated_core_s": cal.cost_s,
                     "done_estimated_core_s": cal.cost_s if done else 0.0,
                     "missing_estimated_core_s": 0.0 if done else cal.cost_s,
                     "job_wall_s": _benchmark_s(cal.benchmark) if done else 0.0,
                     "results_MB": _folder_bytes(cal.folder) / 1e6 if done else 0.0,
                     "incomplete_ids": ""})
    total = row("all runs (each once)", list(plan.runs.values()))
    cal_rows = [r for r in rows if r["group"].startswith("calibration/")]
    for key in ("planned", "done", "missing", "estimated_core_s", "done_estimated_core_s",
                "missing_estimated_core_s", "job_wall_s", "results_MB"):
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


# Winkler's crack path, without a measured value in the data: the inclination at the corner and
# where the cracking starts (measures.crack_origin; "crack_origin_at_corner": the share of the
# runs whose origin is nearer the re-entrant corner than the load strip; Winkler's crack starts
# at the re-entrant corner, a description of the test: the data hold no crack position)
WINKLER_EXTRA = ("crack_direction_deg", "crack_origin_corner_m", "crack_origin_at_corner")


# the element size of continuum_stiffness: 67.06 kN/mm at 5 mm, 66.58 at 2.5 mm, 68.02 at 10 mm
# (Winkler's panel, E 25.85 GPa, nu 0.18): 0.7 % above the 2.5 mm value
CONTINUUM_ELEMENT_M = 0.005


def winkler_prediction_table(ctx: Context) -> pd.DataFrame:
    """tables.winkler_table for the predictions (group winkler: the other seeds at the fit's
    l_min) and for each l_min of group winkler_size (seed 1; the fit's own l_min is the
    calibrated case), with the crack path (WINKLER_EXTRA; no experimental value);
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
                v = (tb.starts_at_corner(g) if measure == "crack_origin_at_corner"
                     else g[measure]).dropna()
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

