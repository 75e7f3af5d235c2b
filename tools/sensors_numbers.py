"""Print the numbers of docs/vehicles.md, "Sensors in the loop": 4.2.5 on the sensors of
vehicles/4.2.5-sensors with every noise density and standard deviation scaled (x 0, 1, 3, 10),
each sensor's noise alone, other seeds, and the real-time factors.

Columns, over 20-30 s unless stated: max and rms |xi_i|, max |f_i - f_i^d|, max roll/pitch
error after 6 s, max |M_hat_i - M_c / 3|, max |v_c - v_d| in x and y. About a minute.

    PYTHONPATH=src python tools/sensors_numbers.py [--rtf]
"""

import sys
import warnings

import numpy as np

import cooplift as cl

NAME = "vehicles/4.2.5-sensors"
NOISE = {"imu": ("gyro_noise", "gyro_random_walk", "accel_noise", "accel_random_walk"),
         "mocap": ("position_std", "attitude_std"), "force": ("std",)}


def scaled(sensors, k, only=None):
    """The scenario's sensors with the noise of each (or of ``only``) scaled by k, the others'
    set to zero."""
    out = dict(sensors)
    for name, keys in NOISE.items():
        factor = k if only in (None, name) else 0.0
        out[name] = {**sensors[name], **{key: sensors[name][key] * factor for key in keys}}
    return out


def stats(traj):
    late = traj.t >= 20.0
    xi = np.linalg.norm(np.asarray(traj["xi"]), axis=-1)[late]
    fe = np.linalg.norm(np.asarray(traj["f_error"]), axis=-1)[late]
    ee = np.linalg.norm(np.asarray(traj["euler_error"])[..., :2], axis=-1)[traj.t >= 6.0]
    M = np.asarray(traj["M_hat"])[late]
    vc = np.asarray(traj["v_c"])[late]
    v_d = np.asarray(traj["v_d"])[late, 0]   # v^d and its two rates
    return (xi.max(), np.sqrt((xi ** 2).mean()), fe.max(), ee.max(), np.abs(M - 0.5).max(),
            np.abs(vc[:, :2] - v_d[:, :2]).max())


def row(label, overrides, name=NAME):
    traj = cl.simulate(cl.load_scenario(name, overrides))
    if not traj.ok:
        print(f"{label:40s} stops at {traj.t[-1]:.2f} s: {traj.meta['status']['message']}")
    else:
        print(f"{label:40s} " + " ".join(f"{v:9.3g}" for v in stats(traj)))


def main():
    warnings.simplefilter("ignore")
    sensors = cl.load_scenario(NAME).sensors.model_dump()
    print(f"{'run':40s} {'xi max':>9s} {'xi rms':>9s} {'f err':>9s} {'angles':>9s} "
          f"{'M_hat':>9s} {'v_c':>9s}")
    row("thesis/4.2.5 (continuous loop)", {}, "thesis/4.2.5")
    row("sampled at 500 Hz, no sensors", {"sensors": None})
    for k in (0.0, 1.0, 3.0, 10.0):
        row(f"noise x {k:g}", {"sensors": scaled(sensors, k)})
    for only in NOISE:
        row(f"only {only} noisy", {"sensors": scaled(sensors, 1.0, only)})
    for seed in (2, 3):
        row(f"seed {seed}", {"sensors.seed": seed})
    if "--rtf" in sys.argv:
        for label, o in (("sampled at 500 Hz, no sensors", {"sensors": None}),
                         ("ideal sensors", {"sensors": {"seed": 1}}),
                         ("the scenario's sensors", {})):
            rtf = [cl.simulate(cl.load_scenario(NAME, o)).meta["timing"]["realtime_factor"]
                   for _ in range(3)]
            print(f"real-time factor, {label}: " + ", ".join(f"{r:.1f}" for r in rtf))


if __name__ == "__main__":
    main()
