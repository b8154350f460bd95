"""YADE plugin: rigid Voronoi particles with the shared facet law, driven from a PyRunner.

``build(mesh, law, history)`` adds to ``O``

- one body per particle at its centroid: mass rho V, principal moments in ``state.inertia`` and the
  principal frame in ``state.ori``/``refOri``, ``aspherical=True`` (YADE then integrates the full
  tensor, yade-notes.md 3); a sphere of the cell's volume for display, no collider, no contacts;
- the supports (``mesh.support``, clamped) and the driven particles (``mesh.load``), all six DOFs
  blocked, the driven ones moved along ``mesh.info['load_direction']`` by ``history`` (a rigid,
  non-rotating platen, as in lattice_ref);
- the engines ``[ForceResetter, PyRunner(FacetLawEngine), NewtonIntegrator(damping=0)]``;
- ``O.dt = dt_safety * dt_crit``, dt_crit = 2/omega_max of the undamaged lattice (kernel.py).

and returns the :class:`FacetLawEngine`. ``run(engine, t_end)`` steps to ``t_end`` (or to the
engine's stop criterion), printing progress. The per-step work is one compiled kernel
(kernel.facet_forces) between the fastest measured transfers (yade-notes.md 1).

Recorded every ``record_every`` steps (the lattice_ref results format, lattice_ref/results.py):
- ``displacement_m``: of the driven particles along the load direction;
- ``force_N``: the load force, the platen's reaction along the load direction d as in lattice_ref
  (boundary.py): minus the sum of the facet forces on the driven particles projected on d, plus
  their inertia m_load a (zero at constant rate); positive when the platen pushes along d;
  ``support_force_N``: the sum of the facet forces on the supports along d (equal to force_N in
  statics);
- ``kinetic_J``: of all particles (the driven ones too, as lattice_ref), each as
  0.5 v(n-1/2).M v(n+1/2) + 0.5 L(n-1/2).w(n+1/2), the step-centred product that leapfrog
  conserves exactly for a linear system (YADE's velocities lag half a step behind the positions
  the kernel sees); a constant-rate run starts with the platen particles' 0.5 m v^2;
- ``elastic_J`` 0.5 sum A L s.eps; ``dissipated_J`` the sum over steps and facets of
  A L 0.5 eps_old.D_e.eps_new dD (lattice_ref/energy.py takes eps_mid.D_e.eps_mid; the two differ
  at second order in the strain increment, this one closes the balance with the trapezoidal work);
  ``external_work_J`` the trapezoidal integral of force_N d(displacement), so that
  kinetic + elastic + dissipated = external work + initial kinetic energy.
A run is stopped as diverged (:class:`Diverged`) when its energies turn non-finite, when
0.5 m v^2 exceeds BLOWUP_FACTOR times the energy supplied, when the dissipated energy turns
negative (strains flipping sign every step as damage grows: the signature of an unstable step),
or when the energy balance (kinetic + elastic + dissipated - work - initial) is off by more than
BALANCE_TOLERANCE of it (it closes to roundoff otherwise, see kernel.facet_forces).
"""
from __future__ import annotations

import __main__
import gc
import math
import sys
import time
from collections import deque
from itertools import chain
from operator import attrgetter

import numpy as np

import yade
from yade.minieigenHP import Quaternion, Vector3
from yade.wrapper import Body, ForceResetter, NewtonIntegrator, PyRunner, Sphere

from lattice_ref.loading import LoadHistory
from lattice_ref.mesh import Mesh
from lattice_ref.stopping import PostPeakStop
from yade_scripts.kernel import critical_time_step, facet_arrays, facet_forces, principal_frames

O = yade.Omega()
DT_SAFETY = 0.8           # dt = 0.8 dt_crit: a margin for what the linear bound leaves out
                          # (YADE's nonlinear rotation update, roundoff)
BALANCE_TOLERANCE = 0.05   # the energy balance closes to roundoff (kernel.facet_forces) ...
BLOWUP_FACTOR = 10.0       # ... also when unstable; leapfrog's 0.5 m v^2 stays below
                           # E/(1 - (omega dt/2)^2) = 2.8 E at dt = 0.8 dt_crit, and grows without
                           # bound beyond dt_crit
ROWS = 2000               # default number of response rows of a run
SNAPSHOTS = 20            # damage snapshots in facets.npz
_vec = Vector3.__getinitargs__
_quat = Quaternion.__getinitargs__


class Diverged(RuntimeError):
    """The explicit run blew up (time step above the stability limit, or bad input)."""


def _read(states, attr, getter, width):
    """Rows of one attribute of all states, (len(states), width), by the fastest measured path."""
    n = len(states)
    return np.fromiter(chain.from_iterable(map(getter, map(attrgetter(attr), states))),
                       float, width * n).reshape(n, width)


def add_particles(mesh: Mesh, rho: float, shapes: bool = True) -> np.ndarray:
    """One body per particle (centroid, mass, principal inertia and frame); returns the ids."""
    mass, moments, quats = principal_frames(mesh, rho)
    radius = np.cbrt(3.0 * mesh.cell_volume / (4.0 * math.pi))
    bodies = []
    for i in range(mesh.n_particles):
        b = Body()
        if shapes:
            b.shape = Sphere(radius=float(radius[i]))
            b.bounded = False
        b.aspherical = True
        s = b.state
        s.pos = s.refPos = Vector3(*mesh.cell_centroid[i])
        s.mass = float(mass[i])
        s.inertia = Vector3(*moments[i])
        s.ori = s.refOri = Quaternion(*quats[i])
        bodies.append(b)
    return np.asarray(O.bodies.append(bodies), dtype=np.int64)


class FacetLawEngine:
    """The PyRunner callable: read pos/ori, run the kernel, add F and T to the free bodies, drive
    the platen, account energies and record. All data lives in numpy arrays on this object."""

    def __init__(self, mesh: Mesh, law, history: LoadHistory | None, ids, dt_crit: float,
                 omega_max: float, dt_safety: float, record_every: int, snapshot_every: int,
                 stop_fraction: float = 0.0, stop_window: float = 0.0):
        self.mesh, self.law, self.history = mesh, law, history
        self.dt_crit, self.omega_max, self.dt_safety = dt_crit, omega_max, dt_safety
        self.dt = dt_safety * dt_crit
        self.ids = ids
        self.facets = facet_arrays(mesh, law)
        self.params = law.kernel_params()
        self.state = law.initial_state(mesh.n_facets)
        n = mesh.n_particles
        self.states = [O.bodies[int(i)].state for i in ids]
        self.ref_pos = _read(self.states, "refPos", _vec, 3)
        self.ref_conj = _read(self.states, "refOri", _quat, 4) * np.array([1.0, -1.0, -1.0, -1.0])
        self.U, self.theta = np.zeros((n, 3)), np.zeros((n, 3))
        self.F, self.T = np.zeros((n, 3)), np.zeros((n, 3))
        self.eps = np.zeros((mesh.n_facets, 3))
        fixed = np.zeros(n, dtype=bool)
        fixed[mesh.support] = fixed[mesh.load] = True
        self.free = np.flatnonzero(~fixed)
        self.free_ids = ids[self.free].tolist()
        self.free_states = [self.states[i] for i in self.free]
        self.free_mass = mesh.cell_mass(law.rho)[self.free]
        self.load_states = [self.states[i] for i in mesh.load]
        self.direction = np.asarray(mesh.info["load_direction"], dtype=float)
        self.record_every, self.snapshot_every = record_every, snapshot_every
        self.stopper = PostPeakStop(stop_fraction, stop_window) if stop_fraction > 0 else None
        self.step = 0
        self.dissipated = self.work = 0.0
        self.force = self.disp = 0.0
        self.energy0 = None
        self.rows, self.pending = [], None
        self.snapshot_time, self.snapshot_damage = [], []
        self.failure = self.stop_reason = None
        self.timers = np.zeros(4)   # read, kernel, write, rest of the callable [s]
        self.ramp_end = history.ramp_t0 + self.dt if history else -1.0
        self.v_half = float(history.velocity(0.0)) if history else 0.0   # v(-1/2) of the platen
        self.load_mass = float(mesh.cell_mass(law.rho)[mesh.load].sum())
        facet_forces(self.ref_pos, self.ref_conj * [1.0, -1.0, -1.0, -1.0], self.ref_pos,
                     self.ref_conj, *self.facets, self.params, *map(np.copy, self.state),
                     self.eps.copy(), self.U, self.theta, self.F, self.T)   # compile/load outside the timers

    # -- the step -------------------------------------------------------------------------------
    def __call__(self):
        t0 = time.perf_counter()
        pos = _read(self.states, "pos", _vec, 3)
        quat = _read(self.states, "ori", _quat, 4)
        t1 = time.perf_counter()
        elastic, dissipated = facet_forces(pos, quat, self.ref_pos, self.ref_conj, *self.facets,
                                           self.params, *self.state, self.eps, self.U, self.theta,
                                           self.F, self.T)
        t2 = time.perf_counter()
        addF, addT = O.forces.addF, O.forces.addT
        deque(map(addF, self.free_ids, self.F[self.free].tolist()), 0)
        deque(map(addT, self.free_ids, self.T[self.free].tolist()), 0)
        t3 = time.perf_counter()
        t, v_prev = O.time, self.v_half
        if t < self.ramp_end:
            self.v_half = self._drive(t)
        self._account(pos, elastic, dissipated, v_prev)
        self.timers += (t1 - t0, t2 - t1, t3 - t2, time.perf_counter() - t3)
        self.step += 1

    def _drive(self, t) -> float:
        """Set the driven bodies' velocity over [t, t + dt] to the exact increment of u(t)."""
        h = self.history
        v = (float(h.displacement(t + self.dt)) - float(h.displacement(t))) / self.dt
        vel = Vector3(*(v * self.direction))
        for s in self.load_states:
            s.vel = vel
            s.angVel = Vector3(0, 0, 0)
        return v

    def _account(self, pos, elastic, dissipated, v_prev):
        """Load force (with the platen particles' inertia m a, a = (v(n+1/2) - v(n-1/2))/dt, as
        lattice_ref's reaction), support force, work, energies; pending rows and snapshots."""
        d = self.direction
        load, support = self.mesh.load, self.mesh.support
        force = -float(self.F[load].sum(axis=0) @ d) + self.load_mass * (self.v_half - v_prev) / self.dt
        disp = float((pos[load[0]] - self.ref_pos[load[0]]) @ d) if len(load) else 0.0
        self.work += 0.5 * (force + self.force) * (disp - self.disp)
        self.force, self.disp = force, disp
        self.dissipated += dissipated
        if self.pending is not None:
            self._finish_row()
        if self.step % self.record_every == 0:
            self.pending = ([O.time, disp, force, float(self.F[support].sum(axis=0) @ d)],
                            _read(self.free_states, "vel", _vec, 3),
                            _read(self.free_states, "angMom", _vec, 3),
                            [elastic, self.dissipated, self.work],
                            0.5 * self.load_mass * v_prev * self.v_half)
        if self.step % self.snapshot_every == 0:
            self.snapshot_time.append(O.time)
            self.snapshot_damage.append(self.state.damage.copy())

    def _finish_row(self):
        """Complete the pending row with the step-centred kinetic energy; check the balance."""
        head, vel, ang_mom, tail, kinetic_platen = self.pending
        self.pending = None
        vel_next = _read(self.free_states, "vel", _vec, 3)
        ang_vel_next = _read(self.free_states, "angVel", _vec, 3)
        kinetic = 0.5 * float(self.free_mass @ np.einsum("ij,ij->i", vel, vel_next)) \
            + 0.5 * float(np.einsum("ij,ij->", ang_mom, ang_vel_next)) + kinetic_platen
        self.rows.append(head + [kinetic] + tail)
        total = kinetic + tail[0] + tail[1] - tail[2]
        if self.energy0 is None:
            self.energy0 = total
        supplied = abs(tail[2]) + abs(self.energy0)
        naive = 0.5 * float(self.free_mass @ np.einsum("ij,ij->i", vel_next, vel_next))
        if not (math.isfinite(total) and abs(total - self.energy0) <= BALANCE_TOLERANCE * supplied
                and naive <= BLOWUP_FACTOR * supplied and tail[1] >= -BALANCE_TOLERANCE * supplied):
            self.failure = (f"run diverged at step {self.step} (t = {head[0]:.6g} s): kinetic "
                            f"energy {naive:.3g} J, energy supplied {supplied:.3g} J, dissipated "
                            f"{tail[1]:.3g} J, balance off by {abs(total - self.energy0):.3g} J; "
                            f"the time step {self.dt:.4g} s "
                            f"(dt_crit {self.dt_crit:.4g} s) is too large "
                            "or the input is unphysical")
        if self.stopper is not None and self.stopper.update(head[1], head[2]):
            self.stop_reason = self.stopper.reason

    def finish(self):
        """Close the last pending row (after the last O.step, the velocities are at n+1/2)."""
        if self.pending is not None:
            self._finish_row()

    # -- results --------------------------------------------------------------------------------
    def response(self) -> dict:
        from lattice_ref.results import RESPONSE_COLUMNS
        table = np.asarray(self.rows, dtype=float).reshape(-1, len(RESPONSE_COLUMNS))
        return {name: table[:, j] for j, name in enumerate(RESPONSE_COLUMNS)}

    def facet_results(self) -> dict:
        """Final damage, crack opening L D eps_N (eps_N > 0; damage-law.md 2.8), snapshots."""
        f = self.facets
        opening = f.length * self.state.damage * np.maximum(self.eps[:, 0], 0.0)
        return {"damage": self.state.damage.copy(), "crack_opening_m": opening,
                "snapshot_time_s": np.asarray(self.snapshot_time),
                "snapshot_damage": np.asarray(self.snapshot_damage).reshape(-1, len(f.area))}

    def timing(self) -> dict:
        """Mean per-step cost of the callable's parts [s]."""
        steps = max(self.step, 1)
        return dict(zip(("read_s", "kernel_s", "write_s", "account_s"), self.timers / steps))


def build(mesh: Mesh, law, history: LoadHistory | None, dt_safety: float = DT_SAFETY,
          record_every: int | None = None, t_end: float | None = None, stop_fraction: float = 0.0,
          stop_window: float = 0.0, shapes: bool = True, log=print) -> FacetLawEngine:
    """Add the particles, boundaries and engines of ``mesh`` to ``O``; returns the engine.

    ``history`` None holds the driven particles in place. ``record_every`` defaults to about
    ``ROWS`` rows up to ``t_end``; ``stop_fraction`` > 0 stops the run by the rule both engines
    share (lattice_ref.stopping.PostPeakStop): once the load force has
    stayed below that fraction of its peak while the load point moved by ``stop_window`` [m] and
    by the displacement at the peak (a window long enough that the oscillations after the elastic
    spike of an abrupt start do not stop a run)."""
    if not 0 < dt_safety:
        raise ValueError(f"dt_safety must be > 0, got {dt_safety}")
    ids = add_particles(mesh, law.rho, shapes)
    fixed = np.concatenate([mesh.support, mesh.load])
    dt_crit, omega = critical_time_step(mesh, law, law.rho, fixed)
    dt = dt_safety * dt_crit
    log(f"critical time step 2/omega_max = {dt_crit:.6g} s (omega_max = {omega:.6g} rad/s); "
        f"dt = {dt_safety:g} x dt_crit = {dt:.6g} s")
    steps = int(math.ceil(t_end / dt)) if t_end else ROWS
    record_every = record_every or max(1, steps // ROWS)
    for i in ids[fixed]:
        O.bodies[int(i)].state.blockedDOFs = "xyzXYZ"
    engine = FacetLawEngine(mesh, law, history, ids, dt_crit, omega, dt_safety, record_every,
                            max(1, steps // SNAPSHOTS), stop_fraction, stop_window)
    __main__._facet_law_engine = engine      # PyRunner commands resolve in __main__
    O.engines = [ForceResetter(),
                 PyRunner(command="_facet_law_engine()", iterPeriod=1, initRun=True),
                 NewtonIntegrator(damping=0.0, exactAsphericalRot=True)]
    O.dt = engine.dt
    return engine


def run(engine: FacetLawEngine, t_end: float, progress_s: float = 10.0, log=print) -> dict:
    """Step until ``O.time`` reaches ``t_end`` or the engine's stop criterion; raises
    :class:`Diverged`.

    Prints step, time, displacement, force and ETA every ``progress_s`` seconds of wall time.
    Returns {"steps" (since build), "wall_s", "step_s" (mean wall time per step of this call),
    "stop_reason"}."""
    n_steps = int(math.ceil((t_end - O.time) / O.dt - 1e-9))
    step0, start = engine.step, time.perf_counter()
    last = start
    gc.disable()    # the transfer makes ~6 short-lived lists per body and step: the collector
    try:            # would double the cost of writing F and T (the hot path makes no cycles)
        for k in range(n_steps):
            O.step()
            if engine.failure:
                raise Diverged(engine.failure)
            if engine.stop_reason:
                break
            now = time.perf_counter()
            if now - last >= progress_s:
                last = now
                eta = (now - start) / (k + 1) * (n_steps - k - 1)
                log(f"step {k + 1}/{n_steps}  t {O.time:.4e} s  u {1e3 * engine.disp:.4f} mm  "
                    f"F {1e-3 * engine.force:.4f} kN  ETA {_duration(eta)}")
                sys.stdout.flush()
    finally:
        gc.enable()
    engine.finish()
    if engine.failure:
        raise Diverged(engine.failure)
    wall = time.perf_counter() - start
    return {"steps": engine.step, "wall_s": wall, "step_s": wall / max(engine.step - step0, 1),
            "stop_reason": engine.stop_reason or "t_end reached"}


def _duration(seconds: float) -> str:
    m, s = divmod(int(seconds + 0.5), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"


def write_results(engine: FacetLawEngine, out_dir: str, status: dict, info: dict,
                  time_scale: float = 1.0) -> dict:
    """The results folder (lattice_ref.results.write_results) of a finished run; returns run.json.

    ``status`` is what :func:`run` returned; ``info`` the case (rate_m_s, elastic, seed, l_min_m,
    specimen, material, ...). ``time_scale`` multiplies the recorded times: a run at rate v_run
    with the true masses is exactly the run at rate v = v_run/time_scale of the model with all
    masses times time_scale^2 (mass scaling; displacements, forces and energies are the same at
    corresponding times)."""
    from lattice_ref.results import software_versions, write_results as write
    timing = {**engine.timing(), "step_s": status["step_s"]}
    run = {"engine": "yade", **info, "law": engine.law.parameters(),
           "dt_s": engine.dt, "dt_crit_s": engine.dt_crit, "omega_max_rad_s": engine.omega_max,
           "dt_safety": engine.dt_safety, "steps": status["steps"], "wall_s": status["wall_s"],
           "stop_reason": status["stop_reason"], "complete": True, "timing_per_step_s": timing,
           "record_every": engine.record_every,
           "versions": software_versions({"yade": yade.config.version})}
    response, facets = engine.response(), engine.facet_results()
    response["time_s"] = time_scale * response["time_s"]
    facets["snapshot_time_s"] = time_scale * facets["snapshot_time_s"]
    return write(out_dir, run, response, facets, engine.mesh)
