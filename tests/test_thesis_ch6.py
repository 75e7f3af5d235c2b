"""Thesis Ch. 6: aerial manipulators at the kinematic level (6.46)-(6.54), scenarios 6.4.2, 6.4.3."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cooplift as cl
from cooplift import integrate
from cooplift.analysis import settling_time
from cooplift.models import manipulator as am
from cooplift.assembly import build, state_layout

from cooplift.schema import ScenarioError

from _support import claims_not_holding, cooplift

G = 9.81


@pytest.fixture(scope="module")
def runs():
    return {n: cl.simulate(cl.load_scenario(f"thesis/{n}")) for n in ("6.4.2", "6.4.3")}


@pytest.mark.parametrize("name,v_end", [("6.4.2", [0.2, 0.0, 0.0]), ("6.4.3", [0.0, 2.0, 0.0])])
def test_velocities_estimates_and_forces_converge(runs, name, v_end):
    r = runs[name]
    assert np.allclose(r["v"][-1], v_end, atol=1e-6)          # Figs. 6.2, 6.8
    assert np.allclose(r["v_c"][-1], v_end, atol=1e-6)        # Figs. 6.3, 6.9
    assert r["M_hat"][-1].sum() == pytest.approx(0.5, abs=1e-12)  # Figs. 6.4, 6.10; (6.48)
    f = r["f"][-1]
    assert np.allclose(f[:, :2], [[0.0, 2.0], [0.0, -2.0]], atol=1e-6)   # Figs. 6.5, 6.11
    assert f[:, 2].sum() == pytest.approx(0.5 * G, abs=1e-12)
    assert np.allclose(f[:, 2], r["M_hat"][-1] * G, atol=1e-6)      # f_z -> M_hat_i g (6.48)
    # (6.54): only x_c, y_c and phi move; the joints and the height stay put
    q = r["q"]
    assert np.array_equal(q[:, :, [2, 4, 5, 6, 7]], np.broadcast_to(q[0, :, [2, 4, 5, 6, 7]].T,
                                                                    q[:, :, [2, 4, 5, 6, 7]].shape))
    assert r["sigma_min"].min() > 0.13


def test_lyapunov_function_never_increases(runs):
    """W = sum P_bar(z_i) + M_c |v_c - v_d|^2 / 2 + sum g (M_hat_i - M_c/N)^2 / (2 gamma) has
    W' = -K sum |f_hat_i^d - f_i|^2 along (6.46), (6.52) with constant v_d."""
    r = runs["6.4.2"]
    W = r["V"] + r["V2"]
    assert np.diff(W).max() <= 1e-12 * W[0]
    assert W[-1] < 0.01 * W[0]


def _reference_rhs(sc):
    """(6.46), (6.48), (6.52)-(6.54) in plain numpy on the model's forward kinematics and
    Jacobian, with a dense solve of the partial Jacobian: no code shared with the hot path."""
    n, arm = sc.n, sc.manipulator
    P = arm.params(sc.simulation.gravity).to_array()
    cols = [0, 1, {"phi": 3, "eta1": 6, "eta2": 7}[arm.redundancy]]
    r = np.array([a.attachment for a in sc.agents])
    squeeze = np.array([a.squeeze[0].value for a in sc.agents])
    k, K, gamma, M_c = sc.contact.stiffness, arm.gain, sc.control.estimation.gain, sc.payload.mass

    def v_d(t):
        if sc.name == "thesis/6.4.2":
            return np.array([0.2, 0.0, 0.0])
        if t < 2.0:
            return np.array([2.0, 0.0, 0.0])
        a = np.pi / 4 * (min(t, 4.0) - 2.0)
        return 2.0 * np.array([np.cos(a), np.sin(a), 0.0])

    L = state_layout(sc)
    xc, vc = L.index("x_c"), L.index("v_c")

    def rhs(t, y):
        dy = np.zeros_like(y)
        x_c, v_c = y[xc], y[vc]
        f_sum = np.zeros(3)
        vd = v_d(t)
        for i in range(n):
            iq, im = L.index("q", i), L.index("M_hat", i)
            q, M_hat = y[iq], y[im][0]
            f = k * (am.forward_kinematics(q, P)[0] - x_c - r[i])
            f_sum += f
            x_dot = K * (squeeze[i] + [0.0, 0.0, M_hat * G] - f) + vd
            dy[iq[cols]] = np.linalg.solve(am.ee_jacobian(q, P)[:, cols], x_dot)
            dy[im] = -gamma * (x_dot[2] - vd[2])
        dy[xc] = v_c
        dy[vc] = f_sum / M_c - [0.0, 0.0, G]
        return dy

    return rhs


@pytest.mark.parametrize("name", ["6.4.2", "6.4.3"])
def test_compiled_rhs_matches_an_independent_numpy_one_at_random_states(name):
    sc = cl.load_scenario(f"thesis/{name}")
    p, y0 = build(sc)
    ref = _reference_rhs(sc)
    rng = np.random.default_rng(6)
    for _ in range(20):
        y = y0 + rng.normal(scale=0.05, size=y0.size)
        t = rng.uniform(0.0, 6.0)
        got, want = integrate.rhs(t, y, p), ref(t, y)
        assert np.allclose(got, want, rtol=1e-11, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("name", ["6.4.2", "6.4.3"])
def test_closed_loop_matches_scipy_dop853_on_the_numpy_rhs(runs, name):
    sc = cl.load_scenario(f"thesis/{name}")
    r = runs[name]
    T = 6.0
    k = r.t <= T + 1e-9
    sol = solve_ivp(_reference_rhs(sc), (0.0, T), r.states[0], method="DOP853", t_eval=r.t[k],
                    rtol=1e-11, atol=1e-13)
    assert sol.success
    dev = np.abs(r.states[k] - sol.y.T).max(axis=0)
    assert dev.max() < 2e-7   # measured 1.5e-8 (6.4.2), 6.5e-8 (6.4.3: v_d has kinks)
    # at 5 ms: measured 5.8e-7 (6.4.2) and 2.6e-6 (6.4.3) (docs/thesis-notes.md, Ch. 6)
    coarse = cl.simulate(cl.variant(sc, {"simulation.dt": 0.005}))
    assert np.allclose(coarse.t[k], r.t[k])
    dev5 = np.abs(coarse.states[k] - sol.y.T).max()
    assert 20 * dev.max() < dev5 < 1e-5


def test_x_then_y_axes_stop_with_the_singularity_status():
    """6.4.1's axes: the forearm has no sideways reach, so (6.53) is near singular."""
    base = cl.load_scenario("thesis/6.4.2")
    r = cl.simulate(cl.variant(base, {"manipulator.joint_axes": "x,y"}))
    st = r.meta["status"]
    assert not r.ok and st["code"] == cl.status.SINGULAR_JACOBIAN
    assert st["time"] == 0.0 and st["agent"] == 1 and st["value"] == pytest.approx(0.01958, abs=1e-4)
    assert "agent 1" in st["message"] and "singular" in st["message"]
    assert np.all(np.isfinite(r.states))
    # with the threshold lowered the run drives the roll into the exact singularity (phi = 0)
    low = cl.simulate(cl.variant(base, {"manipulator.joint_axes": "x,y",
                                        "manipulator.singular_threshold": 1e-3}))
    st = low.meta["status"]
    assert st["code"] == cl.status.SINGULAR_JACOBIAN and 0.0 < st["time"] < 0.02
    assert np.all(np.isfinite(low.states))


def test_both_joints_about_plus_x_start_apart_and_still_converge():
    """6.1.1's axes (both about +x): the end effectors start 1.14 m apart, the springs pull
    with up to 42 N, and the run still converges (docs/thesis-notes.md, Ch. 6, joint axes)."""
    r = cl.simulate(cl.variant(cl.load_scenario("thesis/6.4.2"), {"manipulator.joint_axes": "x,x"}))
    assert r.ok
    assert np.linalg.norm(r["x"][0, 0] - r["x"][0, 1]) == pytest.approx(1.142, abs=0.005)
    assert np.linalg.norm(r["f"], axis=-1).max() == pytest.approx(42.5, abs=0.5)
    assert np.allclose(r["v"][-1], [0.2, 0.0, 0.0], atol=1e-9)
    assert r["M_hat"][-1].sum() == pytest.approx(0.5, abs=1e-9)


def test_quarter_turn_errors_and_settling(runs):
    """6.4.3 through the turn (docs/thesis-notes.md, 6.4.3's v_d): every agent's velocity error
    below 0.057 m/s and contact-force error below 0.57 N after 1 s (claims: 0.1 m/s, 1 N);
    below 1e-3 m/s and 1e-2 N from 4.7 s, 0.7 s after the turn."""
    r = runs["6.4.3"]
    xi = np.linalg.norm(r["xi"], axis=-1)
    fe = np.linalg.norm(r["f_error"], axis=-1)
    after = r.t >= 1.0
    assert xi[after].max() == pytest.approx(0.0567, abs=5e-4)
    assert fe[after].max() == pytest.approx(0.567, abs=5e-3)
    assert settling_time(r.t, xi, 0.0, 1e-3) == pytest.approx(4.7, abs=0.05)
    assert settling_time(r.t, fe, 0.0, 1e-2) == pytest.approx(4.7, abs=0.05)


def test_strict_simulation_raises_on_the_singularity():
    sc = cl.variant(cl.load_scenario("thesis/6.4.2"), {"manipulator.joint_axes": "x,y"})
    with pytest.raises(cl.SimulationFailed, match="partial Jacobian"):
        cl.simulate(sc, strict=True)


def test_printed_sign_of_the_mass_law_fails():
    """(6.46) as printed (+gamma): the estimates run away and the arm is driven singular."""
    r = cl.simulate(cl.variant(cl.load_scenario("thesis/6.4.2"),
                               {"control.estimation.sign": "printed"}))
    assert not r.ok and r.meta["status"]["code"] == cl.status.SINGULAR_JACOBIAN
    assert r["M_hat"][-1].sum() < 0.0


def test_joint_redundancy_moves_the_shoulder_and_keeps_the_claims():
    """(6.53) over x_c, y_c, eta_1 instead of the roll: same end-effector law, level quadrotors."""
    r = cl.simulate(cl.variant(cl.load_scenario("thesis/6.4.2"), {"manipulator.redundancy": "eta1"}))
    assert r.ok
    assert not claims_not_holding(r.summary()["claims"])
    q = r["q"]
    assert np.array_equal(q[:, :, 3], np.broadcast_to(q[0, :, 3], q[:, :, 3].shape))
    assert np.ptp(r["joint_angles"][:, 0, 0]) > 0.1
    assert np.array_equal(r["joint_angles"], q[:, :, 6:8])


def test_logged_points_are_the_model_forward_kinematics(runs):
    r = runs["6.4.3"]
    sc = cl.load_scenario("thesis/6.4.3")
    P = sc.manipulator.params(G).to_array()
    for j in (0, 150, 300, 700):
        for i in range(2):
            x, pos, _ = am.forward_kinematics(r["q"][j, i], P)
            assert np.allclose(r["x"][j, i], x, atol=1e-14)
            assert np.allclose(r["arm_points"][j, i, 2], x, atol=1e-14)
            assert np.linalg.norm(r["arm_points"][j, i, 1] - r["arm_points"][j, i, 0]) == \
                pytest.approx(0.2, abs=1e-14)
            sigma, _ = am.partial_jacobian_conditioning(r["q"][j, i], P, am.ROLL_XY_COLUMNS)
            assert r["sigma_min"][j, i] == pytest.approx(sigma, rel=1e-10)


@pytest.mark.parametrize("override,message", [
    ({"manipulator.joint_axes": "x,w"}, "manipulator.joint_axes: unknown axis 'w'"),
    ({"manipulator.joint_axes": [[1, 0, 0], [0, 0.5, 0]]}, "joint_axes[1]: must be a unit vector"),
    ({"agents[0].q0": [0.0] * 7}, "agents.0.q0: List should have at least 8 items"),
    ({"manipulator.gain": 0.0}, "manipulator.gain: Input should be greater than 0"),
    ({"manipulator.gain": -0.1}, "manipulator.gain: Input should be greater than 0"),
    ({"manipulator.redundancy": "psi"}, "manipulator.redundancy: Input should be"),
    ({"manipulator.link_lengths": [0.2, 0.0]}, "manipulator.link_lengths.1"),
])
def test_bad_manipulator_input_gets_one_line_naming_the_field(override, message):
    with pytest.raises(ScenarioError) as e:
        cl.load_scenario("thesis/6.4.2", override)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_q0_is_required_with_and_refused_without_manipulators():
    doc, _ = cl.loading.read_document("thesis/6.4.2")
    doc["agents"][1].pop("q0")
    with pytest.raises(ScenarioError, match=r"agents.1.q0: required for aerial manipulators"):
        cl.from_dict(doc)
    doc, _ = cl.loading.read_document("thesis/6.4.2")
    doc.pop("manipulator")
    with pytest.raises(ScenarioError, match=r"agents.0.q0: only for aerial manipulators"):
        cl.from_dict(doc)


def test_thesis_order_of_q0_is_converted():
    sc = cl.load_scenario("thesis/6.4.2")
    _, y0 = build(sc)
    assert y0[3] == -0.1 and y0[5] == 0.0   # (6.1) prints [psi, theta, phi]: phi is 6th
    proj = cl.load_scenario("thesis/6.4.2", {"manipulator.q0_order": "project"})
    assert build(proj)[1][3] == 0.0 and build(proj)[1][5] == -0.1


def test_split_of_the_estimates_follows_the_invariant_of_the_mass_law(runs):
    """M_hat_i' = -gamma x_iz' (v_d,z = 0) keeps M_hat_i + gamma x_iz constant, and at rest
    x_1z - x_2z = (f_1z - f_2z)/k = g (M_hat_1 - M_hat_2)/k, so the split is set by the initial
    heights: M_hat_1 - M_hat_2 -> gamma (x_1z(0) - x_2z(0)) / (1 + gamma g / k)."""
    gamma, k = 10.0, 100.0
    for name in ("6.4.2", "6.4.3"):
        r = runs[name]
        dz0 = r["x"][0, 0, 2] - r["x"][0, 1, 2]
        split = r["M_hat"][-1, 0] - r["M_hat"][-1, 1]
        assert split == pytest.approx(gamma * dz0 / (1 + gamma * G / k), rel=1e-9)


def test_reproduce_includes_the_ch6_experiments_with_their_figures(tmp_path):
    r = cooplift("reproduce", "--only", "6.4.2,6.4.3", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    claims = json.loads((tmp_path / "claims.json").read_text())
    assert claims["counts"] == {"pass": 22, "fail": 0, "erratum": 0}
    for name, figs in (("6.4.2", range(2, 6)), ("6.4.3", range(6, 12))):
        for k in figs:
            assert (tmp_path / name / f"fig-6.{k}.png").stat().st_size > 10_000
    with np.load(tmp_path / "6.4.2" / "trajectory.npz") as data:   # what `arm follow` reads
        assert data["t"].shape == (2001,) and data["joint_angles"].shape == (2001, 2, 2)
        assert np.allclose(data["joint_angles"][-1], [[0.0, -np.pi / 2], [0.0, np.pi / 2]])
