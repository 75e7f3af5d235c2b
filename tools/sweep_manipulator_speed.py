"""Kinematic against dynamic level over the speed of 6.4.3's quarter turn (docs/manipulator.md).

    PYTHONPATH=src python tools/sweep_manipulator_speed.py [--figure docs/figures/manipulator-speed.png]

Both levels fly the same law (examples/6.4.3-dynamic: the partial inverse over x_c and both
joints, K_i = 0.02 m/(N s)); v_d rises to 2 m/s along x as 2 (1 - exp(-t / 0.5 s)), then at 4 s
turns to y by a quarter turn of duration T, at the rate pi / (2 T). The measure is the largest
distance between the two runs' end effectors from 3.5 s to 3 s after the turn, and the largest
contact-force difference.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import cooplift as cl

NAME = "examples/6.4.3-dynamic"
T0 = 4.0   # start of the turn (s)


def velocity(T: float) -> list[dict]:
    w = math.pi / (2.0 * T)
    return [{"value": [2.0, 0.0, 0.0], "law": "ramp", "tau": 0.5, "stop": T0},
            {"value": [2.0, 0.0, 0.0], "law": "cos", "omega": w, "phase": -w * T0,
             "start": T0, "stop": T0 + T},
            {"value": [0.0, 2.0, 0.0], "law": "sin", "omega": w, "phase": -w * T0,
             "start": T0, "stop": T0 + T},
            {"value": [0.0, 2.0, 0.0], "start": T0 + T}]


def compare(T: float, overrides: dict | None = None) -> dict:
    """The two levels' runs for the turn of duration T and the largest differences."""
    base = {"control.velocity": velocity(T), "simulation.t_final": T0 + T + 3.0,
            **(overrides or {})}
    kin = cl.simulate(cl.load_scenario(NAME, {**base, "manipulator.level": "kinematic"}))
    dyn = cl.simulate(cl.load_scenario(NAME, base))
    n = min(len(kin.t), len(dyn.t))
    window = (kin.t[:n] >= T0 - 0.5)
    dx = np.linalg.norm(dyn["x"][:n] - kin["x"][:n], axis=-1)[window].max()
    df = np.linalg.norm(dyn["f"][:n] - kin["f"][:n], axis=-1)[window].max()
    return {"T": T, "rate": math.pi / (2.0 * T), "ok": bool(dyn.ok), "t_end": float(dyn.t[-1]),
            "ee_error": float(dx), "force_error": float(df),
            "max_tilt": float(np.abs(dyn["euler"][:, :, :2]).max()),
            "max_rotor": float(np.nanmax(dyn["rotor_forces"])),
            "max_joint_torque": float(np.nanmax(np.abs(dyn["joint_torques"])))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--figure", default=None)
    ap.add_argument("--durations", default="8,4,2,1,0.5,0.25")
    args = ap.parse_args()
    rows = [compare(float(T)) for T in args.durations.split(",")]
    print(f"{'T [s]':>7}{'rate [rad/s]':>14}{'ok':>5}{'ee err [m]':>12}{'force err [N]':>15}"
          f"{'tilt [rad]':>12}{'rotor [N]':>11}{'joint [N m]':>13}")
    for r in rows:
        print(f"{r['T']:>7.2f}{r['rate']:>14.3f}{str(r['ok']):>5}{r['ee_error']:>12.4f}"
              f"{r['force_error']:>15.3f}{r['max_tilt']:>12.3f}{r['max_rotor']:>11.1f}"
              f"{r['max_joint_torque']:>13.2f}")
    if args.figure:
        import matplotlib  # noqa: PLC0415
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415
        fig, ax = plt.subplots(figsize=(6, 3.5))
        rate = [r["rate"] for r in rows]
        ax.loglog(rate, [r["ee_error"] for r in rows], "o-", label="end-effector distance [m]")
        ax.axhline(0.01, color="gray", ls="--", lw=1, label="1 cm")
        for r in rows:
            if not r["ok"]:
                ax.plot(r["rate"], r["ee_error"], "rx", ms=10)
        ax.set_xlabel("turn rate of v_d [rad/s] (quarter turn at 2 m/s)")
        ax.set_ylabel("max |x_dyn - x_kin| [m]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.figure, dpi=120)


if __name__ == "__main__":
    main()
