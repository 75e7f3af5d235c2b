"""Draw docs/img/robustness-attitude-levant.png and print the table of docs/robustness.md
("Ch. 5 attitude from measured forces").

robustness/attitude-levant (5.5.3-a whose law sees measured contact forces and Levant's f_i')
with the force noise sigma and the differentiator constant L varied, against the exact f_i'
(Hess P(z_i) z_i' of the true state) with the same noise; three noise seeds per noisy case.
Columns: where the run stops (if it does), the time after which |q_v^e| stays below 0.01,
max |q_v^e| and max |x_c' - v^d| over 40-60 s, max |f_i' estimate - f_i'| over 10-60 s
(worst seed and agent). About 10 s once compiled. Then 5.5.3-b-stable with Levant's f_i'
(noiseless): where it stops at its 2.5 ms step, and |q_v^e| at 0.1 ms against the exact f_i'.

``--rates`` prints only the rate magnitudes of docs/robustness.md behind those rows (rates()):
L = 30 (noiseless) before it stops; 5.5.3-b-stable's |f_i'|, |f_i''| and the chattering of the
estimate at L = 3e4 and 2.5 ms; and the start of the differentiator, z0 = f_i(0) measured
(assembly._start_differentiator) against z0 = 0.
"""

from unittest import mock

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cooplift as cl  # noqa: E402
from cooplift import assembly  # noqa: E402

BASE = cl.load_scenario("robustness/attitude-levant")
NOISE = (0.0, 1e-4, 1e-3, 1e-2)      # N per component, 200 Hz
LIPSCHITZ = (None, 30.0, 100.0, 300.0, 1000.0)   # None: the exact f_i'
SEEDS = (0, 1, 2)


def case(L, sigma, seed=0):
    """The scenario with f_i' from Levant (constant L, N/s^2) or exact (L None), noise sigma."""
    diff = {"lipschitz": L or 300.0, "use": "levant" if L else "exact"}
    return cl.simulate(cl.variant(BASE, {"simulation.seed": seed, "sensing": {
        "rate": 200.0, "force_noise": sigma, "differentiator": diff}}))


def metrics(r):
    t = r.t
    qe = np.linalg.norm(r["q_v_e"], axis=-1)
    xic = np.linalg.norm(r["xi_c"], axis=-1)
    above = np.nonzero(qe > 0.01)[0]
    err = np.linalg.norm(r["f_rate_est"] - r["f_rate"], axis=-1).max(axis=1)
    late = t >= 40.0
    if not r.ok:
        return {"stop": r.meta["status"]["time"]}
    return {"stop": None, "settle": t[above[-1]] if len(above) else 0.0,
            "qe": qe[late].max(), "xic": xic[late].max(), "ferr": err[t >= 10.0].max()}


def table():
    print("| f_i' | L (N/s^2) | noise (N) | stops at (s) | \\|q_v^e\\| < 0.01 from (s) |"
          " max \\|q_v^e\\| 40-60 s | max \\|x_c' - v^d\\| 40-60 s (m/s) |"
          " max f_i' error 10-60 s (N/s) |")
    print("|---|---|---|---|---|---|---|---|")
    for L in LIPSCHITZ:
        for sigma in NOISE:
            ms = [metrics(case(L, sigma, s)) for s in (SEEDS if sigma else SEEDS[:1])]
            stops = [m["stop"] for m in ms if m["stop"] is not None]
            src, Ls = ("Levant", f"{L:g}") if L else ("exact", "-")
            if stops:
                print(f"| {src} | {Ls} | {sigma:g} | {min(stops):.2f} ({len(stops)}/{len(ms)}"
                      " seeds) | - | - | - | - |")
                continue
            ferr = f"{max(m['ferr'] for m in ms):.2f}" if L else "-"
            print(f"| {src} | {Ls} | {sigma:g} | completes | {max(m['settle'] for m in ms):.1f} |"
                  f" {max(m['qe'] for m in ms):.2e} | {max(m['xic'] for m in ms):.2e} | {ferr} |")


def figure(path="docs/img/robustness-attitude-levant.png"):
    runs = {"exact f', no noise": (None, 0.0), "Levant L = 300, no noise": (300.0, 0.0),
            "exact f', 1 mN": (None, 1e-3), "Levant L = 300, 1 mN (the scenario)": (300.0, 1e-3),
            "Levant L = 30, no noise (stops)": (30.0, 0.0),
            "Levant L = 100, 10 mN (stops)": (100.0, 1e-2)}
    fig, axs = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for k, (label, (L, sigma)) in enumerate(runs.items()):
        r = case(L, sigma)
        axs[0].semilogy(r.t, np.linalg.norm(r["q_v_e"], axis=-1), color=f"C{k}", label=label)
        if L:
            err = np.linalg.norm(r["f_rate_est"] - r["f_rate"], axis=-1).max(axis=1)
            axs[1].semilogy(r.t, err, color=f"C{k}", lw=0.8, label=label)
    axs[0].axhline(0.02, color="k", ls=":", lw=1)
    axs[0].set_ylabel("|q_v^e|")
    axs[1].set_ylabel("max_i |f_i' estimate - f_i'| (N/s)")
    axs[1].set_xlabel("t (s)")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axs[0].set_title("5.5.3-a with measured contact forces (200 Hz) and f_i' from Levant")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def b_stable():
    """5.5.3-b-stable with Levant's f_i' (no noise): stops at 2.5 ms, and max |q_v^e| over
    9-12 s at 0.1 ms with L = 3e4 against the exact f_i' at the same step."""
    b = cl.load_scenario("thesis/5.5.3-b-stable")
    levant = lambda L: {"sensing": {"differentiator": {"lipschitz": L, "use": "levant"}}}
    stops = [cl.simulate(cl.variant(b, levant(L))) for L in (1e3, 1e4, 1e5)]
    print("\n5.5.3-b-stable, Levant, 2.5 ms: L = 1e3 / 1e4 / 1e5 stop at "
          + " / ".join(f"{r.meta['status']['time']:.2f}" if not r.ok else "-" for r in stops) + " s")
    fine = cl.variant(b, {"simulation.t_final": 12.0, "simulation.dt": 1e-4})
    for label, sc in (("Levant L = 3e4", cl.variant(fine, levant(3e4))), ("exact", fine)):
        r = cl.simulate(sc)
        q = np.linalg.norm(r["q_v_e"], axis=-1)[r.t >= 9.0]
        print(f"   0.1 ms, {label}: {'completes' if r.ok else 'stops'}, max |q_v^e| 9-12 s {q.max():.1e}")


def _norms(r, name):
    """|signal| per row and agent, max over agents."""
    return np.linalg.norm(r[name], axis=-1).max(axis=1)


def _accel(r):
    """max_i |f_i''| per row, by central differences of the logged exact f_i'."""
    return np.linalg.norm(np.gradient(r["f_rate"], r.t, axis=0), axis=-1).max(axis=1)


def rates():
    """The magnitudes behind the L = 30 and 5.5.3-b-stable rows and the differentiator's start."""
    ex = case(None, 0.0)   # the true rates of the noiseless run, exact f_i' fed back
    a = _accel(ex)
    print("\nattitude-levant, exact f_i', no noise: max |f_i'| / |f_i''| 0-1 s "
          f"{_norms(ex, 'f_rate')[ex.t < 1].max():.1f} N/s / {a[ex.t < 1].max():.0f} N/s^2, 1-3.4 s "
          f"{_norms(ex, 'f_rate')[(ex.t >= 1) & (ex.t < 3.4)].max():.1f} / "
          f"{a[(ex.t >= 1) & (ex.t < 3.4)].max():.0f}, after 10 s {a[ex.t >= 10].max():.1f} N/s^2")
    r = case(30.0, 0.0)
    err = np.linalg.norm(r["f_rate_est"] - r["f_rate"], axis=-1).max(axis=1)
    true = _norms(r, "f_rate")
    print(f"attitude-levant, L = 30, no noise: stops at {r.meta['status']['time']:.2f} s"
          f" ({r.meta['status']['message']}); max |f_i'| 0-1 s {true[r.t < 1].max():.1f} N/s;"
          f" max f_i' error 0-1 s {err[r.t < 1].max():.1f}, 1-3 s {err[(r.t >= 1) & (r.t < 3)].max():.0f},"
          f" to the stop {err.max():.0f} N/s (above 100 N/s from {r.t[np.argmax(err > 100.0)]:.2f} s)")
    b = cl.variant(cl.load_scenario("thesis/5.5.3-b-stable"), {"simulation.output_dt": 0.0025})
    diff = lambda L, use: {"sensing": {"differentiator": {"lipschitz": L, "use": use}}}
    r = cl.simulate(cl.variant(b, diff(3e4, "exact")))   # the estimate logged, not fed back
    err = np.linalg.norm(r["f_rate_est"] - r["f_rate"], axis=-1).max(axis=1)
    print(f"5.5.3-b-stable, exact f_i', 2.5 ms: max |f_i'| {_norms(r, 'f_rate').max():.0f} N/s,"
          f" max |f_i''| {_accel(r).max():.2g} N/s^2 (0-5 s), after 5 s {_accel(r)[r.t >= 5].max():.2g};"
          f" Levant L = 3e4 not fed back: max f_i' error 1-5 s {err[(r.t >= 1) & (r.t < 5)].max():.0f}"
          f" N/s, 5-30 s {err[r.t >= 5].max():.0f} N/s")
    r = cl.simulate(cl.variant(b, diff(3e4, "levant")))
    print("   fed back (use = levant), L = 3e4: "
          + (f"stops at {r.meta['status']['time']:.2f} s" if not r.ok else "completes"))
    for label, sigma in (("no noise", 0.0), ("1 mN (the scenario)", 1e-3)):
        cells = []
        for start in ("measured", "zero"):
            if start == "zero":
                with mock.patch.object(assembly, "_start_differentiator", lambda *a: None):
                    r = case(300.0, sigma)
            else:
                r = case(300.0, sigma)
            z0 = r.states[0, r.layout.index("z0", 0)]
            err = np.linalg.norm(r["f_rate_est"] - r["f_rate"], axis=-1).max(axis=1)
            cells.append(f"z0 = {start} (|z0_1(0)| {np.linalg.norm(z0):.2f} N): max f_i' error"
                         f" 0-1 s {err[r.t < 1].max():.1f}, 0-5 s {err[r.t < 5].max():.1f} N/s,"
                         f" {'completes' if r.ok else 'stops'}")
        print(f"attitude-levant, L = 300, {label}:\n   " + "\n   ".join(cells))


if __name__ == "__main__":
    import sys

    if "--rates" in sys.argv:
        rates()
    else:
        table()
        b_stable()
        figure()
