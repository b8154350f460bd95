"""Run one engine command of the study into its results folder (a Snakemake job, verification/
Snakefile), with the exit-status rules of the study:

    python3 -m verification.runner --out FOLDER [--accept 0,3] [--dt-from RUN] [--fit-from CAL]
        -- COMMAND ...

``--out FOLDER`` is appended to COMMAND; ``--dt-from RUN`` appends ``--dt <RUN/run.json dt_s>``
(the cross-check's lattice_ref runs take YADE's step) and ``--fit-from CAL`` appends ``--set
ft=... --set Gt=...`` from CAL/calibration.json (Winkler's predictions), both read now, when the
run starts. Every simulation uses one core (OMP, OpenBLAS, MKL and numba threads 1).

Exit status: 0 when the engine exited 0, or with an accepted status (lattice_ref 1: stopped early,
YADE 3: diverged) having written its results marked "complete": false (they are data: the report
marks them incomplete); 2 when the engine refused its input (exit 2: the study asks for a run the
engine cannot do, a bug in the study file); otherwise the engine's status (a crash, a signal:
Snakemake then removes the output and the job fails).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

PROG = "python3 -m verification.runner"
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "NUMBA_NUM_THREADS")


def read_json(path: str) -> dict:
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def resolved_command(command: list, out: str, dt_from: str | None = None,
                     fit_from: str | None = None) -> list:
    """COMMAND with --out and the values read from other runs' outputs."""
    command = [*command, "--out", out]
    if dt_from is not None:
        command += ["--dt", repr(float(read_json(os.path.join(dt_from, "run.json"))["dt_s"]))]
    if fit_from is not None:
        fit = read_json(os.path.join(fit_from, "calibration.json"))
        command += ["--set", f"ft={fit['ft']!r}", "--set", f"Gt={fit['Gt']!r}"]
    return command


def one_core_env(env=None) -> dict:
    return {**(os.environ if env is None else env), **{v: "1" for v in THREAD_VARIABLES}}


def judge(code: int, out: str, accept) -> tuple[int, str]:
    """(exit status of the job, message) for the engine's exit status ``code``."""
    run_json = os.path.join(out, "run.json")
    if code == 0:
        if not os.path.isfile(run_json):
            return 1, f"the engine exited 0 but wrote no {run_json}"
        return 0, "complete"
    if code == 2:
        return 2, ("the engine refused its input (exit 2): the study file asks for a run the engine "
                   "cannot do; fix the study (verification/study.yaml)")
    if code in accept:
        if not os.path.isfile(run_json):
            return code, f"exit {code} without results at {out}"
        run = read_json(run_json)
        if run.get("complete") is not False:
            return code, f"exit {code} but run.json is not marked incomplete"
        return 0, f"incomplete (exit {code}: {run.get('stop_reason')}); results kept"
    return code, f"the engine failed (exit {code})"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--" not in argv:
        print(f"{PROG}: error: give the engine command after --", file=sys.stderr)
        return 2
    split = argv.index("--")
    p = argparse.ArgumentParser(prog=PROG, allow_abbrev=False)
    p.add_argument("--out", required=True)
    p.add_argument("--accept", default="0", help="accepted exit statuses, comma separated")
    p.add_argument("--dt-from", dest="dt_from")
    p.add_argument("--fit-from", dest="fit_from")
    args = p.parse_args(argv[:split])
    command = argv[split + 1:]
    accept = {int(c) for c in args.accept.split(",") if c}
    try:
        command = resolved_command(command, args.out, args.dt_from, args.fit_from)
    except (OSError, KeyError, ValueError) as err:
        print(f"{PROG}: error: cannot read what this run depends on: {err}", file=sys.stderr)
        return 1
    print(f"{PROG}: {' '.join(command)}", flush=True)
    started = time.perf_counter()
    code = subprocess.run(command, env=one_core_env()).returncode
    status, message = judge(code, args.out, accept)
    print(f"{PROG}: {message} ({time.perf_counter() - started:.1f} s)", flush=True,
          file=sys.stderr if status else sys.stdout)
    return status


if __name__ == "__main__":
    sys.exit(main())
