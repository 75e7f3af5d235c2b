"""Payload attitude stabilization with force setpoints (5.1)-(5.21), (5.41)-(5.46), and errata.

Checks: the rigid-payload model against conservation laws, Lambda and its inverse, the
null-space squeeze forces, rank-deficient attachments, the exact f^d' against finite
differences (and the printed (5.42), (5.45) against it), and the closed loop in ideal
actuation (point-mass agents apply F_i of (5.19) directly, linear springs f_i = k z_i),
integrated with scipy's DOP853. Numbers quoted in docs/payload-attitude.md come from here.
"""

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

from cooplift.analysis import settling_time
from cooplift.schema import check_attachments
from cooplift.control.payload_attitude import (
    FD_RATE_EXACT,
    FD_RATE_ZERO,
    attitude_error,
    commanded_forces,
    contact_torque,
    force_setpoint_rates,
    force_setpoints,
    grasp_matrix,
    grasp_pinv,
    null_space_residual,
    setpoint_rates,
    squeeze_forces,
    velocity_errors,
    wrench_setpoint,
)
from cooplift.geometry import E3, qmul, quat_rate, quat_to_R
from cooplift.models.rigid_payload import (
    contact_point_velocities,
    contact_points,
    inertia_inertial,
    payload_accelerations,
)

# 5.5.1 and 5.5.3
S60, C60 = np.sin(np.pi / 3), np.cos(np.pi / 3)
R3 = 0.15 * np.array([[0.0, 1.0, 0.0], [S60, -C60, 0.0], [-S60, -C60, 0.0]])
S3 = np.array([[0.0, -2.0, 0.0], [2.0, 1.0, 0.0], [-2.0, 1.0, 0.0]])
M_C, G, K_SPRING, M_AGENT = 1.5, 9.81, 1000.0, 0.75
I_ISO = np.diag([0.0135, 0.0135, 0.0135])
Q_D_Z90 = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])  # q_v^d = [0, 0, 1/sqrt 2]
V_D = np.array([2.0, 0.0, 0.0])
GAINS_555 = dict(K=0.2, Gamma=0.01, k_q=0.1, k_Omega=0.2)
GAINS_556 = dict(K=1.0, Gamma=0.01, k_q=2.0, k_Omega=1.0)

# A generic configuration: 5 points not in a plane, squeeze forces not in the null space.
R5 = np.array([[0.2, 0.0, 0.05], [0.0, 0.15, -0.03], [-0.12, 0.02, 0.0], [0.03, -0.18, 0.04], [0.05, 0.05, 0.1]])
S5 = np.array([[1.0, -0.5, 0.3], [0.2, 2.0, -1.0], [-1.5, 0.1, 0.4], [0.3, -1.0, 0.0], [0.0, 0.5, 1.2]])


def axis_angle(axis, angle):
    axis = np.asarray(axis, dtype=float)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis / np.linalg.norm(axis)])


# --- a smooth synthetic payload trajectory with exact derivatives --------------------------
# q(t) = qz(alpha) qy(beta) qx(gamma); Omega = 2 vec(q' q*), Omega' = 2 vec(q'' q*) because
# vec(q' q'*) = 0.

def _elementary(theta, dtheta, ddtheta, axis):
    c, s = np.cos(theta / 2), np.sin(theta / 2)
    e = np.concatenate([[c], s * axis])
    de = 0.5 * dtheta * np.concatenate([[-s], c * axis])
    dde = 0.5 * ddtheta * np.concatenate([[-s], c * axis]) - 0.25 * dtheta**2 * e
    return e, de, dde


def trajectory(t):
    """(q, Omega_c, Omega_c', x_c, x_c') of a tumbling, translating payload at time t."""
    angles = [
        (0.7 * np.sin(1.3 * t) + 0.2, 0.91 * np.cos(1.3 * t), -1.183 * np.sin(1.3 * t), np.array([0.0, 0.0, 1.0])),
        (0.5 * np.cos(0.9 * t), -0.45 * np.sin(0.9 * t), -0.405 * np.cos(0.9 * t), np.array([0.0, 1.0, 0.0])),
        (0.4 * t + 0.3 * np.sin(2 * t), 0.4 + 0.6 * np.cos(2 * t), -1.2 * np.sin(2 * t), np.array([1.0, 0.0, 0.0])),
    ]
    (A, dA, ddA), (B, dB, ddB), (C, dC, ddC) = [_elementary(*a) for a in angles]

    def m3(x, y, z):
        return np.array(qmul(qmul(x, y), z))

    q = m3(A, B, C)
    dq = m3(dA, B, C) + m3(A, dB, C) + m3(A, B, dC)
    ddq = m3(ddA, B, C) + m3(A, ddB, C) + m3(A, B, ddC) + 2 * (m3(dA, dB, C) + m3(dA, B, dC) + m3(A, dB, dC))
    q_conj = q * [1, -1, -1, -1]
    Omega = 2 * np.array(qmul(dq, q_conj))[1:]
    Omega_dot = 2 * np.array(qmul(ddq, q_conj))[1:]
    x_c = np.array([np.sin(t), 0.5 * t**2, np.cos(3 * t)])
    x_c_dot = np.array([np.cos(t), t, -3 * np.sin(3 * t)])
    return q, Omega, Omega_dot, x_c, x_c_dot


TIMES = [0.0, 0.37, 1.1, 2.5]


def test_synthetic_trajectory_obeys_quaternion_kinematics():
    for t in TIMES:
        q, Omega, Omega_dot, _, _ = trajectory(t)
        h = 1e-6
        dq = (trajectory(t + h)[0] - trajectory(t - h)[0]) / (2 * h)
        assert np.allclose(dq, quat_rate(q, Omega), atol=1e-8)
        dOmega = (trajectory(t + h)[1] - trajectory(t - h)[1]) / (2 * h)
        assert np.allclose(dOmega, Omega_dot, atol=1e-7)
        assert np.linalg.norm(Omega) > 0.3


# --- model (5.5)-(5.9) ---------------------------------------------------------------------

def test_contact_point_velocity_is_the_derivative_of_5_5():
    """(5.6) with the d/dt restored: a_i' = x_c' + Omega_c x R_c r_i."""
    h = 1e-6
    for t in TIMES:
        q, Omega, _, x_c, x_c_dot = trajectory(t)
        fd = (contact_points(trajectory(t + h)[3], trajectory(t + h)[0], R5)
              - contact_points(trajectory(t - h)[3], trajectory(t - h)[0], R5)) / (2 * h)
        assert np.allclose(contact_point_velocities(x_c_dot, q, Omega, R5), fd, atol=1e-8)
        assert np.allclose(contact_points(x_c, q, R5), x_c + R5 @ quat_to_R(q).T)


def _free_payload_rhs(t, y, I_body):
    q = y[0:4] / np.linalg.norm(y[0:4])
    _, Omega_dot = payload_accelerations(q, y[4:7], np.zeros((1, 3)), np.zeros((1, 3)), 1.0, I_body, 0.0)
    out = np.empty(7)
    out[0:4] = quat_rate(q, y[4:7])
    out[4:7] = Omega_dot
    return out


def test_torque_free_payload_conserves_momentum_and_energy():
    """Corrected (5.9), non-isotropic inertia: J Omega and 0.5 Omega^T J Omega are constant."""
    I_body = np.diag([0.010, 0.0135, 0.020])
    y0 = np.concatenate([axis_angle([1, 2, -1], 0.8), [3.0, -1.0, 2.0]])
    sol = solve_ivp(_free_payload_rhs, (0, 5), y0, method="DOP853", rtol=1e-11, atol=1e-12, args=(I_body,))
    L, E = [], []
    for y in sol.y.T:
        q = y[0:4] / np.linalg.norm(y[0:4])
        J = inertia_inertial(q, I_body)
        L.append(J @ y[4:7])
        E.append(0.5 * y[4:7] @ J @ y[4:7])
    L, E = np.array(L), np.array(E)
    assert np.abs(L - L[0]).max() < 1e-9 * np.linalg.norm(L[0])
    assert np.abs(E - E[0]).max() < 1e-9 * E[0]
    # Omega_c really changes direction (tumbling), so the check is not vacuous ...
    assert np.linalg.norm(sol.y[4:7, -1] - y0[4:7]) > 0.5
    # ... and printed (5.9) with the body inertia and inertial Omega_c gives another Omega_c'.
    Omega = y0[4:7]
    printed = -np.linalg.solve(I_body, np.cross(Omega, I_body @ Omega))
    correct = _free_payload_rhs(0.0, y0, I_body)[4:7]
    assert np.linalg.norm(printed - correct) > 0.3 * np.linalg.norm(correct)


def test_payload_accelerations_with_contact_forces():
    """(5.8) and (5.9): M_c x_c'' = sum f - M_c g e3, d/dt(J Omega) = sum (R_c r_i) x f_i."""
    rng = np.random.default_rng(0)
    I_body = np.array([[0.012, 0.001, 0.0], [0.001, 0.015, -0.002], [0.0, -0.002, 0.02]])
    q = axis_angle([0.2, -1, 0.5], 2.0)
    Omega = np.array([1.0, -2.0, 0.5])
    f = rng.normal(size=(5, 3))
    x_c_ddot, Omega_dot = payload_accelerations(q, Omega, f, R5, M_C, I_body, G)
    assert np.allclose(x_c_ddot, f.sum(axis=0) / M_C - G * E3, atol=1e-14)
    J = inertia_inertial(q, I_body)
    moment = np.cross(R5 @ quat_to_R(q).T, f).sum(axis=0)
    assert np.allclose(J @ Omega_dot + np.cross(Omega, J @ Omega), moment, atol=1e-13)


# --- Lambda, its inverse, the null space (5.20)-(5.21) ------------------------------------

@pytest.mark.parametrize("r", [R3, R5, 0.15 * np.array([[1.0, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])])
def test_grasp_pinv_is_a_right_inverse(r):
    for seed in range(3):
        q = np.random.default_rng(seed).normal(size=4)
        q /= np.linalg.norm(q)
        Lam = grasp_matrix(q, r)
        assert Lam.shape == (6, 3 * r.shape[0])
        assert np.abs(Lam @ grasp_pinv(q, r) - np.eye(6)).max() < 1e-12
        assert np.allclose(grasp_pinv(q, r), np.linalg.pinv(Lam), atol=1e-10)


def test_projected_squeeze_forces_lie_in_the_null_space():
    for seed in range(3):
        q = np.random.default_rng(seed).normal(size=4)
        q /= np.linalg.norm(q)
        f_N = squeeze_forces(q, R5, S5)
        assert np.abs(null_space_residual(q, R5, f_N)).max() < 1e-12
        # The raw user input is not in the null space here; the projection is idempotent.
        assert np.abs(null_space_residual(q, R5, S5 @ quat_to_R(q).T)).max() > 0.1
        f_N_body = f_N @ quat_to_R(q)
        assert np.allclose(squeeze_forces(q, R5, f_N_body), f_N, atol=1e-12)


def test_thesis_squeeze_forces_are_already_in_the_null_space():
    """5.5.1: R_c [0,-2,0], R_c [2,1,0], R_c [-2,1,0] with the r_i of 5.5.1: projection is a no-op."""
    for seed in range(3):
        q = np.random.default_rng(seed).normal(size=4)
        q /= np.linalg.norm(q)
        assert np.abs(squeeze_forces(q, R3, S3) - S3 @ quat_to_R(q).T).max() < 1e-12


def test_setpoints_produce_the_wrench_h():
    """(5.15)-(5.16), with the frame-consistent moment -k_Omega Omega - k_q R_d q_v^e."""
    q, Omega, _, _, _ = trajectory(0.37)
    q_d = axis_angle([1, -2, 3], 2.0)
    f_d = force_setpoints(q, q_d, Omega, R3, S3, M_C, G, 0.2, 0.1)
    assert np.allclose(f_d.sum(axis=0), M_C * G * E3, atol=1e-12)
    moment = np.cross(R3 @ quat_to_R(q).T, f_d).sum(axis=0)
    q_e = np.array(qmul(q_d * [1, -1, -1, -1], q))
    assert np.allclose(quat_to_R(q_e), quat_to_R(q_d).T @ quat_to_R(q))
    assert np.allclose(moment, -0.2 * Omega - 0.1 * quat_to_R(q_d) @ q_e[1:], atol=1e-12)
    assert np.allclose(attitude_error(q, q_d), q_e)
    assert np.allclose(wrench_setpoint(q, q_d, Omega, M_C, G, 0.2, 0.1)[3:], moment, atol=1e-12)


@pytest.mark.parametrize("r, cause", [
    (np.array([[0.1, 0, 0], [-0.1, 0, 0], [0.2, 0, 0]]), "collinear"),           # line through the centre
    (np.array([[0.1, 0.1, 0], [0.0, 0.1, 0], [-0.2, 0.1, 0], [0.3, 0.1, 0]]), "collinear"),  # line off the centre
    (np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]), "at least 3"),
    (np.array([[0.1, 0.2, 0.0]] * 4), "coincide"),
    (np.zeros((3, 2)), "shape"),
])
def test_rank_deficient_attachments_are_rejected(r, cause):
    with pytest.raises(ValueError, match=cause):
        check_attachments(r)
    if r.shape[1] == 3:
        assert np.linalg.matrix_rank(grasp_matrix(np.array([1.0, 0, 0, 0]), r)) < 6


def test_valid_attachments_are_accepted():
    for r in (R3, R5, R3 + np.array([0.0, 0.0, 0.1])):
        check_attachments(r)


# --- f^d' (5.41)-(5.46), corrected ---------------------------------------------------------

@pytest.mark.parametrize("r, s", [(R3, S3), (R5, S5)])
def test_setpoint_rate_matches_finite_differences(r, s):
    """Exact f^d' against central differences of (5.21) along a tumbling trajectory."""
    q_d = axis_angle([1, -2, 3], 2.0)
    gains = (M_C, G, 1.0, 2.0)
    h = 1e-5
    for t in TIMES:
        q, Omega, Omega_dot, _, _ = trajectory(t)
        qp, Op, _, _, _ = trajectory(t + h)
        qm, Om, _, _, _ = trajectory(t - h)
        fd = (force_setpoints(qp, q_d, Op, r, s, *gains) - force_setpoints(qm, q_d, Om, r, s, *gains)) / (2 * h)
        exact = force_setpoint_rates(q, q_d, Omega, Omega_dot, r, s, *gains)
        assert np.abs(exact - fd).max() < 1e-7 * np.abs(fd).max()


def printed_5_45(q, q_d, Omega_c, Omega_c_dot, r, s_body, M_c, g, k_Omega, k_q):
    """(5.45) as printed, f^d' = Lambda^+ g_bar + f_N', read as favourably as possible.

    g_bar is the exact right-hand side of (5.41)-(5.42) (the algebra slips of (5.42)-(5.43)
    are not reproduced: Omega_c' is given), and f_N' is the exact rate of the squeeze forces.
    Only the structure of (5.45) is tested: the minimum-norm solution of Lambda f' = g_bar.
    """
    R = quat_to_R(q)
    f_d = force_setpoints(q, q_d, Omega_c, r, s_body, M_c, g, k_Omega, k_q)
    q_e = attitude_error(q, q_d)
    nu = quat_to_R(q_d) @ q_e[1:]
    nu_dot = 0.5 * (q_e[0] * Omega_c + np.cross(Omega_c, nu))
    g_bar = np.zeros(6)
    g_bar[3:] = -k_Omega * Omega_c_dot - k_q * nu_dot
    for i in range(r.shape[0]):
        g_bar[3:] -= np.cross(np.cross(Omega_c, R @ r[i]), f_d[i])
    f_N_dot = np.cross(Omega_c, squeeze_forces(q, r, s_body))
    return (grasp_pinv(q, r) @ g_bar).reshape(-1, 3) + f_N_dot


def test_printed_5_45_is_not_the_derivative_when_omega_is_nonzero():
    q_d = axis_angle([1, -2, 3], 2.0)
    args = (R3, S3, M_C, G, 1.0, 2.0)
    errors = []
    for t in TIMES:
        q, Omega, Omega_dot, _, _ = trajectory(t)
        exact = force_setpoint_rates(q, q_d, Omega, Omega_dot, *args)
        errors.append(np.abs(printed_5_45(q, q_d, Omega, Omega_dot, *args) - exact).max() / np.abs(exact).max())
    assert min(errors) > 0.05
    # At Omega_c = 0 (but Omega_c' != 0) the printed form is exact: the error is Omega-driven.
    q, _, Omega_dot, _, _ = trajectory(0.37)
    zero = np.zeros(3)
    assert np.allclose(printed_5_45(q, q_d, zero, Omega_dot, *args),
                       force_setpoint_rates(q, q_d, zero, Omega_dot, *args), atol=1e-12)


def test_printed_5_42_moment_rate_terms_are_wrong():
    """-k_Omega Omega_c' with f_i = f_i^d - u_i: I_c^-1 on the sum, + sign on k_Omega k_q I^-1 q."""
    I_body = np.diag([0.010, 0.0135, 0.020])
    k_Omega, k_q = 1.0, 2.0
    q, Omega, _, _, _ = trajectory(1.1)
    q_d = axis_angle([0, 1, 1], 1.0)
    u = np.random.default_rng(1).normal(size=(3, 3))
    f = force_setpoints(q, q_d, Omega, R3, S3, M_C, G, k_Omega, k_q) - u
    _, Omega_dot = payload_accelerations(q, Omega, f, R3, M_C, I_body, G)
    J = inertia_inertial(q, I_body)
    nu = quat_to_R(q_d) @ attitude_error(q, q_d)[1:]
    sum_ru = np.cross(R3 @ quat_to_R(q).T, u).sum(axis=0)
    corrected = k_Omega * np.linalg.solve(J, np.cross(Omega, J @ Omega) + sum_ru + k_Omega * Omega + k_q * nu)
    printed = (k_Omega * np.linalg.solve(J, np.cross(Omega, J @ Omega)) + k_Omega * sum_ru
               - k_Omega * k_q * np.linalg.solve(J, nu) + k_Omega**2 * np.linalg.solve(J, Omega))
    assert np.allclose(corrected, -k_Omega * Omega_dot, atol=1e-10)
    assert np.linalg.norm(printed + k_Omega * Omega_dot) > 0.1 * np.linalg.norm(Omega_dot)


def test_setpoint_rate_selection():
    q, Omega, Omega_dot, _, _ = trajectory(0.37)
    args = (q, Q_D_Z90, Omega, Omega_dot, R3, S3, M_C, G, 1.0, 2.0)
    assert np.all(setpoint_rates(FD_RATE_ZERO, *args) == 0.0)
    assert np.array_equal(setpoint_rates(FD_RATE_EXACT, *args), force_setpoint_rates(*args))


# --- force law (5.17)-(5.19) and contact torque (5.14) -------------------------------------

def test_commanded_forces_formula():
    rng = np.random.default_rng(2)
    x_dot, f, f_dot, f_d, f_d_dot = (rng.normal(size=(3, 3)) for _ in range(5))
    m = np.array([0.75, 0.8, 0.7])
    K = np.stack([np.diag([1.0, 2.0, 3.0])] * 3)
    Gamma = np.stack([0.01 * np.eye(3), 0.02 * np.eye(3), np.diag([0.01, 0.02, 0.03])])
    F = commanded_forces(x_dot, V_D, f, f_dot, f_d, f_d_dot, m, K, Gamma, G)
    for i in range(3):
        xi = x_dot[i] - V_D - Gamma[i] @ (f_d[i] - f[i])
        assert np.allclose(velocity_errors(x_dot, V_D, f, f_d, Gamma)[i], xi)
        expected = -K[i] @ xi + f_d[i] + m[i] * Gamma[i] @ (f_d_dot[i] - f_dot[i]) + m[i] * G * E3
        assert np.allclose(F[i], expected, atol=1e-13)


def test_contact_torque():
    R_agents = np.stack([quat_to_R(axis_angle([0, 0, 1], 0.5)), np.eye(3)])
    rho = np.array([[0.0, 0.0, -0.1], [0.0, 0.0, 0.0]])
    f = np.array([[1.0, 0.0, 0.0], [3.0, 2.0, 1.0]])
    tau = contact_torque(R_agents, rho, f)
    assert np.allclose(tau[0], np.cross(rho[0], -R_agents[0].T @ f[0]))
    # R_0^T f_0 = [cos 0.5, -sin 0.5, 0]; rho_0 x (-R_0^T f_0) by hand:
    assert np.allclose(tau[0], [0.1 * np.sin(0.5), 0.1 * np.cos(0.5), 0.0])
    assert np.all(tau[1] == 0.0)


# --- closed loop in ideal actuation ---------------------------------------------------------

@njit(cache=True)
def core_setpoints(q, q_d, Omega, Omega_dot, r, s_body, M_c, g, k_Omega, k_q, rate_mode):
    """f^d (5.21) and the f^d' the law uses, from the compiled functions of the core."""
    return (force_setpoints(q, q_d, Omega, r, s_body, M_c, g, k_Omega, k_q),
            setpoint_rates(rate_mode, q, q_d, Omega, Omega_dot, r, s_body, M_c, g, k_Omega, k_q))


def _hamilton(p, q):
    return np.array([p[0] * q[0] - p[1:] @ q[1:], *(p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:]))])


def independent_setpoints(q, q_d, Omega, Omega_dot, r, s_body, M_c, g, k_Omega, k_q, rate_mode):
    """(5.15)-(5.21) transcribed anew, sharing no code with the core: the wrench h = [M_c g e3;
    -k_Omega Omega_c - k_q R_c^d q_v^e] (the frame-consistent (5.16)), f^d = Lambda^+ h +
    (I - Lambda^+ Lambda) R_N s with numpy's pinv of the grasp matrix at R_c, and its rate by
    central differences along q' = 0.5 [0, Omega] q and Omega' (zero when the law uses f^d' = 0)."""
    def f_d(q, Omega):
        q = q / np.linalg.norm(q)
        w, x, y, z = q
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        a = r @ R.T
        Lam = np.vstack([np.hstack([np.eye(3)] * len(r)),
                         np.hstack([np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
                                    for c in a])])
        q_e = _hamilton(np.array([q_d[0], *(-np.asarray(q_d[1:]))]), q)
        w_d, x_d, y_d, z_d = q_d
        R_d = np.array([[1 - 2 * (y_d**2 + z_d**2), 2 * (x_d * y_d - w_d * z_d), 2 * (x_d * z_d + w_d * y_d)],
                        [2 * (x_d * y_d + w_d * z_d), 1 - 2 * (x_d**2 + z_d**2), 2 * (y_d * z_d - w_d * x_d)],
                        [2 * (x_d * z_d - w_d * y_d), 2 * (y_d * z_d + w_d * x_d), 1 - 2 * (x_d**2 + y_d**2)]])
        h = np.concatenate([[0.0, 0.0, M_c * g], -k_Omega * Omega - k_q * R_d @ q_e[1:]])
        P = np.linalg.pinv(Lam)
        return (P @ h + (np.eye(3 * len(r)) - P @ Lam) @ (s_body @ R.T).ravel()).reshape(-1, 3)

    if rate_mode != FD_RATE_EXACT:
        return f_d(q, Omega), np.zeros((len(r), 3))
    dq = 0.5 * _hamilton(np.array([0.0, *Omega]), q)
    e = 1e-5
    return (f_d(q, Omega),
            (f_d(q + e * dq, Omega + e * Omega_dot) - f_d(q - e * dq, Omega - e * Omega_dot)) / (2 * e))


def closed_loop_rhs(t, y, r, s_body, q_d, v_d, M_c, I_body, m, K, Gamma, k, g, k_Omega, k_q,
                    rate_mode, setpoints=core_setpoints):
    """y = [x_c, x_c', q, Omega_c, x_1..x_N, x_1'..x_N']; agents m_i x_i'' = F_i - f_i - m_i g e3."""
    n = r.shape[0]
    x_c, v_c, Omega = y[0:3], y[3:6], y[10:13]
    q = y[6:10] / np.linalg.norm(y[6:10])
    x = y[13:13 + 3 * n].copy().reshape((n, 3))
    v = y[13 + 3 * n:].copy().reshape((n, 3))
    f = k * (x - contact_points(x_c, q, r))
    f_dot = k * (v - contact_point_velocities(v_c, q, Omega, r))
    x_c_ddot, Omega_dot = payload_accelerations(q, Omega, f, r, M_c, I_body, g)
    f_d, f_d_dot = setpoints(q, q_d, Omega, Omega_dot, r, s_body, M_c, g, k_Omega, k_q, rate_mode)
    F = commanded_forces(v, v_d, f, f_dot, f_d, f_d_dot, m, K, Gamma, g)
    dy = np.empty_like(y)
    dy[0:3] = v_c
    dy[3:6] = x_c_ddot
    dy[6], dy[7], dy[8], dy[9] = quat_rate(q, Omega)
    dy[10:13] = Omega_dot
    dy[13:13 + 3 * n] = v.ravel()
    for i in range(n):
        dy[13 + 3 * (n + i):16 + 3 * (n + i)] = (F[i] - f[i]) / m[i] - g * E3
    return dy


def make_args(r, s, q_d, gains, I_body=I_ISO, rate_mode=FD_RATE_EXACT, setpoints=core_setpoints):
    n = r.shape[0]
    return (r, s, q_d, V_D, M_C, I_body, np.full(n, M_AGENT), np.tile(gains["K"] * np.eye(3), (n, 1, 1)),
            np.tile(gains["Gamma"] * np.eye(3), (n, 1, 1)), K_SPRING, G, gains["k_Omega"], gains["k_q"], rate_mode,
            setpoints)


def initial_state(args, Omega0=np.zeros(3)):
    """Payload at rest, level, at the origin; agents at rest where f_i = f_i^d(0)."""
    r, s, q_d = args[0], args[1], args[2]
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    f_d = force_setpoints(q0, q_d, Omega0, r, s, M_C, G, args[11], args[12])
    x0 = contact_points(np.zeros(3), q0, r) + f_d / K_SPRING
    return np.concatenate([np.zeros(6), q0, Omega0, x0.ravel(), np.zeros(3 * r.shape[0])])


def spinning(t, y, *args):
    """Divergence: the payload spins faster than 10 rad/s."""
    return 10.0 - np.linalg.norm(y[10:13])


spinning.terminal = True


def simulate(args, T, Omega0=np.zeros(3)):
    return solve_ivp(closed_loop_rhs, (0.0, T), initial_state(args, Omega0), method="DOP853",
                     rtol=1e-8, atol=1e-10, args=args, events=spinning)


def errors(sol, args):
    """||q_v^e||, ||Omega_c||, max over payload and agents of ||velocity - v^d||, max |f - f^d| (N)."""
    r, s, q_d = args[0], args[1], args[2]
    n = r.shape[0]
    qe, om, vel, force = [], [], [], []
    for y in np.ascontiguousarray(sol.y.T):
        q = y[6:10] / np.linalg.norm(y[6:10])
        qe.append(np.linalg.norm(attitude_error(q, q_d)[1:]))
        om.append(np.linalg.norm(y[10:13]))
        v = np.vstack([y[3:6], y[13 + 3 * n:].reshape(n, 3)])
        vel.append(np.linalg.norm(v - V_D, axis=1).max())
        f = K_SPRING * (y[13:13 + 3 * n].reshape(n, 3) - contact_points(y[0:3], q, r))
        f_d = force_setpoints(q, q_d, y[10:13], r, s, M_C, G, args[11], args[12])
        force.append(np.abs(f - f_d).max())
    return sol.t, np.array(qe), np.array(om), np.array(vel), np.array(force)


@pytest.mark.parametrize("rate_mode", [FD_RATE_EXACT, FD_RATE_ZERO])
def test_thesis_example_5_55_converges(rate_mode):
    """5.5.3 with (5.55): 90 degrees about z, v^d = [2, 0, 0]; also with f^d' = 0 (end of 5.5.3)."""
    args = make_args(R3, S3, Q_D_Z90, GAINS_555, rate_mode=rate_mode)
    sol = simulate(args, 40.0)
    assert sol.status == 0
    t, qe, om, vel, force = errors(sol, args)
    assert qe[0] > 0.7
    assert settling_time(t, qe, 0.0, 1e-3) < 30.0     # measured 26.9 s (27.0 with f^d' = 0)
    assert settling_time(t, om, 0.0, 1e-3) < 30.0     # measured 24.2 s (24.3)
    assert settling_time(t, vel, 0.0, 1e-2) < 36.0    # measured 33.2 s (K_i / m_i = 0.27 1/s)
    assert qe[-1] < 1e-4 and om[-1] < 1e-4 and vel[-1] < 5e-3 and force[-1] < 1e-3


def test_printed_5_56_gains_diverge():
    """(5.56) with Gamma = 0.01: k_Omega / I_c = 74 1/s against Gamma k = 10 1/s."""
    sol = simulate(make_args(R3, S3, Q_D_Z90, GAINS_556), 30.0)
    assert sol.status == 1 and sol.t[-1] < 5.0        # |Omega_c| reaches 10 rad/s at 1.3 s


def spectral_abscissa(args):
    """Largest real part of the closed-loop eigenvalues at the moving equilibrium (q = q^d).

    Zero eigenvalues (translation, quaternion norm) are dropped.
    """
    r, s, q_d = args[0], args[1], args[2]
    n = r.shape[0]
    f_d = force_setpoints(q_d, q_d, np.zeros(3), r, s, M_C, G, args[11], args[12])
    x0 = contact_points(np.zeros(3), q_d, r) + f_d / K_SPRING
    y0 = np.concatenate([np.zeros(3), V_D, q_d, np.zeros(3), x0.ravel(), np.tile(V_D, n)])
    h = 1e-7
    J = np.column_stack([(closed_loop_rhs(0.0, y0 + h * e, *args) - closed_loop_rhs(0.0, y0 - h * e, *args)) / (2 * h)
                         for e in np.eye(y0.size)])
    lam = np.linalg.eigvals(J)
    return lam[np.abs(lam) > 1e-6].real.max()


def test_smallest_stable_gamma_for_5_56():
    """Linearized boundary Gamma* = 0.0189 (exact f^d'), 0.0259 (f^d' = 0); the unstable mode is a
    tilt oscillation near 72 rad/s that the thesis's yaw-only manoeuvre does not excite."""
    def gains(Gamma):
        return dict(GAINS_556, Gamma=Gamma)
    assert spectral_abscissa(make_args(R3, S3, Q_D_Z90, gains(0.0185))) > 0.2
    assert spectral_abscissa(make_args(R3, S3, Q_D_Z90, gains(0.0195))) < -0.1
    assert spectral_abscissa(make_args(R3, S3, Q_D_Z90, gains(0.025), rate_mode=FD_RATE_ZERO)) > 0.1
    assert spectral_abscissa(make_args(R3, S3, Q_D_Z90, gains(0.027), rate_mode=FD_RATE_ZERO)) < -0.1
    # With a small tilt rate at t = 0 the unstable tilt mode shows in simulation.
    kick = np.array([1e-3, 0.0, 0.0])
    assert simulate(make_args(R3, S3, Q_D_Z90, gains(0.018)), 30.0, kick).status == 1
    sol = simulate(make_args(R3, S3, Q_D_Z90, gains(0.02)), 30.0, kick)
    t, qe, om, vel, _ = errors(sol, make_args(R3, S3, Q_D_Z90, gains(0.02)))
    assert sol.status == 0 and qe[-1] < 1e-6 and om[-1] < 1e-6


def test_5_56_with_gamma_0_03_converges():
    args = make_args(R3, S3, Q_D_Z90, dict(GAINS_556, Gamma=0.03))
    sol = simulate(args, 20.0)
    t, qe, om, vel, force = errors(sol, args)
    assert sol.status == 0
    assert settling_time(t, qe, 0.0, 1e-3) < 8.0      # measured 6.8 s
    assert settling_time(t, om, 0.0, 1e-3) < 8.5      # measured 7.6 s
    assert settling_time(t, vel, 0.0, 1e-2) < 8.0     # measured 6.7 s
    assert qe[-1] < 1e-8 and om[-1] < 1e-7 and vel[-1] < 1e-6 and force[-1] < 1e-6


C = 0.15
R4 = C * np.array([[1.0, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
R6 = C * np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])


@pytest.mark.parametrize("r, q_d, I_body", [
    (R4, axis_angle([1, -2, 3], np.deg2rad(120)), I_ISO),
    (R6, axis_angle([0.3, 1, -0.5], np.deg2rad(150)), np.diag([0.010, 0.0135, 0.020])),
])
def test_general_N_converges_to_an_arbitrary_attitude(r, q_d, I_body):
    """4 agents in a square, 6 on an octahedron (non-isotropic payload), tilted targets.

    The squeeze input (2 N inwards plus a common offset) is not in the null space; the
    projection removes the offset."""
    check_attachments(r)
    s = -2.0 * r / np.linalg.norm(r, axis=1)[:, None] + np.array([0.5, -0.3, 0.2])
    args = make_args(r, s, q_d, dict(GAINS_556, Gamma=0.03), I_body=I_body)
    sol = simulate(args, 20.0)
    t, qe, om, vel, force = errors(sol, args)
    assert sol.status == 0 and qe[0] > 0.85
    assert settling_time(t, qe, 0.0, 1e-3) < 9.0      # measured 7.2 s (N = 4), 7.6 s (N = 6)
    assert settling_time(t, om, 0.0, 1e-3) < 9.5      # measured 7.9 s, 8.2 s
    assert settling_time(t, vel, 0.0, 1e-2) < 8.0     # measured 6.1 s, 5.5 s
    assert qe[-1] < 1e-7 and om[-1] < 1e-6 and vel[-1] < 1e-5 and force[-1] < 1e-5
