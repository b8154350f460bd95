"""The L-specimen in YADE: the facet-law plugin (facetlaw.py) run to a stop criterion, results in
the lattice_ref format (run.json, response.csv, facets.npz, crack.vtp, PNG figures, mesh).

    yade -n -x yade_scripts/lspecimen.py [--rate 2.4] [--lmin 0.015] [--seed 1] [--out DIR]
         [--set name=value ...] [--elastic] [--ramp-t0 S] [--t-end S | --u-end M] ...
    yade-batch yade_scripts/rates.table yade_scripts/lspecimen.py    (the same names as columns)

The run stops at --u-end (default 2 mm of load-point displacement) or --t-end, or earlier once
the load force has stayed below --stop-fraction (default 0.05) of its peak while the load point
moved by a tenth of --u-end (and at least the displacement at the peak). Exit status: 0 done,
2 bad input, 3 failed run (diverged); nothing is written then.

Quasi-static rates (below QUASI_STATIC_RATE = 0.01 m/s, e.g. the paper's 0.25 mm/s: 4e6 explicit
steps per mm) are run with mass scaling: the model with all masses times s = (v_qs/v)^2 loaded at
the requested rate v is exactly the true-mass model loaded at v_qs (--qs-rate, default 0.01 m/s)
with times divided by sqrt(s), so that is what runs, with a smooth start over the first
QS_RAMP_M of displacement, and the recorded times are multiplied by sqrt(s). That the load does
not depend on the scaling is checked by a second scaling: --qs-rate 0.005 gives a peak within
2 % (tests/test_yade_engine.py; measured on the default mesh in the issue note). For a static
solution use the implicit engine (python3 -m lattice_ref run).
"""
import argparse
import dataclasses
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from lattice_ref import params as lr_params                                       # noqa: E402
from lattice_ref.geometry import DisconnectedCellError                            # noqa: E402
from lattice_ref.loading import LoadHistory                                       # noqa: E402
from lattice_ref.specimens import SPECIMENS, build_mesh, check_l_min, make_specimen  # noqa: E402
from lattice_ref.stopping import STOP_WINDOW_FRACTION                             # noqa: E402

PROG, SPECIMEN = "lspecimen.py", "lspecimen"
QUASI_STATIC_RATE = 0.01     # m/s, as verification.findings.DYNAMIC_THRESHOLD_M_S
QS_RAMP_M = 2e-5             # m, smooth start of a mass-scaled quasi-static run
DEFAULTS = {"rate": 2.4, "lmin": 0.015, "seed": 1, "out": None, "elastic": False, "ramp_t0": 0.0,
            "t_end": None, "u_end": 2e-3, "dt_safety": 0.8, "stop_fraction": 0.05,
            "qs_rate": QUASI_STATIC_RATE}


def parser():
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                epilog="--set names: material " + ", ".join(
                                    [*lr_params.MATERIAL_DEFAULTS, *lr_params.MATERIAL_OPTIONAL])
                                + "; specimen " + ", ".join(
                                    f.name for f in dataclasses.fields(SPECIMENS[SPECIMEN])))
    p.add_argument("--rate", type=float, help=f"load-point velocity in m/s (default {DEFAULTS['rate']:g})")
    p.add_argument("--lmin", type=float, help=f"minimum nucleus distance in m (default {DEFAULTS['lmin']:g})")
    p.add_argument("--seed", type=int, help=f"mesh seed (default {DEFAULTS['seed']})")
    p.add_argument("--out", help="results folder, must not exist (default results/yade_<case>)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="material or specimen parameter, SI units (repeatable)")
    p.add_argument("--elastic", action="store_true", default=None, help="elastic facets (no damage)")
    p.add_argument("--ramp-t0", type=float, dest="ramp_t0",
                   help="smooth start of the velocity over t0 s (lattice_ref.loading; default 0)")
    p.add_argument("--t-end", type=float, dest="t_end", help="end time in s")
    p.add_argument("--u-end", type=float, dest="u_end",
                   help=f"end displacement in m (default {DEFAULTS['u_end']:g}; ignored with --t-end)")
    p.add_argument("--dt-safety", type=float, dest="dt_safety",
                   help=f"time step / critical time step (default {DEFAULTS['dt_safety']:g})")
    p.add_argument("--qs-rate", type=float, dest="qs_rate",
                   help=f"run rate of the mass-scaled quasi-static case, in (0, "
                        f"{QUASI_STATIC_RATE:g}] m/s (default {DEFAULTS['qs_rate']:g})")
    p.add_argument("--stop-fraction", type=float, dest="stop_fraction",
                   help=f"post-peak stop at this fraction of the peak force, 0 = off "
                        f"(default {DEFAULTS['stop_fraction']:g})")
    return p


def table_values() -> dict:
    """The columns of a yade-batch table line (readParamsFromTable), as CLI-style values: the
    options' names, and any material or specimen parameter (as --set)."""
    from yade import utils
    if not utils.runningInBatch():
        return {}
    names = dict(DEFAULTS)
    names.update(lr_params.MATERIAL_DEFAULTS)
    names.update({n: None for n in lr_params.MATERIAL_OPTIONAL})
    names.update({f.name: f.default for f in dataclasses.fields(SPECIMENS[SPECIMEN])})
    utils.readParamsFromTable(noTableOk=True, **names)
    from yade import O
    from yade.params import table
    given = [item.partition("=")[0] for item in O.tags["params"].split(",") if item]
    values = {"set": []}
    for name in given:
        value = getattr(table, name)
        if name in DEFAULTS:
            values[name] = value
        else:
            values["set"].append(f"{name}={value}")
    return values


def options(argv) -> dict:
    """Defaults, then the batch table line, then the command line."""
    args = vars(parser().parse_args(argv))
    merged = dict(DEFAULTS)
    table = table_values()
    sets = table.pop("set", []) + args.pop("set")
    merged.update(table)
    merged.update({k: v for k, v in args.items() if v is not None})
    merged["set"] = sets
    return merged


def check(opts: dict) -> None:
    """ValueError for bad numbers (before any work is done)."""
    for name in ("rate", "ramp_t0", "t_end", "u_end", "dt_safety", "stop_fraction", "qs_rate"):
        value = opts[name]
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"--{name.replace('_', '-')} needs a number, got {value!r}")
    LoadHistory(rate=opts["rate"], ramp_t0=opts["ramp_t0"])      # rate > 0, ramp_t0 >= 0
    if not 0 < opts["qs_rate"] <= QUASI_STATIC_RATE:
        raise ValueError(f"--qs-rate must be in (0, {QUASI_STATIC_RATE:g}] m/s, got {opts['qs_rate']:g}")
    if opts["rate"] < QUASI_STATIC_RATE and opts["ramp_t0"]:
        raise ValueError(f"--ramp-t0 does not apply to a quasi-static rate (< {QUASI_STATIC_RATE:g} "
                         f"m/s): its mass-scaled run starts smoothly over {QS_RAMP_M:g} m")
    for name in ("t_end", "u_end", "dt_safety"):
        if opts[name] is not None and not opts[name] > 0:
            raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {opts[name]:g}")
    if not 0 <= opts["stop_fraction"] < 1:
        raise ValueError(f"--stop-fraction must be in [0, 1), got {opts['stop_fraction']:g}")
    if isinstance(opts["seed"], bool) or not isinstance(opts["seed"], int) or opts["seed"] < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {opts['seed']!r}")


def default_out(opts: dict) -> str:
    tag = f"v{opts['rate']:g}_l{1e3 * opts['lmin']:g}mm_s{opts['seed']}"
    return os.path.join("results", f"yade_{SPECIMEN}_{tag}{'_elastic' if opts['elastic'] else ''}")


def loading(opts: dict) -> tuple[LoadHistory, float, float]:
    """(history of the run, its end time, time scale = sqrt(mass scale)) for the options."""
    rate = opts["rate"]
    if rate < QUASI_STATIC_RATE:
        v_run = opts["qs_rate"]
        history, time_scale = LoadHistory(v_run, 2 * QS_RAMP_M / v_run), v_run / rate
    else:
        history, time_scale = LoadHistory(rate, opts["ramp_t0"]), 1.0
    t_end = opts["t_end"] / time_scale if opts["t_end"] else history.time_at_displacement(opts["u_end"])
    return history, t_end, time_scale


def main(argv) -> int:
    try:
        opts = options(argv)
        check(opts)
        settings = lr_params.parse_set(opts["set"])
        material, spec_params = lr_params.split_settings(
            settings, [f.name for f in dataclasses.fields(SPECIMENS[SPECIMEN])])
        law = lr_params.make_law(material, elastic=opts["elastic"])
        specimen = make_specimen(SPECIMEN, **spec_params)
        check_l_min(specimen, opts["lmin"])
        out = opts["out"] or default_out(opts)
        if os.path.exists(out):
            raise FileExistsError(f"output folder {out} exists; choose another --out or remove it")
        history, t_end, time_scale = loading(opts)
        mesh = build_mesh(specimen, opts["lmin"], opts["seed"])
        law.facet_constants(mesh.facet_length)          # snap-back check of the law
    except (ValueError, FileExistsError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    except DisconnectedCellError as err:
        print(f"{PROG}: error: {err}; try another --seed", file=sys.stderr)
        return 2
    from yade_scripts import facetlaw   # imports YADE: after the input checks, which fail fast
    print(f"{PROG}: {SPECIMEN}, {mesh.n_particles} particles, {mesh.n_facets} facets, "
          f"rate {opts['rate']:g} m/s, {'elastic' if opts['elastic'] else 'damage'} law, "
          f"t_end {t_end * time_scale:.4g} s -> {out}")
    if time_scale != 1:
        print(f"{PROG}: quasi-static: mass scaling {time_scale ** 2:.4g}, run at {history.rate:g} "
              f"m/s (smooth start over {QS_RAMP_M:g} m), times x {time_scale:.4g}")
    engine = facetlaw.build(mesh, law, history, dt_safety=opts["dt_safety"], t_end=t_end,
                            stop_fraction=opts["stop_fraction"],
                            stop_window=STOP_WINDOW_FRACTION * float(history.displacement(t_end)))
    try:
        status = facetlaw.run(engine, t_end)
    except facetlaw.Diverged as err:
        print(f"{PROG}: error: {err}; nothing written", file=sys.stderr)
        return 3
    info = {"rate_m_s": opts["rate"], "elastic": bool(opts["elastic"]), "seed": opts["seed"],
            "l_min_m": opts["lmin"], "specimen": specimen.parameters(), "material": material,
            "ramp_t0_s": opts["ramp_t0"], "t_end_s": t_end * time_scale, "u_end_m": opts["u_end"],
            "command": " ".join([PROG, *argv])}
    if time_scale != 1:
        info["quasi_static"] = {"run_rate_m_s": history.rate, "run_ramp_t0_s": history.ramp_t0,
                                "mass_scale": time_scale ** 2, "time_scale": time_scale}
    run = facetlaw.write_results(engine, out, status, info, time_scale)
    print(f"{PROG}: {status['steps']} steps in {status['wall_s']:.1f} s ({status['stop_reason']}); "
          f"peak force {run['peak_force_N'] / 1e3:.4g} kN at {1e3 * run['disp_at_peak_m']:.4g} mm; "
          f"results in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
