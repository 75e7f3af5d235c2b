"""Vehicle models (issue 21, standalone layer): the rotors, mixer, open-loop vehicle and sensors,
checked against RotorPy 1.1.1's Multirotor (an independent reference: Folk et al. 2023) and
against closed forms. docs/vehicles.md quotes the agreement measured here."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cooplift import sensors
from cooplift.models import rotor_layout
from cooplift.models import rotors as rot
from cooplift.models.vehicle import OpenLoop, pack
from cooplift.vehicles import VEHICLES, vehicle

try:   # the reference; scripts/setup-test.sh installs it, the guard is for other machines
    import rotorpy.vehicles.multirotor as rotorpy_mr
    from rotorpy.vehicles.crazyflie_params import quad_params as CF
    from rotorpy.vehicles.hummingbird_params import quad_params as HB
except ImportError:
    rotorpy_mr = CF = HB = None


@pytest.fixture
def rotorpy():
    """Skips a test that compares with RotorPy where it is not installed."""
    return pytest.importorskip("rotorpy.vehicles.multirotor")

BLOCKS = {"x": (0, 3), "v": (3, 6), "q": (6, 10), "w": (10, 13), "omega": (13, 17)}


def _ours(params, name="crazyflie", **changes):
    """Our vehicle with RotorPy's arms verbatim: RotorPy writes 1/sqrt 2 as 0.70710678118,
    6.5e-12 relative off the x_layout's, which would be the largest difference of all."""
    return vehicle(name, arms=np.array(list(params["rotor_pos"].values())), **changes)


def _to_ours(s):
    """RotorPy's state [x, v, q (qv, q0), w, wind, omega] -> ours [x, v, q (q0, qv), w, omega]."""
    return np.concatenate([s[0:6], s[[9, 6, 7, 8]], s[10:13], s[16:]])


def _to_rotorpy(s, wind):
    return np.concatenate([s[0:6], s[[7, 8, 9, 6]], s[10:13], wind, s[13:]])


def _blockwise(a, b):
    """max |a - b| / max |b| over each block of the state (over time too), the largest."""
    out = {}
    for k, (i, j) in BLOCKS.items():
        scale = np.abs(b[i:j]).max()
        out[k] = np.abs(a[i:j] - b[i:j]).max() / scale if scale > 0 else np.abs(a[i:j]).max()
    return max(out.values()), out


def _random_state(rng, n_rotors=4):
    q = rng.normal(size=4)
    return pack(rng.normal(size=3), 3 * rng.normal(size=3), q / np.linalg.norm(q),
                5 * rng.normal(size=3), rng.uniform(500, 2500, n_rotors))


# -- the parameters -----------------------------------------------------------------------

def test_crazyflie_is_rotorpys(rotorpy):
    cf = vehicle("crazyflie")
    assert (cf.mass, cf.k_eta, cf.k_m, cf.k_d, cf.k_z, cf.k_flap, cf.tau_m) == (
        CF["mass"], CF["k_eta"], CF["k_m"], CF["k_d"], CF["k_z"], CF["k_flap"], CF["tau_m"])
    assert (cf.omega_min, cf.omega_max) == (CF["rotor_speed_min"], CF["rotor_speed_max"])
    assert np.array_equal(np.diag(cf.inertia), [CF["Ixx"], CF["Iyy"], CF["Izz"]])
    assert np.array_equal(cf.c_d, [CF["c_Dx"], CF["c_Dy"], CF["c_Dz"]])
    assert np.array_equal(cf.directions, CF["rotor_directions"])
    arms = np.array(list(CF["rotor_pos"].values()))
    assert np.allclose(cf.arms, arms, rtol=1e-11, atol=0)
    # sqrt(m g / (4 k_eta)); RotorPy's default initial state writes it 1788.53 rad/s
    assert cf.hover_speed() == pytest.approx(1788.5505426, rel=1e-10)
    assert cf.hover_speed() == pytest.approx(1788.53, rel=2e-5)


def test_thesis_vehicle(rotorpy):
    th = vehicle("thesis")
    assert th.mass == 0.75 and np.array_equal(np.diag(th.inertia), [0.0820, 0.0845, 0.1377])
    assert (th.k_eta, th.k_m, th.tau_m, th.omega_max) == (HB["k_eta"], HB["k_m"], HB["tau_m"],
                                                          HB["rotor_speed_max"])
    # full speed: 50 N, thrust-to-weight 4 with a 0.5 kg payload share
    assert 4 * th.k_eta * th.omega_max**2 / ((0.75 + 0.5) * 9.81) == pytest.approx(4.09, abs=0.01)


def test_allocation_is_rotorpys(rotorpy):
    for params, name in ((CF, "crazyflie"), (HB, "thesis")):
        ref = rotorpy_mr.Multirotor(params)
        A = _ours(params, name).allocation()
        assert np.allclose(A, ref.f_to_TM, rtol=1e-15, atol=1e-18)


def test_plus_layout_moments():
    arms, dirs = rotor_layout.plus_layout(0.2)
    A = rotor_layout.allocation(arms, dirs, 1e-6, 2e-8)
    # rotor 1 on +x: pitch -0.2 N m per N; rotor 4 on +y: roll +0.2; yaw 0.02 m alternating
    assert np.allclose(A, [[1, 1, 1, 1], [0, -0.2, 0, 0.2], [-0.2, 0, 0.2, 0],
                           [0.02, -0.02, 0.02, -0.02]], atol=1e-15)


# -- open loop against RotorPy --------------------------------------------------------------

def _rotorpy_params(**changes):
    p = dict(CF)
    p.update(changes)
    return p


@pytest.mark.parametrize("aero", [False, True])
@pytest.mark.parametrize("case", ["crazyflie", "hummingbird", "flapping+products"])
def test_right_hand_side_matches_rotorpy(aero, case, rotorpy):
    """Both right-hand sides at the same 50 random states, commands and winds."""
    if case == "crazyflie":
        params, ours = CF, _ours(CF)
    elif case == "hummingbird":   # the thesis vehicle's rotors, on the Hummingbird's body
        params = HB
        ours = _ours(HB, "thesis", mass=HB["mass"], inertia=[HB["Ixx"], HB["Iyy"], HB["Izz"]])
    else:                          # a flapping moment and products of inertia
        params = _rotorpy_params(k_flap=3e-9, Ixy=1e-6, Ixz=-2e-6, Iyz=5e-7)
        J = np.array([[CF["Ixx"], 1e-6, -2e-6], [1e-6, CF["Iyy"], 5e-7], [-2e-6, 5e-7, CF["Izz"]]])
        ours = _ours(CF, k_flap=3e-9, inertia=J)
    ref = rotorpy_mr.Multirotor(params, aero=aero)
    f = OpenLoop(ours, aero)
    rng = np.random.default_rng(21)
    worst = 0.0
    for _ in range(50):
        s = _random_state(rng)
        wind = 2 * rng.normal(size=3)
        cmd = rng.uniform(0, params["rotor_speed_max"], 4)
        a = f(0.0, s, cmd, wind)
        b = _to_ours(ref._s_dot_fn(0.0, _to_rotorpy(s, wind), cmd))
        worst = max(worst, _blockwise(a, b)[0])
    assert worst < 1e-12


def _hover(t, wh):
    return np.full(4, wh)


def _step(t, wh):   # rotor 1 steps by +10 rad/s at t = 1 s
    c = np.full(4, wh)
    c[0] += 10.0 * (t >= 1.0)
    return c


def _sine(t, wh):   # +-50 rad/s at 2 Hz on all four, phases 0.5 rad apart
    return wh + 50.0 * np.sin(4.0 * np.pi * t + np.array([0.0, 0.5, 1.0, 1.5]))


COMMANDS = {"hover": (_hover, [0.0, 5.0]), "step": (_step, [0.0, 1.0, 5.0]),
            "sine": (_sine, [0.0, 5.0])}


def _integrate(f, s0, breaks):
    """DOP853 at rtol 1e-10 over [0, 5] s, restarted at the command's discontinuities, sampled
    every 10 ms."""
    ys = []
    for t0, t1 in zip(breaks[:-1], breaks[1:]):
        t_eval = np.linspace(t0, t1, int(round((t1 - t0) * 100)) + 1)
        sol = solve_ivp(f, (t0, t1), s0, method="DOP853", rtol=1e-10, atol=1e-12,
                        t_eval=t_eval, max_step=0.01)
        assert sol.success
        ys.append(sol.y if not ys else sol.y[:, 1:])
        s0 = sol.y[:, -1]
    return np.hstack(ys)


@pytest.mark.parametrize("aero", [False, True])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_open_loop_trajectories_match_rotorpy(command, aero, rotorpy):
    """The same rotor-speed commands for 5 s, from hover at rest; with aero on, in a constant
    wind (1, -0.5, 0.2) m/s so that the drag acts. Tolerance 1e-6 relative to each block's
    largest value; what is measured (< 1e-8) is the integrator's own: the two right-hand sides
    differ in rounding only, which moves DOP853's step sizes, whose errors are ~rtol."""
    cf = _ours(CF)
    wh = cf.hover_speed()
    u, breaks = COMMANDS[command]
    wind = np.array([1.0, -0.5, 0.2]) if aero else np.zeros(3)
    ours, ref = OpenLoop(cf, aero), rotorpy_mr.Multirotor(CF, aero=aero)
    s0 = pack(omega=np.full(4, wh))
    a = _integrate(lambda t, s: ours(t, s, u(t, wh), wind), s0, breaks)
    b = _integrate(lambda t, s: ref._s_dot_fn(t, s, u(t, wh)), _to_rotorpy(s0, wind), breaks)
    b = _to_ours(b)
    worst, _ = _blockwise(a, b)
    assert worst < 1e-6
    if command != "hover" or aero:    # the runs go somewhere
        assert np.abs(b[0:3]).max() > 1.0


def test_rotorpys_own_stepping_agrees_to_its_tolerance(rotorpy):
    """RotorPy's Multirotor.step, as its simulator calls it (a 10 ms step of solve_ivp RK45 at
    scipy's default rtol 1e-3, the command held, q renormalised), against our right-hand side
    integrated tightly with the same held commands: within 1e-3 relative (measured 3.2e-4,
    in the body rates: RotorPy's integrator error, which is why the comparisons above use
    one integrator for both). Its motor noise (100 rad/s for the Crazyflie) is turned off."""
    cf = _ours(CF)
    wh = cf.hover_speed()
    wind = np.array([1.0, -0.5, 0.2])
    ref, ours = rotorpy_mr.Multirotor(CF, aero=True), OpenLoop(cf, aero=True)
    ref.motor_noise = 0.0
    st = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
          "w": np.zeros(3), "wind": wind, "rotor_speeds": np.full(4, wh)}
    s = pack(omega=np.full(4, wh))
    a, b = [], []
    for k in range(500):
        c = _sine(k * 0.01, wh)
        st = ref.step(st, {"cmd_motor_speeds": c}, 0.01)
        s = solve_ivp(lambda t, y: ours(t, y, c, wind), (0, 0.01), s, method="DOP853",
                      rtol=1e-10, atol=1e-12).y[:, -1]
        a.append(s)
        b.append(np.concatenate([st["x"], st["v"], st["q"][[3, 0, 1, 2]], st["w"],
                                 st["rotor_speeds"]]))
    worst, _ = _blockwise(np.array(a).T, np.array(b).T)
    assert 1e-5 < worst < 1e-3


# -- motors and mixer -----------------------------------------------------------------------

def test_motor_lag_closed_form():
    """omega(t) = c + (omega_0 - c) exp(-t / tau_m), the command clipped to omega_max."""
    cf = vehicle("crazyflie")
    f = OpenLoop(cf, aero=False)
    s0 = pack(omega=[1000.0, 1000.0, 1000.0, 1000.0])
    cmd = np.array([1500.0, 500.0, 3000.0, 1000.0])   # 3000 is above 2500: clipped
    t = np.linspace(0, 0.03, 31)
    sol = solve_ivp(lambda t, s: f(t, s, cmd), (0, 0.03), s0, method="DOP853", rtol=1e-12,
                    atol=1e-9, t_eval=t)
    c = np.minimum(cmd, 2500.0)
    expect = c[:, None] + (1000.0 - c[:, None]) * np.exp(-t / cf.tau_m)
    assert np.allclose(sol.y[13:], expect, rtol=1e-10, atol=0)


def _mix(v, T, M):
    out = np.empty(v.n_rotors)
    code = rot.mix(T, np.asarray(M, dtype=float), v.mixer(), v.k_eta, v.omega_min,
                   v.omega_max, out)
    return out, code, v.allocation() @ (v.k_eta * out**2)


@pytest.mark.parametrize("name", list(VEHICLES))
def test_mixer_inverts_allocation_below_saturation(name):
    v = vehicle(name)
    rng = np.random.default_rng(4)
    Th = v.mass * 9.81
    lever = np.abs(v.arms[:, 0]).max() * v.k_eta * v.hover_speed() ** 2
    for _ in range(200):
        T = Th * rng.uniform(0.5, 1.5)
        M = lever * rng.uniform(-0.3, 0.3, 3) * np.array([1, 1, v.k_m / v.k_eta / 0.03])
        omega, code, TM = _mix(v, T, M)
        assert code == rot.SAT_NONE
        assert np.allclose(TM, [T, *M], rtol=1e-12, atol=1e-12 * Th)


def test_mixer_of_a_hexacopter():
    """Six rotors: the mixer is the pseudo-inverse, still exact below saturation, and the
    same priorities hold above."""
    ang = np.arange(6) * np.pi / 3
    arms = 0.25 * np.column_stack([np.cos(ang), np.sin(ang), np.zeros(6)])
    v = vehicle("thesis", arms=arms, directions=[1, -1, 1, -1, 1, -1])
    T, M = 9.0, np.array([0.3, -0.2, 0.05])
    omega, code, TM = _mix(v, T, M)
    assert code == rot.SAT_NONE and np.allclose(TM, [T, *M], rtol=1e-12, atol=1e-12)
    omega, code, TM = _mix(v, T, np.array([0.3, -0.2, 5.0]))
    assert code == rot.SAT_YAW and np.allclose(TM[:3], [T, 0.3, -0.2], rtol=1e-12)


def test_mixer_matches_rotorpys_ctbm(rotorpy):
    """RotorPy's cmd_ctbm abstraction mixes with the inverse allocation, no saturation."""
    ref = rotorpy_mr.Multirotor(CF, control_abstraction="cmd_ctbm")
    v = _ours(CF)
    T, M = 0.35, np.array([2e-5, -1e-5, 3e-7])
    omega, code, _ = _mix(v, T, M)
    assert code == rot.SAT_NONE
    expect = ref.get_cmd_motor_speeds(None, {"cmd_thrust": T, "cmd_moment": M})
    assert np.allclose(omega, expect, rtol=1e-13)


def test_mixer_saturation_policy():
    v = vehicle("crazyflie")
    fmax = v.k_eta * v.omega_max**2
    Th = v.mass * 9.81
    # 1. yaw beyond the rotors' range: T, roll, pitch kept exactly, yaw reduced, same sign
    M = np.array([1e-4, -5e-5, 2e-2])
    omega, code, TM = _mix(v, Th, M)
    assert code == rot.SAT_YAW
    assert np.allclose(TM[:3], [Th, *M[:2]], rtol=1e-12, atol=1e-18)
    assert 0 < TM[3] < M[2]
    assert np.isclose(omega.max(), v.omega_max) or np.isclose(omega.min(), v.omega_min)
    # 2. roll and pitch beyond: T kept, (M_x, M_y) scaled together; rotor 4 is then at full
    # speed and this yaw would need it faster: none left
    M = np.array([1.5e-2, 5e-3, -1e-3])
    omega, code, TM = _mix(v, Th, M)
    assert code == rot.SAT_ROLL_PITCH
    assert TM[0] == pytest.approx(Th, rel=1e-12)
    assert TM[1] / TM[2] == pytest.approx(3.0, rel=1e-10) and 0 < TM[1] < M[0]
    assert np.isclose(omega[3], v.omega_max, rtol=1e-12)
    assert abs(TM[3]) < 1e-15
    # 3. thrust beyond: clipped to n f_max, nothing left for the moments
    omega, code, TM = _mix(v, 2.0, np.array([1e-4, 1e-4, 1e-6]))
    assert code == rot.SAT_THRUST
    assert np.allclose(omega, v.omega_max) and TM[0] == pytest.approx(4 * fmax, rel=1e-12)
    omega, code, _ = _mix(v, -1.0, np.zeros(3))
    assert code == rot.SAT_THRUST and np.array_equal(omega, np.zeros(4))


def test_hover_is_an_equilibrium():
    v = vehicle("thesis")
    f = OpenLoop(v, aero=True)
    s = pack(omega=np.full(4, v.hover_speed()))
    assert np.abs(f(0.0, s, s[13:])).max() < 1e-12


def test_wind_of_disturbances_acts_through_the_drag():
    """disturbances.py's wind (a constant 3 m/s plus a 1-cos gust, at its peak 2 m/s across)
    on a Crazyflie hovering level at rest: the airspeed is -w, so the rotors' drag is
    4 omega_h diag(k_d, k_d, k_z) w and the frame's |w| C_D w; the arms sum to zero, so no
    moment."""
    from cooplift import disturbances as dist
    v = vehicle("crazyflie")
    d = dist.pack(1, wind_mean=(3.0, 0.0, 0.0), gust=(1.0, 2.0, 0.0, 2.0, 0.0))
    w = np.array(dist.wind(2.0, d, 1))
    assert np.allclose(w, [3.0, 2.0, 0.0], rtol=1e-15)
    wh = v.hover_speed()
    s = pack(omega=np.full(4, wh))
    rates = OpenLoop(v, aero=True)(2.0, s, s[13:], w)
    expect = (4 * wh * np.array([v.k_d, v.k_d, v.k_z]) * w + np.linalg.norm(w) * v.c_d * w) / v.mass
    assert np.allclose(rates[3:6], expect, rtol=1e-12, atol=1e-12)
    assert np.abs(rates[10:13]).max() < 1e-9 and rates[3] > 2.5   # 2.54 m/s^2 downwind
    assert np.array_equal(OpenLoop(v, aero=False)(2.0, s, s[13:], w)[3:6], np.zeros(3))


# -- bad input ------------------------------------------------------------------------------

@pytest.mark.parametrize("changes, field", [
    ({"k_m": 0.0}, "rank 3 < 4"),                                       # no yaw authority
    ({"arms": [[0.1, 0, 0], [-0.1, 0, 0], [0.2, 0, 0], [-0.2, 0, 0]]}, "rank 3 < 4"),  # no roll
    ({"k_eta": -2.3e-8}, "k_eta"), ({"k_d": -1.0}, "k_d"), ({"k_m": -1e-10}, "k_m"),
    ({"tau_m": 0.0}, "tau_m"), ({"tau_m": -0.01}, "tau_m"), ({"mass": 0.0}, "mass"),
    ({"c_d": [0.1, -0.1, 0.1]}, "c_d"), ({"omega_max": 0.0}, "omega_max"),
    ({"directions": [1, 1, 0, -1]}, "directions"), ({"inertia": [1, -1, 1]}, "inertia"),
    ({"colour": "red"}, "colour"),
])
def test_bad_vehicle_is_a_one_line_error(changes, field):
    with pytest.raises(ValueError) as e:
        vehicle("crazyflie", **changes)
    assert field in str(e.value) and "\n" not in str(e.value)


def test_unknown_vehicle():
    with pytest.raises(ValueError, match="unknown name 'hummingbird'; known: crazyflie, thesis"):
        vehicle("hummingbird")


@pytest.mark.parametrize("make, field", [
    (lambda: sensors.Imu(sensors.ImuParams(rate=2000.0), dt=1e-3), "imu.rate"),
    (lambda: sensors.Mocap(rate=1001.0, dt=1e-3), "mocap.rate"),
    (lambda: sensors.ForceSensor(rate=0.0), "force_sensor.rate"),
    (lambda: sensors.ForceSensor(cutoff=-1.0), "force_sensor.cutoff"),
    (lambda: sensors.Mocap(latency=-0.01), "mocap.latency"),
    (lambda: sensors.Imu(sensors.ImuParams(gyro_noise=-1.0)), "imu.gyro_noise"),
])
def test_bad_sensor_is_a_one_line_error(make, field):
    with pytest.raises(ValueError) as e:
        make()
    assert str(e.value).startswith(field) and "\n" not in str(e.value)


# -- sensors --------------------------------------------------------------------------------

def _imu_run(params, n, seed):
    """n samples of an IMU at rest, level, at its own rate: (accel (n, 3), gyro (n, 3))."""
    imu = sensors.Imu(params, dt=1.0 / params.rate, seed=seed)
    a = np.array([0.0, 0.0, -9.81])        # free fall: the accelerometer's truth is zero
    out = [imu.update(k / params.rate, np.eye(3), a, np.zeros(3)) for k in range(n)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def _slope(tau, sigma):
    return np.polyfit(np.log(tau), np.log(sigma), 1)[0]


def test_imu_white_noise_statistics():
    """Mean = the bias, variance = N^2 rate, Allan deviation N / sqrt(tau) (slope -1/2)."""
    p = sensors.ImuParams(rate=200.0, accel_noise=0.02, gyro_noise=0.004,
                          accel_bias=(0.1, -0.2, 0.3), gyro_bias=(0.01, 0.0, -0.01))
    n = 100_000
    acc, gyr = _imu_run(p, n, seed=1)
    for y, N, b in ((acc, p.accel_noise, p.accel_bias), (gyr, p.gyro_noise, p.gyro_bias)):
        sd = N * np.sqrt(p.rate)
        assert np.all(np.abs(y.mean(axis=0) - b) < 4 * sd / np.sqrt(n))
        assert np.allclose(y.var(axis=0) / sd**2, 1.0, atol=4 * np.sqrt(2.0 / n))
        tau, sigma = sensors.allan_deviation(y[:, 0], p.rate, [2, 5, 10, 20, 50, 100, 200])
        assert _slope(tau, sigma) == pytest.approx(-0.5, abs=0.03)
        assert np.allclose(sigma * np.sqrt(tau) / N, 1.0, atol=0.1)


def test_imu_bias_random_walk_statistics():
    """Allan deviation K sqrt(tau / 3) (slope +1/2); the bias's variance grows as K^2 t."""
    p = sensors.ImuParams(rate=100.0, accel_random_walk=0.001, gyro_random_walk=2e-4)
    acc, gyr = _imu_run(p, 100_000, seed=2)
    for y, K in ((acc, p.accel_random_walk), (gyr, p.gyro_random_walk)):
        tau, sigma = sensors.allan_deviation(y.mean(axis=1) * np.sqrt(3),  # 3 axes averaged
                                             p.rate, [50, 100, 200, 500, 1000, 2000])
        assert _slope(tau, sigma) == pytest.approx(0.5, abs=0.1)
        assert np.allclose(sigma / (K * np.sqrt(tau / 3)), 1.0, atol=0.25)
    # across 500 independent runs of 2 s, the bias after 199 steps: var = K^2 1.99 s
    imu = [sensors.Imu(sensors.ImuParams(rate=100.0, gyro_random_walk=0.01), seed=s)
           for s in range(500)]
    for k in range(200):
        last = [i.update(k / 100.0, np.eye(3), np.zeros(3), np.zeros(3)) for i in imu]
    b = np.array([o[1] for o in last])
    assert b.var() / (0.01**2 * 1.99) == pytest.approx(1.0, abs=0.15)


def test_sensors_same_seed_same_bits():
    p = sensors.ImuParams(rate=500.0, accel_noise=0.02, accel_random_walk=1e-3,
                          gyro_noise=1e-3, gyro_random_walk=1e-4)
    a1, g1 = _imu_run(p, 1000, seed=7)
    a2, g2 = _imu_run(p, 1000, seed=7)
    a3, _ = _imu_run(p, 1000, seed=8)
    assert np.array_equal(a1, a2) and np.array_equal(g1, g2) and not np.array_equal(a1, a3)
    runs = []
    for _ in range(2):
        m = sensors.Mocap(rate=100.0, position_std=1e-3, attitude_std=1e-3, seed=3)
        f = sensors.ForceSensor(rate=500.0, std=0.1, cutoff=30.0, seed=3)
        runs.append([np.concatenate([m.update(k * 0.002, np.ones(3), np.eye(3))[0],
                                     f.update(k * 0.002, np.ones(3))]) for k in range(500)])
    assert np.array_equal(runs[0], runs[1])


def test_imu_samples_at_its_rate():
    """A 100 Hz IMU on a 1 kHz plant: a new sample every 10th step, held between; the
    accelerometer reads R^T (a - g) (a level hover: +g on body z)."""
    imu = sensors.Imu(sensors.ImuParams(rate=100.0, accel_noise=0.1), dt=1e-3, seed=0)
    out = np.array([imu.update(k * 1e-3, np.eye(3), np.zeros(3), np.zeros(3))[0]
                    for k in range(100)])
    changes = np.flatnonzero(np.any(np.diff(out, axis=0) != 0, axis=1)) + 1
    assert np.array_equal(changes, np.arange(10, 100, 10))
    clean = sensors.Imu(sensors.ImuParams(rate=100.0), seed=0)
    R = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])   # rolled 90 deg
    acc, gyro = clean.update(0.0, R, np.zeros(3), np.array([0.1, 0.2, 0.3]))
    assert np.allclose(acc, [0.0, 9.81, 0.0]) and np.array_equal(gyro, [0.1, 0.2, 0.3])


def test_mocap_latency_and_noise():
    """Sampled at 100 Hz on a 1 kHz plant, released 25 ms later: at t the output is the truth
    of the last sample time <= t - 25 ms."""
    m = sensors.Mocap(rate=100.0, latency=0.025, dt=1e-3, seed=0)
    truth = lambda t: np.array([t, 2 * t, 0.0])   # noqa: E731
    out = [m.update(k * 1e-3, truth(k * 1e-3), np.eye(3)) for k in range(200)]
    assert all(o is None for o in out[:25])
    for k in range(25, 200):
        t_sample = np.floor((k - 25) / 10 + 1e-9) * 0.01
        assert np.allclose(out[k][0], truth(t_sample), atol=1e-12)
    noisy = sensors.Mocap(rate=100.0, position_std=2e-3, attitude_std=0.01, seed=1)
    xs, phis = [], []
    for k in range(20000):
        x, R = noisy.update(k * 0.01, np.zeros(3), np.eye(3))
        xs.append(x)
        phis.append([R[2, 1], R[0, 2], R[1, 0]])   # vee(R) ~ phi for small phi
    assert np.allclose(np.std(xs, axis=0) / 2e-3, 1.0, atol=0.03)
    assert np.allclose(np.std(phis, axis=0) / 0.01, 1.0, atol=0.03)


def test_force_sensor_low_pass():
    """Noise-free step: y_k = 1 - (1 - alpha)^k, alpha = 1 - exp(-2 pi f_c / rate) (the
    continuous filter's step response at the samples); white input noise std s leaves
    s^2 alpha / (2 - alpha) after the filter."""
    f = sensors.ForceSensor(rate=1000.0, cutoff=20.0, dt=1e-3, seed=0)
    f.update(0.0, np.zeros(3))
    y = np.array([f.update(k * 1e-3, [1.0, -2.0, 0.5]) for k in range(1, 200)])
    t = np.arange(1, 200) * 1e-3
    step = 1.0 - np.exp(-2 * np.pi * 20.0 * t)
    assert np.allclose(y, step[:, None] * [1.0, -2.0, 0.5], rtol=1e-12, atol=1e-15)
    noisy = sensors.ForceSensor(rate=1000.0, std=0.5, cutoff=20.0, seed=1)
    y = np.array([noisy.update(k * 1e-3, np.zeros(3)) for k in range(100_000)])[1000:]
    a = noisy.alpha
    assert np.allclose(y.var(axis=0) / (0.25 * a / (2 - a)), 1.0, atol=0.08)
