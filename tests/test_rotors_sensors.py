"""Rotors and sensors together (vehicles/4.2.5-rotors-sensors, vehicles/5.5.3-a-rotors-sensors):
the thrust the loops' feed-forward takes ([agent.rotors] feedforward) and the thrust trim on the
rotor speeds ([agent.rotors] thrust_trim). The scenarios' claims are test_claims.py's.

Independent references: the PD law's steady state (2.16) and the Ch. 5 law's vertical force
balance in closed form, with the means of the logged signals; the allocation for the trim.
"""

import numpy as np
import pytest

import cooplift as cl
from cooplift import integrate
from cooplift.assembly import build, params, state_layout
from cooplift.models import rotors as rot
from cooplift.params import P_K, P_KD, P_KF, P_KP
from cooplift.sensor_loop import Suite
from cooplift.signals import AGENT_OFFSET, NS_AGENT

SCENARIO = "vehicles/4.2.5-rotors-sensors"
CH5 = "vehicles/5.5.3-a-rotors-sensors"
#: the scenario with its gyroscope's white noise alone, the other sensors exact, and the thrust
#: trim off (gain 0: the bits of no trim, on the scenario's kernel), which would take the
#: commanded thrust's bias away
GYRO_ONLY = {"simulation.t_final": 20.0, "agent.rotors.thrust_trim": 0.0,
             "sensors": {"seed": 1, "imu": {"rate": 500.0, "gyro_noise": 2.4e-4}}}


def _run(overrides, name=SCENARIO):
    sc = cl.load_scenario(name, overrides)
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


def _agent(S, i, name, size):
    o = i * NS_AGENT + AGENT_OFFSET[name]
    return np.asarray(S[o:o + size])


def test_the_thrust_trim_feeds_the_mixer_and_integrates_the_shortfall():
    """With ``thrust_trim`` the mixer is given T + T_trim (the rotor-speed commands realize it
    through the allocation: k_eta sum omega_c^2 = T + T_trim below saturation), and the trim's
    rate is k_trim (T - k_eta sum omega^2) of the present speeds; held at zero while the mixer
    saturates. Checked at a state off the steady state (speeds 5 rad/s above the start,
    trims of -0.3 to 0.4 N, and one of 60 N that saturates). Below saturation: L = 10 m. On
    the scenario's own (sensed) kernel, its readings made exact at that state."""
    sc = cl.load_scenario(CH5, {"attitude.length": 10.0})
    p, y0 = build(sc)
    layout = state_layout(sc)
    y = y0.copy()
    trims = (0.4, -0.3, 60.0)
    for i in range(sc.n):
        y[layout.index("rotor_speed", i)] += 5.0
        y[layout.index("thrust_trim", i)] = trims[i]
    ideal = sc.model_copy(update={"sensors": sc.sensors.model_copy(update={
        "imu": None, "mocap": None, "force": None, "payload": None})})
    Suite(ideal, p, y).sample(0.0, y, integrate.evaluate(0.0, y, p)[1])
    dydt, S = integrate.evaluate(0.0, y, p)
    k_eta, gain = p.rotors.k_eta, sc.agent.rotors.thrust_trim
    for i in range(sc.n):
        T = _agent(S, i, "wrench_cmd", 4)[0]
        speeds = y[layout.index("rotor_speed", i)]
        rate = dydt[layout.index("thrust_trim", i)]
        code = _agent(S, i, "rotor_sat", 1)[0]
        if trims[i] < 1.0:
            assert code == rot.SAT_NONE
            realized = k_eta * np.sum(_agent(S, i, "rotor_cmd", 4) ** 2)
            assert abs(realized - (T + trims[i])) <= 1e-12 * T
            assert abs(rate - gain * (T - k_eta * np.sum(speeds ** 2))) <= 1e-12 * gain * T
            assert abs(rate) > 0.1   # the speeds' 5 rad/s: a real shortfall, not a zero
        else:
            assert code == rot.SAT_THRUST and rate == 0.0


def _sink(overrides):
    """Agent mean vertical velocity error and each agent's logged thrust shortfall, 15-30 s."""
    sc, traj = _run({"simulation.t_final": 30.0, **overrides}, CH5)
    late = traj.t >= 15.0
    xi_z = np.asarray(traj["xi"])[late][..., 2].mean()
    d = (np.asarray(traj["wrench_cmd"])[late][..., 0]
         - np.asarray(traj["wrench"])[late][..., 0]).mean(axis=0)
    return sc, xi_z, d


def test_the_thrust_trim_stops_the_ch5_team_sinking():
    """The Ch. 5 law (5.19) has no integral action: at the steady state the delivered thrust
    carries the team, so sum_i K_z xi_z,i = -sum_i d_i, d_i the thrust agent i's motors fall
    short of its command over time (the setpoints f_i^d carry the payload's weight and the
    force errors sum to zero vertically). The logged rows fall on the control samples, where
    each held command is new and the motors have not yet answered it: their mean shortfall is
    d_i + b, with b measured where the trim makes the time average zero. On the scenario's
    sensors over 15-30 s: without the trim the motors give 0.12 N less per agent and the team
    sinks at 0.64 m/s, the closed form's 0.61 within 10 %; with the scenario's trim (1 1/s) the
    logged shortfall is only b (-0.012 N) and the team holds v_d within 0.05 m/s (0.035)."""
    sc, xi_trim, b = _sink({})
    _, xi_z, d = _sink({"agent.rotors.thrust_trim": 0.0})   # off, on the same kernel
    K_z = params(sc).core.agent[:, P_KF + 8]
    assert np.abs(b).max() < 0.03, b
    assert abs(xi_trim) < 0.05, xi_trim
    shortfall = d - b.mean()
    assert (shortfall > 0.08).all(), shortfall
    predicted = -shortfall.sum() / K_z.sum()
    assert abs(xi_z - predicted) <= 0.1 * abs(predicted), (xi_z, predicted)
    assert xi_z < -0.4
