"""Aerial manipulators on their full dynamics (6.41): the plant under rotor forces and joint
torques (models/arm_dynamics.py), the inner loop that tracks the kinematic law's references
(control/manipulator_dynamic.py), examples/6.4.2-dynamic and 6.4.3-dynamic."""

import numpy as np
import pytest

import cooplift as cl
from cooplift.models import arm_dynamics as ad
from cooplift.models import arm_statics
from cooplift.models import manipulator as am
from cooplift.loading import read_document
from cooplift.schema import ScenarioError

from _support import claims_not_holding

G = 9.81
P = am.ManipulatorParams(joint_axes=am.AXES_BOTH_MINUS_X).to_array()
Q_LEVEL = np.array([0.05, -0.35, 0.7, 0.0, 0.0, 0.0, 0.0, -np.pi / 2])   # 6.4.2-dynamic, agent 1


def _plant(u, f=(0.0, 0.0, 0.0)):
    """The compiled plant's rates y = (q, q') -> (q', q'') under inputs u, contact force f."""
    P2, sig, dydt = P.reshape(1, -1), np.zeros(6), np.zeros(16)

    def rhs(y):
        ad.rates(P2, 0, y, 0, f, u, 0, 1e6, 1e6, dydt, sig, 0)
        return dydt.copy()
    return rhs


def _rk4(rhs, y, dt, n):
    for _ in range(n):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * dt * k1)
        k3 = rhs(y + 0.5 * dt * k2)
        k4 = rhs(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def test_energy_is_conserved_without_inputs_or_contact():
    """Zero rotor forces and joint torques, no contact: K + U (6.30), (6.40) is a constant of
    (6.41); RK4 at 1 ms over 1 s of tumbling free fall keeps it to 1e-9 relative."""
    q_dot = np.array([0.3, -0.2, 0.5, 1.0, -0.7, 0.4, 2.0, -1.5])
    y = np.concatenate([Q_LEVEL + [0, 0, 0, 0.2, 0.1, 0.3, 0.4, 0.2], q_dot])
    E0 = ad.energy(y[:8], y[8:], P)
    E = [ad.energy(*np.split(y := _rk4(_plant(np.zeros(6)), y, 1e-3, 100), 2), P)
         for _ in range(10)]
    assert abs(np.max(np.abs(np.array(E) - E0))) / abs(E0) < 1e-9
    assert np.linalg.norm(y[8:] - q_dot) > 1.0   # it did tumble: a test that can fail


def test_gravity_compensating_inputs_hover():
    """With the base level, Xi f_u = G(q) has the closed-form solution: total thrust
    (m_b + m_1 + m_2) g, joint 1 and joint 2 each holding link 2's weight at l_2 / 2 (link 1
    hangs straight down, link 2 horizontal); under it the plant stays put for 5 s."""
    u = ad.static_inputs(Q_LEVEL, P)
    assert u[:4].sum() == pytest.approx(6.0 * G, rel=1e-12)
    assert np.abs(u[4:]) == pytest.approx([0.5 * G * 0.1] * 2, rel=1e-12)
    y = _rk4(_plant(u), np.concatenate([Q_LEVEL, np.zeros(8)]), 2e-3, 2500)
    assert np.abs(y[:8] - Q_LEVEL).max() < 1e-9
    assert np.abs(y[8:]).max() < 1e-9


def test_the_schemas_plain_hover_torques_are_the_compiled_statics_joint_torques():
    """models/arm_statics.py's joint torques (plain numpy, for the schema's start check) equal
    those of the compiled least-squares statics (static_inputs: G + J_a^T f through the
    kinematics) to 1e-12 relative, at random configurations and pulls, for the thesis's three
    axis choices, a joint offset and unequal links."""
    rng = np.random.default_rng(3)
    for axes in (am.AXES_BOTH_X, am.AXES_X_THEN_Y, am.AXES_BOTH_MINUS_X):
        arm = am.ManipulatorParams(joint_axes=axes, m_links=(0.4, 0.7), l_links=(0.25, 0.15),
                                   p_c1=tuple(rng.uniform(-0.05, 0.05, 3)))
        for _ in range(5):
            q, pull = rng.uniform(-1.2, 1.2, 8), rng.uniform(0.0, 5.0)
            tau = ad.static_inputs(q, arm.to_array(), (0.0, 0.0, pull))[4:6]
            assert np.abs(tau).max() > 0.05     # a configuration that loads the joints
            np.testing.assert_allclose(arm_statics.hover_joint_torques(q, arm, pull), tau,
                                       rtol=0.0, atol=1e-12 * np.abs(tau).max())
    assert arm_statics.weight(arm) == pytest.approx((5.0 + 0.4 + 0.7) * 9.81, rel=1e-15)


@pytest.fixture(scope="module")
def dynamic_642():
    return cl.simulate(cl.load_scenario("examples/6.4.2-dynamic"))


def test_dynamic_642_meets_the_thesis_claims(dynamic_642):
    """6.4.2's claims (estimates summing to the payload mass, contact forces [0, +/-2, M_hat_i g],
    velocity v_d), with the thesis's tolerances, on the full dynamics."""
    r = dynamic_642
    assert r.ok
    assert not claims_not_holding(r.summary()["claims"])
    assert r["M_hat"][-1].sum() == pytest.approx(0.5, abs=1e-6)
    assert np.allclose(r["f"][-1], [[0.0, 2.0, 0.25 * G], [0.0, -2.0, 0.25 * G]], atol=1e-3)
    assert np.allclose(r["v_c"][-1], [0.2, 0.0, 0.0], atol=1e-4)   # the claims' tolerance
    # in the steady state the thrust carries the arm, the payload's share and the 2 N squeeze
    # (the base rolls to lean on it): |T| = |(0, 2, (6 + 0.25) g)|
    T = r["rotor_forces"][-1].sum(axis=1)
    assert T == pytest.approx([np.hypot(6.25 * G, 2.0)] * 2, rel=1e-5)
    assert np.abs(r["euler"][-1, :, 0]) == pytest.approx([np.arctan2(2.0, 6.25 * G)] * 2, rel=1e-3)
    assert np.abs(r["joint_torques"]).max() <= 5.0 + 1e-12


def test_tracking_error_falls_as_the_inner_loop_gains_grow():
    """4 s of 6.4.2-dynamic against the same law at the kinematic level (q' commanded): the
    largest end-effector distance between the two falls as every bandwidth is scaled up."""
    base = {"simulation.t_final": 4.0}
    kin = cl.simulate(cl.load_scenario("examples/6.4.2-dynamic",
                                       {**base, "manipulator.level": "kinematic"}))
    errors = []
    for s in (0.5, 1.0, 1.5):
        d = cl.simulate(cl.load_scenario("examples/6.4.2-dynamic", {
            **base, "manipulator.dynamic.bandwidth": 3.0 * s,
            "manipulator.dynamic.attitude_bandwidth": 12.0 * s,
            "manipulator.dynamic.joint_bandwidth": 40.0 * s}))
        assert d.ok
        errors.append(np.linalg.norm(d["x"] - kin["x"], axis=-1).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.6 * errors[0]


def test_mismatched_model_still_converges_with_a_larger_transient(dynamic_642):
    """Controller's link masses 30 % heavy and contact feed-forward 30 % high: the force
    feedback of (6.52) and the estimate (6.46) still bring the claims; the transient grows."""
    r = cl.simulate(cl.load_scenario("examples/6.4.2-dynamic", {
        "manipulator.dynamic.mass_error": 0.3, "manipulator.dynamic.payload_error": 0.3}))
    assert r.ok
    assert r["M_hat"][-1].sum() == pytest.approx(0.5, abs=1e-3)
    q_ref, q_ref0 = r.state("q_ref"), dynamic_642.state("q_ref")
    err = np.abs(r["q"][:, :, 2] - q_ref[:, :, 2]).max()
    err0 = np.abs(dynamic_642["q"][:, :, 2] - q_ref0[:, :, 2]).max()
    assert err > err0


def test_joints_redundancy_at_the_kinematic_level_realizes_the_law():
    """Redundancy "joints" at the kinematic level: q_i' moves x_c, y_c (at v^d), eta_1 and
    eta_2 only, and the end effector's velocity J_a(q) q' (6.24) is the law's x_i' (6.52)."""
    r = cl.simulate(cl.load_scenario("examples/6.4.2-dynamic", {
        "manipulator.level": "kinematic", "simulation.t_final": 1.0}))
    assert r.ok
    q, qd = r["q"], r["q_rate"]
    assert np.abs(qd[:, :, 1]).max() == 0.0 and np.abs(qd[:, :, 2:6]).max() == 0.0
    assert np.abs(qd[:, :, 6:]).max() > 0.1   # the joints do move
    v = np.array([[am.ee_jacobian(q[k, i], P) @ qd[k, i] for i in range(2)]
                  for k in range(0, len(r.t), 10)])
    assert np.abs(v - r["v"][::10]).max() < 1e-12
    law = 0.02 * (r["f_d"] - r["f"]) + r["v_d"][:, None, 0]
    assert np.abs(law - r["v"]).max() < 1e-12


def test_default_level_is_kinematic():
    sc = cl.load_scenario("thesis/6.4.2")
    assert sc.manipulator.level == "kinematic"
    assert cl.simulate(sc).layout.agent[0].name == "q" and len(cl.simulate(sc).layout.agent) == 1


@pytest.mark.parametrize("override,message", [
    ({"manipulator.dynamic.torque_limit": 0.3},
     # joint 1 holds link 2 (0.5 kg at 0.1 m) and the payload's share (0.25 kg at 0.2 m)
     rf"manipulator.dynamic.torque_limit: 0.3 N m is below the {0.5 * G * 0.1 + 0.25 * G * 0.2:.3f}"
     r" N m joint 1 of agent 1 needs at hover"),
    ({"manipulator.dynamic.rotor_thrust_limit": 10.0},
     rf"manipulator.dynamic.rotor_thrust_limit: 4 x 10 N is below the {6.25 * G:.4g} N hover"),
    ({"manipulator.dynamic.joint_limits": [[-1.0, 1.0], [-1.0, 1.0]]},
     r"agents.0.q0: eta_2 = -1.571 rad is outside manipulator.dynamic.joint_limits"),
    ({"manipulator.dynamic.bandwidth": 0.0}, r"manipulator.dynamic.bandwidth"),
    ({"manipulator.dynamic.attitude_bandwidth": -1.0}, r"manipulator.dynamic.attitude_bandwidth"),
    ({"manipulator.redundancy": "phi"}, r"manipulator.redundancy: at the dynamic level"),
])
def test_bad_dynamic_input_gets_one_line_naming_the_field(override, message):
    with pytest.raises(ScenarioError, match=message) as e:
        cl.load_scenario("examples/6.4.2-dynamic", override)
    assert "\n" not in str(e.value)


def test_a_manipulator_without_its_initial_configuration_is_refused_by_name():
    """The dynamic level's start checks read q0: an agent without one is the q0 check's
    one line, not a traceback (found by tests/test_fuzz.py's sample)."""
    doc, _ = read_document("examples/6.4.2-dynamic")
    del doc["agents"][0]["q0"]
    with pytest.raises(ScenarioError, match=r"agents.0.q0: required for aerial manipulators"):
        cl.from_dict(doc, "s.toml")
