"""Draw docs/img/robustness-attitude-levant.png and print the table of docs/robustness.md
("Ch. 5 attitude from measured forces").

robustness/attitude-levant (5.5.3-a whose law sees measured contact forces and Levant's f_i')
with the force noise sigma and the differentiator constant L varied, against the exact f_i'
(Hess P(z_i) z_i' of the true state) with the same noise; three noise seeds per noisy case.
Columns: where the run stops (if it does), the time after which |q_v^e| stays below 0.01,
max |q_v^e| and max |x_c' - v^d| over 40-60 s, max |f_i' estimate - f_i'| over 10-60 s
(worst seed and agent). About 10 s once compiled. Then 5.5.3-b-stable with Levant's f_i'
(noiseless): where it stops at its 2.5 ms step, and |q_v^e| at 0.1 ms against the exact f_i'.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cooplift as cl  # noqa: E402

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


if __name__ == "__main__":
    table()
    b_stable()
    figure()
