"""Cables (models/cable.py), the cable controller (control/cable.py) and waypoint paths
(waypoints.py), against closed forms, conservation laws and MuJoCo (docs/cables.md)."""

import math

import numpy as np
import pytest

import cooplift as cl
from cooplift import integrate, waypoints
from cooplift.analysis import cable_transitions
from cooplift.assembly import build, state_layout
from cooplift.loading import from_dict
from cooplift.schema import ScenarioError, ScenarioWarning, warnings_of
from cooplift.trajectory import split_signals

from _support import cooplift

G = 9.81
HOOKS = [[0.05, 0.0, 0.0], [-0.025, 0.0433, 0.0], [-0.025, -0.0433, 0.0]]


def passive(anchors, hooks, x_c, v_c=(0.0, 0.0, 0.0), L=1.0, k=5000.0, c=0.0, m=1e8,
            M=0.5, t_final=3.0, dt=1e-3, still=True):
    """A payload of mass M on cables of length L from agents at rest at ``anchors`` whose
    thrust is their weight, held (no controller): with m = 1e8 kg the agents are fixed points
    to within ~1e-7 m; ``still=False``: they start with the payload's velocity v_c. Returns
    (scenario, params, y0, layout)."""
    sc = from_dict({
        "name": "passive", "simulation": {"t_final": t_final, "dt": dt, "output_dt": dt},
        "payload": {"mass": M, "position": list(x_c)},
        "cable": {"length": L, "stiffness": k, "damping": c},
        "attitude": {"loop": "ideal"}, "agent": {"mass": m},
        "agents": [{"attachment": list(h), "position": list(a)} for a, h in zip(anchors, hooks)]})
    p, y0 = build(sc)
    layout = state_layout(sc)
    y0[layout.index("v_c")] = v_c
    if not still:
        for i in range(sc.n):
            y0[layout.index("v", i)] = v_c
    return sc, p, y0, layout


def run_held(sc, p, y0):
    """The plant under the held input u_i = m_i g e3 (thrust = weight), RK4, every step."""
    sim = sc.simulation
    n_out = int(round(sim.t_final / sim.dt)) + 1
    u = np.zeros(integrate.input_size(p))
    for i in range(p.n):
        u[3 * i + 2] = p.core.agent[i, 0] * G
    t, Y, S, rows, status = integrate.fixed_step(y0, 0.0, sim.dt, n_out, 1, p,
                                                 integrate.TABLEAUX["rk4"], hold=-1, u=u)
    assert rows == n_out and status[0] == 0
    return t, Y, S


# --- statics ------------------------------------------------------------------------------

def test_thesis_law_hover_tensions_equal_the_force_balance():
    """cable/hover (the known-mass law (3.1) on cables) settles from cables hanging straight
    down: each tension is |f_i^d| = sqrt(0.5^2 + (M_c g / 3)^2), and the tensions solve the
    payload's force balance sum_i T_i u_i = M_c g e3 along the final cable directions u_i,
    both to 1e-6 relative."""
    traj = cl.simulate(cl.load_scenario("cable/hover"))
    T = traj["tension"][-1]
    closed = math.hypot(0.5, 0.5 * G / 3)
    assert np.abs(T / closed - 1).max() < 1e-6
    d = traj["x"][-1] - (traj["x_c"][-1] + np.array(HOOKS))
    u = d / np.linalg.norm(d, axis=1)[:, None]
    T_balance = np.linalg.solve(u.T, [0.0, 0.0, 0.5 * G])
    assert np.abs(T / T_balance - 1).max() < 1e-6
    assert cable_transitions(traj) == [[(0.01, "taut")]] * 3   # just taut at t = 0: T = 0


def test_rigid_plate_hover_tensions_equal_the_force_and_moment_balance():
    """cable/plate held at its start: the four tensions are M g / (4 cos 0.3) by symmetry,
    each cable 0.3 rad (control.cable.spread) from the vertical, and they solve the force and
    moment balance of the plate (six equations, least squares) along the final cable
    directions, to 1e-6 relative."""
    sc = cl.load_scenario("cable/plate", {
        "control.trajectory.times": [0.0, 1.0], "simulation.t_final": 14.0,
        "control.trajectory.points": [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]], "claims": []})
    traj = cl.simulate(sc)
    T = traj["tension"][-1]
    assert np.abs(T / (G / (4 * math.cos(0.3))) - 1).max() < 1e-6
    q = traj["q_c"][-1]
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    rho = np.array([a.attachment for a in sc.agents]) @ R.T
    d = traj["x"][-1] - (traj["x_c"][-1] + rho)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    assert np.abs(np.arccos(u[:, 2]) - 0.3).max() < 1e-6
    A = np.vstack([u.T, np.cross(rho, u).T])
    T_balance = np.linalg.lstsq(A, [0, 0, G, 0, 0, 0], rcond=None)[0]
    assert np.abs(T / T_balance - 1).max() < 1e-6


# --- conservation, pendulum -----------------------------------------------------------------

def energy(Y, layout, p, M):
    """Kinetic energy of agents and payload, the payload's potential M g z_c (the agents'
    weight is cancelled by their thrust), the cables' elastic energy."""
    x, v = layout.view(Y, "x"), layout.view(Y, "v")
    x_c, v_c = layout.view(Y, "x_c"), layout.view(Y, "v_c")
    m = p.core.agent[:, 0]
    r = np.array(HOOKS)
    stretch = np.linalg.norm(x - (x_c[:, None, :] + r), axis=2) - p.cable.L
    return (0.5 * (m * (v ** 2).sum(axis=2)).sum(axis=1) + 0.5 * M * (v_c ** 2).sum(axis=1)
            + M * G * x_c[:, 2] + 0.5 * p.cable.k * (np.maximum(stretch, 0.0) ** 2).sum(axis=1))


@pytest.mark.parametrize("case", ["slack and taut", "taut"])
def test_energy_is_conserved_over_10_s_of_free_swinging(case):
    """Three 0.75 kg agents with thrust = weight and a 0.5 kg payload on undamped cables
    inclined 0.2 rad, swinging and falling freely for 10 s (RK4 at 1 ms). "slack and taut":
    the cables start at their rest length and the payload is thrown up at 2 m/s: they go
    slack and snap taut again and again (over a thousand transitions, the cables flickering
    about their rest length); the total mechanical energy stays within 5e-6 of the initial
    kinetic energy (measured 6.2e-7, 1.8e-8 at 0.5 ms: the kinks of the tension, which a
    fixed step straddles, dominate). "taut": started at the stretch of the team's free fall,
    T_i cos(theta) = g / (3 / M + 1 / m), and swinging sideways, the cables never go slack;
    within 1e-8 (measured 1.4e-9, RK4's smooth-path error)."""
    h = np.array(HOOKS)
    u = np.column_stack([4 * h[:, :2], np.ones(3)])
    u /= np.linalg.norm(u, axis=1)[:, None]
    if case == "taut":
        v, stretch, bound = (0.3, 0.1, 0.0), G / (3 / 0.5 + 1 / 0.75) / u[0, 2] / 5000.0, 1e-8
    else:
        v, stretch, bound = (0.5, 0.3, 2.0), 0.0, 5e-6
    sc, p, y0, layout = passive(h + (1.0 + stretch) * u, HOOKS, (0.0, 0.0, 0.0), v, m=0.75,
                                t_final=10.0, still=False)
    t, Y, S = run_held(sc, p, y0)
    E = energy(Y, layout, p, 0.5)
    drift = np.abs(E - E[0]).max() / (0.5 * 2.75 * np.dot(v, v))   # of the initial kinetic
    flags = split_signals(S, p.n)["taut"]
    changes = sum(len(c) for c in _transitions(t, flags))
    if case == "taut":
        assert flags.min() == 1 and changes == 0
    else:
        assert flags.min() == 0 and flags.max() == 1 and changes > 100
    assert drift < bound, drift


def _transitions(t, flags):
    return [np.nonzero(np.diff(flags[:, i]) != 0)[0] for i in range(flags.shape[1])]


def test_a_point_mass_on_a_cable_swings_at_sqrt_g_over_L():
    """One agent hovering (a 1e8 kg agent with thrust = weight: a fixed point), a 0.5 kg point
    mass on a 1 m cable displaced 0.01 rad: its period from 10 swings gives sqrt(g / L)
    within 1e-3, and sqrt(g / (L + M g / k_c)) of the statically stretched cable within
    2e-5 (the remainder: the amplitude's (1 + theta^2 / 16) and the RK4 step)."""
    L, k, M, th = 1.0, 5000.0, 0.5, 0.01
    ell = L + M * G / k
    x0 = (ell * math.sin(th), 0.0, 2.0 - ell * math.cos(th))
    sc, p, y0, layout = passive([[0.0, 0.0, 2.0]], [[0.0, 0.0, 0.001]], np.subtract(x0, (0, 0, 0.001)),
                                L=L, k=k, M=M, t_final=21.0)
    t, Y, _ = run_held(sc, p, y0)
    x = layout.view(Y, "x_c")[:, 0]
    k_up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    crossings = t[k_up] - x[k_up] * (t[k_up + 1] - t[k_up]) / (x[k_up + 1] - x[k_up])
    period = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    omega = 2 * math.pi / period
    assert len(crossings) >= 10
    assert abs(omega / math.sqrt(G / L) - 1) < 1e-3
    assert abs(omega / math.sqrt(G / ell) - 1) < 2e-5


# --- MuJoCo -------------------------------------------------------------------------------

ANCHORS = [[0.6, 0.0, 2.0], [-0.3, 0.52, 2.0], [-0.3, -0.52, 2.0]]


def _mujoco(x0, v0, L, k, limited, hooks, M=0.5, dt=1e-3, steps=3000):
    """The same passive system in MuJoCo: a 0.5 kg body on three slide joints (the point
    mass's coordinates), three spatial tendons from world sites; ``limited``: a tendon range
    [0, L] (MuJoCo's soft constraint), else a spring k with a dead band [0, L]. RK4 at dt."""
    import mujoco

    sites = "".join(f'<site name="a{i}" pos="{a[0]} {a[1]} {a[2]}"/>' for i, a in enumerate(ANCHORS))
    hs = "".join(f'<site name="b{i}" pos="{h[0]} {h[1]} {h[2]}"/>' for i, h in enumerate(hooks))
    law = f'limited="true" range="0 {L}"' if limited else f'stiffness="{k}" springlength="0 {L}"'
    tendons = "".join(f'<spatial {law}><site site="a{i}"/><site site="b{i}"/></spatial>'
                      for i in range(3))
    xml = f"""<mujoco><option timestep="{dt}" integrator="RK4" gravity="0 0 -{G}"/>
      <worldbody>{sites}<body pos="0 0 0">
        <joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" axis="0 1 0"/>
        <joint name="z" type="slide" axis="0 0 1"/>
        <geom type="sphere" size="0.05" mass="{M}" contype="0" conaffinity="0"/>{hs}</body>
      </worldbody><tendon>{tendons}</tendon></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = x0, v0
    out = [d.qpos.copy()]
    for _ in range(steps):
        mujoco.mj_step(m, d)
        out.append(d.qpos.copy())
    return np.array(out)


def test_mujoco_gives_the_same_payload_trajectory():
    """A 0.5 kg payload dropped on three slack 1 m cables from fixed points, off centre and
    moving sideways: it falls, the cables snap taut one after another, and it bounces and
    swings for 3 s.

    MuJoCo with the same model (tendons with a spring of stiffness k_c and a dead band
    [0, L]: an undamped cable) and the same RK4 step gives the same payload trajectory to
    1e-7 m over the first second (the drop and the first snaps: measured 4.3e-8) and 1e-3 m
    over 3 s (2.9e-4): each snap is a kink that the two evaluate at different points of a
    step, and the bouncing amplifies those rounding-level differences.

    MuJoCo's own cable, a tendon with a limit (range [0, L], its default soft constraint:
    time constant 0.02 s, damping ratio 1), catches the payload inelastically; against our
    cable with the damping c_c = 50 N s/m it stays within 2 cm over the 3 s (1.4 cm
    measured: the constraint's softness and dissipation differ from the spring-damper's during
    each catch) and the payload comes to rest at the same place to 1 mm (0.27 mm: the static
    stretches M g / k of the two, MuJoCo's from its constraint impedance)."""
    pytest.importorskip("mujoco")
    x0, v0 = np.array([0.1, -0.05, 1.3]), np.array([0.3, 0.2, 0.0])   # all three slack
    sc, p, y0, layout = passive(ANCHORS, HOOKS, x0, v0)
    t, Y, S = run_held(sc, p, y0)
    ours = layout.view(Y, "x_c")
    flags = split_signals(S, p.n)["taut"]
    assert flags[0].max() == 0 and flags.max(axis=0).min() == 1   # a slack-to-taut drop
    spring = np.abs(ours - _mujoco(x0, v0, 1.0, 5000.0, False, HOOKS)).max(axis=1)
    assert spring[t <= 1.0].max() < 1e-7 and spring.max() < 1e-3
    sc, p, y0, layout = passive(ANCHORS, HOOKS, x0, v0, c=50.0)
    damped = layout.view(run_held(sc, p, y0)[1], "x_c")
    limit = np.abs(damped - _mujoco(x0, v0, 1.0, 5000.0, True, HOOKS)).max(axis=1)
    assert limit.max() < 0.02 and limit[-1] < 1e-3


# --- the lift-off scenario --------------------------------------------------------------------

def test_lift_off_from_the_floor_then_the_waypoints():
    """cable/lift-off: the payload rests on the floor with the cables slack; each cable goes
    taut once, between 0.2 s and 1.5 s, the floor then lets go of the payload, and it tracks
    its waypoint path within 5 cm from 2 s on, 5 mm at the end."""
    traj = cl.simulate(cl.load_scenario("cable/lift-off"))
    assert traj.ok
    t, floor = traj.t, traj["floor_force"][:, 2]
    assert floor[0] == pytest.approx(0.5 * G, rel=0.01)   # resting on the floor
    events = cable_transitions(traj)
    assert all(len(e) == 1 and e[0][1] == "taut" and 0.2 < e[0][0] < 1.5 for e in events), events
    taut = max(e[0][0] for e in events)
    lifted = t[np.nonzero(floor > 0)[0][-1] + 1]
    assert taut <= lifted < 1.6
    assert traj["x_c"][-1, 2] > 1.0
    err = np.linalg.norm(traj["x_c"] - traj["x_d"][:, 0], axis=1)
    assert err[t >= 2.0].max() < 0.05 and err[-1] < 5e-3


def test_a_downdraft_slackens_the_cables_and_the_team_recovers():
    """cable/gust: a 12 m/s downdraft at 9 s pushes the agents down onto their slack cables
    (each goes slack inside the gust, 9.0-9.4 s, and is taut again before 9.5 s); the payload,
    knocked up to 0.4 m off its waypoint, is back within 2 cm by 12.5 s and 5 mm at 13 s."""
    traj = cl.simulate(cl.load_scenario("cable/gust"))
    assert traj.ok
    for events in cable_transitions(traj):
        late = [e for e in events if e[0] > 8.0]
        assert late[0][1] == "slack" and 9.0 < late[0][0] < 9.4, events
        assert late[-1][1] == "taut" and late[-1][0] < 9.5, events
    t = traj.t
    err = np.linalg.norm(traj["x_c"] - traj["x_d"][:, 0], axis=1)
    assert 0.1 < err[(t > 9.0) & (t < 11.0)].max() < 0.5
    assert err[t >= 12.5].max() < 0.02 and err[t >= 13.0].max() < 5e-3


def test_six_agents_agree_on_their_share_on_cables():
    """cable/six: the lift-consensus law (4.16) on a ring of six, on cables: the estimates
    agree on M_c / 6 = 0.2 kg (spread below 1e-6 kg at 30 s), the sum is the payload's mass,
    and no cable goes slack after the first instant."""
    traj = cl.simulate(cl.load_scenario("cable/six"))
    assert traj.ok
    M = traj["M_hat"][-1]
    assert np.ptp(M) < 1e-6 and M.sum() == pytest.approx(1.2, abs=1e-5)
    assert all(len(e) <= 1 for e in cable_transitions(traj))
    assert traj["taut"][traj.t > 0.05].min() == 1.0


def test_cable_figures_draw(tmp_path):
    traj = cl.simulate(cl.load_scenario("cable/hover", {"simulation.t_final": 0.5}))
    from cooplift.plot.figures import save_figures

    paths = save_figures(traj, ["cables", "taut", "cable-path"], tmp_path)
    assert len(paths) == 3 and all(p.stat().st_size > 1000 for p in paths)


# --- waypoints --------------------------------------------------------------------------------

def test_two_waypoints_give_the_rest_to_rest_polynomials():
    """Between two waypoints at rest, minimum snap is p0 + (p1 - p0) (35 s^4 - 84 s^5 +
    70 s^6 - 20 s^7) and minimum jerk p0 + (p1 - p0) (10 s^3 - 15 s^4 + 6 s^5)."""
    p0, p1 = np.array([0.0, 1.0, 2.0]), np.array([3.0, -1.0, 2.5])
    t = np.linspace(1.0, 3.0, 41)
    s = (t - 1.0) / 2.0
    snap = p0 + np.outer(35 * s ** 4 - 84 * s ** 5 + 70 * s ** 6 - 20 * s ** 7, p1 - p0)
    jerk = p0 + np.outer(10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5, p1 - p0)
    np.testing.assert_allclose(waypoints.evaluate([1.0, 3.0], [p0, p1], t), snap, atol=1e-12)
    np.testing.assert_allclose(waypoints.evaluate([1.0, 3.0], [p0, p1], t, "jerk"), jerk,
                               atol=1e-12)


def test_minimum_snap_passes_the_waypoints_with_six_continuous_derivatives():
    """Through five waypoints: at each, the position is the waypoint and the derivatives 1..6
    from either side agree (to 1e-9 of their scale); the 7th jumps (a minimum-snap path is
    C^6, not C^7); the compiled reference table logs the same path."""
    times = [0.0, 1.0, 2.5, 4.0, 6.0]
    pts = [[0, 0, 1], [1, 0.5, 1], [1.5, -0.5, 1.2], [0.5, -1, 1], [0, 0, 1]]
    for k, tk in enumerate(times):
        np.testing.assert_allclose(waypoints.evaluate(times, pts, tk), [pts[k]], atol=1e-12)
    C = waypoints.coefficients(times, pts)
    for k in range(1, len(times) - 1):
        h = times[k] - times[k - 1]
        for d in range(1, 8):
            left = sum(math.factorial(j) / math.factorial(j - d) * h ** (j - d) * C[k - 1, j]
                       for j in range(d, 8))
            right = math.factorial(d) * C[k, d]
            gap = np.abs(left - right).max() / max(np.abs(right).max(), 1.0)
            assert (gap < 1e-9) if d <= 6 else (gap > 1e-3), (k, d, gap)
    sc = cl.load_scenario("cable/plate", {"simulation.t_final": 1.0, "claims": [],
                                          "control.trajectory.times": times,
                                          "control.trajectory.points": pts})
    traj = cl.simulate(sc)
    np.testing.assert_allclose(traj["x_d"][:, 0], waypoints.evaluate(times, pts, traj.t),
                               atol=1e-12)
    np.testing.assert_allclose(traj["x_d"][:, 1], waypoints.evaluate(times, pts, traj.t,
                                                                     derivative=1), atol=1e-11)
    np.testing.assert_allclose(traj["v_d"][:, 0], traj["x_d"][:, 1], atol=1e-12)


# --- bad input --------------------------------------------------------------------------------

def _doc(**changes):
    doc = {"name": "c", "payload": {"mass": 0.5, "position": [0, 0, 1]},
           "cable": {"length": 1.0}, "attitude": {"loop": "ideal"},
           "control": {"law": "cable", "trajectory": {"times": [0, 1],
                                                      "points": [[0, 0, 1], [0, 0, 1]]}},
           "agents": [{"attachment": h} for h in HOOKS]}
    for path, value in changes.items():
        t = doc
        keys = path.split("__")
        for key in keys[:-1]:
            t = t[int(key)] if key.isdigit() else t[key]
        t[int(keys[-1]) if keys[-1].isdigit() else keys[-1]] = value
    return doc


def _refused(doc):
    with pytest.raises(ScenarioError) as e:
        from_dict(doc, "s.toml")
    msg = str(e.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("length", [0.0, -1.0])
def test_a_zero_or_negative_cable_length_is_refused(length):
    assert _refused(_doc(cable__length=length)).startswith("s.toml: cable.length: ")
    msg = _refused(_doc(agents__1__cable_length=length))
    assert msg.startswith("s.toml: agents.1.cable_length: ") and "greater than 0" in msg


def test_rigid_attachments_that_cannot_balance_the_moment_are_refused():
    rigid = {"kind": "rigid", "mass": 1.0, "inertia": [0.03, 0.03, 0.06], "position": [0, 0, 1]}
    line = _doc(payload=rigid, agents=[{"attachment": [x, 0.0, 0.0]} for x in (-0.3, 0.1, 0.3)])
    assert "collinear" in _refused(line) and "agents.attachment" in _refused(line)
    aside = _doc(payload=rigid, agents=[{"attachment": [x, y, 0.0]}
                                        for x, y in ((0.2, 0.0), (0.4, 0.1), (0.4, -0.1))])
    msg = _refused(aside)
    assert msg.startswith("s.toml: agents.attachment: ") and "cables only pull" in msg
    from_dict(_doc(payload=rigid, agents=[{"attachment": [x, y, 0.0]}
                                          for x, y in ((0.3, 0.0), (-0.2, 0.2), (-0.2, -0.2))]))


def test_a_path_needs_two_waypoints_at_increasing_times():
    one = _doc(control__trajectory={"times": [0.0], "points": [[0, 0, 1]]})
    assert _refused(one).startswith("s.toml: control.trajectory.points: a path needs at least 2")
    back = _doc(control__trajectory={"times": [0.0, 2.0, 1.0], "points": [[0, 0, 1]] * 3})
    assert _refused(back).startswith("s.toml: control.trajectory.times: must increase strictly")
    count = _doc(control__trajectory={"times": [0.0, 1.0, 2.0], "points": [[0, 0, 1]] * 2})
    assert "one time per waypoint" in _refused(count)
    assert "needs trajectory" in _refused(_doc(control={"law": "cable"}))


def test_a_cable_that_starts_stretched_runs_and_is_reported_taut(tmp_path):
    """An agent starting farther from its hook than the rest length: a warning (valid), and
    the run starts with that cable taut at k_c (|d| - L)."""
    doc = _doc(agents__0__position=[0.05, 0.0, 2.01])   # 1.01 m above its hook
    sc = from_dict(doc)
    found = warnings_of(sc)
    assert len(found) == 1 and "cable 1 starts taut" in found[0] and "0.01 m" in found[0]
    with pytest.warns(ScenarioWarning, match="cable 1 starts taut"):   # simulate warns
        traj = cl.simulate(cl.load_scenario(_write(tmp_path, doc), {"simulation.t_final": 0.02}))
    assert traj["taut"][0].tolist() == [1.0, 0.0, 0.0]
    assert traj["tension"][0, 0] == pytest.approx(5000.0 * 0.01, rel=1e-9)


def _write(tmp_path, doc):
    import tomli_w

    f = tmp_path / "c.toml"
    f.write_bytes(tomli_w.dumps(doc).encode())
    return f


def test_the_cli_names_the_field_of_a_bad_cable_in_one_line(tmp_path):
    r = cooplift("run", _write(tmp_path, _doc(cable__length=0.0)))
    assert r.returncode != 0 and "Traceback" not in r.stderr
    lines = [line for line in r.stderr.splitlines() if "cable.length" in line]
    assert len(lines) == 1 and "greater than 0" in lines[0]
