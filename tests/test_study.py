# SPDX-License-Identifier: GPL-2.0-or-later
"""The study as data (verification/study.yaml, study-quick.yaml) expanded into run specs by
verification/study.py: counts per group, one id per run, commands the engines' own parsers
accept, tags consistent with the commands, dependencies, switches in the YAML. No simulation."""
import copy
import importlib.util
import math
import os
import re

import pytest

from lattice_ref import params as lr_params
from lattice_ref import runconfig as rc
from lattice_ref.material import meso_elastic
from lattice_ref.specimens import SPECIMENS, make_specimen
from verification import study as st
from verification.study import cost
from verification.study.__main__ import main as study_main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FULL = os.path.join(ROOT, "verification", "study.yaml")
QUICK = os.path.join(ROOT, "verification", "study-quick.yaml")
PAPER_RATES = [0.25e-3, 0.1, 0.35, 0.74, 1.0, 2.4]


@pytest.fixture(scope="module")
def full():
    return st.load_plan(FULL)


@pytest.fixture(scope="module")
def quick():
    return st.load_plan(QUICK)


def _lspecimen_module():
    spec = importlib.util.spec_from_file_location(
        "lspecimen", os.path.join(ROOT, "yade_scripts", "lspecimen.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _runs(plan, group, **tags):
    return [plan.runs[i] for i in plan.groups[group]
            if all(plan.runs[i].tags[k] == v for k, v in tags.items())]


def test_a_misspelt_default_is_refused(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text(f"inherit: {FULL}\ndefaults: {{seed: 1, quasi_static: {{stop-fraction: 0.05}}}}\n")
    with pytest.raises(st.StudyError, match="defaults"):
        st.load_plan(str(study))


def test_group_counts_of_the_full_study(full):
    count = {g: len(m) for g, m in full.groups.items()}
    assert count == {"rate_series": 6 * 5 + 6 * 3, "parametric": 6 * 3 * 5, "elastic": 3 * 3 + 3,
                     "ramp": 3 * 3, "particle_size": 2 * 3 * 3, "crosscheck": 2 * 2 * 3 + 2,
                     "scaling_check": 4, "winkler": 4, "winkler_size": 3,
                     "remedy": 6 * 3 * 3 + 2 * 3 * 4 + 5 * 3 * 2 + 3 * 3,
                     "rate_law": 6 * 3 * 2 + 2 * 3 * 4 + 2 * 2}
    # the remedy group's references are the rate series' runs, its elastic runs at 0.1, 1.0 and
    # 2.4 m/s those of group elastic
    assert len(full.runs) == (48 + 72 + 12 + 9 + 12 + 14 + 4 + 4 + 3 + 6 * 3 * 2 + 2 * 3 * 4
                              + 5 * 3 * 2 - 3 * 3 + 3 * 3 + 6 * 3 + 2 * 3 * 2 + 2)
    # the rate law's references are the rate series' runs, its ft, Gt x1.5 without the law the
    # parametric group's: new are the law's 18 + 12 YADE runs and lattice_ref's 2
    assert list(full.calibrations) == ["winkler"] and full.jobs == len(full.runs) + 1
    yade = _runs(full, "rate_series", engine="yade")
    assert sorted({r.tags["rate_m_s"] for r in yade}) == PAPER_RATES
    assert sorted({r.tags["seed"] for r in yade}) == [1, 2, 3, 4, 5]
    assert sorted({r.tags["seed"] for r in _runs(full, "rate_series", engine="lattice_ref")}) == [1, 2, 3]
    assert {r.tags["l_min_m"] for r in _runs(full, "rate_series")} == {0.015}
    variants = {r.tags["variant"] for r in _runs(full, "parametric")}
    assert variants == {"reference", "E x1.5", "ft x1.5", "Gt x1.5", "rho x1.5"}
    assert {r.engine for r in _runs(full, "parametric")} == {"yade"}
    assert {(r.engine, r.tags["rate_m_s"]) for r in _runs(full, "elastic")} == \
        {(e, v) for e in ("yade", "lattice_ref") for v in (0.1, 1.0, 2.4)}
    assert {r.tags["ramp_t0_s"] for r in _runs(full, "ramp")} == {2e-5, 5e-5, 1e-4}
    assert {(r.tags["rate_m_s"], r.tags["l_min_m"]) for r in _runs(full, "particle_size")} == \
        {(v, l) for v in (0.1, 2.4) for l in (0.0075, 0.015, 0.03)}
    assert {(r.tags["seed"], r.tags["l_min_m"]) for r in _runs(full, "winkler")} == \
        {(s, 0.015) for s in (2, 3, 4, 5)}
    assert {r.tags["l_min_m"] for r in _runs(full, "winkler_size")} == {0.01, 0.015, 0.02}


def test_shared_runs_are_planned_once(full):
    """The parametric reference and the 15 mm particle-size runs are the rate series' runs."""
    ids = [r.id for r in full.runs.values()]
    assert len(ids) == len(set(ids)) == len({r.rule for r in full.runs.values()})
    assert len({r.folder for r in full.runs.values()}) == len(ids)
    refs = _runs(full, "parametric", variant="reference")
    assert len(refs) == 18 and all(r.groups[:2] == ["rate_series", "parametric"] for r in refs)
    size15 = _runs(full, "particle_size", l_min_m=0.015)
    assert len(size15) == 6 and all("rate_series" in r.groups for r in size15)
    assert full.runs["yade/l15/v2.4/s1"].groups == ["rate_series", "parametric", "particle_size", "remedy",
                                                   "rate_law"]


def test_ids_are_readable_and_folders_never_nest(full):
    for rid in ("yade/l15/v2.4/s1", "yade/l15/v2.4/ft1.5/s1", "lattice_ref/l15/v0.00025/s2",
                "yade/l15/v1/elastic/s1", "yade/l15/v2.4/t0-0.05ms/s3", "yade/l7.5/v0.1/s2",
                "yade/small/l10/v2.4/elastic/dt0.4/s1", "lattice_ref/small/l10/v0.00025/s1",
                "yade/panel/l15/v0.00025/fit/s2", "yade/panel/l30/v0.00025/scaling1.3/s1"):
        assert rid in full.runs, rid
    folders = sorted(r.folder for r in full.runs.values()) + \
        [c.folder for c in full.calibrations.values()]
    for a in folders:
        assert not [b for b in folders if b != a and b.startswith(a + os.sep)], a
        assert a.startswith(full.paths["runs"] + os.sep)


def _case(values: dict) -> dict:
    """The checks of the engines' setup that need no mesh: case values, --set, specimen, law."""
    case = rc.case_values(values)
    settings = lr_params.parse_set(case["set"])
    name = values.get("specimen") or "lspecimen"
    fields = [f for f in make_specimen(name).parameters() if f != "name"]
    material, spec = lr_params.split_settings(settings, fields)
    lr_params.make_law(material, elastic=case["elastic"], rate_law=case["rate_law"])
    make_specimen(name, **spec)
    return {**case, "material": material, "specimen_params": spec, "specimen": name}


def test_commands_parse_with_the_engines_own_parsers(full, quick):
    from lattice_ref.implicit import cli
    lspecimen = _lspecimen_module()
    for plan in (full, quick):
        for run in plan.runs.values():
            args = [*run.args, "--out", "x"]
            if run.dt_from:
                args += ["--dt", "1e-7"]
            if run.fit_from:
                args += ["--set", "ft=3e6", "--set", "Gt=50"]
            if run.engine == "lattice_ref":
                assert run.command[:4] == ["/usr/bin/python3", "-m", "lattice_ref", "run"]
                parsed = vars(cli.parser().parse_args(args))
                assert parsed["specimen"] in SPECIMENS
                values = _case(parsed)
            else:
                assert run.command[:2] == ["/usr/bin/python3", "yade_scripts/lspecimen.py"]
                values = lspecimen.options(args)
                values = _case({**values, "set": values["set"]})
            assert values["rate"] == run.tags["rate_m_s"] and values["seed"] == run.tags["seed"]
            assert values["lmin"] == run.tags["l_min_m"] and values["specimen"] == run.tags["specimen"]
            assert values["elastic"] == run.tags["elastic"]
            assert values["ramp_t0"] == run.tags["ramp_t0_s"]
            if run.tags["parameter"] and not run.fit_from:
                base = {"lspecimen": lr_params.MATERIAL_DEFAULTS}[run.tags["specimen"]]
                assert values["material"][run.tags["parameter"]] == pytest.approx(
                    run.tags["factor"] * base[run.tags["parameter"]], rel=1e-15)
    for cal in full.calibrations.values():
        values = lspecimen.options([*cal.args, "--out", "x", "--set", "ft=2e6", "--set", "Gt=40"])
        assert values["specimen"] == "lpanel" and values["stop_fraction"] == 0


def test_stop_options_are_data(full):
    """Every run carries the defaults' stop options unless its group, block or variant says
    otherwise; editing the defaults changes every such command (a YAML edit)."""
    def option(run, name):
        return run.args[run.args.index(name) + 1] if name in run.args else None
    whole_curves = {"crosscheck", "scaling_check", "winkler", "winkler_size"}
    for run in full.runs.values():
        after_peak = run.tags["rate_m_s"] < rc.QUASI_STATIC_RATE and not whole_curves & set(run.groups)
        assert option(run, "--stop-fraction") == ("0.05" if after_peak else "0"), run.id
        assert option(run, "--u-end") is not None
    assert option(full.runs["yade/l15/v2.4/s1"], "--u-end") == "0.002"
    assert option(full.runs["yade/l15/v2.4/s1"], "--stop-dissipation") == "0.02"   # the end rule
    assert option(full.runs["yade/l15/v1/elastic/s1"], "--u-end") == "0.001"      # group
    assert option(full.runs["yade/small/l10/v2.4/dt0.8/s1"], "--u-end") == "0.0004"
    assert option(full.runs["lattice_ref/l15/v0.00025/s1"], "--u-end") == "0.0012"    # block
    assert option(full.runs["lattice_ref/l15/v0.1/s1"], "--u-end") == "0.002"
    for same_end in ("yade/small/l10/v2.4/dt0.8/s1", "yade/panel/l15/v0.00025/fit/s2",
                     "yade/panel/l30/v0.00025/scaling1.3/s1"):        # null: the option not passed
        assert option(full.runs[same_end], "--stop-dissipation") is None
    assert option(full.runs["yade/panel/l30/v0.00025/scaling1.3/s1"], "--u-end") == "0.00078"
    study = st.load(FULL)
    edited = copy.deepcopy(study)
    edited["defaults"]["options"]["stop-dissipation"] = 0.05
    edited["defaults"]["options"]["stop-fraction"] = 0.1
    plan = st.expand(edited)
    run = plan.runs["yade/l15/v2.4/s1"]
    assert option(run, "--stop-fraction") == "0.1" and option(run, "--stop-dissipation") == "0.05"
    assert option(plan.runs["yade/panel/l15/v0.00025/fit/s2"], "--stop-dissipation") is None
    # quasi-static runs: quasi_static_options over the defaults' options
    assert option(plan.runs["yade/l15/v0.00025/s1"], "--stop-fraction") == "0.05"
    assert option(plan.runs["yade/l15/v0.00025/s1"], "--stop-dissipation") == "0.05"


def test_remedy_group(full):
    remedy = [full.runs[i] for i in full.groups["remedy"]]
    assert all(r.tags["engine"] == "yade" for r in remedy)
    assert sorted({r.tags["rate_m_s"] for r in remedy}) == PAPER_RATES
    platen = full.runs["yade/l15/v2.4/platen/s1"]
    assert platen.args[platen.args.index("--platen") + 1] == "0.02" and platen.tags["remedy"] == "platen"
    combined = full.runs["yade/l15/v1/ezone-Gt1.5/s2"]
    assert "--elastic-zone" in combined.args and "Gt=53.25" in combined.args
    assert combined.tags["parameter"] == "Gt" and combined.tags["remedy"] == "elastic zone"
    study = st.load(FULL)
    study["groups"]["remedy"]["enabled"] = False                   # enabled: false plans nothing
    assert "remedy" not in st.expand(study).groups


def test_dependencies_between_runs(full):
    cross = _runs(full, "crosscheck", engine="lattice_ref")
    for run in cross:
        if run.tags["rate_m_s"] >= 0.01:
            source = full.runs[run.dt_from]
            assert source.engine == "yade" and run.id == source.id.replace("yade/", "lattice_ref/", 1)
            assert "--dt-safety" in source.args and "--dt-safety" not in run.args
        else:
            assert run.dt_from is None and run.tags["rate_m_s"] < 0.01     # static by its rate
    fitted = [r for r in full.runs.values() if r.fit_from]
    assert {r.id for r in fitted} == set(full.groups["winkler"]) | set(full.groups["winkler_size"])
    assert all(r.fit_from == "winkler" and "ft=" not in " ".join(r.args) for r in fitted)
    cal = full.calibrations["winkler"]
    assert cal.settings["work_displacement"] == 0.45e-3 and cal.tags["l_min_m"] == 0.015
    assert cal.E0 == pytest.approx(meso_elastic(25.85e9, 0.18)[0])


def test_runs_table_has_the_study_tags(full):
    table = st.runs_table(full)
    assert list(table.columns) == list(st.TAGS)
    assert len(table) == sum(len(m) for m in full.groups.values())
    assert not table.duplicated(["id", "group"]).any()
    ref = table[(table["id"] == "yade/l15/v0.1/s2")]
    assert set(ref["group"]) == {"rate_series", "parametric", "particle_size", "remedy", "rate_law"}
    assert (ref["variant"] == "reference").all() and (ref["factor"] == 1.0).all()


def test_the_quick_study(quick):
    """Inherits the full study's engines, setups and variants; the paper's part on the small L
    (scale 0.4, l_min 10 mm, where ft x 1.5 is within the law's range), one seed; the groups
    every finding needs; estimated well under 15 minutes on 2 cores."""
    assert quick.paths == {"runs": "results/study-quick", "report": "results/verification-quick"}
    assert {r.tags["seed"] for r in _runs(quick, "rate_series")} == {1}
    assert {r.tags["l_min_m"] for r in _runs(quick, "rate_series")} == {0.01}
    assert {r.tags["setup"] for r in _runs(quick, "parametric")} == {"small"}
    assert "--set" in quick.runs["yade/small/l10/v2.4/ft1.5/s1"].args
    rates = {r.tags["rate_m_s"] for r in _runs(quick, "rate_series")}
    assert rates == {0.25e-3, 0.1, 1.0, 2.4}
    assert {r.engine for r in _runs(quick, "rate_series")} == {"yade", "lattice_ref"}
    assert {r.tags["rate_m_s"] for r in _runs(quick, "elastic")} == {0.1, 1.0, 2.4}
    sizes = {r.tags["l_min_m"] for r in _runs(quick, "particle_size")}
    assert min(sizes) < 0.01 < max(sizes)
    assert set(quick.groups) == {"rate_series", "parametric", "elastic", "ramp", "particle_size",
                                 "crosscheck", "scaling_check", "winkler", "winkler_size", "remedy",
                                 "rate_law", "robustness"}
    assert quick.calibrations["winkler"].tags["l_min_m"] == 0.04
    assert st.estimate(quick)["core_h"].iloc[-1] < 0.6


def test_the_robustness_study_switches_on_the_full_studys_group(full):
    """study-robustness.yaml: the full study's group robustness (disabled in study.yaml) with the
    groups of its base setting, the runs those share with make verify planned as make verify
    plans them (the same command, the same folder)."""
    robust = st.load_plan(os.path.join(ROOT, "verification", "study-robustness.yaml"))
    assert "robustness" not in full.groups and not robust.calibrations
    assert set(robust.groups) == {"rate_series", "parametric", "elastic", "robustness"}
    assert len(robust.groups["robustness"]) == 2 * 5 * 3 * 3 + 2 * 3 * 3 + 2 * 5 + 4 * 5 * 3 + 4 * 3
    for i in robust.groups["rate_series"]:
        assert robust.runs[i].command == full.runs[i].command and robust.runs[i].folder == full.runs[i].folder
    dt4 = robust.runs["lattice_ref/dt4-g0.55/l15/v0.1/s1"].args
    assert dt4[dt4.index("--dt-factor") + 1] == "4" and dt4[dt4.index("--gamma") + 1] == "0.55"
    assert robust.runs["yade/strip10/l15/v2.4/ft1.5/s2"].args.count("--set") == 2



def test_the_robustness_subset_is_yades_strip_width_on_make_verifys_runs(full):
    """study-robustness-yade.yaml: the robustness group's YADE part (strips 10 and 40 mm) with the
    base setting's YADE runs at the five dynamic rates, each the same command and folder as in
    make verify; nothing of lattice_ref, no quasi-static rate."""
    subset = st.load_plan(os.path.join(ROOT, "verification", "study-robustness-yade.yaml"))
    assert {run.engine for run in subset.runs.values()} == {"yade"}
    assert len(subset.groups["robustness"]) == 2 * 5 * 3 * 3 + 2 * 3 * 3
    assert len(subset.groups["rate_series"]) == 5 * 3 and len(subset.groups["elastic"]) == 3 * 3
    assert min(run.tags["rate_m_s"] for run in subset.runs.values()) == 0.1
    for i in subset.groups["parametric"]:
        assert subset.runs[i].command == full.runs[i].command and subset.runs[i].folder == full.runs[i].folder


def test_the_step_subset_is_lattice_refs_steps_on_the_four_failing_findings(full):
    """study-robustness-step.yaml: lattice_ref; the elastic findings: reference and elastic at 1.0
    and 2.4 m/s, at the study's step (make verify's own runs where it has them: same command, same
    folder) and at 4 times it with gamma 0.5, 0.55 and 0.6, seeds 1-3, and at 16 times it, seed 1;
    at 0.1 m/s at the study's step, at 16 times it and at 4 times it with gamma 0.5, 0.55 and 0.6,
    seed 1. The ft and Gt findings: reference, ft x1.5 and Gt x1.5 at the five dynamic
    rates at all five settings, seed 1."""
    subset = st.load_plan(os.path.join(ROOT, "verification", "study-robustness-step.yaml"))
    assert {run.engine for run in subset.runs.values()} == {"lattice_ref"}
    assert len(subset.runs) == (4 * 3 + 1) * 2 * 2 + 5 * 2 + 5 * 2 * 5 + 5 * 2
    seeds, rates = {}, {}
    for run in subset.runs.values():
        seeds.setdefault(run.tags["setup"], set()).add(run.tags["seed"])
        rates.setdefault(run.tags["setup"], set()).add(run.tags["rate_m_s"])
    assert seeds == {"paper": {1, 2, 3}, "dt4": {1, 2, 3}, "dt16": {1}, "dt4-g0.55": {1, 2, 3},
                     "dt4-g0.6": {1, 2, 3}}
    dynamic = {0.1, 0.35, 0.74, 1.0, 2.4}
    assert rates == dict.fromkeys(seeds, dynamic)
    assert sum(run.tags["rate_m_s"] == 0.1 for run in subset.runs.values()) == 10 + 5 * 2
    for setup in seeds:                                         # every rate has its reference, ft and Gt, seed 1
        cases = {(run.tags["rate_m_s"], run.tags["variant"]) for run in subset.runs.values()
                 if run.tags["setup"] == setup and run.tags["seed"] == 1}
        assert {(r, v) for r in dynamic for v in ("reference", "ft x1.5", "Gt x1.5")} <= cases, setup
    mine = subset.groups["rate_series"] + subset.groups["elastic"]
    assert len(mine) == 16
    for i in mine:
        if i in full.runs:
            assert subset.runs[i].command == full.runs[i].command and subset.runs[i].folder == full.runs[i].folder
    assert len([i for i in mine if i not in full.runs]) == 4      # lattice_ref's elastic seeds 2, 3
    group = st.load_plan(os.path.join(ROOT, "verification", "study-robustness.yaml"))
    for i in subset.groups["robustness"]:           # make verify-robustness's runs, but for seeds 2-3
        if i in group.runs:
            assert subset.runs[i].command == group.runs[i].command and subset.runs[i].folder == group.runs[i].folder
        else:
            run = subset.runs[i]
            assert run.tags["setup"] in ("dt4", "dt4-g0.55", "dt4-g0.6") and run.tags["seed"] in (2, 3), i
            assert run.tags["rate_m_s"] in (1.0, 2.4) and run.tags["variant"] in ("reference", "elastic"), i


def test_the_study_targets_name_their_study_files_and_reports():
    """make verify-NAME (the Makefile's STUDY_TARGETS) runs verification/study-NAME.yaml and
    prints results/verification-NAME/report.md: each such file plans its report there."""
    makefile = open(os.path.join(ROOT, "Makefile")).read()
    targets = re.search(r"^STUDY_TARGETS = (.+)$", makefile, re.M).group(1).split()
    assert "verify-rate-law" in targets and "verify-robustness" in targets
    for target in targets:
        name = target.removeprefix("verify-")
        plan = st.load_plan(os.path.join(ROOT, "verification", f"study-{name}.yaml"))
        assert plan.paths["report"] == f"results/verification-{name}", target


def test_the_slurm_study_stays_its_three_cheap_jobs():
    """study-slurm.yaml inherits the quick study and switches off every group but the rate series:
    a group added to the quick study must be switched off there too, or make test-slurm grows
    (the rate-law group added 9 runs to it)."""
    slurm = st.load_plan(os.path.join(ROOT, "verification", "study-slurm.yaml"))
    assert set(slurm.groups) == {"rate_series"}
    assert sorted(slurm.runs) == ["lattice_ref/small/l10/v2.4/s1", "yade/small/l10/v2.4/s1"]
    assert list(slurm.calibrations) == ["winkler"]

def test_estimate_table(full):
    table = st.estimate(full)
    assert list(table["group"]) == [*full.groups, "calibration/winkler", "total"]
    assert table["runs"].iloc[-1] == len(full.runs) + full.calibrations["winkler"].settings["maxiter"]
    assert table["core_h"].iloc[-1] == pytest.approx(table["core_h"].iloc[:-1].sum())
    parametric = table.set_index("group").loc["parametric"]
    assert parametric["reused"] == 18 and parametric["runs"] == 72
    costly = st.costliest_runs(full, 3)
    assert costly["core_h"].is_monotonic_decreasing


def test_cost_model_interpolates_its_measured_points():
    """The per-step cost and dt tables are met exactly at their points and log-log linearly
    between them (a power law through two points gives the geometric mean at the geometric mean)."""
    for table in (cost.YADE_STEP_S, cost.YADE_DT_S, cost.LATTICE_STATIC_S_PER_M):
        for x, y in table.items():
            assert cost._loglog(table, x) == pytest.approx(y, rel=1e-12)
        (x0, y0), (x1, y1) = sorted(table.items())[:2]
        assert cost._loglog(table, math.sqrt(x0 * x1)) == pytest.approx(math.sqrt(y0 * y1), rel=1e-12)


def test_cost_model_scales_with_the_simulated_time_and_the_dt():
    """The model's terms (the estimate over MACHINE_FACTOR, the project's machine against the
    model's): fixed start and mesh, stepping in proportion to the steps."""
    def engine_cost_s(engine, args):
        return cost.engine_cost_s(engine, args) / cost.MACHINE_FACTOR

    def run_cost_s(engine, args, source=None):
        return cost.run_cost_s(engine, args, source) / cost.MACHINE_FACTOR
    base = ["--specimen", "lspecimen", "--rate", "2.4", "--lmin", "0.015", "--u-end", "0.002"]
    longer = base[:-1] + ["0.004"]
    fixed = cost.YADE_START_S + cost.MESH_S_PER_PARTICLE * cost.PARTICLES_PER_L3 * \
        cost.PAPER_VOLUME_M3 / 0.015 ** 3
    stepping = engine_cost_s("yade", base) - fixed
    assert stepping > 0
    assert engine_cost_s("yade", longer) - fixed == pytest.approx(2 * stepping, rel=1e-12)
    platen = engine_cost_s("yade", base + ["--platen", "0.02"]) - fixed     # a shorter step
    assert platen == pytest.approx(cost.PLATEN_DT_FACTOR * stepping, rel=1e-12)
    # lattice_ref on YADE's dt (dt_from) at half YADE's safety factor: twice YADE's steps, and in
    # proportion to lattice_ref's own dt over YADE's
    own = run_cost_s("lattice_ref", base)
    on_yade_dt = run_cost_s("lattice_ref", base, base + ["--dt-safety", "0.8"])
    on_half = run_cost_s("lattice_ref", base, base + ["--dt-safety", "0.4"])
    assert on_half == pytest.approx(2 * on_yade_dt, rel=1e-12)
    assert on_yade_dt != pytest.approx(own)
    # an elastic lattice_ref run: the same steps at the elastic cost per step
    lattice_fixed = cost.LATTICE_START_S + fixed - cost.YADE_START_S
    elastic = engine_cost_s("lattice_ref", base + ["--elastic"]) - lattice_fixed
    assert elastic == pytest.approx((own - lattice_fixed) * cost.LATTICE_ELASTIC_STEP_S_PER_PARTICLE
                                    / cost.LATTICE_STEP_S_PER_PARTICLE, rel=1e-12)
    # a static lattice_ref run: in proportion to its travel, at the measured cost of its N
    static = ["--specimen", "lspecimen", "--rate", "0.00025", "--lmin", "0.015", "--u-end", "0.0012"]
    travel = engine_cost_s("lattice_ref", static) - lattice_fixed
    assert travel == pytest.approx(cost.LATTICE_STATIC_S_PER_M[2000] * 1.2e-3, rel=1e-12)
    assert engine_cost_s("lattice_ref", static[:-1] + ["0.0024"]) - lattice_fixed == \
        pytest.approx(2 * travel, rel=1e-12)
    # --dt-factor F: 1/F of the steps at the measured growth of the Newton iterations a step
    slow = ["--specimen", "lspecimen", "--rate", "0.1", "--lmin", "0.015", "--u-end", "0.002"]
    x1 = engine_cost_s("lattice_ref", slow) - lattice_fixed
    x4 = engine_cost_s("lattice_ref", slow + ["--dt-factor", "4"]) - lattice_fixed
    assert x4 == pytest.approx(x1 / 4 * cost.LATTICE_NEWTON_GROWTH[4.0], rel=1e-12)


def test_yaml_numbers_are_floats(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("a: 1e-3\nb: 2.0e3\nc: 0.25e-3\nd: 2\ne: .5\nf: x1.5\n")
    assert st.read_yaml(str(path)) == {"a": 1e-3, "b": 2000.0, "c": 0.25e-3, "d": 2, "e": 0.5,
                                       "f": "x1.5"}


@pytest.mark.parametrize("edit, message", [
    (lambda s: s["groups"]["ramp"]["runs"][0].update(variant="t0 9 ms"), "unknown variant 't0 9 ms'"),
    (lambda s: s["groups"]["ramp"]["runs"][0].update(rates=[1.0]), "unknown key 'rates'"),
    (lambda s: s["groups"]["ramp"]["runs"][0].update(engine="oas"),
     "engine: needs yade, lattice_ref or a non-empty list of them, got 'oas'"),
    (lambda s: s["groups"]["ramp"]["runs"][0].update(seed=1.5), "seed: needs an integer >= 0"),
    (lambda s: s["groups"]["ramp"]["runs"][0].update(rate=-1), "rate: needs a number > 0"),
    (lambda s: s["groups"]["ramp"]["runs"][0].update(setup="cube"), "unknown setup 'cube'"),
    (lambda s: s["groups"]["crosscheck"]["runs"][1].update(dt_safety=[0.3]),
     "takes its dt from yade/small/l10/v2.4/elastic/dt0.3/s1"),
    (lambda s: s["variants"]["fitted"].update(fit="nope"), "calibration 'nope'"),
    (lambda s: s["groups"]["ramp"].update(options={"u-end": [1, 2]}),
     "groups.ramp.options.u-end: needs a number, a string, true or null"),
    (lambda s: s["groups"]["rate_series"]["runs"].append(
        {"engine": "yade", "rate": 2.4, "options": {"u-end": 1e-3}}), "planned twice"),
    # what only the engines know, checked by their own argument checks before any job runs
    (lambda s: s["groups"]["ramp"].update(options={"u-ends": 1e-3}),
     "run yade/l15/v2.4/t0-0.02ms/s1: the yade engine refuses its command line: unrecognized "
     "arguments: --u-ends"),
    (lambda s: s["groups"]["ramp"].update(options={"u-end": -1e-3}), "--u-end must be"),
    (lambda s: [b.update(dt_safety=[2.0]) for b in s["groups"]["crosscheck"]["runs"][:2]],
     "--dt-safety must be"),
    (lambda s: s["variants"]["ft x1.5"].update(set={"fq": 1.0}), "unknown parameter 'fq'"),
    (lambda s: s["setups"]["small"]["set"].update(scale=10.0), "run "),
    (lambda s: s["calibrations"]["winkler"].update(ft0=-1.0), "ft0: needs a number > 0"),
])
def test_malformed_study_names_the_place(edit, message):
    study = st.load(FULL)
    edit(study)
    with pytest.raises(st.StudyError, match=message.replace("(", r"\(").replace(".", r"\.")):
        st.check_commands(st.expand(study))


def test_command_line(capsys, tmp_path):
    assert study_main(["--study", QUICK, "--count"]) == 0
    assert capsys.readouterr().out.strip() == str(st.load_plan(QUICK).jobs)
    assert study_main(["--estimate"]) == 0
    out = capsys.readouterr().out
    assert "total" in out and "core hours" in out and "lattice_ref/l15/v0.1/s1" in out
    bad = tmp_path / "bad.csv"
    bad.write_text("series,reference,rate_m_s\nx,y,1\n")
    assert study_main(["--check-experiments", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "column 'peak_force_N' is missing" in err and len(err.strip().splitlines()) == 1


def test_interim_report_with_nothing_done_writes_nothing(tmp_path, capsys):
    from verification.analysis.__main__ import interim, main as analysis_main
    study = tmp_path / "s.yaml"
    study.write_text(f"inherit: {QUICK}\npaths: {{runs: {tmp_path / 'runs'}, "
                     f"report: {tmp_path / 'report'}}}\n")
    plan = st.load_plan(str(study))
    assert interim(plan, str(tmp_path / "interim")) == 0
    assert analysis_main(["interim", "--study", str(study)]) == 1      # default --out: <report>-interim
    assert f"none of the {len(plan.runs)} runs" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["s.yaml"]
    with pytest.raises(SystemExit):
        analysis_main(["peaks", "--study", str(study)])                # only interim has a default --out
    assert "peaks needs --out" in capsys.readouterr().err
