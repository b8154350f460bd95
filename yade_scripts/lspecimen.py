"""The L-specimen in YADE: the facet-law plugin (facetlaw.py) run to a stop criterion, results in
the lattice_ref format (run.json, response.csv, facets.npz, crack.vtp, PNG figures, mesh).

    yade -n -x yade_scripts/lspecimen.py [--specimen lspecimen|lpanel] [--rate 2.4] [--lmin 0.015]
         [--seed 1] [--out DIR] [--set name=value ...] [--elastic] [--ramp-t0 S]
         [--t-end S | --u-end M] [--shapes polyhedra|spheres|none] [--live-every N]
         [--vtk-every N] ...
    yade yade_scripts/lspecimen.py ...     (with the GUI: the cells coloured by damage and the
                                            yade.plot curves while it runs; look.py)
    /usr/bin/python3 yade_scripts/lspecimen.py ...      (the same, without YADE's servers)
    yade-batch yade_scripts/rates.table yade_scripts/lspecimen.py    (the same names as columns)

The run stops at --u-end (default 2 mm of load-point displacement) or --t-end, or earlier once
the mean load force over the last tenth of --u-end of load-point travel (and at least the
displacement at the peak), all after the peak, is below --stop-fraction (default 0.05) of the peak
(lattice_ref/stopping.py). --specimen chooses the L (lattice_ref.specimens): lspecimen (the
paper's, default) or lpanel (Winkler's panel, 100 mm thick, bottom edge fixed); a yade-batch table
may name it in a ``specimen`` column. Exit status
(lattice_ref.runconfig): 0 done, 2 bad input (nothing written), 3 diverged (results written,
"complete": false), 128 + N stopped by signal N (results written, "complete": false).

Quasi-static rates (below QUASI_STATIC_RATE = 0.01 m/s, e.g. the paper's 0.25 mm/s: 4e6 explicit
steps per mm) are run with mass scaling: the model with all masses times s = (v_qs/v)^2 loaded at
the requested rate v is exactly the true-mass model loaded at v_qs (--qs-rate, default 0.01 m/s)
with times divided by sqrt(s), so that is what runs, with a smooth start over the first
QS_RAMP_M of displacement, and the recorded times are multiplied by sqrt(s). That the load does
not depend on the scaling is checked by a second scaling: --qs-rate 0.005 gives a peak within
QS_SCALING_AGREEMENT (tests/test_yade_engine.py). For a static solution use the implicit engine
(python3 -m lattice_ref run).
"""
import dataclasses
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

import yade_scripts                                                               # noqa: E402,F401
from lattice_ref import params as lr_params                                       # noqa: E402
from lattice_ref import runconfig as rc                                           # noqa: E402
from lattice_ref.loading import LoadHistory                                       # noqa: E402
from lattice_ref.specimens import SPECIMENS, check_l_min, make_specimen           # noqa: E402
from lattice_ref.stopping import STOP_WINDOW_FRACTION                             # noqa: E402

PROG, SPECIMEN = "lspecimen.py", "lspecimen"     # SPECIMEN: the default of --specimen
SPECIMEN_CHOICES = ("lspecimen", "lpanel")      # the L-shaped specimens of lattice_ref.specimens
QS_RAMP_M = 2e-5             # m, smooth start of a mass-scaled quasi-static run
QS_SCALING_AGREEMENT = 0.01    # peaks of two mass scalings agree within this (tested; README)
ENGINE_OPTIONS = {"dt_safety": rc.DT_SAFETY, "dt": None, "qs_rate": rc.QUASI_STATIC_RATE}
LOOK_OPTIONS = {"shapes": None, "live_every": None}   # display only (yade_scripts/look.py); shapes
                                                      # None: polyhedra with the GUI or --vtk-every
                                                      # (3 s to build at 15 mm), none otherwise
LIVE_UPDATES = 200         # with the GUI, the default --live-every gives about this many updates


def _specimen_fields(name: str) -> list[str]:
    return [f.name for f in dataclasses.fields(SPECIMENS[name])]


def parser():
    p = rc.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                          epilog="--set names: material " + ", ".join(
                              [*lr_params.MATERIAL_DEFAULTS, *lr_params.MATERIAL_OPTIONAL])
                          + "; specimen " + "; ".join(
                              f"{name}: " + ", ".join(_specimen_fields(name))
                              for name in SPECIMEN_CHOICES))
    p.add_argument("--specimen", choices=SPECIMEN_CHOICES,
                   help=f"the L-shaped specimen (default {SPECIMEN})")
    rc.add_case_arguments(p)
    step = p.add_mutually_exclusive_group()
    step.add_argument("--dt-safety", type=float, dest="dt_safety",
                      help=f"time step / critical time step, in (0, 1] (default {rc.DT_SAFETY:g})")
    step.add_argument("--dt", type=float, help="time step in s, in (0, dt_crit] (default: "
                                               "--dt-safety x dt_crit)")
    p.add_argument("--qs-rate", type=float, dest="qs_rate",
                   help=f"run rate of the mass-scaled quasi-static case, in (0, "
                        f"{rc.QUASI_STATIC_RATE:g}] m/s (default {rc.QUASI_STATIC_RATE:g})")
    p.add_argument("--shapes", choices=facetlaw_shapes(),
                   help="the bodies' shapes, display only (default: polyhedra, the Voronoi cells, "
                        "with the GUI or --vtk-every; none otherwise)")
    p.add_argument("--live-every", type=int, dest="live_every", metavar="N",
                   help="colour the particles by damage and update the yade.plot curves every N "
                        f"steps, 0 = never (default: about {LIVE_UPDATES} updates with the GUI, "
                        "never in batch)")
    return p


def facetlaw_shapes():
    return ("polyhedra", "spheres", "none")       # facetlaw.SHAPES (imports YADE)


def table_values() -> dict:
    """The columns of a yade-batch table line (readParamsFromTable), as CLI-style values: the
    options' names, and any material or specimen parameter (as --set)."""
    if "yade" not in sys.modules:
        return {}
    from yade import utils
    if not utils.runningInBatch():
        return {}
    options_ = {name: default for name, (default, _, _) in rc.CASE_OPTIONS.items()}
    options_.update(out=None, elastic=False, overwrite=False, platen="", specimen=SPECIMEN,
                    **ENGINE_OPTIONS, **LOOK_OPTIONS)
    names = dict(options_, **lr_params.MATERIAL_DEFAULTS)
    names.update({n: None for n in lr_params.MATERIAL_OPTIONAL})
    for specimen in SPECIMEN_CHOICES:
        names.update({f.name: f.default for f in dataclasses.fields(SPECIMENS[specimen])
                      if f.name not in names})
    utils.readParamsFromTable(noTableOk=True, **names)
    from yade import O
    from yade.params import table
    given = [item.partition("=")[0] for item in O.tags["params"].split(",") if item]
    values = {"set": []}
    for name in given:
        if name in options_:
            values[name] = getattr(table, name)
        else:
            values["set"].append(f"{name}={getattr(table, name)}")
    return values


def options(argv) -> dict:
    """Defaults, then the batch table line, then the command line; checked."""
    args = vars(parser().parse_args(argv))
    table = table_values()
    sets = table.pop("set", []) + (args.pop("set") or [])
    merged = {**table, **{k: v for k, v in args.items() if v is not None}}
    merged["set"] = sets
    for name, default in {**ENGINE_OPTIONS, **LOOK_OPTIONS}.items():
        merged.setdefault(name, default)
    specimen = merged.pop("specimen", None) or SPECIMEN
    values = rc.case_values(merged)
    check(values)
    if specimen not in SPECIMEN_CHOICES:                 # a yade-batch column (argparse checks --specimen)
        raise rc.BadInput(f"--specimen must be one of {', '.join(SPECIMEN_CHOICES)}, got {specimen!r}")
    values["specimen"] = specimen
    return values


def check(values: dict) -> None:
    """BadInput for bad YADE options (before any work is done)."""
    for name in ENGINE_OPTIONS:
        value = values[name]
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not math.isfinite(value)):
            raise rc.BadInput(f"{rc.option_flag(name)} needs a finite number, got {value!r}")
    if not 0 < values["dt_safety"] <= 1:
        raise rc.BadInput(f"--dt-safety must be in (0, 1] (the leapfrog stability limit is "
                          f"dt_crit), got {values['dt_safety']:g}")
    if values["dt"] is not None and not values["dt"] > 0:
        raise rc.BadInput(f"--dt must be a number > 0 (s), got {values['dt']:g}")
    if not 0 < values["qs_rate"] <= rc.QUASI_STATIC_RATE:
        raise rc.BadInput(f"--qs-rate must be in (0, {rc.QUASI_STATIC_RATE:g}] m/s, got "
                          f"{values['qs_rate']:g}")
    live = values.get("live_every")
    if live is not None and (isinstance(live, bool) or not isinstance(live, int) or live < 0):
        raise rc.BadInput(f"--live-every must be an integer >= 0 (steps; 0: never), got {live!r}")
    shapes = values.get("shapes")
    if shapes is not None and shapes not in facetlaw_shapes():
        raise rc.BadInput(f"--shapes must be one of {', '.join(facetlaw_shapes())}, got "
                          f"{shapes!r}")
    if values["rate"] < rc.QUASI_STATIC_RATE and values["ramp_t0"]:
        raise rc.BadInput(f"--ramp-t0 does not apply to a quasi-static rate (< "
                          f"{rc.QUASI_STATIC_RATE:g} m/s): its mass-scaled run starts smoothly over "
                          f"{QS_RAMP_M:g} m")


def default_out(values: dict) -> str:
    tag = f"v{values['rate']:g}_l{1e3 * values['lmin']:g}mm_s{values['seed']}"
    return os.path.join("results", f"yade_{values['specimen']}_{tag}"
                                   f"{'_elastic' if values['elastic'] else ''}")


def loading(values: dict) -> tuple[LoadHistory, float, float]:
    """(history of the run, its end time, time scale = sqrt(mass scale)) for the options."""
    rate = values["rate"]
    if rate < rc.QUASI_STATIC_RATE:
        v_run = values["qs_rate"]
        history, time_scale = LoadHistory(v_run, 2 * QS_RAMP_M / v_run), v_run / rate
    else:
        history, time_scale = LoadHistory(rate, values["ramp_t0"]), 1.0
    t_end = (values["t_end"] / time_scale if values["t_end"] is not None
             else history.time_at_displacement(values["u_end"]))
    return history, t_end, time_scale


def setup(argv):
    """Everything that can fail on bad input, before YADE is touched."""
    values = options(argv)
    try:
        settings = lr_params.parse_set(values["set"])
        material, spec_params = lr_params.split_settings(settings,
                                                         _specimen_fields(values["specimen"]))
        law = lr_params.make_law(material, elastic=values["elastic"])
        specimen = make_specimen(values["specimen"], **spec_params)
        check_l_min(specimen, values["lmin"])
        history, t_end, time_scale = loading(values)
    except ValueError as err:
        raise rc.BadInput(str(err)) from None
    platen, elastic_zone = rc.remedies(values, specimen)
    rc.check_mesh_size(specimen.volume, values["lmin"], values["max_particles"])
    out = rc.check_output(values["out"] or default_out(values), values["overwrite"])
    mesh, materials = rc.mesh_and_materials(specimen, values, law, platen, elastic_zone)
    return values, material, law, materials, specimen, history, t_end, time_scale, out, mesh


def main(argv) -> int:
    with rc.StopSignals() as signals:
        code = _main(argv, signals)
    return signals.exit_code if signals.exit_code is not None else code


def _main(argv, signals) -> int:
    """The run; a SIGTERM or SIGINT before the stepping exits with nothing written, one while
    stepping stops it and the results are written (``main`` returns 128 + N)."""
    try:
        values, material, law, materials, specimen, history, t_end, time_scale, out, mesh = \
            setup(argv)
    except (rc.BadInput, ValueError) as err:
        return rc.fail(PROG, err)
    from yade_scripts import facetlaw   # imports YADE: after the input checks, which fail fast
    print(f"{PROG}: {values['specimen']}, {mesh.n_particles} particles, {mesh.n_facets} facets, "
          f"rate {values['rate']:g} m/s, {'elastic' if values['elastic'] else 'damage'} law, "
          f"t_end {t_end * time_scale:.4g} s -> {out}")
    if time_scale != 1:
        print(f"{PROG}: quasi-static: mass scaling {time_scale ** 2:.4g}, run at {history.rate:g} "
              f"m/s (smooth start over {QS_RAMP_M:g} m), times x {time_scale:.4g}")
    if values["shapes"] is None:
        values["shapes"] = "polyhedra" if gui_shown() or values["vtk_every"] else "none"
    try:
        engine = facetlaw.build(mesh, materials, history, dt_safety=values["dt_safety"], t_end=t_end,
                                stop_fraction=values["stop_fraction"], dt=values["dt"],
                                stop_dissipation=values["stop_dissipation"],
                                stop_window=STOP_WINDOW_FRACTION * rc.travel(history, t_end),
                                shapes=values["shapes"])
        if t_end / engine.dt < rc.MIN_STEPS:
            raise rc.BadInput(f"the run to t = {t_end * time_scale:.4g} s takes "
                              f"{t_end / engine.dt:.3g} steps of {engine.dt:.4g} s, fewer than "
                              f"{rc.MIN_STEPS}: raise --t-end/--u-end or lower --rate")
    except (rc.BadInput, ValueError) as err:
        return rc.fail(PROG, err)
    if signals.received is not None:
        return rc.fail(PROG, f"{signals.reason()} before the run started; nothing written",
                       signals.exit_code)
    from lattice_ref.vtkseries import FrameSeries
    with FrameSeries(out, mesh, materials.elastic_diag(), engine.shapes, time_scale) as series:
        return _run(argv, values, material, law, specimen, history, t_end, time_scale, out, mesh,
                    engine, series, signals)


def gui_shown() -> bool:
    """Whether YADE runs with its GUI (``yade script.py`` with a display, without -n)."""
    runtime = sys.modules.get("yade.runtime")
    return bool(getattr(runtime, "hasDisplay", False))


def _gui():
    """Open the 3D view; the callable that lets the GUI redraw while the script steps."""
    import yade.qt
    from PyQt5.QtWidgets import QApplication
    yade.qt.View()
    return QApplication.processEvents


def _run(argv, values, material, law, specimen, history, t_end, time_scale, out, mesh, engine,
         series, signals) -> int:
    from yade_scripts import facetlaw
    from yade_scripts.look import Look
    gui = gui_shown()
    live = values["live_every"]
    if live is None:
        live = max(1, round(t_end / engine.dt / LIVE_UPDATES)) if gui else 0
    look = Look(engine, live_every=live, series=series if values["vtk_every"] else None,
                vtk_every=values["vtk_every"] or 0, time_scale=time_scale, show=gui)
    look.install()
    status = facetlaw.run(engine, t_end, stop_requested=lambda: signals.received is not None,
                          idle=_gui() if gui else None)
    look.finish()
    if status["stop_reason"] == facetlaw.STOP_REQUESTED:
        status["stop_reason"] = signals.reason()
    info = rc.case_record(values, specimen.parameters(), material, law, " ".join([PROG, *argv]),
                          mesh)
    info["t_end_s"] = t_end * time_scale
    if time_scale != 1:
        info["quasi_static"] = {"run_rate_m_s": history.rate, "run_ramp_t0_s": history.ramp_t0,
                                "mass_scale": time_scale ** 2, "time_scale": time_scale}
    info["shapes"] = values["shapes"]
    info["build_s"] = engine.build_s
    info["look"] = {"live_every": live, **look.timing(),
                    "vtk_frames": series.n_frames if values["vtk_every"] else None}
    run = facetlaw.write_results(engine, out, status, info, time_scale,
                                 overwrite=values["overwrite"], extra=series.move_into,
                                 plot_png=True)
    peak = (f"peak force {run['peak_force_N'] / 1e3:.4g} kN at {1e3 * run['disp_at_peak_m']:.4g} mm"
            if run["peak_force_N"] is not None else "no response rows")
    print(f"{PROG}: {status['steps']} steps in {status['wall_s']:.1f} s ({status['stop_reason']}); "
          f"{peak}; results in {out}")
    if status["diverged"]:
        return rc.fail(PROG, f"{status['stop_reason']}; results kept, marked incomplete",
                       rc.EXIT_DIVERGED)
    return rc.EXIT_OK


if __name__ == "__main__":
    code = main(sys.argv[1:])
    if code != rc.EXIT_OK or not gui_shown():
        sys.exit(code)      # with the GUI, a run that ended well leaves the windows open
