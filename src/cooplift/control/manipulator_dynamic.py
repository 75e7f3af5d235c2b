"""Dynamic-level control of an aerial manipulator: the kinematic law's references tracked by
rotor forces and joint torques.

The kinematic law (6.52)-(6.54) (control/manipulator.py) gives the desired generalized
velocities q_i'^d (nonzero in x_c, y_c and the redundant coordinates; with redundancy "joints"
the base is carried at v^d and the joints take the rest). Their integral is the reference
q_i^r (a controller state, q_i^r(0) = q_i(0)). The inner loop asks, with k_p = w_n^2,
k_d = 2 zeta w_n for the base and k_pj = w_j^2, k_dj = 2 zeta w_j for the joints,

    a_j = k_p (q^r_j - q_j) + k_d (q'^d_j - q'_j) + v^d'_j    for x_c, y_c, z_c
    a_j = k_pj (q^r_j - q_j) + k_dj (q'^d_j - q'_j)           for eta_1, eta_2

(v^d' fed forward with redundancy "joints" only; no other reference acceleration is). The
base's translation is underactuated: the force it needs, F = m (a_x, a_y, a_z + g) + f_hat
(m = m_b + m_1 + m_2, f_hat the contact force's feed-forward), sets the desired roll and pitch
(thrust along R e3 (2.9), ZYX angles (2.11)),

    phi_d = asin((F_x sin psi - F_y cos psi) / |F|)
    theta_d = atan2(F_x cos psi + F_y sin psi, F_z),

each limited to +/- ``max_tilt`` (rotors that push only cannot follow a larger step), tracked
by a_phi = k_a (phi_d - phi) - k_b phi', a_theta likewise (k_a = w_a^2, k_b = 2 zeta w_a).
A joint 1 about the body x axis (a_1 = +/-e1, s = a_1x) holds the first link's absolute angle
phi + s eta_1 at its reference: a_eta1 += s (k_pj (phi^r - phi) + k_dj (phi'^d - phi') - a_phi),
so the roll that moves the base sideways does not swing the end effector the other way first
(the force law (6.52) would fight that motion).

The yaw moment is a PD law of its own, tau_psi = I_bz (w_y^2 (psi^r - psi) + 2 zeta w_y
(psi'^d - psi')), not linearized: the rotors' yaw moment c (f_1 - f_2 + f_3 - f_4) (6.45),
c = 0.008 m, cannot cancel the arm's coupling. The other inputs come from the model by partial
feedback linearization: in the inputs w = (T, tau_x, tau_y, tau_1, tau_2) (thrust and body
moments, Xi f_u = B w + B_psi tau_psi, B = R_f of (6.45)), with a the desired accelerations of
z_c, phi, theta, eta_1, eta_2, the eight rows of (6.41) are solved for w and the accelerations
left free (x_c'', y_c'', psi''):

    [B, -M_{:,x}, -M_{:,y}, -M_{:,psi}] [w; x_c''; y_c''; psi'']
        = M_{:,act} a + C q' + G + J_a^T f_hat - B_psi tau_psi,

and the rotor forces are Omega^-1 (T, tau_x, tau_y, tau_psi) (6.45).

With ``model`` different from the plant's parameters (link masses off) and ``contact_scale``
!= 1 (f_hat = contact_scale * the measured contact force: a payload share off by that
factor), the controller's model is wrong: the mismatched variant.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import vec3 as v3
from ..geometry import euler_to_R
from ..jit import jit
from ..models.manipulator import (COLUMN_ETA1, COLUMN_ETA2, IDX_A_1, IDX_C, IDX_D, IDX_G,
                                  IDX_I_B, IDX_M_1, IDX_M_2, IDX_M_B, N_Q, body_rate_matrix,
                                  coriolis_matrix, ee_jacobian, gravity_vector, inertia_matrix,
                                  kinematics)


class InnerLoop(NamedTuple):
    """Gains and model of the dynamic-level inner loop (see the module docstring)."""

    model: np.ndarray     # (N, manipulator.N_PARAMS) the controller's model of each arm
    gains: tuple          # (w_n, w_a, zeta, w_y, max tilt, w_j): rad/s, 1, rad
    contact_scale: float  # f_hat = contact_scale * measured f (1: the true force)
    reference_at: int     # offset of q_ref in an agent's controller block (state.REFERENCE)


@jit
def joints_inverse(P, i, y, b, x_dot):
    """(x_c', eta_1', eta_2') = J_s^-1 x' for J_s = [e1, c_1, c_2], the columns of J_t (6.19)
    for x_c and both joints, and sigma_min(J_s): the partial inverse (6.53)-(6.54) over x_c,
    eta_1, eta_2, by Cramer's rule, sigma_min from the smallest eigenvalue of J_s^T J_s (closed
    form for a symmetric 3x3). The caller passes x' - v^d and moves the base with v^d besides,
    so the arm moves the end effector across and up relative to a base that carries it along.
    No allocation: the kinematic-level kernels call it too."""
    c1 = kinematics(P, i, y, b, COLUMN_ETA1)[3]
    c2 = kinematics(P, i, y, b, COLUMN_ETA2)[3]
    e1 = (1.0, 0.0, 0.0)
    det = v3.dot(e1, v3.cross(c1, c2))
    w = (v3.dot(x_dot, v3.cross(c1, c2)) / det, v3.dot(e1, v3.cross(x_dot, c2)) / det,
         v3.dot(e1, v3.cross(c1, x_dot)) / det)
    B00, B11, B22 = v3.dot(e1, e1), v3.dot(c1, c1), v3.dot(c2, c2)
    B01, B02, B12 = v3.dot(e1, c1), v3.dot(e1, c2), v3.dot(c1, c2)
    q = (B00 + B11 + B22) / 3.0
    p1 = B01 * B01 + B02 * B02 + B12 * B12
    p = np.sqrt(((B00 - q) ** 2 + (B11 - q) ** 2 + (B22 - q) ** 2 + 2.0 * p1) / 6.0)
    if not p > 0.0:
        return w, np.sqrt(max(q, 0.0))
    a, d, f = (B00 - q) / p, (B11 - q) / p, (B22 - q) / p
    bb, cc, ee = B01 / p, B02 / p, B12 / p
    r = 0.5 * (a * (d * f - ee * ee) - bb * (bb * f - ee * cc) + cc * (bb * ee - d * cc))
    phi = np.arccos(min(max(r, -1.0), 1.0)) / 3.0
    lam = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return w, np.sqrt(max(lam, 0.0))


@jit
def desired_tilt(F, psi):
    """Roll and pitch whose thrust direction R e3 (2.9), (2.11) is along F, at yaw psi."""
    nF = np.sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2])
    s, c = np.sin(psi), np.cos(psi)
    x = (F[0] * s - F[1] * c) / nF
    return np.arcsin(min(max(x, -1.0), 1.0)), np.arctan2(F[0] * c + F[1] * s, F[2])


@jit
def solve(A, b):
    """x of A x = b by Gaussian elimination with partial pivoting (A, b overwritten); a
    singular A gives inf or NaN, which the integrator's check reports, not an exception."""
    n = b.shape[0]
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            b[c], b[p] = b[p], b[c]
        for r in range(c + 1, n):
            m = A[r, c] / A[c, c]
            for j in range(c, n):
                A[r, j] -= m * A[c, j]
            b[r] -= m * b[c]
    x = np.empty(n)
    for r in range(n - 1, -1, -1):
        s = b[r]
        for j in range(r + 1, n):
            s -= A[r, j] * x[j]
        x[r] = s / A[r, r]
    return x


@jit
def inner_loop(Pm, i, y, b, r, qd_d, a_ff, f_hat, gains, u, k):
    """Rotor forces and joint torques of agent i into ``u[k:k + 6]`` (module docstring).

    ``y[b:b + 16]`` is (q, q'), ``y[r:r + 8]`` the reference q^r, ``qd_d`` (8-tuple) q'^d,
    ``a_ff`` the base's reference acceleration (3), ``f_hat`` the contact-force feed-forward
    (force on the payload). Returns (phi_d, theta_d).
    """
    P = Pm[i]
    wn, wa, zeta, wy, tilt, wj = gains
    kp, kd = wn * wn, 2.0 * zeta * wn
    kpj, kdj = wj * wj, 2.0 * zeta * wj
    q = y[b:b + N_Q]
    qd = y[b + N_Q:b + 2 * N_Q]
    a = np.empty(N_Q)
    for j in range(N_Q):
        if j < 6:
            a[j] = kp * (y[r + j] - q[j]) + kd * (qd_d[j] - qd[j])
            if j < 3:
                a[j] += a_ff[j]
        else:
            a[j] = kpj * (y[r + j] - q[j]) + kdj * (qd_d[j] - qd[j])
    m = P[IDX_M_B] + P[IDX_M_1] + P[IDX_M_2]
    F = (m * a[0] + f_hat[0], m * a[1] + f_hat[1], m * (a[2] + P[IDX_G]) + f_hat[2])
    phi_d, theta_d = desired_tilt(F, q[5])
    phi_d, theta_d = min(max(phi_d, -tilt), tilt), min(max(theta_d, -tilt), tilt)
    ka, kb = wa * wa, 2.0 * zeta * wa
    a[3] = ka * (phi_d - q[3]) - kb * qd[3]
    a[4] = ka * (theta_d - q[4]) - kb * qd[4]
    # joint 1 about the body x axis: hold the link's absolute angle phi + s eta_1 (s = a_1x)
    # at its reference, so that a roll of the base does not swing the end effector sideways
    sx = P[IDX_A_1] if abs(P[IDX_A_1]) > 1.0 - 1e-12 else 0.0
    a[6] += sx * (kpj * (y[r + 3] - q[3]) + kdj * (qd_d[3] - qd[3]) - a[3])
    tau_z = P[IDX_I_B + 2] * (wy * wy * (y[r + 5] - q[5]) + 2.0 * zeta * wy * (qd_d[5] - qd[5]))
    M = inertia_matrix(q, P)
    C = coriolis_matrix(q, qd, P)
    G = gravity_vector(q, P)
    R = euler_to_R(q[3:6])
    Qt = body_rate_matrix(q[3:6]).T
    J = ee_jacobian(q, P)
    A = np.zeros((N_Q, N_Q))
    rhs = np.empty(N_Q)
    for row in range(N_Q):
        if row < 3:
            A[row, 0] = R[row, 2]                    # thrust T along R e3
        elif row < 6:
            A[row, 1], A[row, 2] = Qt[row - 3, 0], Qt[row - 3, 1]   # body moments x, y
        A[6, 3] = 1.0
        A[7, 4] = 1.0
        A[row, 5] = -M[row, 0]
        A[row, 6] = -M[row, 1]
        A[row, 7] = -M[row, 5]
        s = G[row] + J[0, row] * f_hat[0] + J[1, row] * f_hat[1] + J[2, row] * f_hat[2]
        if 3 <= row < 6:
            s -= Qt[row - 3, 2] * tau_z
        for col in range(N_Q):
            s += C[row, col] * qd[col]
        for col in (2, 3, 4, 6, 7):
            s += M[row, col] * a[col]
        rhs[row] = s
    sol = solve(A, rhs)   # T, tau_x, tau_y, tau_1, tau_2, x_c'', y_c'', psi''
    T, tx, ty = sol[0] / 4.0, sol[1] / (2.0 * P[IDX_D]), sol[2] / (2.0 * P[IDX_D])
    tz = tau_z / (4.0 * P[IDX_C])
    u[k], u[k + 1], u[k + 2], u[k + 3] = T - ty + tz, T + tx - tz, T + ty + tz, T - tx - tz
    u[k + 4], u[k + 5] = sol[3], sol[4]
    return phi_d, theta_d
