"""Rotors in the closed loop (issue 21: [agent.rotors], plant.rotor_layer): the mixer, the
motor lag and the rotors' wrench against independent references (the allocation matrix, the
closed form of a first-order step, the open-loop vehicle of models/vehicle.py, 4.2.5 without
rotors), and the schema's one-line errors. Without rotors every scenario is as before, bit
for bit: tests/test_reference.py.

Two compiled structures: the PD/Euler one of vehicles/4.2.5-rotors and a geometric/SO(3)
one with aerodynamics and wind (thesis/3.2.3 with rotors)."""

from __future__ import annotations

import numpy as np
import pytest

import cooplift as cl
from cooplift import disturbances as dist
from cooplift import integrate
from cooplift.assembly import build, params, state_layout
from cooplift.geometry import quat_to_R
from cooplift.loading import load_scenario, variant
from cooplift.models import rotor_layout
from cooplift.models import rotors as rot
from cooplift.models.vehicle import OpenLoop, S_OMEGA, S_V, S_W, pack
from cooplift.schema import ScenarioError
from cooplift.signals import AGENT_OFFSET, NS_AGENT
from cooplift.vehicles import vehicle

WIND = [3.0, -2.0, 0.5]


def _agent(S, i, name, size):
    o = i * NS_AGENT + AGENT_OFFSET[name]
    return np.asarray(S[o:o + size])


@pytest.fixture(scope="module")
def pd_loop():
    sc = load_scenario("vehicles/4.2.5-rotors")
    p, y0 = build(sc)
    return sc, p, y0, state_layout(sc)


@pytest.fixture(scope="module")
def geometric_aero():
    """thesis/3.2.3 on the thesis vehicle's rotors with aerodynamics, in a constant wind (the
    agents' quadratic drag of [wind] off: the rotor and frame drag are the drag)."""
    sc = load_scenario("thesis/3.2.3", {"agent.rotors": {"vehicle": "thesis", "aero": True},
                                        "wind": {"mean": WIND, "drag": 0.0,
                                                 "payload_drag": 0.0}})
    p, y0 = build(sc)
    return sc, p, y0, state_layout(sc)


def test_without_rotors_no_rotor_states_no_record():
    sc = load_scenario("thesis/4.2.5")
    p, _ = build(sc)
    assert p.rotors is None and "rotor_speed" not in state_layout(sc).slices()
    assert p._fields[-3:] == ("dynamic", "rotors", "sensed")   # the sensors after the rotors


def test_rotors_start_at_the_mixers_command_and_realize_it(pd_loop):
    """At t = 0 the rotor speeds are the mixer's commands (assembly._start_rotors), and the
    rotors then give the commanded thrust and moment: A mix(T, M) = (T, M) below saturation,
    to rounding. Below saturation: the PD torques scaled down by L = 10 m (0.56 N m)."""
    sc, _, _, layout = pd_loop
    p, y0 = build(variant(sc, {"attitude.length": 10.0}))
    _, S = integrate.evaluate(0.0, y0, p)
    for i in range(p.n):
        assert _agent(S, i, "rotor_sat", 1)[0] == rot.SAT_NONE
        np.testing.assert_array_equal(y0[layout.index("rotor_speed", i)],
                                      _agent(S, i, "rotor_cmd", 4))
        cmd, got = _agent(S, i, "wrench_cmd", 4), _agent(S, i, "wrench", 4)
        assert np.abs(got - cmd).max() <= 1e-12 * np.abs(cmd).max()
        assert abs(cmd[1]) > 0.1   # a real moment, not a hover
        # the thrust along the body axis, by the allocation matrix of the vehicle
        A = vehicle("thesis").allocation()
        np.testing.assert_allclose(A @ (p.rotors.k_eta * _agent(S, i, "rotor_cmd", 4) ** 2),
                                   cmd, rtol=0, atol=1e-12 * np.abs(cmd).max())


def test_rotor_speeds_follow_the_first_order_lag(pd_loop):
    """Input held (integrate.step: the controllers off), so the mixer's command is constant:
    omega(t) = omega_c + (omega(0) - omega_c) exp(-t / tau_m), the closed form of the step."""
    _, p, y0, layout = pd_loop
    T, M = 9.0, (0.2, -0.1, 0.01)
    u = np.tile([T, *M], p.n)
    cmd = np.empty(4)
    code = rot.mix(T, M, p.rotors.mixer, p.rotors.k_eta, p.rotors.omega_min,
                   p.rotors.omega_max, cmd)
    assert code == rot.SAT_NONE
    dt, n = 1e-4, 80   # 8 ms = 1.6 tau_m
    y, status = integrate.step(y0, 0.0, u, n, dt, p, integrate.TABLEAUX["rk4"])
    assert status[0] == 0
    tau = p.rotors.tau_m
    for i in range(p.n):
        w0 = y0[layout.index("rotor_speed", i)]
        want = cmd + (w0 - cmd) * np.exp(-n * dt / tau)
        got = y[layout.index("rotor_speed", i)]
        assert np.abs(got - want).max() <= 1e-9 * np.abs(want).max()
        assert np.abs(got - cmd).max() > 1.0   # still moving: the lag, not its end


def test_425_rotors_converges_to_the_steady_state_of_425():
    """The team on rotors with 5 ms motors ends where 4.2.5 on the same 1000 N/m contacts ends
    (estimates, velocities, forces, angles, deformations, thrusts), and where thesis/4.2.5 on
    its stiffer contacts ends but for the deformations; its rotors at the speeds that carry
    the thrust, unsaturated at the end."""
    thesis = cl.simulate(load_scenario("thesis/4.2.5"))
    plain = cl.simulate(load_scenario("thesis/4.2.5", {"contact.stiffness": 1000.0}))
    rotors = cl.simulate(load_scenario("vehicles/4.2.5-rotors"))
    assert thesis.ok and plain.ok and rotors.ok
    # at 30 s the rotors' run is 5e-6 kg, 4e-5 m/s, 2.6e-4 N, 2e-5 rad, 8e-5 N from the plain
    # one (the saturated start delays it), 10 to 40 times inside the claims' tolerances
    for name, tol in (("M_hat", 1e-5), ("v_c", 1e-4), ("v", 1e-4), ("f", 1e-3),
                      ("euler", 1e-4), ("z", 1e-6), ("thrust", 1e-4)):
        err = np.abs(rotors[name][-1] - plain[name][-1]).max()
        assert err <= tol, (name, err)
        if name != "z":
            err = np.abs(rotors[name][-1] - thesis[name][-1]).max()
            assert err <= tol, ("thesis", name, err)
    sat = rotors["rotor_sat"] > 0
    assert sat[:60].any() and not sat[rotors.t >= 1.0].any()   # the start only
    k_eta = vehicle("thesis").k_eta
    speeds = rotors["rotor_speed"][-1]
    np.testing.assert_allclose(k_eta * (speeds ** 2).sum(axis=1), rotors["thrust"][-1],
                               rtol=1e-3)
    np.testing.assert_allclose(rotors["wrench"][-1], rotors["wrench_cmd"][-1], atol=2e-3)


def test_closed_loop_rates_equal_the_open_loop_vehicle(geometric_aero):
    """The closed loop's agent rates at a state off the trajectory (tilted, turning, moving
    through the wind, rotors at unequal speeds) equal models/vehicle.py's rigid body under the
    same rotor speeds and the mixer's commands, aerodynamics on: v' (less the contact force's
    -f/m, which the open-loop vehicle has not), Omega' and omega' to 1e-12."""
    sc, p, y0, layout = geometric_aero
    rng = np.random.default_rng(7)
    y = y0.copy()
    m = sc.agent.mass
    v = vehicle("thesis")
    assert v.mass == m and np.array_equal(np.diag(v.inertia), sc.agent.inertia)
    ol = OpenLoop(v, aero=True)
    for i in range(p.n):
        q = rng.normal(size=4)
        q = 0.2 * q / np.linalg.norm(q) + np.array([1.0, 0, 0, 0])
        q /= np.linalg.norm(q)
        y[layout.index("R", i)] = quat_to_R(q).ravel()
        y[layout.index("Omega", i)] = rng.normal(size=3)
        y[layout.index("v", i)] += rng.normal(size=3)
        y[layout.index("rotor_speed", i)] = rng.uniform(500.0, 1200.0, 4)
    dydt, S = integrate.evaluate(0.3, y, p)
    for i in range(p.n):
        s = pack(y[layout.index("x", i)], y[layout.index("v", i)], q=_quat(y, layout, i),
                 w=y[layout.index("Omega", i)], omega=y[layout.index("rotor_speed", i)])
        want = ol(0.0, s, _agent(S, i, "rotor_cmd", 4), np.array(WIND))
        f = _agent(S, i, "f", 3)
        for got, ref in ((dydt[layout.index("v", i)] + f / m, want[S_V:S_V + 3]),
                         (dydt[layout.index("Omega", i)], want[S_W:S_W + 3]),
                         (dydt[layout.index("rotor_speed", i)], want[S_OMEGA:S_OMEGA + 4])):
            assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max(), (got, ref)


def _quat(y, layout, i):
    """The unit quaternion of agent i's R (scipy, an independent conversion)."""
    from scipy.spatial.transform import Rotation

    x, yv, z, w = Rotation.from_matrix(y[layout.index("R", i)].reshape(3, 3)).as_quat()
    return (w, x, yv, z)


def test_the_mixer_saturates_and_it_is_counted(pd_loop):
    """At 4.2.5's gains (L = 0.1 m) the PD torques at t = 0 (56 N m) exceed the rotors'
    authority: the mixer keeps the thrust and scales roll and pitch (SAT_ROLL_PITCH), and the
    realized moment is on the commanded one's direction; the run counts the saturated rows."""
    sc, p, y0, _ = pd_loop
    _, S = integrate.evaluate(0.0, y0, p)
    for i in range(p.n):
        assert _agent(S, i, "rotor_sat", 1)[0] == rot.SAT_ROLL_PITCH
        cmd, got = _agent(S, i, "wrench_cmd", 4), _agent(S, i, "wrench", 4)
        assert got[0] == pytest.approx(cmd[0], rel=1e-12)
        a = got[1] / cmd[1]
        assert 0.0 < a < 0.05 and got[2] / cmd[2] == pytest.approx(a, rel=1e-9)
    tr = cl.simulate(variant(sc, {"simulation.t_final": 1.0}))
    counted = tr.saturated_samples()
    assert np.array_equal(counted, (tr["rotor_sat"] > 0).sum(axis=0))
    assert np.all(counted >= 20) and tr.summary()["rotors"]["saturated_samples"] == \
        counted.tolist()


BAD = [
    ({"agent.rotors.k_m": 0.0}, "agent.rotors: vehicle 'thesis': arms/directions/k_m give a "
                                "mixer matrix of rank 3 < 4"),
    ({"agent.rotors.k_eta": -1e-6}, "agent.rotors.k_eta: must be >= 0, got -1e-06"),
    ({"agent.rotors.k_m": -1e-7}, "agent.rotors.k_m: must be >= 0, got -1e-07"),
    ({"agent.rotors.tau_m": 0.0}, "agent.rotors.tau_m: must be > 0, got 0.0"),
    ({"agent.rotors.tau_m": -0.01}, "agent.rotors.tau_m: must be > 0, got -0.01"),
    ({"agent.rotors.arm": 0.0}, "agent.rotors.arm: must be > 0, got 0.0"),
    ({"agent.rotors.omega_max": 600.0}, "agent.rotors.omega_max: 4 rotors at 600 rad/s give "
                                        "8.021 N, not above the 12.26 N"),
    ({"attitude.loop": "ideal"}, "agent.rotors: attitude.loop = 'ideal' commands no moments"),
    ({"agent.rotors.vehicle": "hummingbird"}, "agent.rotors.vehicle: Input should be"),
    ({"agent.rotors.aero": True, "wind": {"drag": 0.05}}, "wind.drag: with agent.rotors.aero"),
]


@pytest.mark.parametrize("change, message", BAD)
def test_bad_rotor_input_is_one_line_naming_the_field(change, message):
    with pytest.raises(ScenarioError) as e:
        load_scenario("vehicles/4.2.5-rotors", change)
    text = str(e.value)
    assert "\n" not in text and message in text, text


def test_aero_replaces_the_agents_quadratic_drag():
    """With the rotors' aerodynamics the wind's default agent drag (0.03 N s^2/m^2) is off:
    the rotor and frame drag are the drag; the payload's stays."""
    sc = load_scenario("vehicles/4.2.5-rotors", {"agent.rotors.aero": True,
                                                 "wind": {"mean": WIND}})
    p = params(sc)   # the parameters alone: no initial state, so no kernel of its own
    rows = [dist.agent_row(p.hooks, i, dist.A_DRAG) for i in range(p.n + 1)]
    assert rows[:p.n] == [0.0] * p.n and rows[p.n] == sc.wind.payload_drag > 0.0


def test_overrides_reach_the_record():
    sc = load_scenario("vehicles/4.2.5-rotors", {"agent.rotors.layout": "+",
                                                 "agent.rotors.arm": 0.2,
                                                 "agent.rotors.tau_m": 0.02,
                                                 "agent.rotors.aero": True})
    r = sc.agent.rotors.vehicle_set()
    np.testing.assert_array_equal(r.arms, rotor_layout.plus_layout(0.2)[0])
    assert r.tau_m == 0.02 and r.k_eta == vehicle("thesis").k_eta


def test_a_dormand_prince_scenario_is_placed_by_its_own_kernel(monkeypatch, pd_loop):
    """vehicles/4.2.5-rotors runs on Dormand-Prince: build() evaluates its start (the rotor
    speeds the mixer commands at t = 0) on that kernel, so that a cold run compiles it alone,
    not the fixed-step kernel too; its evaluation is the fixed-step kernel's, bit for bit."""
    calls = []
    real = integrate.evaluate
    monkeypatch.setattr(integrate, "evaluate",
                        lambda *a, **k: calls.append(k.get("dopri5")) or real(*a, **k))
    sc, p, y0, _ = pd_loop
    _, y0_again = build(sc)
    assert calls and all(calls), calls
    assert np.array_equal(y0_again, y0)
    (f_rk, s_rk), (f_dp, s_dp) = (real(0.0, y0, p, dopri5=k) for k in (False, True))
    assert np.array_equal(f_dp, f_rk) and np.array_equal(s_dp, s_rk, equal_nan=True)
