"""The study's outputs, one Snakemake rule each (verification/Snakefile): the measures table, the
tables (CSV), the figures (PNG) and report.md, from the runs' results folders.

    python3 -m verification.outputs NAME --study FILE --out PATH [--experiments CSV]

NAME is ``measures`` (every run's measures: verification.measures.measures_table over the runs
table of verification.study), a table or figure of OUTPUTS, ``report``, or ``interim``: the
measures, every planned table and figure and report.md at once, on the runs done so far (make
verify-interim: what a study that has not finished shows, while it runs or after it stopped;
nothing is run, and Snakemake's outputs are not touched). Tables and figures read the measures
CSV (``<report>/tables/measures.csv``) and, where they need curves or meshes, the results folders
it names. ``planned(plan)`` lists the outputs a study plans: those whose groups
it has (the remedy table only with the remedy group enabled).

This module is the catalogue (OUTPUTS), what the outputs read (Context) and the dispatch; the
tables over the measures table are verification.tables, those that also read the runs' own files
verification.run_tables, the figures verification.figures, the report verification.study_report.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import sys

import pandas as pd

from . import run_tables as rt
from . import study as st
from . import study_report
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
        try:
            return pd.read_csv(OUTPUTS[name].path(self.report))
        except pd.errors.EmptyDataError:      # a table with no row and no column: no run for it
            return pd.DataFrame()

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

def measures(plan: st.Plan, done_only: bool = False) -> pd.DataFrame:
    """The runs table with every run's measures (one row per run and group); ``done_only``: of
    the runs done (run_tables.is_done) only."""
    from .measures import measures_table
    runs = st.runs_table(plan)
    if done_only:
        runs = runs[runs["folder"].map(rt.is_done)].reset_index(drop=True)
    return measures_table(runs)


def table(name: str, ctx: Context) -> pd.DataFrame:
    m = ctx.measures
    if name == "summary":
        return rt.summary_table(ctx.plan)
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
        return rt.crosscheck_table(ctx)
    if name == "scaling_check":
        return rt.scaling_check_table(ctx)
    if name == "calibration":
        return rt.calibration_table(ctx)
    if name == "winkler":
        return rt.winkler_prediction_table(ctx)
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
        if pairs.empty:
            fg.nothing_to_show(path, "no cross-check pair of runs done")
            return
        plot_engine_pairs(path, pairs[pairs["compared_on"] == "time"])
    elif name == "scaling_check_curves":
        fg.scaling_check(rt.scaling_pairs(ctx), path)
    elif name == "calibration_fit":
        fits = [(n, ctx.calibration(n)) for n in ctx.plan.calibrations]
        fits = [(n, f) for n, f in fits if f is not None]
        if not fits:
            fg.nothing_to_show(path, "no calibration done")
            return
        name_, fit = fits[0]
        fg.calibration_fit(pd.DataFrame(fit["evaluations"]), ctx.winkler_curve(), fit, path)
    elif name == "winkler_curve":
        fg.winkler_curve(m, ctx.winkler_curve(), path)
    else:
        raise KeyError(name)


def write(name: str, ctx: Context, path: str) -> None:
    """The table (CSV) or figure (PNG) ``name`` of OUTPUTS at ``path``."""
    if OUTPUTS[name].kind == "table":
        table(name, ctx).to_csv(path, index=False)
    else:
        figure(name, ctx, path)


# ---------------------------------------------------------------------------------------------
# The interim report

def in_order(outs: dict) -> list:
    """The names of ``outs`` with every output after those it reads (Output.needs)."""
    order = []

    def visit(name):
        if name not in order:
            for need in outs[name].needs:
                visit(need)
            order.append(name)
    for name in outs:
        visit(name)
    return order


def interim(plan: st.Plan, out_dir: str, experiments_csv: str | None = None) -> int:
    """The report of ``plan`` on its runs done so far, in ``out_dir`` (tables/, figures/,
    report.md, as the full report's folder; built in a temporary sibling, then put in place
    whole). Returns the number of runs it covers (0: nothing done, nothing written)."""
    done = sum(rt.is_done(r.folder) for r in plan.runs.values())
    if done == 0:
        return 0
    tmp = out_dir.rstrip("/") + ".tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    plan = dataclasses.replace(plan, paths={**plan.paths, "report": tmp})
    outs = planned(plan)
    try:
        for folder in ("tables", "figures"):
            os.makedirs(os.path.join(tmp, folder))
        measures(plan, done_only=True).to_csv(measures_path(plan), index=False)
        ctx = Context(plan, experiments_csv)
        for name in in_order(outs):
            write(name, ctx, outs[name].path(tmp))
        study_report.report(ctx, outs, report_path(plan), interim=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if os.path.exists(out_dir):
        old = out_dir.rstrip("/") + ".old"
        shutil.rmtree(old, ignore_errors=True)
        os.replace(out_dir, old)
        os.replace(tmp, out_dir)
        shutil.rmtree(old)
    else:
        os.replace(tmp, out_dir)
    return done


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog=PROG, allow_abbrev=False)
    p.add_argument("name", help="measures, report, interim, or a table or figure of OUTPUTS")
    p.add_argument("--study", default=st.STUDY_YAML)
    p.add_argument("--out", help="the output's path (interim: a folder, default <the study's "
                   "report folder>-interim)")
    p.add_argument("--experiments", help="a user's experiments CSV merged into the project's")
    args = p.parse_args(argv)
    plan = st.load_plan(args.study)
    if args.name == "interim" and args.out is None:
        args.out = plan.paths["report"].rstrip("/") + "-interim"
    if args.out is None:
        p.error(f"{args.name} needs --out")
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    if args.name == "interim":
        done = interim(plan, args.out, args.experiments)
        if not done:
            print(f"{PROG}: interim: none of the {len(plan.runs)} runs of {args.study} is done "
                  "yet; nothing written", file=sys.stderr)
            return 1
        fit = Context(plan).calibration
        calibrated = sum(fit(name) is not None for name in plan.calibrations)
        print(f"{PROG}: interim report on {done} of {len(plan.runs)} runs and {calibrated} of "
              f"{len(plan.calibrations)} calibrations -> {os.path.join(args.out, 'report.md')}")
        return 0
    ctx = Context(plan, args.experiments)
    tmp = args.out + ".tmp"
    if args.name == "measures":
        measures(plan).to_csv(tmp, index=False)
    elif args.name == "report":
        study_report.report(ctx, planned(plan), tmp)
    elif args.name in OUTPUTS:
        if OUTPUTS[args.name].kind == "figure":
            tmp = args.out[:-4] + ".tmp.png"
        write(args.name, ctx, tmp)
    else:
        print(f"{PROG}: error: unknown output {args.name!r} (valid: measures, report, "
              f"{', '.join(OUTPUTS)})", file=sys.stderr)
        return 2
    os.replace(tmp, args.out)
    print(f"{PROG}: {args.name} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
