"""Print the numbers of docs/vehicles.md, "Rotors and sensors together" and "5.5.3-a on rotors
and sensors": vehicles/4.2.5-rotors-sensors over seeds 1-3, without the thrust trim and with
each sensor's noise alone, the PD loop's L, the feed-forward's thrust (command or speeds) under
the gyroscope's noise alone; vehicles/5.5.3-a-rotors-sensors over seeds 1-3 and with each of
its four changes undone, beside thesis/5.5.3-a on the same sensors; and the sampled loop on
vehicles/5.5.3-a-rotors without sensors (each claims row: the claims' measured values in
order). About ten minutes warm.

    PYTHONPATH=src python tools/rotors_sensors_numbers.py
"""

import sys
import warnings
from pathlib import Path

import numpy as np

import cooplift as cl
from cooplift.analysis import check_claims

sys.path.insert(0, str(Path(__file__).parent))
from sensors_numbers import NOISE, scaled  # noqa: E402

NAME = "vehicles/4.2.5-rotors-sensors"


def stats(traj):
    """After 20 s: the largest |M_hat_i - 0.5|, |xi_i|, |f_i - f_i^d|; roll/pitch error after
    6 s; the thrust deficit (commanded - delivered, mean, largest agent); saturated logged
    samples per agent after 20 s; the rotor-speed commands' standard deviation."""
    late = traj.t >= 20.0
    a = lambda name: np.asarray(traj[name])[late]   # noqa: E731
    ee = np.linalg.norm(np.asarray(traj["euler_error"])[..., :2], axis=-1)[traj.t >= 6.0]
    deficit = (a("wrench_cmd")[..., 0] - a("wrench")[..., 0]).mean(axis=0).max()
    return (np.abs(a("M_hat") - 0.5).max(), np.linalg.norm(a("xi"), axis=-1).max(),
            np.linalg.norm(a("f_error"), axis=-1).max(), ee.max(), deficit,
            int((a("rotor_sat") > 0).sum(axis=0).max()), a("rotor_cmd").std(axis=0).mean())


def row(label, overrides, name=NAME, measure=None, width=34):
    """One run's line: ``measure(traj)`` (the 4.2.5 ``stats`` by default), or where it stopped."""
    traj = cl.simulate(cl.load_scenario(name, overrides))
    if not traj.ok:
        print(f"{label:{width}s} stops at {traj.t[-1]:.2f} s: {traj.meta['status']['message']}")
        return
    print(f"{label:{width}s} " + " ".join(f"{v:9.3g}" for v in (measure or stats)(traj)))


def claims(label, name, overrides):
    """How many of the scenario's claims hold, and each one's measured value."""
    results = check_claims(cl.simulate(cl.load_scenario(name, overrides)))
    print(f"{label:60s} {sum(r['passed'] for r in results)} of {len(results)} claims: "
          + ", ".join(f"{r['measured']:.3g}" for r in results))


def ch5_stats(traj):
    """After 40 s: the largest |q_v^e|, |xi_i|, |xi_c|, |f_i - f_i^d|; their means over the
    last 20 s; the thrust shortfall (commanded - delivered, logged rows, largest agent mean);
    the share of logged samples saturated; the rotor-speed commands' standard deviation."""
    late = traj.t >= 40.0
    n = {k: np.linalg.norm(np.asarray(traj[k])[late], axis=-1)
         for k in ("q_v_e", "xi", "xi_c", "f_error")}
    if traj.meta["scenario"]["agent"].get("rotors") is None:
        return (*(v.max() for v in n.values()), *(v.mean() for v in n.values()))
    cmd = np.asarray(traj["wrench_cmd"])[late][..., 0] - np.asarray(traj["wrench"])[late][..., 0]
    sat = (np.asarray(traj["rotor_sat"])[late] > 0).mean()
    return (*(v.max() for v in n.values()), *(v.mean() for v in n.values()),
            cmd.mean(axis=0).max(), sat, np.asarray(traj["rotor_cmd"])[late].std(axis=0).mean())


CH5 = "vehicles/5.5.3-a-rotors-sensors"


def ch5_row(label, overrides, name=CH5):
    row(label, overrides, name, ch5_stats, 40)


def tilt(feedforward):
    """Roll/pitch offset |Phi_d - Phi| after 12 s of 20 under the gyroscope's noise alone, and
    the mean desired-angle rate, agent 1."""
    o = {"simulation.t_final": 20.0, "agent.rotors.feedforward": feedforward,
         "agent.rotors.thrust_trim": 0.0,
         "sensors": {"seed": 1, "imu": {"rate": 500.0, "gyro_noise": 2.4e-4}}}
    traj = cl.simulate(cl.load_scenario(NAME, o))
    late = traj.t >= 12.0
    err = np.asarray(traj["euler_error"])[late].mean(axis=0)[:, :2]
    rate = np.asarray(traj["euler_des_rate"])[late].mean(axis=0)[:, :2]
    print(f"gyroscope alone, feedforward = {feedforward!r:9s}: tilt offsets "
          f"{np.round(np.linalg.norm(err, axis=1), 4)} rad, mean desired rates of agent 1 "
          f"{np.round(rate[0], 4)} rad/s")


def main():
    warnings.simplefilter("ignore")
    sensors = cl.load_scenario(NAME).sensors.model_dump()
    print(f"{'run':34s} {'M_hat':>9s} {'xi':>9s} {'f err':>9s} {'angles':>9s} "
          f"{'deficit':>9s} {'sat':>9s} {'cmd std':>9s}")
    for seed in (1, 2, 3):
        row(f"seed {seed}", {"sensors.seed": seed})
    row("seed 1, no thrust trim", {"agent.rotors.thrust_trim": 0.0})
    for only in NOISE:
        row(f"only {only} noisy", {"sensors": scaled(sensors, 1.0, only)})
    for length in (0.2, 0.3, 0.8):
        row(f"L = {length} m", {"attitude.length": length})
    row("L = 0.1 m, feedforward = 'command'",
        {"attitude.length": 0.1, "agent.rotors.feedforward": "command"})
    for feedforward in ("command", "speeds"):
        tilt(feedforward)
    claims("vehicles/4.2.5-rotors, feedforward = 'speeds'", "vehicles/4.2.5-rotors",
           {"agent.rotors.feedforward": "speeds"})

    print(f"\n{'run':40s} " + " ".join(f"{h:>9s}" for h in (
        "q_v_e", "xi", "xi_c", "f err", "mean q", "mean xi", "mean xic", "mean f", "deficit",
        "sat", "cmd std")))
    for seed in (1, 2, 3):
        ch5_row(f"seed {seed}", {"sensors.seed": seed})
    ch5_row("thesis/5.5.3-a at 500 Hz, same sensors", {
        "simulation.method": "rk4", "simulation.dt": 0.002, "control.rate": 500.0,
        "sensors": sensors}, "thesis/5.5.3-a")
    ch5_row("seed 1, no thrust trim", {"agent.rotors.thrust_trim": 0.0})
    ch5_row("seed 1, feedforward = 'command'", {"agent.rotors.feedforward": "command"})
    for length in (0.1, 0.2, 0.4):
        for seed in (1, 2):
            ch5_row(f"seed {seed}, L = {length} m", {"attitude.length": length,
                                                      "sensors.seed": seed})
    ch5_row("seed 1, exact f^d'", {"control.payload_attitude.fd_rate": "exact"})
    sampled = {"simulation.method": "rk4", "simulation.dt": 0.001, "control.rate": 500.0}
    # the scenario's settings without its sensors, on 5.5.3-a-rotors's claims (the thesis's)
    settings = {**sampled, "control.payload_attitude.fd_rate": "zero", "attitude.length": 0.3,
                "agent.rotors.feedforward": "speeds", "agent.rotors.thrust_trim": 1.0}
    claims(f"{CH5} without sensors", "vehicles/5.5.3-a-rotors", settings)
    for length in (0.2, 0.25):
        claims(f"the same at L = {length} m", "vehicles/5.5.3-a-rotors",
               {**settings, "attitude.length": length})
    claims("the same with the exact f^d'", "vehicles/5.5.3-a-rotors",
           {**settings, "control.payload_attitude.fd_rate": "exact"})
    claims("vehicles/5.5.3-a-rotors, loop at 500 Hz (RK4 1 ms)", "vehicles/5.5.3-a-rotors",
           sampled)
    claims("vehicles/5.5.3-a-rotors, loop at 2 kHz (RK4 0.5 ms)", "vehicles/5.5.3-a-rotors",
           {**sampled, "simulation.dt": 5e-4, "control.rate": 2000.0})
    claims("vehicles/5.5.3-a-rotors, continuous loop (RK4 0.5 ms)", "vehicles/5.5.3-a-rotors",
           {"simulation.method": "rk4", "simulation.dt": 5e-4})
    claims("thesis/5.5.3-a, loop at 500 Hz (RK4 1 ms)", "thesis/5.5.3-a", sampled)
    for tau_m in (0.003, 0.004):
        claims(f"vehicles/5.5.3-a-rotors, 500 Hz, tau_m = {1e3 * tau_m:g} ms",
               "vehicles/5.5.3-a-rotors", {**sampled, "agent.rotors.tau_m": tau_m})


if __name__ == "__main__":
    main()
