"""Print the integration-step measurements of docs/thesis-notes.md (Ch. 3-4 "Integration
step"): the largest eigenvalues of 4.2.5's closed loop along its run and the imaginary-axis
stability bounds of RK4 and RK8; the largest contact-force error over the whole run at the
output times, every agent and axis, of fixed-step runs against scipy DOP853 (rtol 1e-11,
atol 1e-12) on the same compiled right-hand side; then RK4 on 3.2.2 at other steps, with the
final-state error; and the corner of the Monte Carlo box of sweeps/monte-carlo.toml where a
lightly damped spring mode sets RK4's final-state error (docs/sweeps.md, "Choice of step").

    python tools/step_accuracy.py          # a few minutes
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

import cooplift as cl
from cooplift import integrate
from cooplift.assembly import build
from cooplift.trajectory import split_signals

SCENARIOS = ["thesis/3.2.2", "thesis/3.2.3", "thesis/3.2.3-rotating", "thesis/4.1.3",
             "thesis/4.2.5", "thesis/4.2.6", "thesis/6.4.2"]
STEPS = [("rk4", 0.002), ("rk8", 0.01), ("rk8", 0.005)]


def reference(name):
    sc = cl.load_scenario(name)
    p, y0 = build(sc)
    sim = sc.simulation
    t_out = np.arange(int(round(sim.t_final / sim.output_dt)) + 1) * sim.output_dt
    sol = solve_ivp(lambda t, y: integrate.rhs(t, y, p), (0.0, sim.t_final), y0,
                    method="DOP853", rtol=1e-11, atol=1e-12, t_eval=t_out)
    ref = split_signals(integrate.signals_at(t_out, sol.y.T, p), p.n)
    return sc, ref["f"], {k: ref[k][-1] for k in ("v", "v_c", "f")}


def errors(sc, f_ref, end_ref, method, dt):
    """(largest |f - f_ref| over the run, every agent and axis, in N; largest difference of
    the final velocities (m/s) and contact forces (N), every agent and axis)."""
    out = sc.simulation.output_dt
    every = 1 if abs(out / dt - round(out / dt)) < 1e-9 else 2   # 4 ms: every other row
    r = cl.simulate(cl.variant(sc, {"simulation.method": method, "simulation.dt": dt,
                                    "simulation.output_dt": every * out}))
    if not r.ok:
        return np.nan, np.nan
    final = max(np.abs(r[k][-1] - end_ref[k]).max() for k in end_ref)
    return float(np.abs(r["f"] - f_ref[::every]).max()), float(final)


def spectrum():
    sc = cl.load_scenario("thesis/4.2.5")
    p, y0 = build(sc)
    r = cl.simulate(sc)
    print("4.2.5: the largest eigenvalues of the closed loop's Jacobian (integrate.jacobian), 1/s")
    for t in (0.0, 0.5, 2.0, 10.0):
        y = y0 if t == 0 else r.states[round(t / sc.simulation.output_dt)]
        lam = np.linalg.eigvals(integrate.jacobian(p, y, t))
        lam = lam[np.argsort(-np.abs(lam))]
        lam = lam[lam.imag >= 0][:6]
        print(f"| t = {t:g} s | " + ", ".join(f"{x.real:.2f} +/- {x.imag:.1f}j" if x.imag
                                              else f"{x.real:.1f}" for x in lam) + " |")
    for name, tab in integrate.TABLEAUX.items():
        lo, hi = 0.1, 10.0   # bisection for the largest y with |R(i s)| <= 1 on 0 < s <= y
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            s = np.linspace(1e-3, mid, 4000)
            lo, hi = ((mid, hi) if np.all(np.abs(integrate.amplification(tab, 1j * s)) <= 1 + 1e-12)
                      else (lo, mid))
        print(f"{name}: stable on the imaginary axis up to |lambda| h = {lo:.2f}, "
              f"{lo / 290 * 1e3:.1f} ms at 290 rad/s")
    print()


def sweep_corner():
    """4.2.5 with 1 kg agents, a 0.75 kg payload, Gamma = [5, 5, 10], lambda = 3 and estimates
    of 1.5 kg, 20 s: final-state error of RK4 at several steps against RK4 at 0.1 ms, the mode
    that sets it, and what RK4 does to that mode."""
    from cooplift.assembly import state_layout

    sc = cl.variant(cl.load_scenario("thesis/4.2.5"), {
        "simulation.t_final": 20.0, "simulation.method": "rk4", "simulation.output_dt": 0.02,
        "agents[*].mass": 1.0, "payload.mass": 0.75, "control.Gamma": [5.0, 5.0, 10.0],
        "control.estimation.gain": 3.0, "agents[*].mass_estimate": 1.5})
    runs = {dt: cl.simulate(cl.variant(sc, {"simulation.dt": dt}))
            for dt in (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 2.5e-3, 4e-3, 5e-3)}
    ref = runs.pop(1e-4)
    p, _ = build(sc)
    lam = np.linalg.eigvals(integrate.jacobian(p, ref.states[-1], ref.t[-1]))
    mode = lam[lam.imag > 50][np.argmax(lam[lam.imag > 50].real)]
    labels = state_layout(sc).labels()
    rates = [labels.index(f"agent {i + 1} Phi_rate[{c}]") for i in range(sc.n) for c in (0, 1)]
    late, mid = ref.t >= 19.0, (ref.t >= 2.0) & (ref.t <= 4.0)
    print(f"\n4.2.5 corner: slowest spring mode {mode.real:.3f} +/- {mode.imag:.1f}j 1/s "
          f"({mode.imag / 2 / np.pi:.1f} Hz); roll/pitch-rate amplitude in 19-20 s (RK4 0.1 ms) "
          f"{0.5 * np.ptp(ref.states[late][:, rates], axis=0).min():.1e} to "
          f"{0.5 * np.ptp(ref.states[late][:, rates], axis=0).max():.1e} rad/s")
    print("| RK4 dt | final-state error (max abs) | RK4's damping of the mode (1/s) "
          "| roll/pitch-rate error 2-4 s (rad/s) |")
    for dt, r in runs.items():
        R = integrate.amplification(integrate.TABLEAUX["rk4"], np.array([mode * dt]))[0]
        damping = -np.log(abs(R)) / dt + mode.real     # beyond the mode's own decay
        print(f"| {dt * 1e3:g} ms | {np.abs(r.states[-1] - ref.states[-1]).max():.2g} "
              f"| {damping:.2g} | {np.abs(r.states[mid][:, rates] - ref.states[mid][:, rates]).max():.2g} |")


def main():
    spectrum()
    print("| scenario | " + " | ".join(f"{m.upper()} {dt * 1e3:g} ms" for m, dt in STEPS) + " |")
    print("|---|" + "---|" * len(STEPS))
    for name in SCENARIOS:
        sc, f_ref, end_ref = reference(name)
        cells = [f"{errors(sc, f_ref, end_ref, m, dt)[0]:.2g}" for m, dt in STEPS]
        print(f"| {name.split('/')[1]} | " + " | ".join(cells) + " |", flush=True)
    sc, f_ref, end_ref = reference("thesis/3.2.2")
    print("\nRK4 on 3.2.2: step, largest contact-force error (N), largest error of the final "
          "velocities and forces")
    for dt in (0.001, 0.002, 0.004, 0.005):
        force, final = errors(sc, f_ref, end_ref, "rk4", dt)
        print(f"| {dt * 1e3:g} ms | {force:.2g} | {final:.2g} |")
    sweep_corner()


if __name__ == "__main__":
    main()
