# SPDX-License-Identifier: GPL-2.0-or-later
"""The workflow (verification/Snakefile, runner, profiles, Makefile targets) without the real
simulations: the SLURM profile's dry run plans the full study, the quick study's dry run, a
finished run is reused and a changed parameter reruns only its runs (a fake engine), a removed
results folder is run again, the runner's exit-status rules (its results appear only for an
accepted run; one stopped by SIGTERM keeps them in FOLDER.partial), make verify refusing a
malformed EXPERIMENTS file, and the lock a killed make verify leaves (named, removed by make
verify-unlock). On a real SLURM cluster: tests/test_slurm.py."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from verification import runner
from verification.analysis import planned
from verification.analysis.catalogue import measures_path, report_path
from verification.folders import summary_table
from verification import study as st

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SNAKEFILE = os.path.join(ROOT, "verification", "Snakefile")
SNAKEMAKE = shutil.which("snakemake")
needs_snakemake = pytest.mark.skipif(SNAKEMAKE is None, reason="snakemake is not installed")


def _snakemake(*args, cwd=ROOT, env=None, timeout=300):
    env = {**os.environ, "PYTHONPATH": ROOT, **(env or {})}
    return subprocess.run([SNAKEMAKE, "-s", SNAKEFILE, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def _job_count(output: str) -> int:
    return int(re.search(r"^total\s+(\d+)", output, re.M).group(1))


def _planned_jobs(plan) -> int:
    """Simulations + calibrations + measures + the planned tables and figures + report + all."""
    return plan.jobs + 1 + len(planned(plan)) + 1 + 1


@needs_snakemake
def test_slurm_profile_dry_run_plans_the_full_study(tmp_path):
    profile = os.path.join(ROOT, "verification", "profiles", "slurm")
    plan = st.load_plan(os.path.join(ROOT, st.STUDY_YAML))
    proc = _snakemake("--profile", profile, "--dry-run", "--quiet", "--directory", str(tmp_path),
                      "--config", f"study={os.path.join(ROOT, st.STUDY_YAML)}",
                      env={"VERIFY_SLURM_ACCOUNT": "acct", "VERIFY_SLURM_PARTITION": "part"})
    assert proc.returncode == 0, proc.stderr + proc.stdout
    out = proc.stdout + proc.stderr
    assert _job_count(out) == _planned_jobs(plan) == len(plan.runs) + 1 + 30      # 30: tables, figures, report
    for run in ("run_yade_l15_v2_4_s1", "run_lattice_ref_l15_v0_00025_s3",
                "run_calibration_winkler", "table_findings", "figure_fig3_sensitivity"):
        assert re.search(rf"^{run}\s+1\s", out, re.M), run


@needs_snakemake
def test_quick_study_dry_run(tmp_path):
    quick = os.path.join(ROOT, st.QUICK_YAML)
    proc = _snakemake("--cores", "2", "--dry-run", "--quiet", "--directory", str(tmp_path),
                      "--config", f"study={quick}")
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert _job_count(proc.stdout + proc.stderr) == _planned_jobs(st.load_plan(quick))


# tests/fake_engine.py, to be copied anywhere (it finds the project at ROOT)
FAKE_ENGINE = open(os.path.join(ROOT, "tests", "fake_engine.py"), encoding="utf-8").read().replace(
    "os.path.dirname(os.path.dirname(os.path.abspath(__file__)))", repr(ROOT))

FAKE_STUDY = """
study: fake
paths: {{runs: {root}/runs, report: {root}/report}}
engines:
  yade: {{command: [/usr/bin/python3, {engine}], accept_exit: [0, 3]}}
  lattice_ref: {{command: [/usr/bin/python3, {engine}], accept_exit: [0, 1]}}
setups: {{paper: {{specimen: lspecimen}}}}
defaults: {{l_min: 0.015, options: {{u-end: 2.0e-3, stop-fraction: 0.05}}}}
variants:
  reference: {{}}
  ft x1.5: {{id: ft1.5, parameter: ft, factor: {factor}}}
groups:
  rate_series: {{runs: [{{engine: yade, rate: [0.1, 2.4]}}]}}
  parametric: {{runs: [{{engine: yade, rate: [0.1, 2.4], variant: [reference, ft x1.5]}}]}}
  crosscheck: {{runs: [{{engine: lattice_ref, rate: 2.4, dt_from: yade}}]}}
"""


@needs_snakemake
def test_finished_runs_are_reused_and_a_changed_parameter_reruns_only_its_runs(tmp_path):
    engine = tmp_path / "fake_engine.py"
    engine.write_text(FAKE_ENGINE)
    study = tmp_path / "study.yaml"

    def write(factor):
        study.write_text(FAKE_STUDY.format(root=tmp_path, engine=engine, factor=factor))
        return st.load_plan(str(study))

    plan = write(1.5)
    targets = [r.folder for r in plan.runs.values()]
    assert len(targets) == 5
    config = ("--config", f"study={study}")                      # last: it takes every word
    args = ("--cores", "2", "--directory", str(tmp_path), *targets)
    first = _snakemake(*args, *config)
    assert first.returncode == 0, first.stderr
    lattice = json.load(open(os.path.join(plan.runs["lattice_ref/l15/v2.4/s1"].folder, "run.json")))
    assert lattice["args"][-2:] == ["--dt", "1e-06"]           # dt of the YADE run of the case
    again = _snakemake(*args, *config)
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr
    write(1.6)                                                  # ft x1.6: two runs change
    dry = _snakemake(*args, "--dry-run", "--quiet", *config)
    assert dry.returncode == 0, dry.stderr
    out = dry.stdout + dry.stderr
    assert _job_count(out) == 2
    assert re.search(r"^run_yade_l15_v0_1_ft1_5_s1\s+1", out, re.M)
    assert re.search(r"^run_yade_l15_v2_4_ft1_5_s1\s+1", out, re.M)


def _synthetic_run(folder, info):
    """A sound results folder (tests/synthetic.py) with ``info`` in its run.json."""
    import numpy as np
    from synthetic import MESH, SPECIMEN, write_run
    u = np.linspace(0, 1e-3, 20)
    write_run(folder, {"engine": "yade", "rate_m_s": 0.1, "elastic": False, "seed": 1,
                       "l_min_m": 0.015, "specimen": SPECIMEN, **info}, u, u * 1e6, MESH,
              np.zeros(MESH.n_facets), np.zeros(MESH.n_facets))


def test_progress_counts_the_done_runs_their_job_times_and_what_is_left(tmp_path):
    study = tmp_path / "study.yaml"
    study.write_text(FAKE_STUDY.format(root=tmp_path, engine=tmp_path / "engine.py", factor=1.5))
    plan = st.load_plan(str(study))
    first, second, third = list(plan.runs.values())[:3]
    for run, info in ((first, {"complete": True}), (second, {"complete": False, "wall_s": 3.0})):
        _synthetic_run(run.folder, info)
    _synthetic_run(third.folder, {"complete": True})
    os.remove(os.path.join(third.folder, "facets.npz"))          # a damaged folder: not done
    os.makedirs(os.path.dirname(first.benchmark))
    with open(first.benchmark, "w") as f:           # Snakemake's benchmark file of the job
        f.write("s\th:m:s\tmax_rss\n12.5\t0:00:12\t100\n")
    total = summary_table(plan).iloc[-1]
    assert (total["planned"], total["done"], total["incomplete"], total["damaged"],
            total["missing"]) == (5, 2, 1, 1, 2)
    assert total["damaged_ids"] == f"{third.id} ({os.path.join(third.folder, 'facets.npz')}: " \
        "cannot be read ([Errno 2] No such file or directory: " \
        f"'{os.path.join(third.folder, 'facets.npz')}'))"
    assert total["job_wall_s"] == pytest.approx(12.5 + 3.0)        # run.json wall_s: no benchmark
    assert total["done_estimated_core_s"] == pytest.approx(first.cost_s + second.cost_s)
    assert total["missing_estimated_core_s"] == pytest.approx(
        sum(r.cost_s for r in plan.runs.values()) - first.cost_s - second.cost_s)
    proc = subprocess.run([sys.executable, "-m", "verification.study", "--study", str(study),
                           "--progress", "--cores", "2"], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "2 of 5 jobs done (1 incomplete), 1 damaged" in proc.stdout
    left = total["missing_estimated_core_s"] / 3600
    assert f"estimated at {left:.2f} core hours, {left / 2:.2f} h on 2 cores" in proc.stdout


def _fake_run(tmp_path, complete, name="res"):
    out = tmp_path / name
    out.mkdir()
    (out / "run.json").write_text(json.dumps({"complete": complete, "stop_reason": "why"}))
    return str(out)


def test_runner_exit_rules(tmp_path):
    assert runner.judge(0, _fake_run(tmp_path, True, "a"), {0, 1})[0] == 0
    assert runner.judge(0, str(tmp_path / "none"), {0, 1})[0] == 1       # exit 0, nothing written
    status, message = runner.judge(1, _fake_run(tmp_path, False, "b"), {0, 1})
    assert status == 0 and "incomplete" in message
    assert runner.judge(3, _fake_run(tmp_path, False, "c"), {0, 3})[0] == 0
    assert runner.judge(3, _fake_run(tmp_path, False, "d"), {0, 1})[0] == 3   # not lattice_ref's
    assert runner.judge(1, str(tmp_path / "none"), {0, 1})[0] == 1      # a crash (traceback, 1)
    assert runner.judge(1, _fake_run(tmp_path, True, "e"), {0, 1})[0] == 1
    status, message = runner.judge(2, str(tmp_path / "none"), {0, 1})
    assert status == 2 and "study" in message
    assert runner.judge(143, _fake_run(tmp_path, False, "f"), {0, 1})[0] == 143   # a signal


def test_runner_resolves_what_a_run_depends_on(tmp_path):
    source = _fake_run(tmp_path, True, "yade")
    json.dump({"complete": True, "dt_s": 1.25e-7}, open(os.path.join(source, "run.json"), "w"))
    cal = tmp_path / "cal"
    cal.mkdir()
    (cal / "calibration.json").write_text(json.dumps({"ft": 2.75e6, "Gt": 61.5}))
    cmd = runner.resolved_command(["eng", "--rate", "1"], "out", source, str(cal))
    assert cmd == ["eng", "--rate", "1", "--out", "out", "--dt", "1.25e-07",
                   "--set", "ft=2750000.0", "--set", "Gt=61.5"]


@pytest.mark.parametrize("code, complete, expected", [(0, True, 0), (3, False, 0), (2, None, 2),
                                                      (5, None, 5)])
def test_runner_end_to_end(tmp_path, code, complete, expected):
    script = tmp_path / "engine.py"
    script.write_text(textwrap.dedent(f"""
        import json, os, sys
        out = sys.argv[sys.argv.index("--out") + 1]
        assert os.environ["OMP_NUM_THREADS"] == "1" and os.environ["NUMBA_NUM_THREADS"] == "1"
        if {complete!r} is not None:
            os.makedirs(out)
            json.dump({{"complete": {complete!r}}}, open(os.path.join(out, "run.json"), "w"))
        sys.exit({code})
    """))
    out = str(tmp_path / "res")
    many = {**os.environ, "OMP_NUM_THREADS": "4", "NUMBA_NUM_THREADS": "4"}   # the runner sets 1
    proc = subprocess.run([sys.executable, "-m", "verification.runner", "--out", out, "--accept",
                           "0,3", "--", sys.executable, str(script)], cwd=ROOT,
                          capture_output=True, text=True, timeout=60, env=many)
    assert proc.returncode == expected, proc.stderr
    # the engine wrote into res.partial; the folder appears only for an accepted run
    assert os.path.isfile(os.path.join(out, "run.json")) == (expected == 0)
    assert not os.path.exists(out + ".partial") or expected != 0


SIGNALLED_ENGINE = """
import json, os, signal, sys, time
out = sys.argv[sys.argv.index("--out") + 1]
def stop(signum, frame):
    os.makedirs(out)
    json.dump({"complete": False, "stop_reason": "stopped by SIGTERM"},
              open(os.path.join(out, "run.json"), "w"))
    sys.exit(128 + signum)
signal.signal(signal.SIGTERM, stop)
print("stepping", flush=True)
time.sleep(60)
"""


def test_a_run_stopped_by_a_signal_keeps_its_results_and_is_not_taken_as_done(tmp_path):
    """SIGTERM to the runner (a cluster's time limit, scancel) reaches the engine, which writes
    what it computed, marked incomplete: the job fails (143), the results stay in FOLDER.partial
    and FOLDER does not exist (the workflow runs it again, which removes FOLDER.partial first)."""
    script = tmp_path / "engine.py"
    script.write_text(SIGNALLED_ENGINE)
    out = str(tmp_path / "res")
    command = [sys.executable, "-m", "verification.runner", "--out", out, "--accept", "0,3", "--",
               sys.executable, str(script)]
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    for line in proc.stdout:                   # the engine runs: only the runner gets the signal
        if "stepping" in line:
            break
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "stopped by SIGTERM (exit 143)" in err and "runs it again" in err
    assert not os.path.exists(out)
    kept = json.load(open(os.path.join(out + ".partial", "run.json")))
    assert kept["complete"] is False
    script.write_text(FAKE_ENGINE)            # the next attempt: the earlier results removed
    again = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert again.returncode == 0, again.stderr
    assert f"removing {out}.partial" in again.stdout
    assert json.load(open(os.path.join(out, "run.json")))["complete"] is True
    assert not os.path.exists(out + ".partial")


@pytest.mark.parametrize("content, message", [
    ("series,reference,rate_m_s\nx,y,1\n", "column 'peak_force_N' is missing"),
    ("series,reference,rate_m_s,peak_force_N,peak_force_std_N,n_specimens,disp_at_peak_m,"
     "how_obtained,note\nozbolt2015,lab,abc,1000,,,,table,\n", "column 'rate_m_s', line 2"),
])
def test_make_verify_refuses_a_malformed_experiments_file(tmp_path, content, message):
    bad = tmp_path / "bad.csv"
    bad.write_text(content)
    proc = subprocess.run(["make", "-s", "-C", ROOT, "verify", f"EXPERIMENTS={bad}"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr and str(bad) in proc.stderr
    assert "Building DAG" not in proc.stdout + proc.stderr        # nothing planned, nothing run


def test_an_experiments_file_whose_path_holds_a_space_reaches_the_workflow(tmp_path):
    """make verify EXPERIMENTS="dir with space/my.csv": the file is checked, and Snakemake's
    dry run of the study (SNAKEMAKE_ARGS) plans with it: the tables that read the experiments
    take it as one argument."""
    folder = tmp_path / "my data"
    folder.mkdir()
    good = folder / "my experiments.csv"
    good.write_text("series,reference,rate_m_s,peak_force_N,peak_force_std_N,n_specimens,"
                    "disp_at_peak_m,how_obtained,note\nmine,a lab,2.4,1.2e5,,3,,table,\n")
    check = subprocess.run(["make", "-s", "-C", ROOT, "verify-experiments", f"EXPERIMENTS={good}"],
                           capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout + check.stderr
    good.write_text("series,reference\nmine,a lab\n")
    bad = subprocess.run(["make", "-s", "-C", ROOT, "verify-experiments", f"EXPERIMENTS={good}"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and str(good) in bad.stderr
    good.write_text("series,reference,rate_m_s,peak_force_N,peak_force_std_N,n_specimens,"
                    "disp_at_peak_m,how_obtained,note\nmine,a lab,2.4,1.2e5,,3,,table,\n")
    proc = subprocess.run(["make", "-s", "-C", ROOT, "verify-quick", f"EXPERIMENTS={good}",
                           "SNAKEMAKE=snakemake -s verification/Snakefile --cores 1 --dry-run "
                           "--printshellcmds --forceall", "PYTHON=true"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"--experiments '{good}'" in proc.stdout


def test_make_verify_that_does_not_finish_points_to_the_interim_report():
    proc = subprocess.run(["make", "-s", "-C", ROOT, "verify", "SNAKEMAKE=sh -c 'exit 7'"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0, proc.stdout + proc.stderr
    assert "the study did not finish (Snakemake exit 7" in proc.stderr
    assert "make verify-interim reports on the runs done so far" in proc.stderr
    assert "report: results/verification/report.md" not in proc.stdout




@needs_snakemake
def test_a_killed_make_verify_leaves_a_lock_that_is_named_and_make_verify_unlock_removes(tmp_path):
    engine = tmp_path / "fake_engine.py"
    engine.write_text(FAKE_ENGINE)
    (tmp_path / "hold").write_text("")                 # the fake engine waits while this exists
    study = tmp_path / "study.yaml"
    study.write_text(FAKE_STUDY.format(root=tmp_path, engine=engine, factor=1.5))
    targets = [r.folder for r in st.load_plan(str(study)).runs.values()]
    locks = tmp_path / ".snakemake" / "locks"
    snakemake = " ".join([SNAKEMAKE, "-s", SNAKEFILE, "--cores", "1", "--directory", str(tmp_path),
                          *targets])
    make = ["make", "-s", "-C", ROOT, f"SNAKEMAKE={snakemake}", f"SNAKEMAKE_LOCKS={locks}",
            f"VERIFY_CONFIG=study={study}"]
    env = {**os.environ, "PYTHONPATH": ROOT, "FAKE_HOLD": str(tmp_path / "hold")}
    killed = subprocess.Popen(make + ["verify"], env=env, start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(600):                           # until Snakemake holds its lock
            if locks.is_dir() and any(locks.iterdir()):
                break
            time.sleep(0.1)
        assert locks.is_dir() and any(locks.iterdir()), "Snakemake took no lock"
    finally:
        os.killpg(killed.pid, signal.SIGKILL)          # as a power loss: nothing cleans up
        killed.wait()
    (tmp_path / "hold").unlink()
    locked = subprocess.run(make + ["verify"], env=env, capture_output=True, text=True, timeout=300)
    assert locked.returncode != 0
    assert "cannot be locked" in locked.stdout + locked.stderr
    assert f"Snakemake's lock is held ({locks})" in locked.stderr
    assert "make verify-unlock removes it" in locked.stderr
    unlock = subprocess.run(make + ["verify-unlock"], env=env, capture_output=True, text=True,
                            timeout=300)
    assert unlock.returncode == 0, unlock.stdout + unlock.stderr
    again = subprocess.run(make + ["verify"], env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stdout + again.stderr
    assert all(os.path.exists(os.path.join(t, "run.json")) for t in targets)
    assert "lock" not in again.stderr.lower()


@needs_snakemake
def test_a_removed_results_folder_is_run_again(tmp_path):
    """The Snakefile's promise: removing a run's folder runs it again (and what reads it), also
    when the report is there and newer than everything (a target names every results folder)."""
    engine = tmp_path / "fake_engine.py"
    engine.write_text(FAKE_ENGINE)
    study = tmp_path / "study.yaml"
    study.write_text(FAKE_STUDY.format(root=tmp_path, engine=engine, factor=1.5))
    plan = st.load_plan(str(study))
    config = ("--config", f"study={study}")
    first = _snakemake("--cores", "2", "--directory", str(tmp_path),
                       *[r.folder for r in plan.runs.values()], *config)
    assert first.returncode == 0, first.stderr
    report = report_path(plan)
    for path in [measures_path(plan), *(o.path(plan.paths["report"]) for o in planned(plan).values()),
                 report]:                     # the analysis as built, after the runs
        os.makedirs(os.path.dirname(path), exist_ok=True)
        open(path, "w").close()
    args = ("--cores", "2", "--directory", str(tmp_path))
    done = _snakemake(*args, "--dry-run", *config)
    assert done.returncode == 0 and "Nothing to be done" in done.stdout + done.stderr, done.stdout
    removed = plan.runs["yade/l15/v2.4/s1"]
    kept = plan.runs["yade/l15/v0.1/s1"]
    kept_mtime = os.path.getmtime(os.path.join(kept.folder, "run.json"))
    shutil.rmtree(removed.folder)
    dry = _snakemake(*args, "--dry-run", "--quiet", *config)
    out = dry.stdout + dry.stderr
    assert dry.returncode == 0, out
    assert re.search(rf"^{removed.rule}\s+1", out, re.M), out
    assert re.search(r"^measures\s+1", out, re.M) and re.search(r"^report\s+1", out, re.M), out
    assert not re.search(rf"^{kept.rule}\s", out, re.M), out
    again = _snakemake(*args, "--omit-from", "measures", *config)    # the run, not the analysis
    assert again.returncode == 0, again.stderr
    assert os.path.isfile(os.path.join(removed.folder, "run.json"))
    assert os.path.getmtime(os.path.join(kept.folder, "run.json")) == kept_mtime
