"""Print the measurement tables of docs/thesis-notes.md (PD length L, gains gamma, lambda, and
the Ch. 6 gamma) and the closed-loop joint-axes table of docs/manipulator.md (section 9)."""

import numpy as np

import cooplift as cl
from cooplift.analysis import settling_time

GAINS = [0.25, 0.5, 1.0, 2.0, 4.0]


def pd_length_table():
    """3.2.2 against L over its first 3 s (RK8 at 2 ms; the scenario's 10 ms step is unstable
    for L = 0.02 m). The whole run, per agent and axis, and the modes: tools/spring_modes.py."""
    sc = cl.load_scenario("thesis/3.2.2")
    print("| L (m) | status | HF contact-force ripple 0-3 s, x / y / z (N rms, max over agents) "
          "| max abs f_x (N) | roll/pitch error < 0.01 rad from (s) |")
    for L in [0.02, 0.05, 0.1, 0.2, 0.5, 1.0]:
        tr = cl.simulate(cl.variant(sc, {"attitude.length": L, "simulation.dt": 0.002,
                                         "simulation.output_dt": 0.002}))
        t, f = tr.t, tr["f"]
        w = (t > 0.1) & (t < 3)
        ripple = []
        for c in range(3):   # 50 ms moving average removed, per agent
            hf = [f[:, i, c] - np.convolve(f[:, i, c], np.ones(25) / 25, mode="same")
                  for i in range(f.shape[1])]
            ripple.append(max(np.sqrt(np.mean(x[w] ** 2)) for x in hf))
        ts = settling_time(t, tr["euler_error"][:, :, :2], 0.0, 0.01)
        print(f"| {L} | {tr.meta['status']['message'][:9]} | "
              + " / ".join(f"{x:.3f}" for x in ripple)
              + f" | {np.abs(f[:, :, 0]).max():.2f} | {ts:.2f} |")


def gain_table(name, label, reduce, target, band):
    sc = cl.load_scenario(name)
    print(f"\n| {label} (kg s/m) | estimates within {band} kg of {target} kg from (s) |")
    for gain in GAINS:
        tr = cl.simulate(cl.variant(sc, {"control.estimation.gain": gain}))
        print(f"| {gain} | {settling_time(tr.t, reduce(tr['M_hat']), target, band):.2f} |")


def am_gain_table():
    """6.4.2: the mass gain gamma against the arm's reach. The payload sinks until the estimates
    add up, and with (6.54) only the roll can lower the end effectors."""
    sc = cl.load_scenario("thesis/6.4.2")
    print("\n| gamma (kg s/m), 6.4.2 | run | smallest sigma_min of (6.53) (m/rad) | roll range (rad) "
          "| payload sinks (cm) | sum of estimates within 1 % of 0.5 kg from (s) |")
    for gain in [1.0, 2.0, 5.0, 10.0, 20.0, 50.0]:
        tr = cl.simulate(cl.variant(sc, {"control.estimation.gain": gain}))
        phi = tr["q"][:, :, 3]
        sink = 100 * (tr["x_c"][0, 2] - tr["x_c"][:, 2].min())
        ts = settling_time(tr.t, tr["M_hat"].sum(axis=1), 0.5, 0.005) if tr.ok else float("nan")
        run = "completed" if tr.ok else f"singular at {tr.meta['status']['time']:.2f} s"
        print(f"| {gain:g} | {run} | {tr['sigma_min'].min():.3f} | {phi.min():.2f} .. {phi.max():.2f} "
              f"| {sink:.1f} | {ts:.2f} |")


def am_axes_table():
    """6.4.2 with other joint axes (docs/manipulator.md, "Joint axes in the closed loop"); rates
    logged every step (2 ms)."""
    from cooplift.analysis import check_claims

    sc = cl.variant(cl.load_scenario("thesis/6.4.2"), {"simulation.output_dt": 0.002})
    print("\n| joint axes | sigma_min(0) | run | smallest sigma_min | largest roll rate (rad/s) "
          "| initial contact force agent 1 (N) |")
    for axes, extra in (("-x,-x", {}), ("x,x", {}), ("x,y", {}),
                        ("x,y", {"manipulator.singular_threshold": 1e-3}),
                        ("x,y", {"manipulator.singular_threshold": 1e-4})):
        tr = cl.simulate(cl.variant(sc, {"manipulator.joint_axes": axes, **extra}))
        claims = check_claims(tr) if tr.ok else []
        run = (f"completes, {sum(c['status'] == 'pass' for c in claims)}/{len(claims)} claims"
               if tr.ok else f"stops at t = {tr.meta['status']['time']:.3f} s")
        label = axes + "".join(f", threshold {v:g}" for v in extra.values())
        print(f"| {label} | {tr['sigma_min'][0].min():.4f} | {run} | {tr['sigma_min'].min():.3f} "
              f"| {np.abs(tr['q_rate'][:, :, 3]).max():.1f} | {np.round(tr['f'][0, 0], 1)} |")


if __name__ == "__main__":
    pd_length_table()
    gain_table("thesis/4.1.3", "gamma", lambda M: M.sum(axis=1), 1.5, 0.015)
    gain_table("thesis/4.2.5", "lambda", lambda M: M, 0.5, 0.01)
    am_gain_table()
    am_axes_table()
