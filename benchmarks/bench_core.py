"""Speed of the compiled core on thesis scenarios, warm: real-time factor and steps of each
integrator (the scenario's own, RK4 at 1 and 2 ms, RK8 at 10 ms, adaptive Dormand-Prince),
with its error against a scipy DOP853 reference (rtol 1e-10) on the same right-hand side: in
the final state, and in the contact forces over the whole run; and the cost of a whole
`cl.simulate` against its kernel's. Prints tables; run with `python benchmarks/bench_core.py`
(about 10 minutes; cold start is `benchmarks/bench_cold.py`), or with scenario names to run
those alone. The vehicles/ rows are the thesis scenarios on rotors with motor lag
([agent.rotors], docs/vehicles.md), beside their plain runs."""

from __future__ import annotations

import os
import sys
import importlib
import time

import numpy as np
from scipy.integrate import solve_ivp

import cooplift as cl
from cooplift import integrate
from cooplift.assembly import build
from cooplift.trajectory import split_signals

SCENARIOS = ["thesis/3.2.2", "thesis/4.2.5", "vehicles/4.2.5-rotors", "thesis/3.2.3",
             "thesis/5.5.3-a", "vehicles/5.5.3-a-rotors", "vehicles/crazyflie-three",
             "thesis/6.4.2", "cable/lift-off"]
simulate_module = importlib.import_module("cooplift.simulate")   # the module, not cl.simulate


def best(f, repeats=10) -> float:
    """Least CPU time of this thread over ``repeats`` calls (other processes do not count)."""
    out = np.inf
    for _ in range(repeats):
        t0 = time.thread_time()
        f()
        out = min(out, time.thread_time() - t0)
    return out


def final_signals(p, y, t):
    return split_signals(integrate.signals_at(np.array([t]), y[None, :], p), p.n)


def deviation(p, y, y_ref, t) -> float:
    got, ref = final_signals(p, y, t), final_signals(p, y_ref, t)
    return max(np.abs(got[k] - ref[k]).max() / np.abs(ref[k]).max()
               for k in ("v", "v_c", "f", "thrust") if np.all(np.isfinite(ref[k])))  # no thrust
    # for the kinematic-level aerial manipulators of 6.4.2


def main(names=SCENARIOS):
    rows, api = [], []
    for name in names:
        sc = cl.load_scenario(name)
        p, y0 = build(sc)
        sim = sc.simulation
        T = sim.t_final
        t_out = np.arange(int(round(T / sim.output_dt)) + 1) * sim.output_dt
        t0 = time.perf_counter()
        sol = solve_ivp(lambda t, y: integrate.rhs(t, y, p), (0.0, T), y0, method="DOP853",
                        rtol=1e-10, atol=1e-12, t_eval=t_out)
        scipy_s = time.perf_counter() - t0
        y_ref = sol.y[:, -1]
        F_ref = split_signals(integrate.signals_at(t_out, sol.y.T, p), p.n)["f"]
        # RK4 at 1 and 2 ms as the baseline, RK8 at 10 ms, and the scenario's own setting (*)
        runs = {("rk4", 0.001), ("rk4", 0.002), ("rk8", 0.01), (sim.method, sim.dt)}
        for method, dt in sorted(r for r in runs if r[0] in integrate.TABLEAUX):
            tab = integrate.TABLEAUX[method]
            stride = int(round(sim.output_dt / dt))
            run = lambda log: integrate.fixed_step(y0, 0.0, dt, t_out.size, stride, p, tab,  # noqa: E731
                                                   log=log)
            _, Y, S, _, _ = run(True)
            warm, logged = best(lambda: run(False)), best(lambda: run(True))
            own = "*" if (method, dt) == (sim.method, sim.dt) else ""
            rows.append((name, f"{own}{method} {dt * 1e3:g} ms", warm, T / warm, T / logged,
                         int(round(T / dt)), deviation(p, Y[-1], y_ref, T),
                         float(np.abs(split_signals(S, p.n)["f"] - F_ref).max()), scipy_s / warm))
        run = lambda: integrate.dopri5(y0, t_out, 1e-9, 1e-12, 1e-4, 10**8, p)  # noqa: E731
        _, Y, S, _, _, steps = run()
        w = best(run, 3)
        rows.append((name, "dopri5 rtol 1e-9", w, T / w, T / w, steps,
                     deviation(p, Y[-1], y_ref, T),
                     float(np.abs(split_signals(S, p.n)["f"] - F_ref).max()), scipy_s / w))
        rows.append((name, "scipy DOP853 1e-10", scipy_s, T / scipy_s, T / scipy_s, sol.nfev,
                     0.0, 0.0, 1.0))
        hold = simulate_module.control_hold(sc)
        kernel = best(lambda: simulate_module._integrate(p, y0, sim, hold, None))
        api.append((name, best(lambda: cl.simulate(sc)), kernel))
    head = ("scenario", "integrator", "warm s", "real-time x", "logged x", "steps", "rel. dev",
            "force err N", "x scipy")
    print("* the scenario's own integrator; real-time x without logging, logged x with the "
          "signals logged at every output time (what a run does); rel. dev: final state; "
          "force err: largest contact-force error over the run at the output times; both "
          "against scipy DOP853")
    print(" | ".join(f"{h:>{18 if k == 1 else 14}s}" for k, h in enumerate(head)))
    for r in rows:
        print(" | ".join([f"{r[0]:>14s}", f"{r[1]:>18s}"] + [f"{v:14.3g}" for v in r[2:]]))
    print()
    print("a whole cl.simulate (assembly, kernel in chunks, trajectory) against its kernel alone")
    for name, whole, kernel in api:
        print(f"{name:16s} simulate {1e3 * whole:7.2f} ms  kernel {1e3 * kernel:7.2f} ms  "
              f"ratio {whole / kernel:5.2f}")
    print(f"one am_dynamics call (6.41), 8 coordinates: {am_dynamics_us():.2f} us in a compiled "
          "loop (benchmarks/bench_manipulator.py has the parts)")
    print()
    print("the 500 Hz sampled loop, sensors sampled in Python once per control period "
          "(sensor_loop.py): real-time factor of a whole cl.simulate; vehicles/4.2.5-sensors "
          "(RK4 at 2 ms), and with rotors vehicles/4.2.5-rotors-sensors and "
          "vehicles/5.5.3-a-rotors-sensors (RK4 at 1 ms)")
    for name, label, overrides in (
            ("vehicles/4.2.5-sensors", "no sensors", {"sensors": None}),
            ("vehicles/4.2.5-sensors", "ideal sensors", {"sensors": {"seed": 1}}),
            ("vehicles/4.2.5-sensors", "IMU + mocap + force", {}),
            ("vehicles/4.2.5-rotors-sensors", "rotors, no sensors", {"sensors": None}),
            ("vehicles/4.2.5-rotors-sensors", "rotors + IMU + mocap + force", {}),
            ("vehicles/5.5.3-a-rotors-sensors", "Ch. 5, rotors, no sensors", {"sensors": None}),
            ("vehicles/5.5.3-a-rotors-sensors", "Ch. 5, rotors + IMU + mocap + force", {})):
        sc = cl.load_scenario(name, overrides)
        print(f"{label:30s} {sc.simulation.t_final / best(lambda: cl.simulate(sc), 3):8.1f} x")


def am_dynamics_us(n=20000) -> float:
    """Best of five compiled loops of the aerial manipulator's forward dynamics, per call."""
    sys.path.insert(0, os.path.dirname(__file__))
    from bench_manipulator import PARAMS, Q, Q_DOT, ROTORS, TORQUES, _loop_dynamics  # noqa: PLC0415

    _loop_dynamics(1, Q, Q_DOT, ROTORS, TORQUES, PARAMS)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        _loop_dynamics(n, Q, Q_DOT, ROTORS, TORQUES, PARAMS)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6


if __name__ == "__main__":
    main(sys.argv[1:] or SCENARIOS)
