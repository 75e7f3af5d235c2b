"""What a designer states in a scenario (issue 22, item 4): the printed moment law (5.16)
beside the frame-consistent one, the desired attitude as a full quaternion, per-agent gains,
the known-mass law's lifts (weighted graph edges and (4.16)'s separate consensus gain:
test_graph.py, test_linear.py). docs/payload-attitude.md, docs/scenarios.md."""

import math

import numpy as np
import pytest

import cooplift as cl
from cooplift.control.payload_attitude import (MOMENT_CONSISTENT, MOMENT_PRINTED,
                                               setpoint_wrenches)
from cooplift.geometry import qmul, quat_to_R
from cooplift.schema import ScenarioError


def _tilt(r, t):
    """|q_v^e| in the tilt (x, y) components at time t of a run."""
    k = np.searchsorted(r.t, t)
    return math.hypot(*r["q_v_e"][k, :2])


@pytest.mark.parametrize("moment", [MOMENT_CONSISTENT, MOMENT_PRINTED])
def test_moment_rates_match_finite_differences(moment):
    """w = h' - Omega^ h and w' of setpoint_wrenches, both forms, along a rotation at a
    constant inertial Omega_c (q' = 0.5 [0; Omega] q), by central differences."""
    Om = (0.3, -0.5, 0.7)
    q0 = np.array([0.9, 0.1, -0.3, 0.2])
    q0 /= np.linalg.norm(q0)
    q_d = (math.cos(0.7), 0.0, 0.0, math.sin(0.7))
    R_d = tuple(map(tuple, quat_to_R(np.array(q_d))))
    w_n = np.linalg.norm(Om)
    z = (0.0, 0.0, 0.0)

    def at(t):
        a = 0.5 * w_n * t
        e = (math.cos(a),) + tuple(math.sin(a) * x / w_n for x in Om)
        q = tuple(qmul(e, tuple(q0)))
        _, h_F, h_t, w_F, w_t, _, w1_t = setpoint_wrenches(q, q_d, R_d, Om, z, z, 1.5, 9.81,
                                                           0.8, 2.0, moment)
        return np.array(h_t), np.array(w_t), np.array(w1_t)

    h = 1e-5
    h_t, w_t, w1_t = at(0.3)
    dh = (at(0.3 + h)[0] - at(0.3 - h)[0]) / (2 * h)
    dw = (at(0.3 + h)[1] - at(0.3 - h)[1]) / (2 * h)
    np.testing.assert_allclose(w_t, dh - np.cross(Om, h_t), rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(w1_t, dw, rtol=1e-8, atol=1e-9)


@pytest.fixture(scope="module")
def moment_runs():
    base = cl.load_scenario("thesis/5.5.3-b-stable", {"simulation.t_final": 60.0})
    runs = {m: cl.simulate(cl.variant(base, {"control.payload_attitude.moment": m}))
            for m in ["consistent", "printed"]}
    runs[None] = cl.simulate(base)
    return runs


def test_default_moment_is_the_consistent_one_bit_for_bit(moment_runs):
    a, b = moment_runs[None], moment_runs["consistent"]
    assert np.array_equal(a.states, b.states)


def test_printed_moment_leaves_a_slow_tilt_mode_unstable(moment_runs):
    """The erratum as a run (docs/payload-attitude.md): the printed (5.16) turns the payload
    90 degrees about z as the consistent one does, but its tilt error grows at 0.034 1/s
    (measured 1.3e-4 at 30 s, 3.6e-4 at 60 s), while the consistent one's decays."""
    c, p = moment_runs["consistent"], moment_runs["printed"]
    assert c.ok and p.ok
    rate = math.log(_tilt(p, 59.9) / _tilt(p, 30.0)) / 29.9
    assert rate == pytest.approx(0.034, rel=0.1)
    assert _tilt(c, 59.9) < 1e-8 < 1e-4 < _tilt(p, 30.0)
    # the yaw turn itself is done by both
    assert abs(p["q_v_e"][-1, 2]) < 1e-6 and abs(c["q_v_e"][-1, 2]) < 1e-6


def test_moment_forms_have_different_stability_regions():
    """k_Omega_c over [0.1, 3] on 5.5.3-b-stable: consistent stable up to 1.4787, printed
    nowhere (abscissa +2.05 1/s at 0.1 falling to +0.016 at 1.29, then the fast mode)."""
    base = cl.load_scenario("thesis/5.5.3-b-stable")
    regions = {m: cl.stability_region(cl.variant(base, {"control.payload_attitude.moment": m}),
                                      "control.payload_attitude.k_Omega", 0.1, 3.0, points=9)
               for m in ["consistent", "printed"]}
    c, p = regions["consistent"], regions["printed"]
    assert len(c.boundaries) == 1 and c.boundaries[0] == pytest.approx(1.4787, rel=1e-3)
    assert c.intervals[0][0] == pytest.approx(0.1)
    assert p.intervals == [] and np.all(np.asarray(p.abscissa) > 0)


def test_bad_moment_form_is_one_line_naming_the_field():
    with pytest.raises(ScenarioError) as e:
        cl.load_scenario("thesis/5.5.3-a", {"control.payload_attitude.moment": "upside"})
    msg = str(e.value)
    assert "moment" in msg and "\n" not in msg, msg


def _turn(overrides):
    base = cl.load_scenario("thesis/5.5.3-b-stable", {"simulation.t_final": 20.0,
                                                      "control.payload_attitude.axis": [1, 2, 3],
                                                      "control.payload_attitude.angle": 1.2})
    return cl.variant(base, overrides) if overrides else base


def test_full_quaternion_target_equals_axis_angle_bit_for_bit():
    by_axis = _turn({})
    q = by_axis.control.payload_attitude.target
    given = _turn({"control.payload_attitude.q_d": q.tolist()})   # replaces axis and angle
    assert given.control.payload_attitude.axis is None
    assert np.array_equal(given.control.payload_attitude.target, q)
    a, b = cl.simulate(by_axis), cl.simulate(given)
    assert a.ok and np.array_equal(a.states, b.states)


def test_target_in_the_other_hemisphere_is_accepted_and_reached():
    """q_d with q0 < 0 is the same attitude as -q_d; the law (no sign switch) turns the long
    way round, to q_c = q_d (|q_c . q_d| = 1)."""
    q = _turn({}).control.payload_attitude.target
    sc = _turn({"control.payload_attitude.q_d": (-q).tolist(), "simulation.t_final": 30.0})
    r = cl.simulate(sc)
    assert r.ok, r.meta["status"]["message"]
    assert abs(abs(r["q_c"][-1] @ q) - 1.0) < 1e-8


@pytest.mark.parametrize("overrides, text", [
    ({"control.payload_attitude.q_d": [1.0, 0.1, 0.0, 0.0]}, "q_d must be a unit quaternion"),
    ({"control.payload_attitude.q_d": [1.0, 0.0, 0.0]}, "q_d"),
])
def test_bad_full_quaternion_is_one_line_naming_the_field(overrides, text):
    with pytest.raises(ScenarioError) as e:
        cl.load_scenario("thesis/5.5.3-a", overrides)
    msg = str(e.value)
    assert text in msg and "\n" not in msg, msg


def test_full_quaternion_excludes_the_other_forms():
    from pydantic import ValidationError
    from cooplift.schema import PayloadAttitude
    with pytest.raises(ValidationError, match="only one"):
        PayloadAttitude(q_d=[1.0, 0.0, 0.0, 0.0], q_v_d=[0.0, 0.0, 0.0])


# --------------------------------------------------------------------------------------------
# per-agent gains and lifts

G_KSPRING = 2.5e4


def _axis_spectrum(m, M, k, gammas):
    """One axis of N agents on springs k to a point payload M, ideal attitude, each with its
    own velocity gain: m v_i' = -Gamma_i v_i - k z_i, M v_c' = k sum z_i, z_i' = v_i - v_c
    (deviations; the common position removed). Eigenvalues of that 2N + 1 system."""
    n = len(gammas)
    A = np.zeros((2 * n + 1, 2 * n + 1))        # (z_1..z_N, v_1..v_N, v_c)
    for i, G in enumerate(gammas):
        A[i, n + i], A[i, 2 * n] = 1.0, -1.0
        A[n + i, i], A[n + i, n + i] = -k / m, -G / m
        A[2 * n, i] = k / M
    return list(np.linalg.eigvals(A))


def test_per_agent_gains_give_each_agent_its_own_modes():
    """3.2.2 with ideal attitude and agents[i].Gamma = diag(G_i) (different per agent and
    axis): the linearized team's 15 eigenvalues are those of the hand-written chain above,
    to 1e-6 relative."""
    from cooplift import linear
    from test_linear import assert_same_spectrum
    G1, G2 = [10.0, 12.0, 25.0], [4.0, 6.5, 9.0]
    sc = cl.load_scenario("thesis/3.2.2", {
        "attitude.loop": "ideal", "control.velocity": [1.0, 0.0, 0.0],
        "control.setpoint_shape": [1.0, 0.0, 0.0], "agents[0].squeeze": [0.0, 2.0, 0.0],
        "agents[1].squeeze": [0.0, -2.0, 0.0], "agents[0].Gamma": G1, "agents[1].Gamma": G2})
    lin = linear.linearize(sc, at="equilibrium", inputs=False)
    expected = sum((_axis_spectrum(0.75, 1.5, G_KSPRING, [a, b]) for a, b in zip(G1, G2)), [])
    assert_same_spectrum(lin.eigenvalues, expected)


def test_unequal_lifts_are_what_each_agent_carries():
    """Known-mass law with agents[].lift = 40 % and 60 % of M_c g: each contact force's
    vertical part settles at its lift (f_i -> f_i^d, (3.1)), and the team still moves at
    v^d; the default (equal shares) and lifts of M_c g / N are the same run bit for bit."""
    base = cl.load_scenario("thesis/3.2.2")
    W = base.payload.mass * base.simulation.gravity
    r = cl.simulate(cl.variant(base, {"agents[0].lift": 0.4 * W, "agents[1].lift": 0.6 * W}))
    assert r.ok
    np.testing.assert_allclose(r["f"][-1, :, 2], [0.4 * W, 0.6 * W], atol=1e-4)
    np.testing.assert_allclose(r["v_c"][-1], r["v_d"][-1, 0], atol=1e-4)
    share = base.payload.mass / 2 * base.simulation.gravity
    same = cl.simulate(cl.variant(base, {"agents[*].lift": share}))
    assert np.array_equal(same.states, cl.simulate(base).states)


@pytest.mark.parametrize("name, overrides, text", [
    ("thesis/3.2.2", {"agents[0].lift": 7.0},
     "agents.1.lift: give every agent's lift or none"),
    ("thesis/3.2.2", {"agents[*].lift": 7.0},
     "agents.lift: the lifts must sum to M_c g = 14.715 N (3.2); they sum to 14 N"),
    ("thesis/4.2.5", {"agents[*].lift": 5.0}, "agents.0.lift: not a gain of control.law = "
                                              "'consensus'"),
    ("thesis/4.1.3", {"control.estimation.consensus_gain": 2.0},
     "control.estimation.consensus_gain: only for control.law = 'consensus' (4.16)"),
    ("thesis/3.2.2", {"agents[1].K": [1.0, 1.0, 1.0]}, "agents.1.K: not a gain of control.law"),
    ("thesis/3.2.2", {"agents[1].Gamma": [1.0, -1.0, 1.0]},
     "agents.1.Gamma: must be positive definite (Gamma_i = Gamma_i^T > 0, (3.1))"),
])
def test_bad_agent_gains_are_one_line_naming_the_field(name, overrides, text):
    with pytest.raises(ScenarioError) as e:
        cl.load_scenario(name, overrides)
    msg = str(e.value)
    assert text in msg and "\n" not in msg, msg
