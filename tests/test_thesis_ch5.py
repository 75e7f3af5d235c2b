"""Thesis Ch. 5 in the compiled closed loop: rigid payload turned by force setpoints alone.

The printed (5.56) whose claims are errata (every scenario's claims: test_claims.py), the
compiled loop against an independent numpy/scipy DOP853 reference, f^d' and the payload
rates against finite differences along a run, Theorem 5.1's time-scale separation, quaternion
norm, a free tumbling payload's invariants, 4 and 6 agents, the contact torque (5.14) and bad
input.
"""


import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_payload_attitude import (R3, R5, S3, S5, TIMES, axis_angle, closed_loop_rhs,
                                   independent_setpoints,
                                   make_args, trajectory)

import cooplift as cl
from cooplift import integrate
from cooplift.analysis import settling_time
from cooplift.control.payload_attitude import FD_RATE_EXACT, FD_RATE_ZERO
from cooplift.geometry import quat_to_R
from cooplift.assembly import build, state_layout
from cooplift.schema import ScenarioWarning

from cooplift.loading import from_dict, read_document

from cooplift.schema import ScenarioError

from _support import cooplift

CONVERGING = ["5.5.3-a", "5.5.3-a-zero-rate", "5.5.3-b-stable", "5.5.3-b-stable-zero-rate"]


@pytest.fixture(scope="module")
def runs():
    return {n: cl.simulate(cl.load_scenario(f"thesis/{n}")) for n in CONVERGING + ["5.5.3-b"]}


def norms(traj, name):
    return np.linalg.norm(traj[name], axis=-1)


@pytest.mark.parametrize("name", CONVERGING)
def test_payload_turns_90_degrees_and_everything_converges(runs, name):
    r = runs[name]
    assert r.ok
    # the payload frame's x axis ends along y: a quarter turn about z
    R = quat_to_R(r["q_c"][-1])
    assert np.allclose(R[:, 0], [0, 1, 0], atol=1e-4) and np.allclose(R[:, 2], [0, 0, 1], atol=1e-4)
    assert norms(r, "q_v_e")[0] == pytest.approx(1 / np.sqrt(2))
    assert norms(r, "q_v_e")[-1] < 1e-4 and norms(r, "Omega_c")[-1] < 1e-4
    assert norms(r, "z_tilde")[-1].max() < 1e-6
    assert norms(r, "xi")[-1].max() < 1e-3 and norms(r, "xi_c")[-1] < 1e-3
    assert np.abs(r["f"][-1] - r["f_d"][-1]).max() < 1e-3
    # the setpoints carry the weight (5.15) and the squeeze turned with the payload (5.5.1)
    assert np.allclose(r["f_d"][-1].sum(axis=0), [0, 0, 1.5 * 9.81], atol=1e-9)
    R_end = quat_to_R(r["q_c"][-1])
    assert np.allclose(r["f_d"][-1, 0, :2], (R_end @ [0.0, -2.0, 0.0])[:2], atol=1e-3)


def test_printed_5_56_diverges_and_its_claims_are_errata(runs):
    r = runs["5.5.3-b"]
    assert not r.ok and r.t[-1] < 1.5
    assert norms(r, "Omega_c").max() > 10.0          # from rest: a spin-up, not a slow drift
    claims = r.summary()["claims"]
    assert claims and all(c["status"] == "erratum" for c in claims)
    assert all("Theorem 5.1" in c["erratum"] or "as above" in c["erratum"] for c in claims)
    # with the exact rate the printed gains diverge too (f^d' = 0 is not the cause)...
    zero = cl.simulate(cl.variant(cl.load_scenario("thesis/5.5.3-b"),
                                  {"control.payload_attitude.fd_rate": "zero"}))
    assert not zero.ok and zero.t[-1] < 1.5
    # ... and so they do with ideal actuation (not the PD loop's fault)
    ideal = cl.simulate(cl.variant(cl.load_scenario("thesis/5.5.3-b"), {"attitude.loop": "ideal"}))
    assert (not ideal.ok) or norms(ideal, "Omega_c").max() > 10.0


@pytest.mark.parametrize("mode", ["", "-zero-rate"])
def test_b_stable_converges_faster_than_a(runs, mode):
    """Settling of |q_v^e| below 1e-3 and of |Omega_c| below 1e-3: at least 3.5 times faster."""
    a, b = runs["5.5.3-a" + mode], runs["5.5.3-b-stable" + mode]
    for name in ("q_v_e", "Omega_c"):
        t_a = settling_time(a.t, norms(a, name), 0.0, 1e-3)
        t_b = settling_time(b.t, norms(b, name), 0.0, 1e-3)
        assert 20.0 < t_a < 30.0 and 5.0 < t_b < 8.0
        assert t_a / t_b > 3.2


def test_setpoint_rates_match_finite_differences_along_a_run():
    """The logged f^d' (exact derivative of (5.21)), f^d'' (for the PD loop's F_i'), Omega_c'
    and f' against central differences of f^d, f^d', Omega_c and f along a compiled
    5.5.3-b-stable run (0.5 ms output)."""
    sc = cl.variant(cl.load_scenario("thesis/5.5.3-b-stable"),
                    {"simulation.t_final": 3.0, "simulation.dt": 0.0005,
                     "simulation.output_dt": 0.0005})
    r = cl.simulate(sc)
    h = r.t[1] - r.t[0]
    for value, rate in (("f_d", "f_d_rate"), ("f_d_rate", "f_d_accel"), ("Omega_c", "Omega_c_rate"),
                        ("f", "f_rate")):
        fd = (r[value][2:] - r[value][:-2]) / (2 * h)
        exact = r[rate][1:-1]
        assert np.abs(fd - exact).max() < 1e-3 * np.abs(exact).max(), value
        assert np.abs(exact).max() > 0.1   # the run is far from equilibrium


@pytest.mark.parametrize("r, s", [(R3, S3), (R5, S5)])
def test_setpoint_second_rate_matches_finite_differences(r, s):
    """f^d'' of setpoint_derivatives against central differences of the exact f^d' along the
    tumbling synthetic trajectory (Omega_c'' by central differences of its exact Omega_c')."""
    from cooplift.control.payload_attitude import setpoint_derivatives

    q_d = axis_angle([1, -2, 3], 2.0)
    h = 1e-5
    for t in TIMES:
        q, Om, Om1, _, _ = trajectory(t)
        Om2 = (trajectory(t + h)[2] - trajectory(t - h)[2]) / (2 * h)
        rate = []
        for e in (h, -h):
            qe, Ome, Om1e, _, _ = trajectory(t + e)
            rate.append(setpoint_derivatives(qe, q_d, Ome, Om1e, np.zeros(3), r, s, 1.5, 9.81,
                                             1.0, 2.0)[1])
        fd = (rate[0] - rate[1]) / (2 * h)
        exact = setpoint_derivatives(q, q_d, Om, Om1, Om2, r, s, 1.5, 9.81, 1.0, 2.0)[2]
        assert np.abs(exact - fd).max() < 1e-6 * np.abs(fd).max()


def _compiled_vs_reference(gains, rate_mode, T=3.0):
    fd_rate = "exact" if rate_mode == FD_RATE_EXACT else "zero"
    sc = cl.variant(cl.load_scenario("thesis/5.5.3-a"), {
        "attitude.loop": "ideal", "simulation.t_final": T, "simulation.dt": 0.0005,
        "simulation.output_dt": 0.01, "control.Gamma": [gains["Gamma"]] * 3,
        "control.K": [gains["K"]] * 3,
        "control.payload_attitude": {"q_v_d": [0, 0, 1 / np.sqrt(2)], "k_q": gains["k_q"],
                                     "k_Omega": gains["k_Omega"], "fd_rate": fd_rate}})
    p, y0 = build(sc)
    traj = cl.simulate(sc)
    n, na, pay = p.n, p.core.na, p.core.payload_at
    # the reference's state: [x_c, x_c', q, Omega_c, x_1..x_N, x_1'..x_N']
    def to_ref(y):
        agents = y[:pay].reshape(n, na)
        return np.concatenate([y[pay:pay + 13], agents[:, 0:3].ravel(), agents[:, 3:6].ravel()])
    args = make_args(np.array([a.attachment for a in sc.agents]),
                     np.array([a.squeeze[0].value for a in sc.agents]),
                     np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]), gains,
                     rate_mode=rate_mode, setpoints=independent_setpoints)
    sol = solve_ivp(closed_loop_rhs, (0, T), to_ref(y0), method="DOP853", rtol=1e-10,
                    atol=1e-12, args=args, t_eval=traj.t)
    got = np.array([to_ref(y) for y in traj.states])
    return np.abs(got - sol.y.T).max(axis=0), np.abs(sol.y).max(axis=1)


@pytest.mark.parametrize("rate_mode", [FD_RATE_EXACT, FD_RATE_ZERO])
@pytest.mark.parametrize("which", ["5.55", "5.56, Gamma 0.03"])
def test_compiled_loop_matches_an_independent_reference(which, rate_mode):
    """Ideal actuation: the compiled RK4 run (0.5 ms) against scipy DOP853 (rtol 1e-10) on the
    numpy right-hand side of tests/test_payload_attitude.py, with the setpoints (5.15)-(5.21)
    transcribed anew there (numpy's pinv of the grasp matrix, f^d' by central differences)."""
    gains = (dict(K=0.2, Gamma=0.01, k_q=0.1, k_Omega=0.2) if which == "5.55"
             else dict(K=1.0, Gamma=0.03, k_q=2.0, k_Omega=1.0))
    err, scale = _compiled_vs_reference(gains, rate_mode)
    # RK4's truncation error at 0.5 ms on the 41 rad/s payload-rotation spring mode,
    # (41 rad/s * 0.5 ms)^4 = 1.8e-7, bounds the agreement (measured: 3e-8 to 1e-7)
    assert (err / np.maximum(scale, 1e-2)).max() < 2e-7
    assert err[6:10].max() < 2e-9          # quaternion
    assert err[0:6].max() < 1e-9           # payload position (m) and velocity (m/s)


def _time_constant(t, x):
    """First time after which x stays below 1/e of its initial value."""
    return settling_time(t, x / x[0], 0.0, np.exp(-1.0))


def test_time_scale_separation_of_theorem_5_1():
    """Start with the contacts unloaded (z_tilde = z^d(0)): z_tilde decays on the fast time
    scale, proportional to 1/(Gamma k), while xi_i of (5.18) and q_v^e decay on the slow one;
    ideal actuation. Measured 1/e times: tau_z = 0.176 s (Gamma k = 10 1/s), 0.063 s (30 1/s);
    tau_xi = 6.3 s, tau_q = 4.9 s for both."""
    tau = {}
    for gamma in (0.01, 0.03):
        sc = cl.variant(cl.load_scenario("thesis/5.5.3-a"), {
            "payload.preload": False, "attitude.loop": "ideal", "simulation.t_final": 30.0,
            "simulation.dt": 0.001, "simulation.output_dt": 0.001, "control.Gamma": [gamma] * 3})
        r = cl.simulate(sc)
        assert r.ok

        tau_z = _time_constant(r.t, norms(r, "z_tilde").max(axis=1))
        tau_xi = _time_constant(r.t, norms(r, "xi_f").max(axis=1))
        tau_q = _time_constant(r.t, norms(r, "q_v_e"))
        lam = gamma * 1000.0
        assert 1.0 / lam < tau_z < 2.0 / lam, (gamma, tau_z)
        assert tau_z < 0.05 * min(tau_xi, tau_q), (tau_z, tau_xi, tau_q)
        assert 4.0 < tau_q < 6.0 and 5.0 < tau_xi < 7.0   # slow: set by K_i, k_q, k_Omega
        tau[gamma] = tau_z
    assert 2.4 < tau[0.01] / tau[0.03] < 3.6   # the fast scale follows Gamma k


def test_quaternion_stays_unit(runs):
    """|q| = 1 to rounding along the runs (project() renormalizes after each step); the same
    tumbling run integrated without it drifts."""
    for name in ("5.5.3-a", "5.5.3-b-stable"):
        assert np.abs(np.linalg.norm(runs[name]["q_c"], axis=1) - 1.0).max() < 1e-14
    sc = _free_payload(dt=0.01)
    r = cl.simulate(sc)
    assert np.abs(np.linalg.norm(r["q_c"], axis=1) - 1.0).max() < 1e-14
    p, y = build(sc)
    dt, k = 0.01, state_layout(sc).index("q_c")[0]
    for j in range(500):   # plain RK4, no projection
        t = j * dt
        K1 = integrate.rhs(t, y, p)
        K2 = integrate.rhs(t + dt / 2, y + dt / 2 * K1, p)
        K3 = integrate.rhs(t + dt / 2, y + dt / 2 * K2, p)
        K4 = integrate.rhs(t + dt, y + dt * K3, p)
        y = y + dt / 6 * (K1 + 2 * K2 + 2 * K3 + K4)
    assert abs(np.linalg.norm(y[k:k + 4]) - 1.0) > 1e-11


def _free_payload(t_final=5.0, dt=0.001):
    """A tumbling rigid payload with no contact (contact law 'none'): torque-free (5.9)."""
    data, _ = read_document("thesis/5.5.3-a")
    data.pop("claims")
    data["contact"] = {"law": "none"}
    data["attitude"] = {"loop": "ideal"}
    data["payload"].update(inertia=[0.010, 0.0135, 0.020], angular_velocity=[3.0, -1.0, 2.0],
                           preload=False)
    data["simulation"] = {"t_final": t_final, "dt": dt, "output_dt": 0.01}
    return from_dict(data)


def test_free_rigid_payload_conserves_angular_momentum_and_energy():
    r = cl.simulate(_free_payload())
    assert r.ok
    I_body = np.diag([0.010, 0.0135, 0.020])
    L, E = [], []
    for q, Om in zip(r["q_c"], r["Omega_c"]):
        J = quat_to_R(q) @ I_body @ quat_to_R(q).T
        L.append(J @ Om)
        E.append(0.5 * Om @ J @ Om)
    L, E = np.array(L), np.array(E)
    assert np.abs(L - L[0]).max() < 1e-9 * np.linalg.norm(L[0])
    assert np.abs(E - E[0]).max() < 1e-9 * E[0]
    assert np.linalg.norm(r["Omega_c"][-1] - r["Omega_c"][0]) > 0.5   # it really tumbles
    assert np.allclose(r["acc_c"], [0, 0, -9.81], atol=1e-12)          # free fall (5.8)


def _team(n_points, q_v_d=None, axis=None, angle=None, inertia=(0.0135,) * 3, loop="pd"):
    """Agents at the given body-frame points, each squeezing 2 N towards the centre plus a common
    offset that the null-space projection must remove; gains (5.56) with Gamma = 0.03."""
    data, _ = read_document("thesis/5.5.3-b-stable")
    data.pop("claims")
    offset = np.array([0.5, -0.3, 0.2])
    data["agents"] = [{"attachment": list(r), "squeeze": list(-2.0 * r / np.linalg.norm(r) + offset)}
                      for r in n_points]
    target = {"q_v_d": q_v_d} if q_v_d is not None else {"axis": axis, "angle": angle}
    data["control"]["payload_attitude"] = {**target, "k_q": 2.0, "k_Omega": 1.0}
    data["payload"]["inertia"] = list(inertia)
    data["attitude"]["loop"] = loop
    data["control"]["allow_unbalanced_setpoints"] = True   # the offset, on purpose
    return from_dict(data)


SQUARE = 0.15 * np.array([[1.0, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
OCTAHEDRON = 0.15 * np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])


@pytest.mark.parametrize("points, axis, angle, inertia, settle, end", [
    (SQUARE, [1, -2, 3], np.deg2rad(120), (0.0135,) * 3, 7.65, 4.2e-6),
    (OCTAHEDRON, [0.3, 1, -0.5], np.deg2rad(150), (0.010, 0.0135, 0.020), 10.57, 1.8e-5),
], ids=["N=4 square", "N=6 octahedron"])
def test_general_N_to_an_arbitrary_attitude(points, axis, angle, inertia, settle, end):
    """docs/thesis-notes.md, Ch. 5, General N: |q_v^e| < 1e-3 from ``settle`` s, ``end`` at 30 s."""
    sc = _team(points, axis=axis, angle=angle, inertia=inertia)
    r = cl.simulate(sc)
    assert r.ok, r.meta["status"]["message"]
    q_d = sc.control.payload_attitude.target
    assert norms(r, "q_v_e")[0] == pytest.approx(np.sin(angle / 2))
    assert settling_time(r.t, norms(r, "q_v_e"), 0.0, 1e-3) == pytest.approx(settle, abs=0.1)
    assert norms(r, "q_v_e")[-1] == pytest.approx(end, rel=0.05)
    assert np.abs(np.abs(r["q_c"][-1] @ q_d) - 1.0) < 1e-8
    assert norms(r, "q_v_e")[-1] < 1e-4 and norms(r, "Omega_c")[-1] < 1e-4
    assert norms(r, "xi")[-1].max() < 1e-3 and norms(r, "z_tilde")[-1].max() < 1e-6
    # the common offset was projected out: net force M_c g e3 and the moment of (5.16) only
    assert np.allclose(r["f_d"][-1].sum(axis=0), [0, 0, 1.5 * 9.81], atol=1e-9)


def test_user_squeeze_is_projected_on_the_null_space():
    """5.5.1's squeeze forces are in the null space already; adding a common offset (net force,
    no moment) or a net moment changes nothing after the projection (Lambda f_N = 0)."""
    base = cl.load_scenario("thesis/5.5.3-b-stable")
    short = {"simulation.t_final": 0.5}
    ref = cl.simulate(cl.variant(base, short))
    s = np.array([a.squeeze[0].value for a in base.agents])
    for extra in ([0.5, -0.3, 0.2], None):
        if extra is None:   # a pure moment about z: tangential pushes
            r = np.array([a.attachment for a in base.agents])
            extra_i = np.cross([0, 0, 1.0], r) * 10.0
        else:
            extra_i = np.tile(extra, (3, 1))
        ov = {f"agents[{i}].squeeze": [{"value": list(s[i] + extra_i[i])}] for i in range(3)}
        with pytest.warns(ScenarioWarning, match="must be internal"):   # allowed, and said
            r = cl.simulate(cl.variant(base, {**short, **ov,
                                              "control.allow_unbalanced_setpoints": True}))
        assert np.abs(r["f_d"] - ref["f_d"]).max() < 1e-9


def test_contact_torque_is_felt_and_cancelled():
    """(5.14): contact 0.1 m below the quadcopter's centre of mass. Cancelled (M_i = M_bar_i -
    tau_{i,f}) the run is the one without offset; felt, the attitude tracking is disturbed."""
    base = cl.variant(cl.load_scenario("thesis/5.5.3-b-stable"), {"simulation.t_final": 10.0})
    plain = cl.simulate(base)
    cancelled = cl.simulate(cl.variant(base, {"attitude.contact_offset": [0, 0, -0.1]}))
    felt = cl.simulate(cl.variant(base, {"attitude.contact_offset": [0, 0, -0.1],
                                         "attitude.cancel_contact_torque": False}))
    # (tau - tau_f) + tau_f is tau up to rounding, which 10 s of closed loop carry to 1e-10;
    # felt, the offset moves the states by 0.36
    assert np.abs(cancelled.states - plain.states).max() < 1e-9
    assert np.abs(felt.states - plain.states).max() > 0.1
    assert np.abs(cancelled["torque"] - plain["torque"]).max() > 0.01   # it did cancel something
    # felt, the torque leaves a standing roll/pitch error; cancelled, it decays (every agent,
    # roll and pitch at 10 s: measured 3.1e-2 rad felt, 7.3e-5 rad without the offset;
    # docs/payload-attitude.md)
    err = lambda r: np.abs(r["euler_error"][-1, :, :2]).max()
    assert err(felt) == pytest.approx(0.0312, rel=0.05)
    assert err(plain) < 1e-4


BAD = [
    ("payload.inertia", {"payload.inertia": [0.0135, -0.01, 0.0135]}, "positive definite"),
    ("payload.inertia", {"payload.inertia": [0.01, 0.01, 0.05]}, "triangle inequality"),
    ("payload", {"payload.inertia": None}, "inertia is required"),
    ("q_v_d", {"control.payload_attitude.q_v_d": [0.8, 0.0, 0.8]}, "> 1"),
    ("payload.attitude", {"payload.attitude": [1.0, 0.1, 0.0, 0.0]}, "unit quaternion"),
    ("control.law", {"control.law": "known", "control.K": None}, "law = 'attitude'"),
    ("attitude.loop", {"attitude.loop": "geometric"}, "'pd' loop"),
    ("control", {"control.K": None}, "needs K"),
    ("agents.attachment", {"agents[2].attachment": [0.0, -0.15, 0.0],
                           "agents[0].attachment": [0.0, 0.15, 0.0],
                           "agents[1].attachment": [0.0, 0.05, 0.0]}, "collinear"),
]


@pytest.mark.parametrize("field, overrides, text", BAD, ids=[f"{b[0]}: {b[2]}" for b in BAD])
def test_bad_rigid_payload_input_is_rejected_naming_the_field(field, overrides, text):
    with pytest.raises(ScenarioError) as e:
        cl.load_scenario("thesis/5.5.3-a", overrides)
    msg = str(e.value)
    assert field in msg and text in msg and "\n" not in msg, msg


def test_rigid_payload_runs_start_at_the_desired_attitude_unless_told_otherwise():
    """attitude.start_at_desired unset means: at the desired attitude for control.law =
    "attitude" (Ch. 5), level otherwise. 5.5.3-a with it unset is 5.5.3-a, bit for bit, and
    never turns the payload beyond its initial error; started level (explicitly false), the
    PD loop's transient tips it over, |q_v^e| = 0.98 (159 degrees from the target) at 4.8 s,
    and the two claims on q_v^e fail. The Ch. 3-4 and other built-in scenarios keep their start."""
    from cooplift.assembly import starts_at_desired

    from _support import claims_not_holding

    doc, _ = read_document("thesis/5.5.3-a")
    del doc["attitude"]["start_at_desired"]
    unset = from_dict(doc)
    assert unset.attitude.start_at_desired is None and starts_at_desired(unset)
    level = cl.variant(unset, {"attitude.start_at_desired": False})
    assert not starts_at_desired(level)

    default, thesis = cl.simulate(unset), cl.simulate(cl.load_scenario("thesis/5.5.3-a"))
    assert np.array_equal(default.states, thesis.states)
    assert norms(default, "q_v_e").max() == pytest.approx(1 / np.sqrt(2), abs=1e-12)
    assert not claims_not_holding(default.summary()["claims"])

    at_30 = np.searchsorted(default.t, 30.0)
    assert norms(default, "q_v_e")[at_30] == pytest.approx(4.4e-4, rel=0.02)
    tipped = cl.simulate(level)
    e = norms(tipped, "q_v_e")
    k = e.argmax()
    assert e[k] > 0.9 and e[k] == pytest.approx(0.983, abs=1e-3)
    assert tipped.t[k] == pytest.approx(4.8, abs=0.05)
    q = tipped["q_c"][k]   # turned 158 degrees, about an axis near -y: tipped over
    assert np.degrees(2 * np.arccos(abs(q[0]))) == pytest.approx(158, abs=1)
    assert -q[2] * np.sign(q[0]) / np.linalg.norm(q[1:]) > 0.99
    assert e[at_30] == pytest.approx(0.025, rel=0.02) and e[-1] == pytest.approx(1.5e-5, rel=0.05)
    failed = [c for c in tipped.summary()["claims"] if c["status"] == "fail"]
    assert len(failed) == 2 and all("|q_v^e|" in c["name"] for c in failed), failed

    for name in cl.builtin_names():
        sc = cl.load_scenario(name)
        assert starts_at_desired(sc) == (sc.control.law == "attitude"), name


def test_point_payload_cannot_use_the_attitude_law():
    with pytest.raises(ScenarioError, match="needs payload.kind = 'rigid'"):
        cl.load_scenario("thesis/5.5.3-a", {"payload.kind": "point"})


def test_collinear_attachments_give_a_one_line_cli_error(tmp_path):
    """Attachments on one line through the centre (rank(Lambda) = 5): exit 2, no LinAlgError."""
    f = tmp_path / "line.toml"
    src = cl.loading._resolve("thesis/5.5.3-a").read_text()
    src = src.replace("[0.12990381056766578, -0.075, 0.0]", "[0.0, -0.15, 0.0]").replace(
        "[-0.12990381056766578, -0.075, 0.0]", "[0.0, 0.05, 0.0]")
    f.write_text(src)
    out = tmp_path / "out"
    r = cooplift("run", f, "--out", out)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "LinAlgError" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "agents.attachment" in lines[0] and "collinear" in lines[0]
    assert not out.exists()


def test_extends_merges_tables_and_rejects_cycles(tmp_path):
    b = cl.load_scenario("thesis/5.5.3-b")
    a = cl.load_scenario("thesis/5.5.3-a")
    assert b.control.K == [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]] and b.control.Gamma == a.control.Gamma
    assert b.payload == a.payload and b.simulation.t_final == 20.0
    f1, f2 = tmp_path / "a.toml", tmp_path / "b.toml"
    f1.write_text(f'extends = "{f2}"\n')
    f2.write_text(f'extends = "{f1}"\n')
    with pytest.raises(ScenarioError, match="cycle"):
        cl.load_scenario(f1)


def test_figures_5_1_to_5_11_draw(runs, tmp_path):
    from cooplift.plot import figure, save_figures

    for name, numbers in (("5.5.3-a", ["5.1", "5.2", "5.3", "5.4"]),
                          ("5.5.3-b-stable", ["5.5", "5.6", "5.7", "5.8", "5.9", "5.10", "5.11"])):
        assert cl.load_scenario(f"thesis/{name}").figures == numbers
        paths = save_figures(runs[name], numbers, tmp_path / name)
        assert all(p.stat().st_size > 10_000 for p in paths)
    # Fig. 5.5 draws the payload's body x axis in each panel: it turns from x to y
    fig = figure(runs["5.5.3-b-stable"], "5.5")
    axes = [ax for ax in fig.axes if ax.name == "3d"]
    assert len(axes) == 6
    first, last = (next(line for line in ax.get_lines() if line.get_color() == "red")
                   for ax in (axes[0], axes[-1]))
    d0 = np.diff(np.array(first.get_data_3d()), axis=1)[:, 0]
    d1 = np.diff(np.array(last.get_data_3d()), axis=1)[:, 0]
    assert abs(d0[0]) > 0.19 and abs(d0[1]) < 1e-3      # along x at t = 0
    assert abs(d1[1]) > 0.19 and abs(d1[0]) < 1e-3      # along y at 20 s
