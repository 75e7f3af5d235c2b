"""Run a scenario: assemble, integrate in compiled chunks (for progress), report."""

from __future__ import annotations

import platform
import threading
import time
import warnings
from contextlib import contextmanager
from importlib.metadata import version
from typing import Callable, Optional

import numpy as np

from . import __version__, integrate
from .assembly import build, state_layout
from .schema import Scenario, ScenarioWarning, warnings_of
from .status import report as status_report, signal_failure
from .trajectory import Trajectory, split_signals

N_CHUNKS = 10
# read from the installed metadata, not by importing numba here: a module that imports numba
# counts as compiling code for the cache's key (_jitcache.py)
_NUMBA = version("numba")


class SimulationFailed(RuntimeError):
    """Raised by :func:`simulate` with ``strict=True``; carries the partial trajectory."""

    def __init__(self, traj: Trajectory):
        self.trajectory = traj
        super().__init__(traj.meta["status"]["message"])


def simulate(sc: Scenario, progress: Optional[Callable[[float], None]] = None,
             strict: bool = False, on_compile: Optional[Callable[[], None]] = None
             ) -> Trajectory:
    """Simulate a scenario and return its :class:`Trajectory`.

    A run that fails (non-finite state, non-positive commanded thrust, gimbal lock, speed
    bound) returns the trajectory up to the failure with ``traj.ok`` False and the reason in
    ``traj.meta["status"]``; with ``strict=True`` it raises :class:`SimulationFailed` instead.
    ``progress`` is called with the fraction done after each chunk; ``on_compile`` (from
    another thread) when the kernel of this scenario's structure is being compiled rather
    than loaded from the cache.
    """
    t0 = time.perf_counter()
    with compiling(on_compile):
        p, y0 = build(sc)   # a preloaded or started-at-desired run evaluates the kernel here
        sim = sc.simulation
        prepare(p, y0, sim.method)              # compile, or load from the on-disk cache
    compile_s = time.perf_counter() - t0

    t_start = time.perf_counter()
    T, Y, S, status, steps = _integrate(p, y0, sim, control_hold(sc), progress,
                                        suite_of(sc, p, y0))
    wall = time.perf_counter() - t_start
    report = status_report(status)
    if report["ok"] and (failed := signal_failure(T, S, p.n)) is not None:
        row, report = failed   # the trajectory before it is kept (at least its first row)
        T, Y, S = T[:max(row, 1)], Y[:max(row, 1)], S[:max(row, 1)]
    found = warnings_of(sc) + ([] if report["ok"] else step_warnings(sc, p, y0))
    for w in found:
        warnings.warn(w, ScenarioWarning, stacklevel=2)
    traj = Trajectory(
        t=T, states=Y, signals=split_signals(S, p.n), layout=state_layout(sc),
        meta={"scenario": sc.model_dump(mode="json"),
              "status": report,
              "seed": sim.seed,
              "warnings": found,
              "timing": {"wall_s": wall, "compile_s": compile_s, "steps": int(steps),
                         "simulated_s": float(T[-1]), "realtime_factor": float(T[-1]) / wall
                         if wall > 0 else None},
              "versions": {"cooplift": __version__, "numpy": np.__version__,
                           "numba": _NUMBA, "python": platform.python_version()},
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


@contextmanager
def compiling(notify: Optional[Callable[[], None]], after: float = 0.5):
    """Call ``notify`` if the block takes longer than ``after`` seconds: loading a kernel
    from the cache takes less, compiling it several seconds."""
    timer = threading.Timer(after, notify) if notify else None
    if timer:
        timer.daemon = True
        timer.start()
    try:
        yield
    finally:
        if timer:
            timer.cancel()


def prepare(p, y0, method) -> None:
    """Compile the kernel of ``p``'s structure, or load it from the on-disk cache."""
    if method in integrate.TABLEAUX:
        integrate.fixed_step(y0, 0.0, 1e-6, 1, 1, p, integrate.TABLEAUX[method])
    else:
        integrate.dopri5(y0, np.array([0.0]), 1e-6, 1e-9, 1e-7, 10, p)


def output_grid(sim) -> tuple[int, int]:
    """Number of output rows of a run and fixed steps per output interval."""
    return int(round(sim.t_final / sim.output_dt)) + 1, int(round(sim.output_dt / sim.dt))


def control_hold(sc: Scenario) -> int:
    """Integrator steps per control period: 0 for the continuous loop (``[control] rate``
    unset), else the steps the input is held for."""
    rate = sc.control.rate
    return 0 if rate is None else int(round(1.0 / (rate * sc.simulation.dt)))


def chunk_edges(n_out: int) -> np.ndarray:
    """Output rows at which a run is split into compiled chunks (the batch engine splits the
    same way, so that its runs are bitwise those of :func:`simulate`)."""
    return np.unique(np.linspace(0, n_out - 1, min(N_CHUNKS, n_out - 1) + 1).astype(int))


def suite_of(sc: Scenario, p, y0):
    """The sensors of a run (sensor_loop.Suite), None without ``[sensors]``."""
    if sc.sensors is None:
        return None
    # sensor_loop (and scipy.spatial) imported here: a run without sensors loads faster
    from .sensor_loop import Suite  # noqa: PLC0415

    return Suite(sc, p, y0)


def _integrate(p, y0, sim, hold, progress, suite=None):
    """Integrate in chunks of output rows so progress can be shown and Ctrl-C is prompt; with
    sensors (``suite``) one control period at a time (sensor_loop.run)."""
    n_out, stride = output_grid(sim)
    edges = chunk_edges(n_out)
    if suite is not None:
        from .sensor_loop import run  # noqa: PLC0415

        return run(p, y0, sim, hold, progress, suite, n_out, stride, edges)
    T = np.empty(n_out)
    Y = np.empty((n_out, y0.size))
    S = np.full((n_out, integrate.signal_width(p)), np.nan)
    T[0], Y[0] = 0.0, y0
    steps = 0
    status = np.zeros(4)
    for a, b in zip(edges[:-1], edges[1:]):
        last = b == n_out - 1
        t_out = np.arange(a, b + 1) * sim.output_dt
        if sim.method in integrate.TABLEAUX:
            _, _, _, rows, status = integrate.fixed_step(
                Y[a], t_out[0], sim.dt, b - a + 1, stride, p, integrate.TABLEAUX[sim.method],
                hold=hold, log_last=last, out=(T[a:b + 1], Y[a:b + 1], S[a:b + 1]))
            steps += (rows - 1) * stride
        else:
            _, Yc, Sc, rows, status, k = integrate.dopri5(Y[a], t_out, sim.rtol, sim.atol,
                                                          sim.dt, 10_000_000, p, log_last=last)
            T[a:a + rows], Y[a:a + rows], S[a:a + rows] = t_out[:rows], Yc[:rows], Sc[:rows]
            steps += k
        if progress is not None:
            progress((a + rows - 1) / (n_out - 1))
        if status[0] != 0:
            return T[:a + rows], Y[:a + rows], S[:a + rows], status, steps
    return T, Y, S, status, steps
