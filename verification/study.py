"""The verification study as data: verification/study.yaml (or another study file) expanded into
run specs, pure functions (nothing is run). verification/Snakefile plans one rule per run from
them; the analysis layer reads the runs table (``runs_table``: the study tags of
verification.tables.STUDY_TAGS, one row per run and group).

    python3 -m verification.study [--study FILE] [--list] [--estimate] [--count] [--progress]
    python3 -m verification.study --check-experiments FILE     (exit 2 naming the bad column)

A study file (study.yaml documents the keys) has ``paths`` (runs, report), ``engines`` (command,
accept_exit), ``setups`` (specimen and --set values), ``defaults`` (setup, l_min, seed, options and, for
rates below the quasi-static threshold, quasi_static_options over them),
``variants``, ``groups`` (each a list of run blocks; ``enabled: false`` plans nothing of it) and
``calibrations``. A file with ``inherit: OTHER.yaml`` takes every top-level section it does not
give from OTHER (relative to itself); ``groups`` and ``calibrations`` are inherited by name (a
group given replaces the inherited one of that name). A run block is a product over its
list-valued axes AXES; each point is one run whose id is built from the axes (``run_id``), so a
run named by several groups (the rate series reused as the parametric reference) is one id, one
command and one results folder, listed in each group.

Runs may depend on others, resolved when they start (verification/runner.py): ``dt_from:
ENGINE`` takes ``--dt`` from that engine's run of the same case (run.json dt_s); a variant with
``fit: NAME`` takes ``--set ft=... --set Gt=...`` from calibration NAME's calibration.json.
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import os
import re
import shlex
import sys

import pandas as pd
import yaml

from lattice_ref.material import meso_elastic
from lattice_ref.params import MATERIAL_DEFAULTS
from lattice_ref.runconfig import QUASI_STATIC_RATE

from . import cost

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STUDY_YAML = os.path.join("verification", "study.yaml")
QUICK_YAML = os.path.join("verification", "study-quick.yaml")

ENGINES = ("yade", "lattice_ref")
AXES = ("engine", "setup", "l_min", "rate", "variant", "dt_safety", "seed")  # product order
DEFAULT_KEYS = ("setup", "l_min", "seed", "options", "quasi_static_options")
BLOCK_KEYS = (*AXES, "options", "dt_from")
GROUP_KEYS = ("runs", "options", "enabled", "title")
VARIANT_KEYS = ("id", "parameter", "factor", "set", "elastic", "ramp_t0", "options", "fit", "remedy")
SETUP_KEYS = ("specimen", "set")
TOP_KEYS = ("study", "title", "inherit", "paths", "engines", "setups", "defaults", "variants",
            "rates", "groups", "calibrations")
CALIBRATION_KEYS = ("engine", "setup", "l_min", "seed", "rate", "options", "ft0", "l_t_bounds",
                    "lambda_bounds", "xatol", "maxiter", "work_displacement", "experiment")
DEFAULT_SETUP = "paper"
LOG_FOLDER = "_logs"
BENCHMARK_FOLDER = "_benchmarks"


class StudyError(ValueError):
    """A malformed study file: the message names the file and the place in it."""


# ---------------------------------------------------------------------------------------------
# Loading

class _Loader(yaml.SafeLoader):
    """YAML 1.2 floats: PyYAML (YAML 1.1) reads 1e-3 and 2.0e3 as strings."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)
                   |[-+]?(?:[0-9][0-9_]*)\.[0-9_]*
                   |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?)$""", re.X),
    list("-+0123456789."))


def read_yaml(path: str) -> dict:
    with open(path, encoding="utf-8") as f:
        data = yaml.load(f, Loader=_Loader)  # noqa: S506 (a SafeLoader)
    if not isinstance(data, dict):
        raise StudyError(f"{path}: a study file is a mapping of sections ({', '.join(TOP_KEYS)})")
    return data


def load(path: str = STUDY_YAML) -> dict:
    """The study file at ``path`` with its ``inherit`` chain resolved (the ``file`` key records
    ``path``); checked by ``expand``."""
    data = read_yaml(path)
    data["file"] = path
    base = data.pop("inherit", None)
    if base is None:
        return data
    parent = load(os.path.join(os.path.dirname(path), base))
    merged = {**parent, **{k: v for k, v in data.items() if k not in ("groups", "calibrations")}}
    for key in ("groups", "calibrations"):
        merged[key] = {**(parent.get(key) or {}), **(data.get(key) or {})}
    merged["file"] = path
    return merged


# ---------------------------------------------------------------------------------------------
# Run specs

@dataclasses.dataclass
class Run:
    """One simulation: ``command`` (engine command + ``args``; ``--out folder`` is added when it
    runs, and --dt / the fitted --set values where ``dt_from`` / ``fit_from`` name them)."""
    id: str
    engine: str
    command: list
    args: list
    folder: str
    log: str
    benchmark: str
    tags: dict                    # study tags (verification.tables.STUDY_TAGS without group, folder)
    groups: list
    accept_exit: list
    dt_from: str | None = None    # id of the run whose dt_s this run takes
    fit_from: str | None = None   # name of the calibration whose ft, Gt this run takes
    cost_s: float = math.nan      # estimated core seconds (verification.cost.run_cost_s)
    rule: str = ""                # the Snakemake rule name

    def shell(self) -> str:
        return shlex.join(self.command)


@dataclasses.dataclass
class Calibration:
    """The identification of ft and Gt (verification/calibration.py): its engine command without
    ft and Gt, and its settings."""
    name: str
    id: str
    engine: str
    command: list
    args: list
    folder: str
    log: str
    benchmark: str
    settings: dict
    tags: dict
    E0: float
    accept_exit: list
    cost_s: float = math.nan
    rule: str = ""


@dataclasses.dataclass
class Plan:
    study: dict
    runs: dict                    # id -> Run (every run once)
    groups: dict                  # group -> [id, ...]
    calibrations: dict            # name -> Calibration
    paths: dict

    @property
    def jobs(self) -> int:
        """Snakemake jobs of the simulations (runs and calibrations)."""
        return len(self.runs) + len(self.calibrations)


def _number(value, where: str, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or (positive and not value > 0):
        raise StudyError(f"{where}: needs a number{' > 0' if positive else ''}, got {value!r}")
    return float(value)


def _fmt(value) -> str:
    """A number for a command line or an id: integers plainly, floats exactly (repr)."""
    if isinstance(value, bool):
        raise TypeError(value)
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def _g(value: float) -> str:
    return f"{value:g}"


def rule_name(run_id: str) -> str:
    """The Snakemake rule of a run: the id with every other character than [A-Za-z0-9] as _."""
    return "run_" + re.sub(r"[^A-Za-z0-9]+", "_", run_id).strip("_")


def run_id(engine: str, setup: str, l_min: float, rate: float, variant_id: str | None,
           dt_safety: float | None, seed: int) -> str:
    """engine/[setup/]l<mm>/v<rate>/[variant/][dt<safety>/]s<seed>; run folders never nest (a
    variant is a sibling folder of the seeds, not inside the reference run's folder)."""
    parts = [engine] + ([] if setup == DEFAULT_SETUP else [setup])
    parts += [f"l{_g(1e3 * l_min)}", f"v{_g(rate)}"]
    parts += [variant_id] if variant_id else []
    parts += [f"dt{_g(dt_safety)}"] if dt_safety is not None else []
    return "/".join(parts + [f"s{seed}"])


def _list(value) -> list:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _options_args(options: dict, where: str) -> list:
    args = []
    for name, value in options.items():
        if not re.fullmatch(r"[a-z][a-z0-9-]*", str(name)):
            raise StudyError(f"{where}: option {name!r} is not a command-line option name "
                             "(lower case, dashes)")
        if value is None or value is False:
            continue
        if value is True:
            args.append(f"--{name}")
        elif isinstance(value, (int, float)):
            args += [f"--{name}", _fmt(value)]
        elif isinstance(value, str):
            args += [f"--{name}", value]
        else:
            raise StudyError(f"{where}: option {name}: needs a number, a string, true or null, "
                             f"got {value!r}")
    return args


def _check_keys(d, allowed, where: str) -> dict:
    if not isinstance(d, dict):
        raise StudyError(f"{where}: needs a mapping, got {d!r}")
    unknown = [k for k in d if k not in allowed]
    if unknown:
        raise StudyError(f"{where}: unknown key {unknown[0]!r} (valid: {', '.join(allowed)})")
    return d


def _setup_values(study: dict, name: str, where: str) -> dict:
    setups = study.get("setups") or {}
    if name not in setups:
        raise StudyError(f"{where}: unknown setup {name!r} (the file's setups: "
                         f"{', '.join(setups)})")
    setup = _check_keys(setups[name], SETUP_KEYS, f"{study['file']}: setups.{name}")
    if "specimen" not in setup:
        raise StudyError(f"{study['file']}: setups.{name}: needs a specimen")
    return setup


def _material_value(setup: dict, parameter: str, where: str) -> float:
    sets = setup.get("set") or {}
    if parameter in sets:
        return _number(sets[parameter], where)
    if parameter not in MATERIAL_DEFAULTS:
        raise StudyError(f"{where}: parameter {parameter!r} has no default to multiply (valid: "
                         f"{', '.join(MATERIAL_DEFAULTS)})")
    return float(MATERIAL_DEFAULTS[parameter])


@dataclasses.dataclass(frozen=True)
class _Case:
    engine: str
    setup: str
    l_min: float
    rate: float
    variant: str
    dt_safety: float | None
    seed: int


def _expand_block(study, group, block, where) -> list[tuple[_Case, dict]]:
    _check_keys(block, BLOCK_KEYS, where)
    defaults = study.get("defaults") or {}
    axes = {"engine": block.get("engine"), "setup": block.get("setup", defaults.get("setup", DEFAULT_SETUP)),
            "l_min": block.get("l_min", defaults.get("l_min")), "rate": block.get("rate"),
            "variant": block.get("variant", "reference"), "dt_safety": block.get("dt_safety"),
            "seed": block.get("seed", defaults.get("seed", 1))}
    for name in ("engine", "l_min", "rate"):
        if axes[name] is None:
            raise StudyError(f"{where}: needs {name}")
    points = []
    for values in itertools.product(*(_list(axes[a]) for a in AXES)):
        case = dict(zip(AXES, values))
        if case["engine"] not in ENGINES:
            raise StudyError(f"{where}: unknown engine {case['engine']!r} (valid: {', '.join(ENGINES)})")
        seed = case["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise StudyError(f"{where}: seed needs an integer >= 0, got {seed!r}")
        dt_safety = case["dt_safety"]
        points.append(_Case(case["engine"], str(case["setup"]), _number(case["l_min"], f"{where}: l_min"),
                            _number(case["rate"], f"{where}: rate"), str(case["variant"]),
                            None if dt_safety is None else _number(dt_safety, f"{where}: dt_safety"),
                            seed))
    return points


def _variant(study, name, where) -> dict:
    variants = study.get("variants") or {}
    if name not in variants:
        raise StudyError(f"{where}: unknown variant {name!r} (the file's variants: {', '.join(variants)})")
    return _check_keys(variants[name] or {}, VARIANT_KEYS, f"{study['file']}: variants.{name}")


def _make_run(study, case: _Case, group_options: dict, block: dict, where: str) -> Run:
    engines = study.get("engines") or {}
    if case.engine not in engines:
        raise StudyError(f"{study['file']}: engines: no engine {case.engine!r}")
    engine = _check_keys(engines[case.engine], ("command", "accept_exit"),
                         f"{study['file']}: engines.{case.engine}")
    setup = _setup_values(study, case.setup, where)
    variant = _variant(study, case.variant, where)
    sets = dict(setup.get("set") or {})
    parameter, factor = variant.get("parameter"), float(variant.get("factor", 1.0))
    if parameter is not None:
        if "factor" not in variant:
            raise StudyError(f"{study['file']}: variants.{case.variant}: a parameter needs a factor")
        sets[parameter] = factor * _material_value(setup, parameter, f"variants.{case.variant}")
    sets.update(variant.get("set") or {})
    defaults = study.get("defaults") or {}
    quasi_static = defaults.get("quasi_static_options", {}) if case.rate < QUASI_STATIC_RATE else {}
    options = {**defaults.get("options", {}), **quasi_static, **group_options,
               **(block.get("options") or {}), **(variant.get("options") or {})}
    ramp_t0 = float(variant.get("ramp_t0", 0.0))
    elastic = bool(variant.get("elastic", False))
    args = ["--specimen", setup["specimen"], "--rate", _fmt(case.rate), "--lmin", _fmt(case.l_min),
            "--seed", str(case.seed)]
    for name, value in sets.items():
        args += ["--set", f"{name}={_fmt(_number(value, f'{where}: --set {name}'))}"]
    if elastic:
        args.append("--elastic")
    if ramp_t0:
        args += ["--ramp-t0", _fmt(ramp_t0)]
    if case.dt_safety is not None and case.engine == "yade":
        args += ["--dt-safety", _fmt(case.dt_safety)]
    args += _options_args(options, where)
    if variant.get("fit") is not None and not isinstance(variant["fit"], str):
        raise StudyError(f"{study['file']}: variants.{case.variant}: fit names a calibration")
    rid = run_id(case.engine, case.setup, case.l_min, case.rate, variant.get("id"),
                 case.dt_safety, case.seed)
    paths = study["paths"]
    tags = {"id": rid, "engine": case.engine, "specimen": setup["specimen"], "rate_m_s": case.rate,
            "seed": case.seed, "l_min_m": case.l_min, "elastic": elastic, "variant": case.variant,
            "parameter": parameter, "factor": factor, "ramp_t0_s": ramp_t0, "setup": case.setup,
            "dt_safety": case.dt_safety, "remedy": variant.get("remedy")}
    dt_from = None
    if block.get("dt_from") is not None:
        if block["dt_from"] not in ENGINES or block["dt_from"] == case.engine:
            raise StudyError(f"{where}: dt_from names the other engine, got {block['dt_from']!r}")
        dt_from = run_id(block["dt_from"], case.setup, case.l_min, case.rate, variant.get("id"),
                         case.dt_safety, case.seed)
    return Run(id=rid, engine=case.engine, command=[*engine["command"], *args], args=args,
               folder=os.path.join(paths["runs"], rid),
               log=os.path.join(paths["runs"], LOG_FOLDER, rid + ".log"),
               benchmark=os.path.join(paths["runs"], BENCHMARK_FOLDER, rid + ".tsv"),
               tags=tags, groups=[], accept_exit=list(engine.get("accept_exit", [0])),
               dt_from=dt_from, fit_from=variant.get("fit"), rule=rule_name(rid))


def _make_calibration(study, name: str, spec: dict) -> Calibration:
    where = f"{study['file']}: calibrations.{name}"
    _check_keys(spec, CALIBRATION_KEYS, where)
    for key in ("engine", "setup", "l_min", "rate", "ft0", "l_t_bounds", "work_displacement"):
        if key not in spec:
            raise StudyError(f"{where}: needs {key}")
    case = _Case(spec["engine"], spec["setup"], _number(spec["l_min"], f"{where}: l_min"),
                 _number(spec["rate"], f"{where}: rate"), "reference", None, int(spec.get("seed", 1)))
    run = _make_run(study, case, {}, {"options": spec.get("options") or {}}, where)
    setup = _setup_values(study, spec["setup"], where)
    E = _material_value(setup, "E", where)
    nu = _material_value(setup, "nu", where)
    bounds = [_number(b, f"{where}: l_t_bounds") for b in spec["l_t_bounds"]]
    lam = [_number(b, f"{where}: lambda_bounds") for b in spec.get("lambda_bounds", [0.25, 4.0])]
    if len(bounds) != 2 or not bounds[0] < bounds[1] or len(lam) != 2 or not lam[0] < lam[1]:
        raise StudyError(f"{where}: l_t_bounds and lambda_bounds are [low, high] with low < high")
    settings = {"ft0": _number(spec["ft0"], f"{where}: ft0"), "l_t_bounds": bounds,
                "lambda_bounds": lam, "xatol": _number(spec.get("xatol", 0.02), f"{where}: xatol"),
                "maxiter": int(spec.get("maxiter", 12)),
                "work_displacement": _number(spec["work_displacement"], f"{where}: work_displacement"),
                "experiment": spec.get("experiment", "winkler-series-A")}
    cid = f"calibration/{name}"
    paths = study["paths"]
    tags = {**run.tags, "id": cid, "variant": "calibration"}
    return Calibration(name=name, id=cid, engine=run.engine, command=run.command, args=run.args,
                       folder=os.path.join(paths["runs"], cid),
                       log=os.path.join(paths["runs"], LOG_FOLDER, cid + ".log"),
                       benchmark=os.path.join(paths["runs"], BENCHMARK_FOLDER, cid + ".tsv"),
                       settings=settings, tags=tags, E0=float(meso_elastic(E, nu)[0]),
                       accept_exit=run.accept_exit, rule=rule_name(cid))


def expand(study: dict) -> Plan:
    """The plan of ``study`` (``load``): every run once, the groups' members, the calibrations.
    StudyError names the place of anything malformed: unknown keys, engines, setups, variants,
    a dt_from or fit that names nothing, two different runs of one id."""
    file = study.get("file", "study")
    _check_keys(study, (*TOP_KEYS, "file"), file)
    _check_keys(study.get("defaults") or {}, DEFAULT_KEYS, f"{file}: defaults")
    paths = _check_keys(study.get("paths") or {}, ("runs", "report"), f"{file}: paths")
    if set(paths) != {"runs", "report"}:
        raise StudyError(f"{file}: paths needs runs and report")
    study = {**study, "paths": paths, "file": file}
    calibrations = {name: _make_calibration(study, name, spec or {})
                    for name, spec in (study.get("calibrations") or {}).items()}
    runs, groups = {}, {}
    for group, body in (study.get("groups") or {}).items():
        where = f"{file}: groups.{group}"
        body = _check_keys(body or {}, GROUP_KEYS, where)
        if not body.get("enabled", True):
            continue
        members = []
        for k, block in enumerate(body.get("runs") or []):
            bwhere = f"{where}.runs[{k}]"
            for case in _expand_block(study, group, block, bwhere):
                run = _make_run(study, case, body.get("options") or {}, block, bwhere)
                known = runs.get(run.id)
                if known is None:
                    runs[run.id] = known = run
                elif known.command != run.command or known.dt_from != run.dt_from \
                        or known.fit_from != run.fit_from:
                    raise StudyError(f"{bwhere}: run {run.id} is planned twice with different "
                                     f"commands:\n  {known.shell()}\n  {run.shell()}")
                if group not in known.groups:
                    known.groups.append(group)
                if run.id not in members:
                    members.append(run.id)
        groups[group] = members
    for run in runs.values():
        if run.dt_from is not None and run.dt_from not in runs:
            raise StudyError(f"{file}: run {run.id} takes its dt from {run.dt_from}, which the "
                             "study does not plan")
        if run.fit_from is not None and run.fit_from not in calibrations:
            raise StudyError(f"{file}: run {run.id} takes fitted values from calibration "
                             f"{run.fit_from!r}, which the study does not define")
    names = [r.rule for r in runs.values()] + [c.rule for c in calibrations.values()]
    if len(set(names)) != len(names):
        raise StudyError(f"{file}: two runs map to one rule name")
    plan = Plan(study=study, runs=runs, groups=groups, calibrations=calibrations, paths=paths)
    for run in runs.values():
        run.cost_s = cost.run_cost_s(run.engine, run.args,
                                     runs[run.dt_from].args if run.dt_from else None)
    for cal in calibrations.values():
        cal.cost_s = cost.calibration_cost_s(cal.engine, cal.args, cal.settings["maxiter"])
    return plan


def load_plan(path: str = STUDY_YAML) -> Plan:
    return expand(load(path))


def runs_table(plan: Plan) -> pd.DataFrame:
    """One row per run and group: the study tags (verification.tables.STUDY_TAGS, plus setup,
    dt_safety, remedy) and ``folder``; the input of verification.measures.measures_table."""
    rows = [{**run.tags, "group": group, "folder": run.folder}
            for group, members in plan.groups.items() for run in (plan.runs[i] for i in members)]
    columns = ["id", "group", "engine", "specimen", "rate_m_s", "seed", "l_min_m", "elastic",
               "variant", "parameter", "factor", "ramp_t0_s", "setup", "dt_safety", "remedy", "folder"]
    return pd.DataFrame(rows, columns=columns)


# ---------------------------------------------------------------------------------------------
# Cost estimate (the per-run model: verification.cost)

def estimate(plan: Plan) -> pd.DataFrame:
    """Core hours per group: each run counted once, in the first group that lists it (later
    groups reuse it: ``reused``); calibrations as their own rows; a total row."""
    rows, seen = [], set()
    for group, members in plan.groups.items():
        new = [plan.runs[i] for i in members if i not in seen]
        seen.update(r.id for r in new)
        by_engine = {e: sum(r.cost_s for r in new if r.engine == e) for e in ENGINES}
        costliest = max(new, key=lambda r: r.cost_s) if new else None
        rows.append({"group": group, "runs": len(new), "reused": len(members) - len(new),
                     **{f"{e}_core_h": by_engine[e] / 3600 for e in ENGINES},
                     "core_h": sum(by_engine.values()) / 3600,
                     "results_GB": sum(cost.result_bytes(r.args) for r in new) / 1e9,
                     "costliest_run": costliest.id if costliest else "",
                     "costliest_core_h": costliest.cost_s / 3600 if costliest else 0.0})
    for cal in plan.calibrations.values():
        rows.append({"group": cal.id, "runs": cal.settings["maxiter"], "reused": 0,
                     **{f"{e}_core_h": (cal.cost_s / 3600 if e == cal.engine else 0.0) for e in ENGINES},
                     "core_h": cal.cost_s / 3600,
                     "results_GB": cal.settings["maxiter"] * cost.result_bytes(cal.args) / 1e9,
                     "costliest_run": f"{cal.id} (one evaluation)",
                     "costliest_core_h": cal.cost_s / cal.settings["maxiter"] / 3600})
    table = pd.DataFrame(rows)
    total = {"group": "total", "runs": int(table["runs"].sum()), "reused": int(table["reused"].sum()),
             **{c: table[c].sum() for c in ("yade_core_h", "lattice_ref_core_h", "core_h",
                                             "results_GB")},
             "costliest_run": "", "costliest_core_h": math.nan}
    return pd.concat([table, pd.DataFrame([total])], ignore_index=True)


def costliest_runs(plan: Plan, n: int = 10) -> pd.DataFrame:
    runs = sorted(plan.runs.values(), key=lambda r: -r.cost_s)[:n]
    return pd.DataFrame([{"id": r.id, "groups": ", ".join(r.groups), "core_h": r.cost_s / 3600}
                         for r in runs])


# ---------------------------------------------------------------------------------------------
# Command line

def _print_estimate(plan: Plan) -> None:
    table = estimate(plan)
    total = table["core_h"].iloc[-1]
    print(f"{plan.study['file']}: {len(plan.runs)} runs and {len(plan.calibrations)} "
          f"calibration(s); estimated cost (core hours; upper bound: runs to u-end)")
    print(table.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    print(f"\ntotal {total:.1f} core hours, {total / 2:.1f} h on 2 cores, "
          f"{table['results_GB'].iloc[-1]:.2f} GB of results; the costliest runs:")
    print(costliest_runs(plan).to_string(index=False, float_format=lambda x: f"{x:.3f}"))


def _print_progress(plan: Plan, cores: int) -> None:
    """What is done of the study (verification.run_tables.summary_table) and what is left. It
    counts results folders: a run whose command line changed since it ran (Snakemake reruns it;
    ``snakemake -n`` lists it) counts as done."""
    from .run_tables import summary_table
    table = summary_table(plan)
    hours = {"estimated_core_s": "estimated_core_h", "done_estimated_core_s": "done_estimated_core_h",
             "missing_estimated_core_s": "missing_estimated_core_h", "job_wall_s": "job_core_h"}
    for seconds, name in hours.items():
        table[name] = table.pop(seconds) / 3600
    total = table.iloc[-1]
    print(f"{plan.study['file']}: {int(total['done'])} of {int(total['planned'])} jobs done "
          f"({int(total['incomplete'])} incomplete), {total['results_MB']:.0f} MB")
    print(table.drop(columns=["incomplete_ids"]).to_string(index=False,
                                                            float_format=lambda x: f"{x:.2f}"))
    ratio = total["job_core_h"] / total["done_estimated_core_h"] if total["done"] else math.nan
    print(f"\nthe done jobs ran {total['job_core_h']:.2f} core hours against "
          f"{total['done_estimated_core_h']:.2f} estimated (x{ratio:.2f}); the missing ones are "
          f"estimated at {total['missing_estimated_core_h']:.2f} core hours, "
          f"{total['missing_estimated_core_h'] / cores:.2f} h on {cores} cores")


def main(argv=None) -> int:
    from lattice_ref import runconfig as rc
    p = rc.ArgumentParser(prog="python3 -m verification.study", description=__doc__.split("\n\n")[0])
    p.add_argument("--study", default=STUDY_YAML, help=f"study file (default {STUDY_YAML})")
    p.add_argument("--list", action="store_true", help="print every run: id, groups, command")
    p.add_argument("--estimate", action="store_true", help="print the cost estimate per group")
    p.add_argument("--count", action="store_true", help="print the number of simulation jobs")
    p.add_argument("--progress", action="store_true",
                   help="print what is done (results folders, Snakemake's job times) and what is left")
    p.add_argument("--cores", type=int, default=os.cpu_count() or 1,
                   help="cores for the time left in --progress (default: this machine's)")
    p.add_argument("--check-experiments", dest="experiments", metavar="FILE",
                   help="check a user's experiments CSV (exit 2 naming the bad column)")
    try:
        args = p.parse_args(argv)
        if args.cores < 1:
            raise rc.BadInput(f"--cores must be a whole number >= 1, got {args.cores}")
    except rc.BadInput as err:
        return rc.fail(p.prog, err)
    if args.experiments is not None:
        from .experiments import read_experiments
        try:
            if not os.path.isfile(args.experiments):
                raise ValueError(f"{args.experiments}: no such file")
            read_experiments(extra=args.experiments)
        except ValueError as err:
            return rc.fail("EXPERIMENTS", err)
        return 0
    try:
        plan = load_plan(args.study)
    except (StudyError, OSError, yaml.YAMLError) as err:
        return rc.fail(p.prog, err)
    if args.list:
        for run in plan.runs.values():
            extra = (f" [--dt from {run.dt_from}]" if run.dt_from else "") + \
                (f" [ft, Gt from calibration {run.fit_from}]" if run.fit_from else "")
            print(f"{run.id}  ({', '.join(run.groups)})\n    {run.shell()}{extra}")
        for cal in plan.calibrations.values():
            print(f"{cal.id}\n    {shlex.join(cal.command)} [--set ft, Gt searched]")
    if args.count:
        print(plan.jobs)
    if args.progress:
        _print_progress(plan, args.cores)
    if args.estimate or not (args.list or args.count or args.progress):
        _print_estimate(plan)
    return 0


if __name__ == "__main__":
    sys.exit(main())
