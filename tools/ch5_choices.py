"""Print the Ch. 5 measurement tables of docs/thesis-notes.md: the RK4 step against DOP853,
the Gamma scan of the gains (5.56) with the PD loop, the settling times and end values of the
scenarios, the PD loop's tail, and where the printed gains (5.56) stop."""

import numpy as np
from scipy.integrate import solve_ivp

import cooplift as cl
from cooplift import integrate, system
from cooplift.analysis import settling_time
from cooplift.assembly import build
from cooplift.trajectory import split_signals


def step_table(name, T):
    """Largest contact-force and q_v^e deviations of RK4 runs from DOP853 (rtol 1e-10)."""
    sc = cl.variant(cl.load_scenario(name), {"simulation.t_final": T, "simulation.output_dt": 0.02})
    p, y0 = build(sc)
    sol = solve_ivp(lambda t, y: integrate.rhs(t, y, p), (0, T), y0, method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=True)
    t = np.arange(0, T + 1e-9, 0.02)
    ref = split_signals(integrate.signals_at(t[:len(t)], sol.sol(t).T[:len(t)], p), p.n)
    print(f"\n{name}, {T:g} s: | dt | max |f - f_ref| (N) | max |q_v^e - ref| |")
    for dt in (0.001, 0.002, 0.004, 0.005):
        r = cl.simulate(cl.variant(sc, {"simulation.dt": dt}))
        print(f"| {dt * 1e3:g} ms | {np.abs(r['f'] - ref['f']).max():.1e} "
              f"| {np.abs(r['q_v_e'] - ref['q_v_e']).max():.1e} |")


def gamma_scan():
    base = cl.load_scenario("thesis/5.5.3-b-stable")
    print("\n| f^d' | Gamma | status | |q_v^e| < 1e-3 from (s) | |q_v^e| at 30 s | max |Omega_c| |")
    for mode in ("exact", "zero"):
        for gamma in (0.015, 0.018, 0.02, 0.022, 0.025, 0.027, 0.03):
            r = cl.simulate(cl.variant(base, {"control.Gamma": [gamma] * 3,
                                              "control.payload_attitude.fd_rate": mode}))
            q = np.linalg.norm(r["q_v_e"], axis=-1)
            status = "ok" if r.ok else f"stops {r.t[-1]:.1f} s"
            print(f"| {mode} | {gamma} | {status} | {settling_time(r.t, q, 0, 1e-3):.1f} "
                  f"| {q[-1]:.1e} | {np.linalg.norm(r['Omega_c'], axis=-1).max():.1f} |")


def gamma_boundary(lo=0.01, hi=0.03, tol=2e-4):
    """The smallest Gamma from which 5.5.3-b-stable's own initial condition converges
    (|q_v^e| < 1e-3 at 30 s), by bisection of simulations, for both f^d' choices."""
    base = cl.load_scenario("thesis/5.5.3-b-stable")

    def converges(gamma, mode):
        r = cl.simulate(cl.variant(base, {"control.Gamma": [gamma] * 3,
                                          "control.payload_attitude.fd_rate": mode}))
        return r.ok and np.linalg.norm(r["q_v_e"][-1]) < 1e-3

    for mode in ("exact", "zero"):
        a, b = lo, hi
        assert not converges(a, mode) and converges(b, mode)
        while b - a > tol:
            m = 0.5 * (a + b)
            a, b = (a, m) if converges(m, mode) else (m, b)
        print(f"f^d' {mode}: converges from the thesis's start for Gamma >= {b:.4f} "
              f"(diverges at {a:.4f})")


def settling_table():
    print("\n| scenario | |q_v^e| < 1e-3 | |Omega_c| < 1e-3 | velocity errors < 1e-2 m/s (s) "
          "| at the end: |q_v^e|, velocity error (m/s), max_i |f_i - f_i^d| (N) |")
    q_times = {}
    for name in ("5.5.3-a", "5.5.3-a-zero-rate", "5.5.3-b-stable", "5.5.3-b-stable-zero-rate"):
        r = cl.simulate(cl.load_scenario(f"thesis/{name}"))
        vel = np.maximum(np.linalg.norm(r["xi"], axis=-1).max(axis=1),
                         np.linalg.norm(r["xi_c"], axis=-1))
        q = np.linalg.norm(r["q_v_e"], axis=-1)
        times = [settling_time(r.t, np.linalg.norm(r[k], axis=-1), 0, 1e-3)
                 for k in ("q_v_e", "Omega_c")] + [settling_time(r.t, vel, 0, 1e-2)]
        q_times[name] = times
        end = np.linalg.norm(r["f_error"][-1], axis=-1).max()
        print(f"| {name} | " + " | ".join(f"{x:.1f}" for x in times)
              + f" | {q[-1]:.1e}, {vel[-1]:.1e}, {end:.1e} |")
    for suffix in ("", "-zero-rate"):
        a, b = q_times[f"5.5.3-a{suffix}"], q_times[f"5.5.3-b-stable{suffix}"]
        print(f"5.5.3-b-stable{suffix} against 5.5.3-a{suffix}: {a[0] / b[0]:.1f} times faster in "
              f"|q_v^e|, {a[1] / b[1]:.1f} in |Omega_c|")


def pd_tail():
    """5.5.3-b-stable: the PD loop's roll/pitch error at 1 s and its decay, both f^d'; ideal
    actuation."""
    for name in ("5.5.3-b-stable", "5.5.3-b-stable-zero-rate"):
        r = cl.simulate(cl.load_scenario(f"thesis/{name}"))
        e = np.abs(r["euler_error"][:, :, :2]).max(axis=(1, 2))   # every agent, roll and pitch
        q = np.linalg.norm(r["q_v_e"], axis=-1)
        k1, k2, k3 = np.searchsorted(r.t, [10.0, 20.0, r.t[-1]])
        print(f"{name}: roll/pitch error peak {e[r.t <= 1.0].max():.3f} rad, "
              f"{e[np.searchsorted(r.t, 1.0)]:.1e} rad at 1 s, decay 10-20 s "
              f"{np.log(e[k1] / e[k2]) / (r.t[k2] - r.t[k1]):.3f} 1/s; |q_v^e| decay 20-30 s "
              f"{np.log(q[k2] / q[k3]) / (r.t[k3] - r.t[k2]):.3f} 1/s")
        ideal = cl.simulate(cl.variant(cl.load_scenario(f"thesis/{name}"),
                                       {"attitude.loop": "ideal", "simulation.t_final": 20.0}))
        print(f"   ideal actuation: |q_v^e| at 20 s {np.linalg.norm(ideal['q_v_e'][-1]):.1e}")


def printed_gains():
    """5.5.3-b, the printed (5.56): where it stops, with the PD loop and ideal actuation."""
    for mode in ("exact", "zero"):
        sc = cl.variant(cl.load_scenario("thesis/5.5.3-b"),
                        {"control.payload_attitude.fd_rate": mode})
        r = cl.simulate(sc)
        print(f"5.5.3-b, f^d' {mode}: {r.meta['status']['message'][:90]}; max |Omega_c| "
              f"{np.linalg.norm(r['Omega_c'], axis=-1).max():.1f} rad/s")
    r = cl.simulate(cl.variant(cl.load_scenario("thesis/5.5.3-b"), {"attitude.loop": "ideal"}))
    w = np.linalg.norm(r["Omega_c"], axis=-1)
    print(f"   ideal actuation: |Omega_c| > 10 rad/s from {r.t[np.argmax(w > 10)]:.2f} s; "
          f"{r.meta['status']['message'][:90]}")


if __name__ == "__main__":
    step_table("thesis/5.5.3-a", 20.0)
    step_table("thesis/5.5.3-b-stable", 10.0)
    gamma_scan()
    gamma_boundary()
    settling_table()
    pd_tail()
    printed_gains()
