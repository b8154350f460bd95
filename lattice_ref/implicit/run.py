# SPDX-License-Identifier: GPL-2.0-or-later
"""The run loop of the implicit engine: steps from a state until u_end / t_end, the post-peak
stop, or failure (control.py), recording every accepted step (recorder.py)."""
from __future__ import annotations

import math
import time

from threadpoolctl import threadpool_limits

from .control import Controls, Fallback, NominalSteps
from .linear import BLAS_THREADS
from .newton import Tolerances
from .problem import Problem, State
from .recorder import Recorder, RunResult
from .step import Stepper, default_stepper

STOP_REQUESTED = "stop requested"


def run(problem: Problem, state: State, controls: Controls, tol: Tolerances = Tolerances(),
        stepper: Stepper | None = None, observer=None, stop_requested=None) -> RunResult:
    """Step from ``state`` until u_end / t_end, the post-peak drop, or failure; ``stepper``
    defaults to ``default_stepper(problem, tol)``. ``observer(state, info)`` is called after every
    accepted step (progress). The run stops incomplete, returning what was computed, when
    ``stop_requested()`` turns true (checked before every step; reason STOP_REQUESTED) or on
    Ctrl-C (KeyboardInterrupt, reason "interrupted")."""
    start = time.perf_counter()
    stepper = stepper or default_stepper(problem, tol)
    t_stop = min(controls.t_end, problem.history.time_at_displacement(controls.u_end)
                 if math.isfinite(controls.u_end) else math.inf)
    rec = Recorder(state, t_stop, controls.n_snapshots, controls.stop_rule.start(), observer)
    fallback = (Fallback(stepper, controls, tol)
                if not problem.dynamic and controls.dynamic_below is not None else None)
    nominal = NominalSteps(stepper, controls, tol, fallback)
    with threadpool_limits(limits=BLAS_THREADS, user_api="blas"):
        try:
            while rec.stop_reason is None:
                if stop_requested is not None and stop_requested():
                    rec.stop(STOP_REQUESTED, False)
                    break
                if rec.state.t >= t_stop * (1 - 1e-12):
                    rec.stop("end time" if t_stop == controls.t_end else "end displacement", True)
                    break
                if fallback is not None and fallback.active:
                    fallback.advance(rec, nominal)
                else:
                    nominal.advance(rec)
        except KeyboardInterrupt:
            rec.stop("interrupted", False)
    summary = {}
    if fallback is not None:
        summary = fallback.summary()
        if fallback.steps:
            rec.stop_reason = f"{rec.stop_reason}; {fallback.describe()}"
    return rec.result(time.perf_counter() - start, **summary)
