"""Geometric SE(3) attitude control (thesis 2.6): exact derivatives checked by finite
differences, the printed errata of (2.46)/(2.50), the guards, the thrust laws, the F', F''
chain of a closed-loop agent, and convergence of a rigid body from 170 degrees."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from cooplift.control import geometric
from cooplift.control.force import commanded_force
from cooplift.geometry import hat, psi_lee, psi_thesis, vee

class _Arrays:
    """The geometric module with its tuple results (vec3.py) returned as numpy arrays."""

    MULTI = {"heading", "desired_attitude", "desired_rates", "unit_vector_derivatives",
             "beta_derivatives", "attitude_errors", "force_derivatives"}

    def __getattr__(self, name):
        obj = getattr(geometric, name)
        if not callable(obj):
            return obj
        if name in self.MULTI:
            return lambda *a: tuple(_array(r) for r in obj(*a))
        return lambda *a: _array(obj(*a))


def _array(r):
    return np.array(r) if isinstance(r, tuple) else r


G = _Arrays()
E3 = np.array([0.0, 0.0, 1.0])
J = np.diag([0.0820, 0.0845, 0.1377])  # kg m^2, thesis 3.2
K_R, K_OMEGA, EPS = 1.5, 1.0, 1.0  # gains of 3.2.3
OMEGA_B1 = np.pi  # rotating heading (2.33)
TS = np.linspace(0.0, 6.0, 61)
H1 = 1e-5  # s, central-difference step for first derivatives
H2 = 3e-5  # s, step of the second central difference (rounding grows as 1/h^2)


def synthetic_force(t):
    """A smooth F(t) with exact derivatives; tilts reach 101 degrees (F_z < 0) and b1d comes
    within 4.6 degrees of b3d (|beta| = 0.08), so the quotient rules are stressed."""
    a, b, c = 1.3, 0.9, 1.7
    F = np.array([12 * np.sin(a * t), 8 * np.sin(b * t + 0.4), 4 + 6 * np.cos(c * t)])
    F_dot = np.array([12 * a * np.cos(a * t), 8 * b * np.cos(b * t + 0.4), -6 * c * np.sin(c * t)])
    F_ddot = np.array([-12 * a * a * np.sin(a * t), -8 * b * b * np.sin(b * t + 0.4),
                       -6 * c * c * np.cos(c * t)])
    return F, F_dot, F_ddot


def attitude(t):
    return G.desired_attitude(*synthetic_force(t), *G.heading(t, OMEGA_B1))


def rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def test_heading():
    b1, b1_dot, b1_ddot = G.heading(3.7, 0.0)
    assert np.array_equal(b1, [1.0, 0.0, 0.0])
    assert not b1_dot.any() and not b1_ddot.any()
    for t in (0.0, 0.3, 1.25):
        b1, b1_dot, b1_ddot = G.heading(t, np.pi)
        np.testing.assert_allclose(b1, [np.cos(np.pi * t), np.sin(np.pi * t), 0.0], atol=1e-15)
        fd1 = (G.heading(t + H1, np.pi)[0] - G.heading(t - H1, np.pi)[0]) / (2 * H1)
        fd2 = (G.heading(t + H1, np.pi)[1] - G.heading(t - H1, np.pi)[1]) / (2 * H1)
        np.testing.assert_allclose(b1_dot, fd1, atol=1e-8)
        np.testing.assert_allclose(b1_ddot, fd2, atol=1e-8)


def test_rd_is_a_rotation_and_tilts_are_large():
    tilt = []
    for t in TS:
        Rd, _, _, status = attitude(t)
        assert status == G.STATUS_OK
        assert np.abs(Rd.T @ Rd - np.eye(3)).max() < 1e-12
        assert abs(np.linalg.det(Rd) - 1.0) < 1e-12
        tilt.append(np.degrees(np.arccos(Rd[2, 2])))
    assert max(tilt) > 100.0


def test_rd_derivatives_match_finite_differences():
    """(2.40)-(2.50) as corrected: measured max relative errors 5e-8 (Rd') and 7e-7 (Rd'')."""
    for t in TS:
        Rd, Rd_dot, Rd_ddot, _ = attitude(t)
        fd1 = (attitude(t + H1)[0] - attitude(t - H1)[0]) / (2 * H1)
        fd2 = (attitude(t + H2)[0] - 2 * Rd + attitude(t - H2)[0]) / H2**2
        assert rel(Rd_dot, fd1) < 1e-6
        assert rel(Rd_ddot, fd2) < 1e-5


def test_desired_rates_match_finite_differences():
    """(2.29) against vee(Rd^T Rd'_FD); (2.31) against the FD derivative of Omega_d."""
    for t in TS:
        Rd, Rd_dot, Rd_ddot, _ = attitude(t)
        Omega_d, Omega_d_dot = G.desired_rates(Rd, Rd_dot, Rd_ddot)
        fd_Rd_dot = (attitude(t + H1)[0] - attitude(t - H1)[0]) / (2 * H1)
        assert rel(Omega_d, vee(Rd.T @ fd_Rd_dot)) < 1e-6
        fd_Omega_d_dot = (G.desired_rates(*attitude(t + H1)[:3])[0]
                          - G.desired_rates(*attitude(t - H1)[:3])[0]) / (2 * H1)
        assert rel(Omega_d_dot, fd_Omega_d_dot) < 1e-6


def test_printed_first_columns_of_2_46_and_2_50_are_wrong():
    """(2.46) and (2.50) print beta' and beta'' as the first columns of Rd' and Rd''; finite
    differences reject them (relative errors 0.44 to 12, median 1.24, over the 61 points;
    tools/geometric_numbers.py) and accept the first columns of (2.40) and (2.47) used by
    desired_attitude."""
    for t in TS:
        F, F_dot, F_ddot = synthetic_force(t)
        b1, b1_dot, b1_ddot = G.heading(t, OMEGA_B1)
        b3, b3_dot, b3_ddot = G.unit_vector_derivatives(F, F_dot, F_ddot)
        _, beta_dot, beta_ddot = G.beta_derivatives(b3, b3_dot, b3_ddot, b1, b1_dot, b1_ddot)
        Rd, Rd_dot, Rd_ddot, _ = attitude(t)
        fd1 = (attitude(t + H1)[0][:, 0] - attitude(t - H1)[0][:, 0]) / (2 * H1)
        fd2 = (attitude(t + H2)[0][:, 0] - 2 * Rd[:, 0] + attitude(t - H2)[0][:, 0]) / H2**2
        assert rel(beta_dot, fd1) > 0.3
        assert rel(beta_ddot, fd2) > 0.3
        assert rel(Rd_dot[:, 0], fd1) < 1e-6
        assert rel(Rd_ddot[:, 0], fd2) < 1e-5


def test_guards_report_and_stay_finite():
    zero = np.zeros(3)
    b1, b1_dot, b1_ddot = G.heading(0.0, 0.0)
    cases = [
        (zero, b1, G.STATUS_SMALL_FORCE),
        (np.array([10.0, 0.0, 0.0]), b1, G.STATUS_HEADING_PARALLEL),
        (np.array([-3.0, 0.0, 0.0]), b1, G.STATUS_HEADING_PARALLEL),
        (zero, E3.copy(), G.STATUS_SMALL_FORCE | G.STATUS_HEADING_PARALLEL),
    ]
    for F, b1c, expected in cases:
        Rd, Rd_dot, Rd_ddot, status = G.desired_attitude(F, zero, zero, b1c, b1_dot, b1_ddot)
        assert status == expected
        assert np.isfinite(Rd).all() and np.isfinite(Rd_dot).all() and np.isfinite(Rd_ddot).all()
        assert np.abs(Rd.T @ Rd - np.eye(3)).max() < 1e-12 and abs(np.linalg.det(Rd) - 1) < 1e-12
    # |F| just above F_MIN and b1d just off b3d are still the law, not the fallback
    assert G.desired_attitude(np.array([0.0, 0.0, 2e-6]), zero, zero, b1, zero, zero)[3] == 0
    F = np.array([1.0, 0.0, 1e-5])
    assert G.desired_attitude(F, zero, zero, b1, zero, zero)[3] == 0


def test_thrust_laws_and_their_rate():
    m, g = 0.75, 9.81
    F = np.array([0.0, 0.0, m * g])
    R_level = np.eye(3)
    R_inverted = Rotation.from_rotvec([np.pi, 0.0, 0.0]).as_matrix()
    assert G.thrust(F, R_level, 0, 0) == pytest.approx(m * g)
    assert G.thrust(F, R_level, 1, 0) == pytest.approx(m * g)
    assert G.thrust(F, R_inverted, 0, 1) == pytest.approx(m * g)  # (2.20): full thrust, downwards
    assert G.thrust(F, R_inverted, 1, 0) == pytest.approx(-m * g)  # projection pulls
    assert G.thrust(F, R_inverted, 1, 1) == 0.0  # ... unless clipped
    assert G.thrust_rate(F, np.ones(3), R_inverted, np.ones(3), 1, 1) == 0.0

    # T' along R(t) = R0 exp(hat(Omega) t), i.e. R' = R hat(Omega) (2.25), and F(t) above
    Omega = np.array([0.4, -1.1, 0.7])
    R0 = Rotation.from_rotvec([0.3, 0.2, -0.5]).as_matrix()

    def R_of(t):
        return R0 @ Rotation.from_rotvec(Omega * t).as_matrix()

    for mode in (0, 1):
        for t in (0.2, 1.0, 2.3):
            F, F_dot, _ = synthetic_force(t)
            fd = (G.thrust(synthetic_force(t + H1)[0], R_of(t + H1), mode, 0)
                  - G.thrust(synthetic_force(t - H1)[0], R_of(t - H1), mode, 0)) / (2 * H1)
            assert G.thrust_rate(F, F_dot, R_of(t), Omega, mode, 0) == pytest.approx(fd, rel=1e-7)


# --- a free agent on a spring, closed by the full law: F', F'' against finite differences ---

M_AGENT, GRAV, K_SPRING = 0.75, 9.81, 200.0  # kg, m/s^2, N/m
GAMMA = 5.0 * np.eye(3)  # N s/m, 3.2.3


def v_desired(t):
    v = np.array([2 + 0.5 * np.sin(t), 0.3 * np.cos(0.7 * t), 0.2 * np.sin(1.3 * t)])
    v1 = np.array([0.5 * np.cos(t), -0.21 * np.sin(0.7 * t), 0.26 * np.cos(1.3 * t)])
    v2 = np.array([-0.5 * np.sin(t), -0.147 * np.cos(0.7 * t), -0.338 * np.sin(1.3 * t)])
    return v, v1, v2


def f_desired(t):
    f = np.array([0.3 * np.sin(0.9 * t), 2 + 0.2 * np.cos(1.1 * t),
                  0.75 * GRAV + 0.5 * np.sin(0.6 * t)])
    f1 = np.array([0.27 * np.cos(0.9 * t), -0.22 * np.sin(1.1 * t), 0.3 * np.cos(0.6 * t)])
    f2 = np.array([-0.243 * np.sin(0.9 * t), -0.242 * np.cos(1.1 * t), -0.18 * np.sin(0.6 * t)])
    return f, f1, f2


def anchor(t):
    """Moving attachment point x_c + r of a linear spring, P = k |z|^2 / 2, Hessian k I."""
    return (np.array([2 * t, 0.1 * np.sin(2 * t), 0.02 + 0.05 * np.cos(t)]),
            np.array([2.0, 0.2 * np.cos(2 * t), -0.05 * np.sin(t)]))


def agent_chain(t, y, mode):
    """The right-hand side's evaluation order of geometric.py's module docstring."""
    x, v, R, Omega = y[0:3], y[3:6], y[6:15].reshape(3, 3), y[15:18]
    v_d, v_d1, v_d2 = v_desired(t)
    f_d, f_d1, f_d2 = f_desired(t)
    a, a_dot = anchor(t)
    f, f_dot = K_SPRING * (x - a), K_SPRING * (v - a_dot)
    F = np.array(commanded_force(GAMMA, v, v_d, f_d, M_AGENT, GRAV))
    T = G.thrust(F, R, mode, 1)
    x_ddot = (T * R[:, 2] - f) / M_AGENT - GRAV * E3
    F_dot = G.force_rate(GAMMA, x_ddot, v_d1, f_d1)
    T_dot = G.thrust_rate(F, F_dot, R, Omega, mode, 1)
    x_dddot = (T_dot * R[:, 2] + T * R @ np.cross(Omega, E3) - f_dot) / M_AGENT
    F_ddot = G.force_rate(GAMMA, x_dddot, v_d2, f_d2)
    Rd, Rd_dot, Rd_ddot, status = G.desired_attitude(F, F_dot, F_ddot, *G.heading(t, OMEGA_B1))
    Omega_d, Omega_d_dot = G.desired_rates(Rd, Rd_dot, Rd_ddot)
    M = G.geometric_moment(R, Omega, Rd, Omega_d, Omega_d_dot, J, K_R, K_OMEGA, EPS)
    return dict(F=F, F_dot=F_dot, F_ddot=F_ddot, T=T, x_ddot=x_ddot, x_dddot=x_dddot, M=M,
                status=status)


@pytest.mark.parametrize("mode", [0, 1])
def test_force_derivatives_along_a_closed_loop(mode):
    """F' and F'' from the model quantities (x'' with T, x''' with T' and the spring rate
    k (x' - x_c')) equal finite differences of F and F' along the closed loop (2.19)-(2.28)."""

    def rhs(t, y):
        c = agent_chain(t, y, mode)
        R, Omega = y[6:15].reshape(3, 3), y[15:18]
        Omega_dot = np.linalg.solve(J, c["M"] - np.cross(Omega, J @ Omega))
        return np.concatenate((y[3:6], c["x_ddot"], (R @ hat(Omega)).ravel(), Omega_dot))

    R0 = Rotation.from_rotvec([0.4, -0.3, 0.2]).as_matrix()
    y0 = np.concatenate((anchor(0.0)[0] + [0.0, 0.01, 0.03], [1.0, 0.0, 0.0], R0.ravel(),
                         [0.5, -0.2, 0.1]))
    sol = solve_ivp(rhs, (0.0, 2.0), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    h = 1e-4
    for t in np.linspace(0.1, 1.9, 10):
        c = agent_chain(t, sol.sol(t), mode)
        cp, cm = agent_chain(t + h, sol.sol(t + h), mode), agent_chain(t - h, sol.sol(t - h), mode)
        assert c["status"] == 0 and c["T"] > 0.0
        assert rel(c["F_dot"], (cp["F"] - cm["F"]) / (2 * h)) < 1e-5
        assert rel(c["F_ddot"], (cp["F_dot"] - cm["F_dot"]) / (2 * h)) < 1e-5
    # the all-at-once form (for logging, when x'' and x''' are known) gives the same numbers
    y = sol.sol(1.0)
    c = agent_chain(1.0, y, mode)
    F, F_dot, F_ddot = G.force_derivatives(GAMMA, M_AGENT, GRAV, y[3:6], c["x_ddot"], c["x_dddot"],
                                           *v_desired(1.0), *f_desired(1.0))
    assert np.array_equal(F, c["F"]) and np.array_equal(F_dot, c["F_dot"])
    assert np.array_equal(F_ddot, c["F_ddot"])


# --- a rigid body tracking the time-varying Rd(t) of the synthetic force ---

def test_rigid_body_converges_from_170_degrees():
    """J Omega' = M - Omega x J Omega, R' = R hat(Omega) (2.25), (2.27) under (2.28) with the
    3.2.3 gains, from 170 degrees off Rd(0) at rest. Measured: Psi (Fig. 3.13) falls below
    1e-6 at 6.13 s (6.5e-2 at 3 s, 5.4e-5 at 5 s); docs/geometric.md has 90 and 179 degrees."""
    Jinv = np.linalg.inv(J)

    def rhs(t, y):
        R, Omega = y[:9].reshape(3, 3), y[9:]
        Rd, Rd_dot, Rd_ddot, _ = attitude(t)
        Omega_d, Omega_d_dot = G.desired_rates(Rd, Rd_dot, Rd_ddot)
        M = G.geometric_moment(R, Omega, Rd, Omega_d, Omega_d_dot, J, K_R, K_OMEGA, EPS)
        return np.concatenate(((R @ hat(Omega)).ravel(), Jinv @ (M - np.cross(Omega, J @ Omega))))

    axis = np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)
    R0 = attitude(0.0)[0] @ Rotation.from_rotvec(np.radians(170.0) * axis).as_matrix()
    assert psi_thesis(R0, attitude(0.0)[0]) == pytest.approx(2 * (1 - np.cos(np.radians(170.0))))
    sol = solve_ivp(rhs, (0.0, 7.5), np.concatenate((R0.ravel(), np.zeros(3))), method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.success
    psi = {t: psi_thesis(sol.sol(t)[:9].reshape(3, 3), attitude(t)[0])
           for t in np.arange(0.0, 7.51, 0.25)}
    assert psi[3.0] < 0.1
    assert all(p < 1e-6 for t, p in psi.items() if t >= 6.5)
    assert all(p > 1e-6 for t, p in psi.items() if t <= 6.0)  # the stated time is tight


def test_psi_thesis_is_twice_psi_lee():
    R = Rotation.from_rotvec([0.9, -2.0, 0.4]).as_matrix()
    Rd = Rotation.from_rotvec([-0.3, 0.1, 1.7]).as_matrix()
    assert psi_thesis(R, Rd) == pytest.approx(2 * psi_lee(R, Rd), rel=1e-14)
    assert psi_thesis(R, Rd) == pytest.approx(0.5 * np.linalg.norm(R - Rd) ** 2, rel=1e-12)
