"""Sensors in the loop ([sensors], sensor_loop.py): the controllers see sensor outputs only.

Independent references: the sampled-controller run without sensors (the same [control] rate),
the PD law's steady state under a gyroscope bias in closed form (2.16), and 4.2.5's claims.
Three compiled structures with the Sensed record: 4.2.5 (PD loop), 3.2.3 (geometric loop),
5.5.3-a (the Ch. 5 law).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cooplift as cl
from cooplift.analysis import check_claims
from cooplift.assembly import params, state_layout
from cooplift.geometry import euler_body_rates, euler_rates
from cooplift.params import P_J, P_K, P_KD, P_KP
from cooplift.schema import ScenarioError
from cooplift.sensing import MP_OM, MP_Q, MP_V, MP_X, NM
from cooplift.sensor_loop import Suite

SAMPLED = {"simulation.method": "rk4", "simulation.dt": 0.002, "control.rate": 500.0}
SCENARIO = "vehicles/4.2.5-sensors"


def _run(name, overrides):
    traj = cl.simulate(cl.load_scenario(name, overrides))
    assert traj.ok, traj.meta["status"]["message"]
    return traj


@pytest.fixture(scope="module")
def sampled():
    """4.2.5's first 3 s with its controllers sampled at 500 Hz, no sensors."""
    return _run("thesis/4.2.5", {**SAMPLED, "simulation.t_final": 3.0})


def _signals_close(a, b, names, tol):
    for name in names:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert np.array_equal(np.isfinite(x), np.isfinite(y)), name
        scale = max(np.nanmax(np.abs(x)), 1.0)
        assert np.nanmax(np.abs(x - y)) <= tol * scale, name


def test_ideal_sensors_give_the_sampled_run_bit_for_bit(sampled):
    """[sensors] without a sensor block: every quantity measured exactly at the controller's
    samples. The states are the sampled run's bits; a logged row is evaluated at the step's
    accumulated time instead of the row's (the kernel's two passes), 1e-14 s apart, so the
    controller signals agree to 1e-12 relative."""
    ideal = _run("thesis/4.2.5", {**SAMPLED, "simulation.t_final": 3.0, "sensors": {"seed": 0}})
    assert np.array_equal(ideal.t, sampled.t)
    assert np.array_equal(ideal.states, sampled.states)
    _signals_close(ideal, sampled, ("f", "xi", "F", "euler_des", "euler_error", "f_meas",
                                    "M_hat"), 1e-12)


def test_ideal_sensors_geometric_loop_bit_for_bit():
    """The same on the geometric loop (R and Omega read through the seam): 3.2.3."""
    o = {**SAMPLED, "simulation.t_final": 2.0}
    plain = _run("thesis/3.2.3", o)
    ideal = _run("thesis/3.2.3", {**o, "sensors": {"seed": 0}})
    assert np.array_equal(ideal.states, plain.states)
    noisy = _run("thesis/3.2.3", {**o, "sensors": {"seed": 0, "imu": {"gyro_noise": 2.4e-4}}})
    assert not np.array_equal(noisy.states, plain.states)   # the loop reads the gyroscope


def test_ideal_sensors_payload_attitude_law_bit_for_bit():
    """The same under the Ch. 5 law (5.19)-(5.21), whose setpoints read the measured contact
    forces: 5.5.3-a."""
    o = {**SAMPLED, "simulation.t_final": 1.0}
    plain = _run("thesis/5.5.3-a", o)
    ideal = _run("thesis/5.5.3-a", {**o, "sensors": {"seed": 0}})
    assert np.array_equal(ideal.states, plain.states)


@pytest.mark.parametrize("sensors, dv_max, df_max, dv_settled", [
    # the force sensor without noise or filter passes the plant's force: the same bits
    ({"force": {"rate": 500.0}}, 0.0, 0.0, 0.0),
    # the gyroscope: Euler rates through body rates and back, rounding only (measured 8.3e-13
    # m/s, 1.6e-10 N)
    ({"imu": {"rate": 500.0}}, 1e-11, 1e-9, 1e-11),
    # with motion capture the velocity is the complementary filter's: the accelerometer's mean
    # acceleration integrates exactly, but the position difference is the mean velocity over
    # the last 2 ms, 1 ms behind (measured 1.56e-3 m/s in the first 0.1 s, 4.5e-4 after 2 s,
    # 0.076 N)
    ({"imu": {"rate": 500.0}, "mocap": {"rate": 500.0, "velocity_cutoff": 10.0},
      "force": {"rate": 500.0}}, 2e-3, 0.1, 6e-4),
])
def test_sensors_without_noise_or_latency_against_the_sampled_run(sampled, sensors, dv_max,
                                                                  df_max, dv_settled):
    """Each sensor at 500 Hz without noise or latency, against the run that reads the state."""
    traj = _run("thesis/4.2.5", {**SAMPLED, "simulation.t_final": 3.0,
                                 "sensors": {"seed": 0, **sensors}})
    dv = np.abs(traj.state("v") - sampled.state("v")).reshape(traj.t.size, -1).max(axis=1)
    df = np.abs(np.asarray(traj["f"]) - np.asarray(sampled["f"])).max()
    assert dv.max() <= dv_max and df <= df_max and dv[traj.t > 2.0].max() <= dv_settled, (
        dv.max(), df, dv[traj.t > 2.0].max())


def test_a_seed_gives_the_same_bits_and_another_seed_others():
    o = {"simulation.t_final": 1.0}
    a, b = _run(SCENARIO, o), _run(SCENARIO, o)
    c = _run(SCENARIO, {**o, "sensors.seed": 2})
    assert np.array_equal(a.states, b.states)
    assert np.array_equal(np.asarray(a["F"]), np.asarray(b["F"]), equal_nan=True)
    assert np.abs(a.states - c.states).max() > 1e-6


def test_a_gyroscope_bias_shifts_the_attitude_as_the_pd_law_predicts():
    """A constant gyroscope bias b (body frame) on exact angles: at the steady state the true
    rates are zero and the loop reads Phi'_m = W(Phi)^-1 b, so (2.16)'s torque vanishes where
    Kp e = (K + Kd) (Phi'_m - Phi_d') + gyro(Phi'_m), e = Phi_d - Phi (Phi_d' the logged
    desired rate, below 2e-5 rad/s): e per axis in closed form. The bias drives (2.16)'s slow pole, s = -Kp / (K + Kd) = -0.21 1/s (4.8 s),
    so the offset is compared after 40 s (within e^(-40 / 4.8) = 2e-4 of its final value)."""
    b = np.array([0.003, -0.002, 0.02])   # rad/s
    sc = cl.load_scenario(SCENARIO, {"simulation.t_final": 45.0, "sensors": {
        "seed": 0, "imu": {"gyro_bias": b.tolist()}}})
    traj = cl.simulate(sc)
    assert traj.ok
    A = params(sc).core.agent
    late = traj.t >= 40.0
    Phi = np.asarray(traj["euler"])[late]            # (rows, agents, 3)
    err = np.asarray(traj["euler_error"])[late]
    des_rate = np.asarray(traj["euler_des_rate"])[late]
    for i in range(sc.n):
        K, Kp, Kd = A[i, P_K:P_K + 3], A[i, P_KP:P_KP + 3], A[i, P_KD:P_KD + 3]
        Ix, Iy, Iz = A[i, P_J:P_J + 3]
        for row in range(0, late.sum(), 100):
            w = euler_rates(Phi[row, i], b)
            gyro = np.array([(Iy - Iz) / Ix * w[1] * w[2], (Iz - Ix) / Iy * w[0] * w[2],
                             (Ix - Iy) / Iz * w[0] * w[1]])
            predicted = ((K + Kd) * (w - des_rate[row, i]) + gyro) / Kp
            # within the slow pole's residue, 2e-4 of the largest (yaw) offset
            assert np.abs(err[row, i] - predicted).max() <= 1e-3 * np.abs(predicted).max(), (
                i, err[row, i], predicted)
    assert np.abs(err[:, :, 2]).min() > 0.09   # yaw: (K + Kd) b / Kp = 0.097 rad


def test_euler_and_body_rates_are_inverse():
    rng = np.random.default_rng(0)
    for _ in range(20):
        Phi, w = rng.uniform(-1.0, 1.0, 3), rng.normal(size=3)
        assert np.allclose(euler_body_rates(Phi, euler_rates(Phi, w)), w, rtol=0, atol=1e-12)


def test_4_2_5_on_realistic_sensors_converges():
    """vehicles/4.2.5-sensors (500 Hz loop; gyroscope and accelerometer at 500 Hz, motion
    capture at 100 Hz with 10 ms latency, force sensors at 500 Hz): its claims, 4.2.5's at the
    tolerances the noise leaves."""
    traj = _run(SCENARIO, {})
    results = check_claims(traj)
    assert results and all(r["passed"] for r in results), [r for r in results if not r["passed"]]


@pytest.mark.parametrize("overrides, message", [
    ({"sensors.imu.rate": 1000.0}, "sensors.imu.rate: 1000 Hz is above the plant's step rate"),
    ({"sensors.mocap.rate": 70.0}, "sensors.mocap.rate: 70 Hz must be control.rate"),
    ({"control.rate": None}, "sensors: the controllers read the sensors at their samples"),
    ({"sensors.force.std": -0.1}, "sensors.force.std"),
    ({"sensors.mocap.latency": -0.01}, "sensors.mocap.latency"),
    ({"sensors.imu.gyro_noise": -1.0}, "sensors.imu.gyro_noise"),
    ({"sensing": {"velocity_noise": 0.01}}, "sensors: not with sensing"),
    ({"attitude.loop": "ideal"}, "sensors.imu: attitude.loop = 'ideal'"),
    ({"sensors.payload": {"rate": 100.0}}, "sensors.payload: only the Ch. 5 law"),
])
def test_bad_sensor_input_is_a_one_line_error(overrides, message):
    with pytest.raises(ScenarioError) as e:
        cl.load_scenario(SCENARIO, overrides)
    text = str(e.value)
    assert message in text and "\n" not in text, text


@pytest.mark.parametrize("latency", [0.0, 0.02])
def test_payload_motion_capture_measures_a_rotating_payload(latency):
    """[sensors.payload] on a payload turning at a constant inertial angular velocity omega
    about a tilted axis and moving at a constant velocity v (the state written by hand, the
    closed form q(t) = exp(omega t / 2) q_0): the controllers' payload row holds the pose
    released ``latency`` s before, the velocity and angular velocity the differences of
    successive releases give, exact for this motion (to 1e-12), and without a filter. The
    agents' sensors are ideal."""
    sc = cl.load_scenario("thesis/5.5.3-a", {**SAMPLED, "sensors": {"seed": 3, "payload": {
        "rate": 100.0, "latency": latency}}})
    p, layout = params(sc), state_layout(sc)
    omega, v = np.array([0.3, -0.5, 1.2]), np.array([1.0, 0.5, -0.2])
    R0 = Rotation.from_rotvec([0.2, 0.1, -0.4])

    def state(t):
        y = np.zeros(layout.size)
        w = (Rotation.from_rotvec(omega * t) * R0).as_quat()   # [qv, q0]
        y[layout.index("q_c")] = [w[3], w[0], w[1], w[2]]
        y[layout.index("x_c")] = v * t
        y[layout.index("v_c")] = v
        y[layout.index("Omega_c")] = omega
        return y, np.array([w[3], w[0], w[1], w[2]])

    suite = Suite(sc, p, state(0.0)[0])
    row = p.sensed.values[sc.n * NM:]
    sig = np.zeros(4096)
    for k in range(101):   # 0.2 s at the 500 Hz control rate
        t = k / 500.0
        suite.sample(t, state(t)[0], sig)
    t_seen = 0.2 - latency
    q_seen = state(t_seen)[1]
    q = row[MP_Q:MP_Q + 4]
    assert np.abs(q * np.sign(q @ q_seen) - q_seen).max() < 1e-12
    np.testing.assert_allclose(row[MP_X:MP_X + 3], v * t_seen, atol=1e-12)
    np.testing.assert_allclose(row[MP_V:MP_V + 3], v, atol=1e-12)
    np.testing.assert_allclose(row[MP_OM:MP_OM + 3], omega, atol=1e-12)
