"""Rotors and sensors together (vehicles/4.2.5-rotors-sensors): the thrust the loops'
feed-forward takes ([agent.rotors] feedforward). The scenario's claims are test_claims.py's.

Independent reference: the PD law's steady state (2.16) in closed form, with the mean of the
logged desired-angle rates.
"""

import numpy as np
import pytest

import cooplift as cl
from cooplift import integrate
from cooplift.assembly import build, params
from cooplift.params import P_K, P_KD, P_KP

SCENARIO = "vehicles/4.2.5-rotors-sensors"
#: the scenario with its gyroscope's white noise alone, the other sensors exact
GYRO_ONLY = {"simulation.t_final": 20.0, "sensors": {"seed": 1, "imu": {
    "rate": 500.0, "gyro_noise": 2.4e-4}}}


def _run(overrides):
    sc = cl.load_scenario(SCENARIO, overrides)
    traj = cl.simulate(sc)
    assert traj.ok, traj.meta["status"]["message"]
    return sc, traj


@pytest.mark.parametrize("feedforward", ["command", "speeds"])
def test_the_commanded_thrust_biases_the_desired_rates_into_a_tilt(feedforward):
    """Under noise, motors that lag their commands give less thrust than commanded (the
    mean of omega^2 falls short of omega_c^2 by var omega_c - var omega). A feed-forward on the
    commanded thrust then sees an upward acceleration that is not there, the desired-angle
    rates it forms have a mean, and the PD law (2.16), whose torque averages zero at the
    steady state, holds the tilt e = Phi_d - Phi at -(K + Kd) mean(Phi_d') / Kp (the true
    and measured rates average zero). Measured: the commanded thrust exceeds the delivered,
    the offset is the closed form's within 10 %, and it is large with ``command`` (0.034-0.039
    rad) and gone with ``speeds`` (0.001-0.0024 rad), whose feed-forward takes the rotor
    speeds' thrust."""
    sc, traj = _run({**GYRO_ONLY, "agent.rotors.feedforward": feedforward})
    A = params(sc).core.agent
    late = traj.t >= 12.0
    err = np.asarray(traj["euler_error"])[late].mean(axis=0)          # (agents, 3)
    des_rate = np.asarray(traj["euler_des_rate"])[late].mean(axis=0)
    wrench_cmd, wrench = np.asarray(traj["wrench_cmd"])[late], np.asarray(traj["wrench"])[late]
    deficit = (wrench_cmd[..., 0] - wrench[..., 0]).mean(axis=0)      # (agents,) N
    assert (deficit > 0.01).all(), deficit
    for i in range(sc.n):
        K, Kp, Kd = A[i, P_K:P_K + 3], A[i, P_KP:P_KP + 3], A[i, P_KD:P_KD + 3]
        predicted = -(K + Kd) * des_rate[i] / Kp
        tilt = np.linalg.norm(err[i, :2])   # roll and pitch: yaw's desired rate is zero
        assert np.abs(err[i, :2] - predicted[:2]).max() <= 0.1 * tilt + 1e-3, (
            i, err[i], predicted)
        if feedforward == "command":
            assert tilt > 0.02, err[i]
        else:
            assert tilt < 0.005, err[i]



def test_a_sensed_scenario_is_placed_by_its_own_kernel_at_the_truth(monkeypatch):
    """The start of vehicles/4.2.5-rotors-sensors (rotor speeds at the mixer's command) is
    evaluated on the sensed kernel the run uses, with the readings made exact, so that a cold
    run compiles that kernel alone; the state it gives is the unsensed start, bit for bit."""
    seen = []
    real = integrate.evaluate
    monkeypatch.setattr(integrate, "evaluate", lambda t, y, p, **k: (
        seen.append(p.sensed is not None) or real(t, y, p, **k)))
    _, y0 = build(cl.load_scenario(SCENARIO))
    assert seen and all(seen), seen
    monkeypatch.undo()
    _, y0_unsensed = build(cl.load_scenario(SCENARIO, {"sensors": None}))
    assert np.array_equal(y0, y0_unsensed)
