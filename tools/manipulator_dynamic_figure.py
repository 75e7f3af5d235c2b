"""Figure and numbers of docs/manipulator.md section 10: examples/6.4.2-dynamic against the same
law at the kinematic level (q' commanded), and the mismatched-model variant.

    PYTHONPATH=src python tools/manipulator_dynamic_figure.py [docs/img/manipulator-dynamic-6.4.2.png]
"""

from __future__ import annotations

import sys

import numpy as np

import cooplift as cl

NAME = "examples/6.4.2-dynamic"
MISMATCH = {"manipulator.dynamic.mass_error": 0.3, "manipulator.dynamic.payload_error": 0.3}


def runs():
    return {"kinematic": cl.simulate(cl.load_scenario(NAME, {"manipulator.level": "kinematic"})),
            "dynamic": cl.simulate(cl.load_scenario(NAME)),
            "dynamic, model off": cl.simulate(cl.load_scenario(NAME, MISMATCH))}


def numbers(r):
    kin = r["kinematic"]
    for k, t in r.items():
        n = min(len(t.t), len(kin.t))
        dx = np.linalg.norm(t["x"][:n] - kin["x"][:n], axis=-1)
        late = t.t[:n] >= 5.0
        print(f"{k:>20}: ok {t.ok}, sum M_hat(20 s) {t['M_hat'][-1].sum():.6f} kg, "
              f"f(20 s) {np.round(t['f'][-1], 4).tolist()}, "
              f"max |x - x_kin| {dx.max():.4f} m (after 5 s {dx[late].max():.2e} m), "
              f"max |f - f_kin| {np.linalg.norm(t['f'][:n] - kin['f'][:n], axis=-1).max():.3f} N")
        if k != "kinematic":
            print(f"{'':>22}rotor forces {np.nanmin(t['rotor_forces']):.2f}..{np.nanmax(t['rotor_forces']):.2f} N, "
                  f"joint torques |tau| <= {np.nanmax(np.abs(t['joint_torques'])):.3f} N m, "
                  f"tilt <= {np.abs(t['euler'][:, :, :2]).max():.3f} rad")


def figure(r, path):
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    fig, ax = plt.subplots(2, 3, figsize=(13, 6.5))
    styles = {"kinematic": "k-", "dynamic": "C0-", "dynamic, model off": "C3--"}
    for k, t in r.items():
        st = styles[k]
        ax[0, 0].plot(t["x"][:, 0, 1], t["x"][:, 0, 2], st, label=k)
        ax[0, 0].plot(t["x"][:, 1, 1], t["x"][:, 1, 2], st)
        ax[0, 1].plot(t.t, t["f"][:, 0, 1], st, label=k)
        ax[0, 1].plot(t.t, t["f"][:, 0, 2], st)
        ax[0, 2].plot(t.t, t["M_hat"].sum(axis=1), st, label=k)
        if k != "kinematic":
            ax[1, 0].plot(t.t, t["joint_torques"][:, 0], st)
            ax[1, 1].plot(t.t, t["rotor_forces"][:, 0], st)
            ax[1, 2].plot(t.t, t["euler"][:, 0, :2], st)
    ax[0, 0].set(title="end effectors, y-z plane [m]", xlabel="y", ylabel="z")
    ax[0, 1].set(title="agent 1: contact force f_y, f_z [N]", xlabel="t [s]")
    ax[0, 2].set(title="sum of the mass estimates [kg]", xlabel="t [s]")
    ax[1, 0].set(title="agent 1: joint torques [N m]", xlabel="t [s]")
    ax[1, 1].set(title="agent 1: rotor forces [N]", xlabel="t [s]")
    ax[1, 2].set(title="agent 1: roll, pitch [rad]", xlabel="t [s]")
    for a in ax.flat:
        a.grid(alpha=0.3)
    ax[0, 1].set_xlim(0, 5)
    for a in ax[1]:
        a.set_xlim(0, 5)
    ax[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    r = runs()
    numbers(r)
    figure(r, sys.argv[1] if len(sys.argv) > 1 else "docs/img/manipulator-dynamic-6.4.2.png")
