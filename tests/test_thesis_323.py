"""Thesis 3.2.3 and section 2.6: the geometric SE(3) attitude loop in the closed loop."""

import numpy as np
import pytest

import cooplift as cl
from cooplift import integrate
from cooplift.analysis import settling_time
from cooplift.assembly import build, state_layout
from cooplift.trajectory import split_signals


@pytest.fixture(scope="module")
def run_323():
    return cl.simulate(cl.load_scenario("thesis/3.2.3"))


def test_velocities_forces_and_attitude_error_converge(run_323):
    assert np.allclose(run_323["v"][-1], [2.0, 0.0, 0.0], atol=1e-6)
    assert np.allclose(run_323["v_c"][-1], [2.0, 0.0, 0.0], atol=1e-6)
    assert np.allclose(run_323["f"][-1], [[0, 2, 7.3575], [0, -2, 7.3575]], atol=1e-5)
    assert run_323["psi_att"][-1].max() < 1e-9
    # the exact law asks for large moments in the first instants (docs/thesis-notes.md):
    # measured 36.4 N m on one axis, 38.6 N m in norm, at the logged 10 ms rows
    assert 30.0 < np.abs(run_323["torque"]).max() < 45.0


def _signals_at(p, y, t):
    return split_signals(integrate.signals_at(np.array([t]), y[None, :], p), p.n)


def test_desired_attitude_rates_match_finite_differences_along_the_run(run_323):
    """Rd', Rd'' logged by the loop against central differences of Rd along the solution
    (states at t -/+ h from RK4 at h/20 steps); Omega_d against vee(Rd^T Rd'_FD)."""
    p, _ = build(cl.load_scenario("thesis/3.2.3"))
    h1, h2 = 1e-5, 1e-4   # first and second differences (rounding grows as 1/h^2)
    for t in (0.02, 0.3, 2.0, 8.0):
        y = run_323.states[int(round(t / 0.01))]
        now = _signals_at(p, y, t)

        def Rd_at(h):
            y_h = integrate.fixed_step(y, t, h / 20, 2, 20, p, integrate.TABLEAUX["rk4"])[1][-1]
            return _signals_at(p, y_h, t + h)["R_des"]

        Rd = now["R_des"]
        fd1 = (Rd_at(h1) - Rd_at(-h1)) / (2 * h1)
        fd2 = (Rd_at(h2) - 2 * Rd + Rd_at(-h2)) / h2**2
        scale1 = max(np.abs(now["R_des_rate"]).max(), 1e-3)
        scale2 = max(np.abs(now["R_des_accel"]).max(), 1e-2)
        assert np.abs(now["R_des_rate"] - fd1).max() / scale1 < 1e-5, t
        assert np.abs(now["R_des_accel"] - fd2).max() / scale2 < 1e-3, t
        for i in range(p.n):
            A = Rd[0, i].T @ fd1[0, i]
            vee = 0.5 * np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
            assert np.abs(now["Omega_des"][0, i] - vee).max() < 1e-5 * max(1.0, np.abs(vee).max())


#: 60 s at RK8 2 ms: the scenario's 10 ms step damps the 41 Hz modes numerically by 0.035 1/s
#: (RK8's |R(i omega h)| at omega h = 2.58), more than the shortcut's x mode decays or grows.
LONG = {"simulation.t_final": 60.0, "simulation.dt": 0.002, "simulation.output_dt": 0.002}


def _ptp(r, a, b):
    """Peak-to-peak of f_i - f_i^d over [a, b) s: array (agent, axis)."""
    e = r["f_error"][(r.t >= a) & (r.t < b)]
    return e.max(axis=0) - e.min(axis=0)


@pytest.fixture(scope="module")
def feedforward_runs():
    sc = cl.variant(cl.load_scenario("thesis/3.2.3"), LONG)
    return {ff: cl.simulate(cl.variant(sc, {"attitude.feedforward": ff})) for ff in ("exact", "zero")}


def test_exact_feedforward_damps_every_contact_force_ring_and_the_shortcut_not_the_x_ring(
        feedforward_runs):
    """docs/thesis-notes.md, "Exact feed-forward against the shortcut": peak-to-peak of
    f_i - f_i^d on every agent and axis (tools/spring_modes.py prints the table)."""
    exact, zero = feedforward_runs["exact"], feedforward_runs["zero"]
    assert exact.ok and zero.ok
    # exact: every component down by > 1e3 from 5-10 s to 40-60 s, below 1e-6 N at the end
    # (measured at most 3.8e-3 N in 5-10 s; 1.9e-7 N in 40-60 s, f_x's floor)
    assert np.all(_ptp(exact, 5, 10) < 1e-2)
    assert np.all(_ptp(exact, 40, 60) < 1e-6)
    # shortcut, x (both agents): the 41 Hz ring does not decay (3.3, 3.0, 3.0, 3.0 N in 5-10,
    # 10-20, 20-40, 40-60 s)
    x = np.array([_ptp(zero, a, b)[:, 0] for a, b in ((10, 20), (20, 40), (40, 60))])
    assert np.all((x > 2.7) & (x < 3.3))
    assert np.all((x[2] / x[0] > 0.98) & (x[2] / x[0] < 1.05))
    # y: decays at about 0.06 1/s (1.4e-3, 7.6e-4, 2.3e-4 N)
    y_late = _ptp(zero, 40, 60)[:, 1]
    assert np.all((y_late > 1e-4) & (y_late < 5e-4))
    assert np.all(y_late / _ptp(zero, 10, 20)[:, 1] < 0.3)
    # z: 0.076 N in 5-10 s, 9.4e-6 N in 40-60 s (the x ring's second harmonic)
    assert np.all(_ptp(zero, 5, 10)[:, 2] > 10 * _ptp(exact, 5, 10)[:, 2])
    assert np.all(_ptp(zero, 40, 60)[:, 2] < 5e-5)
    # the x ring is at the team mode's 41.09 Hz and grows at about 4e-4 1/s (eigenvalue 4.4e-4)
    for i in range(2):
        e = zero["f_error"][:, i, 0]
        m = zero.t >= 10.0
        spec = np.abs(np.fft.rfft((e[m] - e[m].mean()) * np.hanning(m.sum())))
        assert np.fft.rfftfreq(m.sum(), 0.002)[np.argmax(spec)] == pytest.approx(41.09, abs=0.05)
        mids = np.arange(10.5, 60.0, 1.0)
        amp = [np.ptp(e[(zero.t >= t - 0.5) & (zero.t < t + 0.5)]) for t in mids]
        growth = np.polyfit(mids, np.log(amp), 1)[0]
        assert 2e-4 < growth < 8e-4, growth


def test_the_shortcut_leaves_two_spring_modes_unstable(feedforward_runs):
    """Eigenvalues of the closed loop's Jacobian at the converged end state (docs/thesis-notes.md):
    with the exact terms every spring mode decays at Gamma/(4m) = 1.667 1/s (agents with each
    other against the payload, 258.2 rad/s) or Gamma/(2m) = 3.333 1/s (agents against each
    other, 182.6 rad/s); with the shortcut one of each pair (x) grows, at 4.4e-4 and 1.8e-3 1/s."""
    sc = cl.variant(cl.load_scenario("thesis/3.2.3"), LONG)
    y, t = feedforward_runs["exact"].states[-1], feedforward_runs["exact"].t[-1]
    spring = {}
    for ff in ("exact", "zero"):
        p, _ = build(cl.variant(sc, {"attitude.feedforward": ff}))
        lam = np.linalg.eigvals(integrate.jacobian(p, y, t))
        spring[ff] = lam[lam.imag > 50.0]
        assert spring[ff].size == 6 and np.all(lam.real < 1e-2)
    team = spring["exact"][np.abs(spring["exact"].imag - 258.2) < 1]
    squeeze = spring["exact"][np.abs(spring["exact"].imag - 182.5) < 1]
    assert team.size == squeeze.size == 3
    assert np.allclose(team.real, -5.0 / 3.0, rtol=0.01)
    assert np.allclose(squeeze.real, -10.0 / 3.0, rtol=0.01)
    growing = spring["zero"][spring["zero"].real > 0]
    growing = growing[np.argsort(growing.imag)]
    assert growing.size == 2
    assert growing.real == pytest.approx([1.77e-3, 4.4e-4], rel=0.05)      # 182.57j, 258.20j
    assert growing.imag == pytest.approx([182.57, 258.20], abs=0.05)
    rest = np.sort(spring["zero"][spring["zero"].real < 0].real)
    assert rest == pytest.approx([-3.27, -1.64, -0.0587, -0.0297], rel=0.02)   # z, z, y, y


def test_the_scenario_step_damps_the_shortcut_x_ring_numerically():
    """At 3.2.3's own RK8 10 ms the shortcut's x ring decays (2.1, 1.5, 0.74 N in 10-20,
    20-40, 40-60 s, about 0.035 1/s): RK8's damping at omega h = 2.58, not the model's."""
    sc = cl.variant(cl.load_scenario("thesis/3.2.3"),
                    {"simulation.t_final": 60.0, "attitude.feedforward": "zero"})
    r = cl.simulate(sc)
    x = np.array([_ptp(r, a, b)[:, 0] for a, b in ((10, 20), (40, 60))])
    assert np.all((x[0] > 1.8) & (x[0] < 2.4) & (x[1] > 0.6) & (x[1] < 0.9))
    R = integrate.amplification(integrate.TABLEAUX["rk8"], 1j * 258.2 * 0.01)
    assert -np.log(abs(R)) / 0.01 == pytest.approx(0.035, rel=0.02)


def _drift(R):
    """max ||R^T R - I|| (entries) over rows and agents of R (k, agent, 3, 3)."""
    return np.abs(np.einsum("kiab,kiac->kibc", R, R) - np.eye(3)).max()


def test_rotation_stays_orthonormal_over_60_s():
    """docs/thesis-notes.md, "Keeping R on SO(3)": with the Newton-Schulz step after every
    integrator step the drift stays at rounding (measured 2.7e-15, RK8 10 ms; 1.3e-15, RK4
    2 ms); without it, RK4 at 2 ms leaves 7e-7 after the first 0.5 s and 7.9e-7 at 60 s."""
    sc = cl.variant(cl.load_scenario("thesis/3.2.3-rotating"), {"simulation.t_final": 60.0})
    r = cl.simulate(sc)
    assert r.ok and _drift(r["R"]) < 1e-14
    rk4 = cl.variant(sc, {"simulation.method": "rk4", "simulation.dt": 0.002})
    p, y0 = build(rk4)
    drift = {}
    for reproject in (0, 1):
        q = p._replace(rotation=p.rotation._replace(reproject=reproject))
        _, Y, _, rows, _ = integrate.fixed_step(y0, 0.0, 0.002, 6001, 5, q,
                                                integrate.TABLEAUX["rk4"], log=False)
        R = np.stack([Y[:rows, state_layout(rk4).index("R", i)] for i in range(2)], axis=1)
        drift[reproject] = (_drift(R[:51].reshape(-1, 2, 3, 3)), _drift(R.reshape(-1, 2, 3, 3)))
    assert drift[1][1] < 1e-14
    assert 3e-7 < drift[0][0] < 2e-6 and 3e-7 < drift[0][1] < 2e-6


def test_inverted_quadcopter_recovers_only_with_the_projected_clipped_thrust():
    sc = cl.load_scenario("examples/inverted-recovery")
    good = cl.simulate(sc)
    assert good.ok and good["psi_att"][-1, 0] < 1e-9
    # docs/thesis-notes.md: Psi < 1e-9 from 8.24 s, 25.0 m lost while upside down
    assert settling_time(good.t, good["psi_att"][:, 0], 0.0, 1e-9) == pytest.approx(8.24, abs=0.1)
    lost = good["x"][0, 0, 2] - good["x"][:, 0, 2].min()
    assert lost == pytest.approx(25.0, abs=0.2)
    for bad, stop in (({"attitude.thrust": "norm", "attitude.thrust_clip": False}, 0.536),  # (2.20)
                      ({"attitude.loop": "pd"}, 0.566)):                       # Euler PD (2.16)
        r = cl.simulate(cl.variant(sc, bad))
        assert not r.ok and r.meta["status"]["code"] == cl.status.BOUND
        assert r.meta["status"]["time"] == pytest.approx(stop, abs=0.01)
        assert r["thrust"].max() > 10 * good["thrust"][0, 0]     # runs away: 481 N, 486 N


def test_euler_path_reports_gimbal_lock():
    sc = cl.variant(cl.load_scenario("thesis/3.2.2"),
                    {"agents[0].euler": [0.0, np.radians(89.99), 0.0]})
    r = cl.simulate(sc)
    assert not r.ok and r.meta["status"]["code"] == cl.status.GIMBAL_LOCK
    assert "gimbal lock" in r.meta["status"]["message"] and r.meta["status"]["agent"] == 1
