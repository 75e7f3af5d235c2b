"""The compiled core: integrators against scipy DOP853, Lyapunov monotonicity, failure reports."""

import re

import numpy as np
import pytest
from scipy.integrate import DOP853, solve_ivp

import cooplift as cl
from cooplift import integrate, system
from cooplift.assembly import build
from cooplift.schema import ScenarioWarning
from cooplift.trajectory import split_signals

from _support import constant_setpoints, max_rel_increase


def test_rk8_weights_are_those_of_scipys_dop853_bit_for_bit():
    A, B, C = integrate.TABLEAUX["rk8"]
    n = DOP853.n_stages
    np.testing.assert_array_equal(A, DOP853.A[:n, :n])
    np.testing.assert_array_equal(B, DOP853.B)
    # C is the row sums of A (the nodes the runs have always used): scipy's C to their rounding
    np.testing.assert_allclose(C, DOP853.C[:n], rtol=0, atol=2e-15)


def _final_signals(p, y):
    return split_signals(integrate.signals_at(np.array([20.0]), y[None, :], p), p.n)


@pytest.fixture(scope="module")
def reference_322():
    """scipy DOP853 at rtol 1e-10 on the same compiled right-hand side. (atol 1e-12 took 18
    times the evaluations, for components near zero, and moved the compared signals by 3e-10
    relative, 3000 times below the tolerance of the tests.)"""
    p, y0 = build(cl.load_scenario("thesis/3.2.2"))
    sol = solve_ivp(lambda t, y: integrate.rhs(t, y, p), (0.0, 20.0), y0, method="DOP853",
                    rtol=1e-10, atol=1e-10)
    assert sol.success
    return p, y0, sol.y[:, -1]


@pytest.mark.parametrize("method, dt", [("rk4", 0.002), ("rk8", 0.01), ("dopri5", None)])
def test_integrators_agree_with_dop853(reference_322, method, dt):
    p, y0, y_ref = reference_322
    if dt is not None:
        _, Y, _, rows, status = integrate.fixed_step(y0, 0.0, dt, 2, int(round(20.0 / dt)), p,
                                                     integrate.TABLEAUX[method], log=False)
    else:
        _, Y, _, rows, status, _ = integrate.dopri5(y0, np.array([0.0, 20.0]), 1e-9, 1e-12,
                                                    1e-4, 10**7, p, log=False)
    assert status[0] == cl.status.OK and rows == 2
    got, ref = _final_signals(p, Y[-1]), _final_signals(p, y_ref)
    for name in ("v", "v_c", "f", "thrust"):
        rel = np.abs(got[name] - ref[name]).max() / np.abs(ref[name]).max()
        assert rel < 1e-6, (name, rel)


@pytest.mark.parametrize("name", ["thesis/3.2.2", "thesis/4.2.5"])
def test_whole_run_agrees_with_dop853_through_the_transient(name):
    """Final values hide a too-coarse step (RK4 damps the 290 rad/s agent-payload spring modes:
    at 5 ms the transient contact forces are off by 1.4 N while the final state agrees to
    1e-7). Measured over the first 3 s of 3.2.2 (4.2.5): RK4 0.065 N (0.044) at 2 ms and
    0.004 N at 1 ms; RK8 at the scenario's 10 ms 0.017 N (0.019)."""
    sc = cl.variant(cl.load_scenario(name), {"simulation.t_final": 3.0})
    assert (sc.simulation.method, sc.simulation.dt) == ("rk8", 0.01)
    p, y0 = build(sc)
    t = np.arange(0.0, 3.0 + 1e-9, 0.01)
    sol = solve_ivp(lambda t, y: integrate.rhs(t, y, p), (0.0, 3.0), y0, method="DOP853",
                    rtol=1e-10, atol=1e-12, t_eval=t)
    ref = split_signals(integrate.signals_at(t, sol.y.T, p), p.n)
    for method, dt, tol in (("rk8", 0.01, 0.03), ("rk4", 0.002, 0.1), ("rk4", 1e-3, 0.01)):
        _, _, S, rows, _ = integrate.fixed_step(y0, 0.0, dt, t.size, int(round(0.01 / dt)), p,
                                                integrate.TABLEAUX[method])
        got = split_signals(S[:rows], p.n)
        assert np.abs(got["f"] - ref["f"]).max() < tol, (method, dt)
        assert np.abs(got["v"] - ref["v"]).max() < tol / 100, (method, dt)


@pytest.mark.parametrize("method", ["rk8", "dopri5"])
def test_signals_logged_while_stepping_are_those_at_the_stored_states(method):
    """The kernels log each row from the first stage of the step that leaves it: the same
    signals as an evaluation of the closed loop at the stored state and time (with dopri5's
    rejected steps in between: 3.2.2's ramps make it reject some)."""
    p, y0 = build(cl.load_scenario("thesis/3.2.2"))
    t = np.arange(0, 201) * 0.01
    if method == "dopri5":
        _, Y, S, rows, _, _ = integrate.dopri5(y0, t, 1e-9, 1e-12, 1e-4, 10**8, p)
    else:
        _, Y, S, rows, _ = integrate.fixed_step(y0, 0.0, 0.01, t.size, 1, p,
                                                integrate.TABLEAUX[method])
    assert rows == t.size
    np.testing.assert_array_equal(S, integrate.signals_at(t, Y, p))


@pytest.mark.parametrize("method, order", [("rk4", 4), ("rk8", 8)])
def test_fixed_step_methods_converge_at_their_order(method, order):
    """Halving the step divides the error at t = 0.3 s of 4.2.5 by 2^order (a wrong
    coefficient in a tableau drops the order). Steps small enough for the asymptotic regime
    (RK4 1 ms down, RK8 5 ms down on the 290 rad/s modes) and large enough to stay above
    rounding (RK8's error at 1.25 ms is 3e-10)."""
    p, y0 = build(cl.load_scenario("thesis/4.2.5"))
    sol = solve_ivp(lambda t, y: integrate.rhs(t, y, p), (0.0, 0.3), y0, method="DOP853",
                    rtol=1e-13, atol=1e-14)
    errors = []
    for k in range(3):
        n = {"rk4": 300, "rk8": 60}[method] * 2**k
        Y = integrate.fixed_step(y0, 0.0, 0.3 / n, 2, n, p, integrate.TABLEAUX[method],
                                 log=False)[1]
        errors.append(np.abs(Y[-1] - sol.y[:, -1]).max())
    rates = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(np.abs(rates - order) < 0.5), (errors, rates)


def test_fixed_step_tableaux_meet_the_quadrature_order_conditions():
    """b . c^k = 1 / (k + 1) up to the order, and c the row sums of A (explicit methods)."""
    for method, order in (("rk4", 4), ("rk8", 8)):
        A, B, C = integrate.TABLEAUX[method]
        assert np.allclose(np.triu(A), 0.0)
        for k in range(order):
            assert abs(B @ C**k - 1 / (k + 1)) < 1e-14, (method, k)
        assert abs(B @ C**order - 1 / (order + 1)) > 1e-6   # and no higher: the order is exact


def test_stability_functions_are_those_of_the_methods():
    """RK4's R(z) is the degree-4 Taylor polynomial of e^z, whose imaginary-axis bound is
    2 sqrt(2); RK8's agrees with e^z to order 8 (its error falls as z^9)."""
    rk4, rk8 = integrate.TABLEAUX["rk4"], integrate.TABLEAUX["rk8"]
    z = np.array([0.3, -2.0, 1.5j, -1 + 2j])
    assert np.allclose(integrate.amplification(rk4, z), 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24,
                       rtol=1e-14)
    assert abs(abs(integrate.amplification(rk4, 2j * np.sqrt(2))) - 1) < 1e-12
    for x in (0.4, -0.4, 0.4j):   # smaller |z| reach rounding
        err = [abs(integrate.amplification(rk8, x / k) - np.exp(x / k)) for k in (1, 2)]
        assert abs(np.log2(err[0] / err[1]) - 9) < 0.3, x


def test_a_step_beyond_the_stability_of_a_mode_is_warned_with_one_that_is_not():
    """4.2.5 with 8 times the contact stiffness: its spring modes move from 290 to 817 rad/s,
    beyond RK8's stability at 10 ms (|lambda| dt = 8.2, the bound is 5.96). The run diverges,
    and the warning names simulation.dt and the largest stable step; 5 ms runs."""
    sc = cl.load_scenario("thesis/4.2.5", {"contact.stiffness": 2e5, "simulation.t_final": 1.0})
    with pytest.warns(ScenarioWarning, match="simulation.dt: rk8 at 0.01 s multiplies") as rec:
        traj = cl.simulate(sc)
    assert not traj.ok and traj.meta["warnings"] == [str(rec[0].message)]
    bound = float(re.search(r"dt <= (\S+) s", str(rec[0].message)).group(1))
    assert bound == pytest.approx(5.96 / 817, rel=0.02)
    assert cl.simulate(cl.variant(sc, {"simulation.dt": 0.005})).ok


def test_lyapunov_function_never_increases_with_ideal_actuation():
    sc = constant_setpoints(cl.variant(cl.load_scenario("thesis/3.2.2"),
                                       {"attitude.loop": "ideal", "simulation.dt": 0.0005,
                                        "simulation.output_dt": 0.001,
                                        "simulation.t_final": 10.0}))
    traj = cl.simulate(sc)
    V = traj["V"]
    assert V[0] > 1.0 and V[-1] < 1e-6 * V[0]
    assert max_rel_increase(V) < 1e-9


def test_failure_is_reported_with_time_signal_and_value():
    sc = cl.variant(cl.load_scenario("thesis/3.2.2"), {"simulation.max_speed": 1.0})
    traj = cl.simulate(sc)
    st = traj.meta["status"]
    assert not traj.ok and st["code"] == cl.status.BOUND and st["signal"] == "v"
    assert st["value"] > 1.0 and 0.0 < st["time"] < 20.0
    assert traj.t[-1] <= st["time"] + 1e-12
    assert np.all(np.isfinite(traj.states))
    with pytest.raises(cl.SimulationFailed, match="max_speed"):
        cl.simulate(sc, strict=True)


def test_trajectory_roundtrip(tmp_path, thesis_322):
    path = thesis_322.save(tmp_path / "t.npz")
    back = cl.Trajectory.load(path)
    assert np.array_equal(back.t, thesis_322.t)
    assert np.array_equal(back["f"], thesis_322["f"])
    assert back.meta["scenario"]["name"] == "thesis/3.2.2"
    csv = back.to_csv(tmp_path / "t.csv")
    header = csv.read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "thrust[1]" in header
    assert not list(tmp_path.glob("*.part*"))
