"""Run a scenario: assemble, integrate in compiled chunks (for progress), log, report."""

from __future__ import annotations

import platform
import time
import warnings
from typing import Callable, Optional

import numba
import numpy as np

from . import __version__, integrate, system
from .scenario import Scenario, ScenarioWarning, build, warnings_of
from .trajectory import Trajectory, split_signals

_FAILURES = {
    system.NONFINITE: ("state", "a state became non-finite (NaN or inf)"),
    system.BOUND: ("v", "an agent's speed exceeded simulation.max_speed"),
    system.FZ_NONPOSITIVE: ("F_cmd", "the commanded vertical force F_z is not positive, so "
                            "(3.6)-(3.8) have no upright solution"),
    system.GIMBAL_LOCK: ("euler", "pitch reached gimbal lock (|cos theta| < 1e-3, section 2.3.1)"),
    system.STEP_LIMIT: ("dt", "the adaptive integrator exceeded its step budget (stiff or "
                        "diverging run)"),
    system.ATTITUDE_UNDEFINED: ("F_cmd", "the desired attitude is undefined: |F| is near zero "
                                "(value 1) or b1d is parallel to F (value 2), section 2.6.4"),
    system.SINGULAR_JACOBIAN: ("sigma_min", "the partial Jacobian (6.53) of the aerial "
                               "manipulator is near singular: its smallest singular value fell "
                               "below manipulator.singular_threshold, so (6.54) would ask for "
                               "unbounded rates"),
}

N_CHUNKS = 10


class SimulationFailed(RuntimeError):
    """Raised by :func:`simulate` with ``strict=True``; carries the partial trajectory."""

    def __init__(self, traj: Trajectory):
        self.trajectory = traj
        super().__init__(traj.meta["status"]["message"])


def status_report(status: np.ndarray, n_agents: int) -> dict:
    """A failure as a dict: code, time, agent (from 1), signal, value, message."""
    code = int(status[0])
    if code == system.OK:
        return {"ok": True, "code": 0, "message": "completed"}
    signal, what = _FAILURES[code]
    agent = int(status[1]) + 1 if status[1] >= 0 else None
    t, value = float(status[3]), float(status[2])
    who = f"agent {agent}: " if agent else ""
    return {"ok": False, "code": code, "time": t, "agent": agent, "signal": signal,
            "value": value,
            "message": f"run stopped at t = {t:.4f} s: {who}{what} ({signal} = {value:.6g})"}


def simulate(sc: Scenario, progress: Optional[Callable[[float], None]] = None,
             strict: bool = False) -> Trajectory:
    """Simulate a scenario and return its :class:`Trajectory`.

    A run that fails (non-finite state, non-positive commanded thrust, gimbal lock, speed
    bound) returns the trajectory up to the failure with ``traj.ok`` False and the reason in
    ``traj.meta["status"]``; with ``strict=True`` it raises :class:`SimulationFailed` instead.
    ``progress`` is called with the fraction done after each chunk.
    """
    p, y0 = build(sc)
    sim = sc.simulation
    n_out, _ = output_grid(sim)
    t0 = time.perf_counter()
    _warm(p, y0, sim.method)                    # compile, or load from the on-disk cache
    compile_s = time.perf_counter() - t0

    t_start = time.perf_counter()
    T, Y, status, steps = _integrate(p, y0, sim, n_out, progress)
    wall = time.perf_counter() - t_start
    S = integrate.signals(T, Y, T.size, system.signal_size(p), p)
    report = status_report(status, p.n)
    found = warnings_of(sc) + ([] if report["ok"] else step_warnings(sc, p, y0))
    for w in found:
        warnings.warn(w, ScenarioWarning, stacklevel=2)
    traj = Trajectory(
        t=T, states=Y, signals=split_signals(S, p.n),
        meta={"scenario": sc.model_dump(mode="json"),
              "status": report,
              "seed": sim.seed,
              "warnings": found,
              "timing": {"wall_s": wall, "compile_s": compile_s, "steps": int(steps),
                         "simulated_s": float(T[-1]), "realtime_factor": float(T[-1]) / wall
                         if wall > 0 else None},
              "versions": {"cooplift": __version__, "numpy": np.__version__,
                           "numba": numba.__version__, "python": platform.python_version()},
              "integrator": {"method": sim.method, "dt": sim.dt, "rtol": sim.rtol,
                             "atol": sim.atol}})
    if strict and not report["ok"]:
        raise SimulationFailed(traj)
    return traj


def step_warnings(sc: Scenario, p, y0) -> list[str]:
    """Why a fixed-step run failed, if its step makes a decaying mode of the initial state
    grow (:func:`integrate.unstable_step`; run for failed runs only, it costs 2m evaluations
    and an eigenvalue problem). Not with Levant's differentiator: its sqrt|e| law has no
    linearization at e = 0, where it starts."""
    sim = sc.simulation
    if sim.method not in integrate.TABLEAUX or (sc.sensing and sc.sensing.differentiator):
        return []
    found = integrate.unstable_step(p, y0, 0.0, sim.dt, integrate.TABLEAUX[sim.method])
    if found is None:
        return []
    lam, amp, dt_max = found
    return [f"simulation.dt: {sim.method} at {sim.dt:g} s multiplies a mode of the initial state "
            f"that decays (lambda = {lam.real:.3g} {lam.imag:+.3g}j 1/s) by {amp:.3g} per step, "
            f"so the run diverges; dt <= {dt_max:.2g} s keeps every mode of the initial state "
            f"stable"]


def _warm(p, y0, method):
    if method in integrate.TABLEAUX:
        integrate.fixed_step(y0, 0.0, 1e-6, 2, 1, p, integrate.TABLEAUX[method])
    else:
        integrate.dopri5(y0, np.array([0.0, 1e-6]), 1e-6, 1e-9, 1e-7, 10, p)
    integrate.signals(np.zeros(1), y0[None, :], 1, system.signal_size(p), p)


def output_grid(sim) -> tuple[int, int]:
    """Number of output rows of a run and fixed steps per output interval."""
    return int(round(sim.t_final / sim.output_dt)) + 1, int(round(sim.output_dt / sim.dt))


def chunk_edges(n_out: int) -> np.ndarray:
    """Output rows at which a run is split into compiled chunks (the batch engine splits the
    same way, so that its runs are bitwise those of :func:`simulate`)."""
    return np.unique(np.linspace(0, n_out - 1, min(N_CHUNKS, n_out - 1) + 1).astype(int))


def _integrate(p, y0, sim, n_out, progress):
    """Integrate in chunks of output rows so progress can be shown and Ctrl-C is prompt."""
    _, stride = output_grid(sim)
    edges = chunk_edges(n_out)
    T = np.empty(n_out)
    Y = np.empty((n_out, y0.size))
    T[0], Y[0] = 0.0, y0
    steps = 0
    status = np.zeros(4)
    for a, b in zip(edges[:-1], edges[1:]):
        t_a = a * sim.output_dt
        if sim.method in integrate.TABLEAUX:
            Tc, Yc, rows, status = integrate.fixed_step(Y[a], t_a, sim.dt, b - a + 1, stride, p,
                                                        integrate.TABLEAUX[sim.method])
            steps += (rows - 1) * stride
        else:
            t_out = np.arange(a, b + 1) * sim.output_dt
            Tc, Yc, rows, status, k = integrate.dopri5(Y[a], t_out, sim.rtol, sim.atol, sim.dt,
                                                       10_000_000, p)
            steps += k
        T[a:a + rows], Y[a:a + rows] = Tc[:rows], Yc[:rows]
        if progress is not None:
            progress((a + rows - 1) / (n_out - 1))
        if status[0] != system.OK:
            return T[:a + rows], Y[:a + rows], status, steps
    return T, Y, status, steps
