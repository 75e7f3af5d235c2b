"""Payload attitude stabilization with force setpoints alone (5.15)-(5.21), (5.41)-(5.46).

The agents cannot exert moments on the payload, only contact forces. The setpoints
``f^d = Lambda^+ h + f_N`` (5.21) are chosen so that, if the contact forces equal them, the
payload carries its weight (5.15) and feels the attitude-stabilizing moment (5.16); each agent
then regulates its contact force to its setpoint with the force law (5.17)-(5.19).

Conventions: quaternions scalar first; ``Omega_c`` inertial; attachment vectors ``r`` (N, 3)
and squeeze forces ``s_body`` (N, 3) in the payload frame; forces (N, 3) in the inertial
frame, in newtons; gains per agent as (N, 3, 3) matrices ``K``, ``Gamma``.

Corrections to the printed thesis (DESIGN.md section 6, docs/payload-attitude.md):
- (5.16) uses the frame-consistent moment ``-k_Omega Omega_c - k_q R_c^d q_v^e``.
- ``f^d'`` is the exact time derivative of (5.21), not (5.42)-(5.45).
Call :func:`check_attachments` once on ``r`` before any compiled function: rank-deficient
(collinear) attachments make ``Lambda Lambda^T`` singular and the setpoints infinite.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cooplift.geometry import E3, cross, hat, quat_conj, quat_mul, quat_to_R
from cooplift.models.rigid_payload import contact_wrench, inv3

# Choices of f^d' in u_i' of (5.19): zero is the shortcut of the last paragraph of 5.5.3.
FD_RATE_ZERO = 0
FD_RATE_EXACT = 1


def check_attachments(r, rtol=1e-6):
    """Reject attachment vectors for which ``Lambda`` of (5.20) has rank < 6.

    ``Lambda^T [y1; y2] = 0`` means ``y1 + y2 x a_i = 0`` for all i, which has a solution
    with ``y2 != 0`` exactly when all contact points lie on one line (parallel to ``y2``, not
    necessarily through the centre of mass): no set of contact forces then makes a moment
    about that line. Fewer than three points are always collinear. The rank does not depend
    on ``R_c``, so checking the body-frame ``r`` once suffices. Points are treated as collinear
    when the second singular value of the centred points is below ``rtol`` times the first.

    Raises ``ValueError`` naming the cause; returns None.
    """
    r = np.asarray(r, dtype=float)
    if r.ndim != 2 or r.shape[1] != 3 or r.shape[0] == 0:
        raise ValueError(f"attachment vectors r must have shape (N, 3) with N >= 1, got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("attachment vectors r contain non-finite values")
    n = r.shape[0]
    if n < 3:
        raise ValueError(
            f"{n} attachment point(s): at least 3 non-collinear points are needed; with {n} "
            "the points lie on one line, Lambda of (5.20) has rank < 6 and no moment about "
            "that line can be produced"
        )
    _, sv, vt = np.linalg.svd(r - r.mean(axis=0))
    if sv[0] <= rtol * max(np.abs(r).max(), 1.0):
        raise ValueError(
            "all attachment points r_i coincide: Lambda of (5.20) has rank 3 < 6 and the "
            "contact forces can produce no moment at all"
        )
    if sv[1] <= rtol * sv[0]:
        raise ValueError(
            "attachment points r_i are collinear (all on the line through "
            f"{np.array2string(r.mean(axis=0), precision=4)} along "
            f"{np.array2string(vt[0], precision=4)}): Lambda of (5.20) has rank 5 < 6, "
            "no contact forces can produce a moment about that line, and Lambda Lambda^T "
            "of (5.21) is singular"
        )


@njit(cache=True, error_model="numpy")
def grasp_matrix(q, r):
    """``Lambda = [I ... I; (R_c r_1)^ ... (R_c r_N)^]`` (5.20), shape (6, 3N)."""
    R = quat_to_R(q)
    n = r.shape[0]
    Lam = np.zeros((6, 3 * n))
    # Element by element: numba compiles 2-D block assignment slowly (seconds).
    for i in range(n):
        a_hat = hat(R @ r[i])
        for j in range(3):
            Lam[j, 3 * i + j] = 1.0
            for k in range(3):
                Lam[3 + j, 3 * i + k] = a_hat[j, k]
    return Lam


@njit(cache=True, error_model="numpy")
def min_norm_forces(q, r, w):
    """``Lambda^+ w`` of (5.21): minimum-norm forces (N, 3) with net wrench ``w = [F; tau]``.

    Closed form of ``Lambda^T (Lambda Lambda^T)^-1 w``: with contact points ``a_i = R_c r_i``,
    their centroid ``a_bar`` and ``d_i = a_i - a_bar``,

        f_i = F / N + omega x d_i,   G omega = tau - a_bar x F,   G = sum (|d_i|^2 I - d_i d_i^T).

    These sum to ``F``, have moment ``a_bar x F + G omega = tau``, and have the form
    ``y1 + y2 x a_i = Lambda^T y``, so they are the minimum-norm solution. ``G`` is singular
    exactly when the contact points are collinear (:func:`check_attachments`).
    """
    R = quat_to_R(q)
    n = r.shape[0]
    a = np.empty(r.shape)
    a_bar = np.zeros(3)
    for i in range(n):
        a[i] = R @ r[i]
        a_bar += a[i] / n
    G = np.zeros((3, 3))
    for i in range(n):
        d_hat = hat(a[i] - a_bar)
        G -= d_hat @ d_hat  # -d^ d^ = |d|^2 I - d d^T
    omega = inv3(G) @ (w[3:6] - cross(a_bar, w[0:3]))
    f = np.empty(r.shape)
    for i in range(n):
        f[i] = w[0:3] / n + cross(omega, a[i] - a_bar)
    return f


@njit(cache=True, error_model="numpy")
def grasp_pinv(q, r):
    """Moore-Penrose inverse ``Lambda^+ = Lambda^T (Lambda Lambda^T)^-1`` (5.21), shape (3N, 6)."""
    # Rows, then one transpose: numba compiles column assignment slowly.
    P_T = np.empty((6, 3 * r.shape[0]))
    unit = np.eye(6)
    for k in range(6):
        P_T[k] = min_norm_forces(q, r, unit[k]).ravel()
    return np.ascontiguousarray(P_T.T)


@njit(cache=True, error_model="numpy")
def attitude_error(q, q_d):
    """Error quaternion ``q^e = (q^d)^* q``, parameterizing ``(R_c^d)^T R_c`` (5.16), (5.29)-(5.30).

    Its vector part ``q_v^e`` is expressed in the desired payload frame. No sign switch on
    ``q_0^e`` is made (the thesis has none): with ``q_0^e < 0`` the law turns the long way.
    """
    return quat_mul(quat_conj(q_d), q)


@njit(cache=True, error_model="numpy")
def wrench_setpoint(q, q_d, Omega_c, M_c, g, k_Omega, k_q):
    """Wrench setpoint ``h = [M_c g e3; -k_Omega Omega_c - k_q R_c^d q_v^e]`` (5.15), (5.20), N, N m.

    The moment is the frame-consistent form of (5.16): ``q_v^e`` lives in the desired frame,
    ``Omega_c`` in the inertial one, so ``q_v^e`` is rotated by ``R_c^d`` (DESIGN.md section 6).
    With it ``V = 0.5 Omega_c^T J Omega_c + 2 k_q (1 - q_0^e)`` has ``V' = -k_Omega |Omega_c|^2``.
    """
    q_e = attitude_error(q, q_d)
    h = np.empty(6)
    h[0:3] = M_c * g * E3
    h[3:6] = -k_Omega * Omega_c - k_q * (quat_to_R(q_d) @ q_e[1:])
    return h


@njit(cache=True, error_model="numpy")
def squeeze_forces(q, r, s_body):
    """Null-space setpoints ``f_N = (I - Lambda^+ Lambda) R_c s_i`` (5.21), shape (N, 3), N.

    ``s_body`` are the user's squeeze forces in the payload frame (5.5.1 gives them as
    ``R_c [..]``); subtracting ``Lambda^+`` of their net wrench removes any part that would
    add net force or moment.
    Forces already in the null space, such as those of 5.5.1, pass unchanged.
    """
    R = quat_to_R(q)
    s = np.empty(s_body.shape)
    for i in range(s_body.shape[0]):
        s[i] = R @ s_body[i]
    return s - min_norm_forces(q, r, null_space_residual(q, r, s))


@njit(cache=True, error_model="numpy")
def null_space_residual(q, r, f_N):
    """``Lambda f_N`` (5.20), (6,): net force (N) and moment (N m); zero in the null space (5.21)."""
    force, moment = contact_wrench(q, f_N, r)
    out = np.empty(6)
    out[0:3] = force
    out[3:6] = moment
    return out


@njit(cache=True, error_model="numpy")
def force_setpoints(q, q_d, Omega_c, r, s_body, M_c, g, k_Omega, k_q):
    """Time-varying contact-force setpoints ``f^d = Lambda^+ h + f_N`` (5.21), shape (N, 3), N."""
    h = wrench_setpoint(q, q_d, Omega_c, M_c, g, k_Omega, k_q)
    return min_norm_forces(q, r, h) + squeeze_forces(q, r, s_body)


@njit(cache=True, error_model="numpy")
def force_setpoint_rates(q, q_d, Omega_c, Omega_c_dot, r, s_body, M_c, g, k_Omega, k_q):
    """Exact time derivative ``f^d'`` of (5.21), shape (N, 3), N/s (replaces (5.42)-(5.45)).

    With ``Lambda = blkdiag(R_c, R_c) Lambda_0 blkdiag(R_c, .., R_c)^T`` and ``f_N`` fixed in
    the payload frame, differentiating (5.21) gives, per agent,

        f_i^d' = Omega_c x f_i^d + [Lambda^+ w]_i,
        w = [ -M_c g Omega_c x e3 ;
              -k_Omega Omega_c' - (k_q / 2) (q_0^e Omega_c - Omega_c x R_c^d q_v^e) ],

    i.e. ``w = h' - blkdiag(Omega_c^, Omega_c^) h`` with ``q^e`` of (5.29)-(5.30).
    ``Omega_c_dot`` is the payload's angular acceleration from the model (corrected (5.9));
    nothing else of the state is needed. Derivation: docs/payload-attitude.md.
    """
    f_d = force_setpoints(q, q_d, Omega_c, r, s_body, M_c, g, k_Omega, k_q)
    q_e = attitude_error(q, q_d)
    nu = quat_to_R(q_d) @ q_e[1:]
    w = np.empty(6)
    w[0:3] = -M_c * g * cross(Omega_c, E3)
    w[3:6] = -k_Omega * Omega_c_dot - 0.5 * k_q * (q_e[0] * Omega_c - cross(Omega_c, nu))
    f_d_dot = min_norm_forces(q, r, w)
    for i in range(f_d.shape[0]):
        f_d_dot[i] += cross(Omega_c, f_d[i])
    return f_d_dot


@njit(cache=True, error_model="numpy")
def setpoint_rates(rate_mode, q, q_d, Omega_c, Omega_c_dot, r, s_body, M_c, g, k_Omega, k_q):
    """``f^d'`` in ``u_i'`` of (5.19): ``FD_RATE_ZERO`` (zeros) or ``FD_RATE_EXACT``; (N, 3), N/s."""
    if rate_mode == FD_RATE_ZERO:
        return np.zeros(r.shape)
    return force_setpoint_rates(q, q_d, Omega_c, Omega_c_dot, r, s_body, M_c, g, k_Omega, k_q)


@njit(cache=True, error_model="numpy")
def velocity_errors(x_dot, v_d, f, f_d, Gamma):
    """``xi_i = x_i' - v^d - Gamma_i u_i`` with ``u_i = f_i^d - f_i`` (5.17)-(5.18), (N, 3), m/s."""
    xi = np.empty(x_dot.shape)
    for i in range(x_dot.shape[0]):
        xi[i] = x_dot[i] - v_d - Gamma[i] @ (f_d[i] - f[i])
    return xi


@njit(cache=True, error_model="numpy")
def commanded_forces(x_dot, v_d, f, f_dot, f_d, f_d_dot, m, K, Gamma, g):
    """Agent forces ``F_i = -K_i xi_i + f_i^d + m_i Gamma_i u_i' + m_i g e3`` (5.19), (N, 3), N.

    ``x_dot`` agent velocities (N, 3); ``f``, ``f_dot`` measured contact forces and their rates;
    ``f_d``, ``f_d_dot`` setpoints (5.21) and their rates (:func:`setpoint_rates`); ``m`` (N,)
    agent masses in kg; ``K``, ``Gamma`` (N, 3, 3) symmetric positive definite gains.
    """
    xi = velocity_errors(x_dot, v_d, f, f_d, Gamma)
    F = np.empty(x_dot.shape)
    for i in range(x_dot.shape[0]):
        u_dot = f_d_dot[i] - f_dot[i]
        F[i] = -K[i] @ xi[i] + f_d[i] + m[i] * (Gamma[i] @ u_dot) + m[i] * g * E3
    return F


@njit(cache=True, error_model="numpy")
def contact_torque(R_agents, rho, f):
    """Body-frame torque ``tau_{i,f}`` of (5.14) on each quadcopter from its contact, (N, 3), N m.

    The agent feels ``-f_i`` (5.10) at the point ``rho_i`` (N, 3) of its body frame, measured
    from its centre of mass, so ``tau_{i,f} = rho_i x (R_i^T (-f_i))``; ``R_agents`` (N, 3, 3)
    are the agents' rotations (5.13). It is zero when the contact acts at the centre of mass,
    as in the spring model (5.7); the attitude loop cancels it with ``M_i = M_bar_i - tau_{i,f}``.
    """
    tau = np.empty(f.shape)
    for i in range(f.shape[0]):
        tau[i] = cross(rho[i], -(R_agents[i].T @ f[i]))
    return tau
