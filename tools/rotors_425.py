"""4.2.5 on rotors with motor lag (vehicles/4.2.5-rotors) against 4.2.5: the transient
(settling time, peak contact-force error, largest tilt, saturated samples), the figure
docs/img/rotors-425.png, and the motor time constant tau_m at which convergence stops (a
sweep, then bisection). Numbers for docs/vehicles.md; run with
`PYTHONPATH=src python tools/rotors_425.py` (about a minute warm)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import cooplift as cl
from cooplift.analysis import check_claims

ROTORS = "vehicles/4.2.5-rotors"
F_TOL, V_TOL = 0.01, 1e-3   # the claims' tolerances: contact-force error (N), |xi| (m/s)


def run(name, **changes):
    return cl.simulate(cl.load_scenario(name, changes))


def settling(tr, signal, tol):
    """The last output time at which the largest agent's |signal| exceeds ``tol`` (s)."""
    e = np.linalg.norm(tr[signal], axis=-1).max(axis=1)
    out = np.nonzero(~(e <= tol))[0]
    return float(tr.t[out[-1]]) if out.size else 0.0


def tilt(tr):
    """Each agent's tilt from e3 over the run, arccos(cos phi cos theta) (rad)."""
    e = tr["euler"]
    return np.arccos(np.clip(np.cos(e[..., 0]) * np.cos(e[..., 1]), -1.0, 1.0))


def converged(tr) -> bool:
    """Run to the end, and at the end the claims' final values: each |f_i - f_i^d| within
    0.01 N, |xi_i| within 1e-3 m/s, M_hat_i within 5 g of 0.5 kg, no rotor saturated in the
    last second (the scenario's "settle after 6 s" claim aside: a slower start is no
    divergence)."""
    last = tr.t >= tr.t[-1] - 1.0
    return bool(tr.ok and np.linalg.norm(tr["f_error"][-1], axis=-1).max() <= F_TOL
                and np.linalg.norm(tr["xi"][-1], axis=-1).max() <= V_TOL
                and np.abs(tr["M_hat"][-1] - 0.5).max() <= 0.005
                and not (tr["rotor_sat"][last] > 0).any())


def claims_hold(tr) -> bool:
    return tr.ok and all(c["status"] == "pass" for c in check_claims(tr))


def metrics(tr):
    f_err = np.linalg.norm(tr["f_error"], axis=-1).max(axis=1)
    after = tr.t >= 1.0
    return {"status": tr.meta["status"].get("message"), "claims": claims_hold(tr),
            "settle_f": settling(tr, "f_error", F_TOL), "settle_xi": settling(tr, "xi", V_TOL),
            "peak_f_err": round(float(np.nanmax(f_err)), 3),
            "peak_f_err_after_1s": round(float(np.nanmax(f_err[after])), 3) if after.any()
            else None,
            "final_f_err": float(f_err[-1]),
            "max_tilt_deg": round(float(np.degrees(np.nanmax(tilt(tr)))), 2),
            "saturated": tr.saturated_samples().tolist(), "samples": int(tr.t.size),
            "converged": converged(tr) if "rotor_sat" in tr.signals else None}


def figure(runs, path):
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, ax = plt.subplots(3, 1, figsize=(7.5, 8), sharex=True)
    for label, tr in runs.items():
        ax[0].semilogy(tr.t, np.linalg.norm(tr["f_error"], axis=-1).max(axis=1), label=label)
        ax[1].plot(tr.t, np.degrees(tilt(tr)).max(axis=1), label=label)
        ax[2].plot(tr.t, tr["M_hat"].sum(axis=1), label=label)
    ax[0].axhline(F_TOL, color="k", lw=0.5, ls=":")
    ax[0].set_ylabel("max_i |f_i - f_i^d| (N)")
    ax[1].set_ylabel("max_i tilt (deg)")
    ax[1].set_ylim(0, 20)
    ax[2].set_ylabel("sum of M_hat_i (kg)")
    ax[2].set_xlabel("t (s)")
    ax[0].legend(fontsize=8)
    ax[0].set_title("4.2.5 with and without rotors (thesis vehicle, tau_m = 5 ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(out=Path(__file__).resolve().parents[1] / "docs" / "img" / "rotors-425.png"):
    same = {"contact.stiffness": 1000.0, "simulation.method": "dopri5"}
    stiff = {"contact.stiffness": 2.5e4}
    runs = {"thesis/4.2.5 (2.5e4 N/m, no rotors)": run("thesis/4.2.5"),
            "4.2.5 on 1000 N/m, no rotors": run("thesis/4.2.5", **same),
            "4.2.5-rotors (1000 N/m, tau_m = 5 ms)": run(ROTORS),
            "4.2.5-rotors on 2.5e4 N/m": run(ROTORS, **stiff),
            "4.2.5-rotors on 2.5e4 N/m, L = 10 m, 60 s": run(
                ROTORS, **stiff, **{"attitude.length": 10.0, "simulation.t_final": 60.0})}
    for label, tr in runs.items():
        print(f"{label}: {metrics(tr)}")
    figure(dict(list(runs.items())[:3]), out)
    print(f"figure: {out}")
    for horizon in (30.0, 60.0):
        sweep(horizon)
    print("near the threshold the saturated start decides, and the integrator's error moves it:")
    integrators = {"dopri5 rtol 1e-8": {}, "dopri5 rtol 1e-10": {"simulation.rtol": 1e-10,
                                                               "simulation.atol": 1e-12},
                   "rk4 1 ms": {"simulation.method": "rk4", "simulation.dt": 0.001}}
    for label, how in integrators.items():
        got = {tau: converged(run(ROTORS, **how, **{"agent.rotors.tau_m": tau}))
               for tau in (0.010, 0.012, 0.013, 0.014, 0.016, 0.017, 0.018)}
        print(f"  {label}: converged at tau_m = {got}")


def sweep(horizon):
    """tau_m from 5 to 200 ms, then bisection of the first step at which a run of
    ``horizon`` seconds no longer ends converged (:func:`converged`)."""
    print(f"tau_m sweep (vehicles/4.2.5-rotors, {horizon:g} s): converged (see converged())")
    runs = lambda tau: run(ROTORS, **{"agent.rotors.tau_m": tau,  # noqa: E731
                                      "simulation.t_final": horizon})
    last_ok, first_bad = None, None
    for tau in (0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2):
        m = metrics(runs(tau))
        print(f"  tau_m = {tau:g} s: {m}")
        if first_bad is None:
            if m["converged"]:
                last_ok = tau
            else:
                first_bad = tau
    if last_ok is not None and first_bad is not None:
        lo, hi = last_ok, first_bad
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if converged(runs(mid)) else (lo, mid)
        print(f"convergence (at {horizon:g} s) stops between tau_m = {lo:.4g} s "
              f"and {hi:.4g} s")

if __name__ == "__main__":
    main(*sys.argv[1:])
