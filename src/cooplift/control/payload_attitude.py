"""Payload attitude stabilization with force setpoints alone (5.15)-(5.21), (5.41)-(5.46).

The agents cannot exert moments on the payload, only contact forces. The setpoints
``f^d = Lambda^+ h + f_N`` (5.21) are chosen so that, if the contact forces equal them, the
payload carries its weight (5.15) and feels the attitude-stabilizing moment (5.16); each agent
then regulates its contact force to its setpoint with the force law (5.17)-(5.19).

Conventions: quaternions scalar first; ``Omega_c`` inertial; attachment vectors ``r`` (N, 3)
and squeeze forces ``s_body`` (N, 3) in the payload frame; forces (N, 3) in the inertial
frame, in newtons; gains per agent as (N, 3, 3) matrices ``K``, ``Gamma``.

Corrections to the printed thesis (docs/thesis-notes.md, docs/payload-attitude.md):
- (5.16) uses the frame-consistent moment ``-k_Omega Omega_c - k_q R_c^d q_v^e`` (the printed
  ``-k_Omega Omega_c - k_q q_v^e`` is selectable, ``MOMENT_PRINTED``, to show the erratum).
- ``f^d'`` is the exact time derivative of (5.21), not (5.42)-(5.45).
The schema refuses attachments for which ``Lambda Lambda^T`` is singular (collinear points,
schema.check_attachments): the setpoints would be infinite.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from cooplift.jit import jit

from cooplift import vec3 as v3
from cooplift.geometry import hat, qmul, quat_rot, quat_to_R
from cooplift.models.quadrotor import contact_torque_body
from cooplift.models.rigid_payload import contact_wrench

# Choices of f^d' in u_i' of (5.19): zero is the shortcut of the last paragraph of 5.5.3.
FD_RATE_ZERO = 0
FD_RATE_EXACT = 1
# Forms of the moment of (5.16): the frame-consistent -k_Omega Omega_c - k_q R_c^d q_v^e (the
# project's), or the printed -k_Omega Omega_c - k_q q_v^e (q_v^e of the desired frame used as
# an inertial vector; docs/payload-attitude.md).
MOMENT_CONSISTENT = 0
MOMENT_PRINTED = 1


class AttitudeLaw(NamedTuple):
    """The law (5.15)-(5.21): target attitude, gains of (5.16), f^d' choice, attachment
    geometry; K_i of (5.19) is per agent, in ``Core.agent``."""

    q_d: tuple      # desired attitude q^d = [q0, qv]
    R_d: tuple      # and its rotation matrix, rows
    r_bar: tuple    # centroid of the body-frame r_i
    G0_inv: tuple   # of attachment_geometry, rows
    k_q: float
    k_Omega: float
    fd_rate: int    # FD_RATE_ZERO | FD_RATE_EXACT
    moment: int     # MOMENT_CONSISTENT | MOMENT_PRINTED


@jit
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


@jit
def attachment_geometry(a):
    """Centroid ``a_bar`` of the contact points ``a`` (N, 3) and ``G^-1``,
    ``G = sum_i (|d_i|^2 I - d_i d_i^T) = -sum_i hat(d_i)^2``, ``d_i = a_i - a_bar``: the
    constants of :func:`wrench_split` (tuples). ``G`` is singular exactly when the points
    are collinear."""
    n = a.shape[0]
    m = (0.0, 0.0, 0.0)
    for i in range(n):
        m = (m[0] + a[i, 0] / n, m[1] + a[i, 1] / n, m[2] + a[i, 2] / n)
    G = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for i in range(n):
        x, y, z = a[i, 0] - m[0], a[i, 1] - m[1], a[i, 2] - m[2]
        G = ((G[0][0] + (z * z + y * y), G[0][1] - y * x, G[0][2] - z * x),
             (G[1][0] - x * y, G[1][1] + (z * z + x * x), G[1][2] - z * y),
             (G[2][0] - x * z, G[2][1] - y * z, G[2][2] + (y * y + x * x)))
    return m, v3.inv(G)


def attachment_constants(r: np.ndarray) -> tuple[tuple, tuple]:
    """:func:`attachment_geometry` of the body-frame attachments r (N, 3), computed with
    numpy for the assembly of a run (nothing to compile). Its operations, sum of hat(d_i)^2
    and the cofactor inverse, are those the compiled core used when the thesis runs were
    first reproduced (BLAS matrix products), so those runs keep their bits."""
    r_bar = np.zeros(3)
    for x in r:
        r_bar += x / len(r)
    G = np.zeros((3, 3))
    for x in r:
        x, y, z = x - r_bar
        d_hat = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        G -= d_hat @ d_hat
    adj_T = np.array([np.cross(G[1], G[2]), np.cross(G[2], G[0]), np.cross(G[0], G[1])])
    G_inv = adj_T.T / (G[0] @ adj_T[0])
    return tuple(r_bar.tolist()), tuple(tuple(row) for row in G_inv.tolist())


@jit
def wrench_split(F, tau, a_bar, G_inv, n):
    """``Lambda^+ [F; tau]`` (5.21) in closed form: ``f_i = F / N + omega x d_i``, returns
    ``(F / N, omega)`` with ``G omega = tau - a_bar x F`` (tuples).

    With contact points ``a_i``, centroid ``a_bar`` and ``d_i = a_i - a_bar``, these forces sum
    to ``F``, have moment ``a_bar x F + G omega = tau``, and have the form
    ``y1 + y2 x a_i = Lambda^T y``, so they are the minimum-norm solution of
    ``Lambda f = [F; tau]`` (no LAPACK: slow to compile in numba).
    """
    return v3.scale(1.0 / n, F), v3.mv(G_inv, v3.sub(tau, v3.cross(a_bar, F)))


@jit
def min_norm_forces(q, r, w):
    """``Lambda^+ w`` of (5.21): minimum-norm forces (N, 3) with net wrench ``w = [F; tau]``
    (:func:`wrench_split` at the contact points ``R_c r_i``)."""
    R = quat_to_R(q)
    a = r @ R.T
    a_bar, G_inv = attachment_geometry(a)
    c, omega = wrench_split(w[0:3], w[3:6], a_bar, G_inv, r.shape[0])
    f = np.empty(r.shape)
    for i in range(r.shape[0]):
        f[i] = np.array(v3.add(c, v3.cross(omega, v3.sub(a[i], a_bar))))
    return f


@jit
def grasp_pinv(q, r):
    """Moore-Penrose inverse ``Lambda^+ = Lambda^T (Lambda Lambda^T)^-1`` (5.21), shape (3N, 6)."""
    # Rows, then one transpose: numba compiles column assignment slowly.
    P_T = np.empty((6, 3 * r.shape[0]))
    unit = np.eye(6)
    for k in range(6):
        P_T[k] = min_norm_forces(q, r, unit[k]).ravel()
    return np.ascontiguousarray(P_T.T)


@jit
def setpoint_wrenches(q, q_d, R_d, Omega, Omega1, Omega2, M_c, g, k_Omega, k_q, moment):
    """The wrench ``h`` of (5.15)-(5.16), (5.20) and the two rates the setpoint derivatives need.

    ``h = [M_c g e3; -k_Omega Omega_c - k_q nu]`` with the frame-consistent moment of
    docs/thesis-notes.md: ``nu = R_c^d q_v^e``, ``q^e = (q^d)^* q`` (``q_v^e`` lives in the
    desired frame, ``Omega_c`` in the inertial one). With it
    ``V = 0.5 Omega_c^T J Omega_c + 2 k_q (1 - q_0^e)`` has ``V' = -k_Omega |Omega_c|^2``.
    From (5.29)-(5.30), ``q_0^e' = -0.5 Omega_c . nu`` and ``nu' = 0.5 (q_0^e Omega_c +
    Omega_c x nu)``. Returns ``q^e`` and the force and moment parts of
    ``h``, ``w = h' - blkdiag(Omega^, Omega^) h`` and ``w'`` (tuples; N, N m, and per second):

        w  = [-M_c g Omega x e3; -k_Omega Omega' - (k_q/2) (q_0^e Omega - Omega x nu)],
        w' = [-M_c g Omega' x e3; -k_Omega Omega'' - (k_q/2) (q_0^e' Omega + q_0^e Omega'
                                                   - Omega' x nu - Omega x nu')].

    ``moment = MOMENT_PRINTED``: the printed (5.16), ``h_t = -k_Omega Omega_c - k_q p`` with
    ``p = q_v^e`` itself, ``p' = 0.5 (q_0^e W + W x p)``, ``W = (R_c^d)^T Omega_c`` (5.30),
    ``p'' = 0.5 (q_0^e' W + q_0^e W' + W' x p + W x p')``; then ``w_t = -k_Omega Omega'
    - k_q (p' - Omega x p)`` and ``w_t' = -k_Omega Omega'' - k_q (p'' - Omega' x p - Omega x p')``.
    """
    q_e = qmul((q_d[0], -q_d[1], -q_d[2], -q_d[3]), q)
    q0 = q_e[0]
    nu = v3.mv(R_d, (q_e[1], q_e[2], q_e[3]))
    q0_1 = -0.5 * v3.dot(Omega, nu)
    nu1 = v3.lin(0.5 * q0, Omega, 0.5, v3.cross(Omega, nu))
    Mg = M_c * g
    h_F, h_t = (0.0, 0.0, Mg), v3.lin(-k_Omega, Omega, -k_q, nu)
    w_F = (-Mg * Omega[1], Mg * Omega[0], 0.0)    # -M_c g Omega x e3
    w_t = v3.lin3(-k_Omega, Omega1, -0.5 * k_q * q0, Omega, 0.5 * k_q, v3.cross(Omega, nu))
    w1_F = (-Mg * Omega1[1], Mg * Omega1[0], 0.0)
    if moment == MOMENT_PRINTED:
        p = (q_e[1], q_e[2], q_e[3])
        W, W1 = v3.mtv(R_d, Omega), v3.mtv(R_d, Omega1)
        p1 = v3.lin(0.5 * q0, W, 0.5, v3.cross(W, p))
        p2 = v3.add(v3.lin(0.5 * q0_1, W, 0.5 * q0, W1),
                    v3.lin(0.5, v3.cross(W1, p), 0.5, v3.cross(W, p1)))
        h_t = v3.lin(-k_Omega, Omega, -k_q, p)
        w_t = v3.lin(-k_Omega, Omega1, -k_q, v3.sub(p1, v3.cross(Omega, p)))
        w1_t = v3.lin(-k_Omega, Omega2, -k_q, v3.sub(p2, v3.add(v3.cross(Omega1, p),
                                                               v3.cross(Omega, p1))))
        return q_e, h_F, h_t, w_F, w_t, w1_F, w1_t
    w1_t = v3.add(v3.lin3(-k_Omega, Omega2, -0.5 * k_q * q0_1, Omega, -0.5 * k_q * q0, Omega1),
                  v3.lin(0.5 * k_q, v3.cross(Omega1, nu), 0.5 * k_q, v3.cross(Omega, nu1)))
    return q_e, h_F, h_t, w_F, w_t, w1_F, w1_t


@jit
def setpoint_terms(R, Omega, h_F, h_t, w_F, w_t, w1_F, w1_t, sq, sq1, sq2, r_bar, G0_inv, n):
    """Payload-frame coefficients of the setpoints (5.21) and of their two time derivatives.

    ``Lambda(R_c) = R_6 Lambda_0 R_N^T`` (``R_6 = blkdiag(R_c, R_c)``, ``R_N`` likewise, and
    ``Lambda_0`` that of the body-frame ``r_i``), so ``f^d = R_N phi`` with
    ``phi = s + Lambda_0^+ (R_6^T h - Lambda_0 s)``: user squeeze forces ``s_i`` (payload
    frame) projected on the null space, plus the minimum-norm forces for ``h``. The body-frame
    wrench has rates ``(R_6^T h)' = R_6^T w`` and ``(R_6^T w)' = R_6^T (w' - Omega^_6 w)``.
    ``sq``, ``sq1``, ``sq2`` are the net force and moment ``Lambda_0 s`` of the squeeze input
    and of its rates, as (force, moment) pairs; ``r_bar``, ``G0_inv`` from
    :func:`attachment_geometry` of the body-frame ``r_i``. Returns the (c, omega) pairs of
    :func:`wrench_split` for ``phi``, ``phi'`` and ``phi''``.
    """
    b_F, b_t = v3.mtv(R, h_F), v3.mtv(R, h_t)
    c0, o0 = wrench_split(v3.sub(b_F, sq[0]), v3.sub(b_t, sq[1]), r_bar, G0_inv, n)
    b_F, b_t = v3.mtv(R, w_F), v3.mtv(R, w_t)
    c1, o1 = wrench_split(v3.sub(b_F, sq1[0]), v3.sub(b_t, sq1[1]), r_bar, G0_inv, n)
    b_F = v3.mtv(R, v3.sub(w1_F, v3.cross(Omega, w_F)))
    b_t = v3.mtv(R, v3.sub(w1_t, v3.cross(Omega, w_t)))
    c2, o2 = wrench_split(v3.sub(b_F, sq2[0]), v3.sub(b_t, sq2[1]), r_bar, G0_inv, n)
    return c0, o0, c1, o1, c2, o2


@jit
def agent_setpoint(R, w, w1, d, s, s1, s2, c0, o0, c1, o1, c2, o2):
    """Agent i's setpoint ``f_i^d`` (5.21) and its exact first and second time derivatives.

    ``phi_i = s_i + c + omega x d_i`` (payload frame, ``d_i = r_i - r_bar``) for each
    derivative order; with the body rate ``w = R_c^T Omega_c`` and ``R_c' = R_c w^``:
    ``f^d = R phi``, ``f^d' = R psi`` with ``psi = w x phi + phi'``, and
    ``f^d'' = R (w x psi + w' x phi + w x phi' + phi'')``. Tuples, N, N/s, N/s^2.
    """
    phi = v3.add(s, v3.add(c0, v3.cross(o0, d)))
    phi1 = v3.add(s1, v3.add(c1, v3.cross(o1, d)))
    phi2 = v3.add(s2, v3.add(c2, v3.cross(o2, d)))
    psi = v3.add(v3.cross(w, phi), phi1)
    acc = v3.add(v3.add(v3.cross(w, psi), v3.cross(w1, phi)), v3.add(v3.cross(w, phi1), phi2))
    return v3.mv(R, phi), v3.mv(R, psi), v3.mv(R, acc)


@jit
def setpoint_derivatives(q, q_d, Omega_c, Omega_c_dot, Omega_c_ddot, r, s_body, M_c, g,
                         k_Omega, k_q, moment=MOMENT_CONSISTENT):
    """``f^d`` (5.21) and its exact first and second time derivatives, each (N, 3), for
    constant payload-frame squeeze inputs ``s_body``: array form of :func:`agent_setpoint`."""
    n = r.shape[0]
    R = quat_rot(q)
    _, h_F, h_t, w_F, w_t, w1_F, w1_t = setpoint_wrenches(
        q, q_d, quat_rot(q_d), Omega_c, Omega_c_dot, Omega_c_ddot, M_c, g, k_Omega, k_q, moment)
    r_bar, G0_inv = attachment_geometry(r)
    F_s, tau_s = np.zeros(3), np.zeros(3)
    for i in range(n):
        F_s += s_body[i]
        tau_s += np.array(v3.cross(r[i], s_body[i]))
    zero = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    c0, o0, c1, o1, c2, o2 = setpoint_terms(R, Omega_c, h_F, h_t, w_F, w_t, w1_F, w1_t,
                                            (F_s, tau_s), zero, zero, r_bar, G0_inv, n)
    w, w1 = v3.mtv(R, Omega_c), v3.mtv(R, Omega_c_dot)
    out = np.empty((3, n, 3))
    z3 = (0.0, 0.0, 0.0)
    for i in range(n):
        f_d, f_d1, f_d2 = agent_setpoint(R, w, w1, v3.sub(r[i], r_bar), s_body[i], z3, z3,
                                         c0, o0, c1, o1, c2, o2)
        for j in range(3):
            out[0, i, j], out[1, i, j], out[2, i, j] = f_d[j], f_d1[j], f_d2[j]
    return out[0], out[1], out[2]


@jit
def attitude_error(q, q_d):
    """Error quaternion ``q^e = (q^d)^* q``, parameterizing ``(R_c^d)^T R_c`` (5.16), (5.29)-(5.30).

    Its vector part ``q_v^e`` is expressed in the desired payload frame. No sign switch on
    ``q_0^e`` is made (the thesis has none): with ``q_0^e < 0`` the law turns the long way.
    """
    z = np.zeros(3)
    return np.array(setpoint_wrenches(q, q_d, quat_rot(q_d), z, z, z, 0.0, 0.0, 0.0, 0.0,
                                      MOMENT_CONSISTENT)[0])


@jit
def wrench_setpoint(q, q_d, Omega_c, M_c, g, k_Omega, k_q):
    """Wrench setpoint ``h = [M_c g e3; -k_Omega Omega_c - k_q R_c^d q_v^e]`` (5.15), (5.20), N, N m
    (:func:`setpoint_wrenches`)."""
    z = np.zeros(3)
    _, h_F, h_t, _, _, _, _ = setpoint_wrenches(q, q_d, quat_rot(q_d), Omega_c, z, z, M_c, g,
                                                k_Omega, k_q, MOMENT_CONSISTENT)
    return np.array([h_F[0], h_F[1], h_F[2], h_t[0], h_t[1], h_t[2]])


@jit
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


@jit
def null_space_residual(q, r, f_N):
    """``Lambda f_N`` (5.20), (6,): net force (N) and moment (N m); zero in the null space (5.21)."""
    force, moment = contact_wrench(q, f_N, r)
    out = np.empty(6)
    out[0:3] = force
    out[3:6] = moment
    return out


@jit
def force_setpoints(q, q_d, Omega_c, r, s_body, M_c, g, k_Omega, k_q):
    """Time-varying contact-force setpoints ``f^d = Lambda^+ h + f_N`` (5.21), shape (N, 3), N."""
    z = np.zeros(3)
    return setpoint_derivatives(q, q_d, Omega_c, z, z, r, s_body, M_c, g, k_Omega, k_q)[0]


@jit
def force_setpoint_rates(q, q_d, Omega_c, Omega_c_dot, r, s_body, M_c, g, k_Omega, k_q):
    """Exact time derivative ``f^d'`` of (5.21), shape (N, 3), N/s (replaces (5.42)-(5.45)).

    ``f^d' = Omega^_N f^d + Lambda^+ w`` with ``w`` of :func:`setpoint_wrenches`: per agent
    ``f_i^d' = Omega_c x f_i^d + [Lambda^+ w]_i``. ``Omega_c_dot`` is the payload's angular
    acceleration from the model (corrected (5.9)); nothing else of the state is needed.
    Derivation: docs/payload-attitude.md.
    """
    z = np.zeros(3)
    return setpoint_derivatives(q, q_d, Omega_c, Omega_c_dot, z, r, s_body, M_c, g, k_Omega,
                                k_q)[1]


@jit
def setpoint_rates(rate_mode, q, q_d, Omega_c, Omega_c_dot, r, s_body, M_c, g, k_Omega, k_q):
    """``f^d'`` in ``u_i'`` of (5.19): ``FD_RATE_ZERO`` (zeros) or ``FD_RATE_EXACT``; (N, 3), N/s."""
    if rate_mode == FD_RATE_ZERO:
        return np.zeros(r.shape)
    return force_setpoint_rates(q, q_d, Omega_c, Omega_c_dot, r, s_body, M_c, g, k_Omega, k_q)


@jit
def attitude_force(K, Gamma, v, v_d, f, f1, f_d, f_d1, m, g):
    """``u_i = f_i^d - f_i`` (5.17), ``xi_i = x_i' - v^d - Gamma_i u_i`` (5.18) and
    ``F_i = -K_i xi_i + f_i^d + m_i Gamma_i u_i' + m_i g e3`` (5.19), with
    ``u_i' = f_i^d' - f_i'``. Matrices as row tuples or arrays; returns ``(F_i, xi_i)`` (N, m/s)."""
    xi = v3.sub(v3.sub(v, v_d), v3.mv(Gamma, v3.sub(f_d, f)))
    F = v3.lin3(-1.0, v3.mv(K, xi), 1.0, f_d, m, v3.mv(Gamma, v3.sub(f_d1, f1)))
    return (F[0], F[1], F[2] + m * g), xi


@jit
def attitude_force_rate(K, Gamma, a, v_d1, f1, f2, f_d1, f_d2, m):
    """Time derivative of (5.19): ``F_i' = -K_i xi_i' + f_i^d' + m_i Gamma_i u_i''`` with
    ``xi_i' = x_i'' - v^d' - Gamma_i (f_i^d' - f_i')`` and ``u_i'' = f_i^d'' - f_i''``
    (N/s). ``f_d1`` is the true rate of ``f^d``; ``f_d2`` the rate of the ``f^d'`` the law
    uses (zero when it uses ``f^d' = 0``)."""
    xi1 = v3.sub(v3.sub(a, v_d1), v3.mv(Gamma, v3.sub(f_d1, f1)))
    return v3.lin3(-1.0, v3.mv(K, xi1), 1.0, f_d1, m, v3.mv(Gamma, v3.sub(f_d2, f2)))


@jit
def velocity_errors(x_dot, v_d, f, f_d, Gamma):
    """``xi_i = x_i' - v^d - Gamma_i u_i`` with ``u_i = f_i^d - f_i`` (5.17)-(5.18), (N, 3), m/s."""
    xi = np.empty(x_dot.shape)
    for i in range(x_dot.shape[0]):   # xi does not depend on K, m or the rates
        xi[i] = np.array(attitude_force(Gamma[i], Gamma[i], x_dot[i], v_d, f[i], f[i], f_d[i],
                                        f_d[i], 0.0, 0.0)[1])
    return xi


@jit
def commanded_forces(x_dot, v_d, f, f_dot, f_d, f_d_dot, m, K, Gamma, g):
    """Agent forces ``F_i`` of (5.19) (:func:`attitude_force`), (N, 3), N.

    ``x_dot`` agent velocities (N, 3); ``f``, ``f_dot`` measured contact forces and their rates;
    ``f_d``, ``f_d_dot`` setpoints (5.21) and their rates (:func:`setpoint_rates`); ``m`` (N,)
    agent masses in kg; ``K``, ``Gamma`` (N, 3, 3) symmetric positive definite gains.
    """
    F = np.empty(x_dot.shape)
    for i in range(x_dot.shape[0]):
        F[i] = np.array(attitude_force(K[i], Gamma[i], x_dot[i], v_d, f[i], f_dot[i], f_d[i],
                                       f_d_dot[i], m[i], g)[0])
    return F


@jit
def contact_torque(R_agents, rho, f):
    """:func:`contact_torque_body` for every agent: ``R_agents`` (N, 3, 3), ``rho``, ``f`` (N, 3)."""
    tau = np.empty(f.shape)
    for i in range(f.shape[0]):
        tau[i] = np.array(contact_torque_body(R_agents[i], rho[i], f[i]))
    return tau
