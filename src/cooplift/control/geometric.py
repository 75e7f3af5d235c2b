"""Geometric SE(3) attitude control of one agent, thesis section 2.6 (2.19)-(2.50).

Chain of the law, in the order a right-hand side evaluates it (x'' and x''' come from the
agent model, f' is the contact-force rate):

    force.commanded_force  F                  (2.19), which is (3.1)
    thrust                 T                  (2.20) |F|, or the projection F . R e3 of 2.6.1
    [model]                x''                (2.8)-(2.9)
    force_rate             F'                 d/dt (2.19)
    thrust_rate            T'
    [model]                x'''               d/dt (2.8)-(2.9)
    force_rate             F''                d^2/dt^2 (2.19)
    heading                b1d, b1d', b1d''   (2.33), (2.42)
    desired_attitude       Rd, Rd', Rd''      (2.21), (2.32)-(2.50), errata corrected
    desired_rates          Omega_d, Omega_d'  (2.29), (2.31)
    geometric_moment       M                  (2.23), (2.28)

force_derivatives gives F, F', F'' at once when x'' and x''' are already known.

Corrections to the printed text (docs/thesis-notes.md): the first columns of Rd' and Rd''
are those of (2.40) and (2.47), not beta' and beta'' as (2.46) and (2.50) print; the
quotient-rule lines of (2.48)-(2.49) are replaced by their (correct) final lines, which are
the same formula for b3 = F/|F| and b2 = beta/|beta| (see :func:`unit_vector_derivatives`).
Derivations and measured numbers: docs/geometric.md.

All functions are compiled with numba and take integer flags; vectors and matrices go in as
arrays or tuples and come out as tuples (vec3.py: a matrix is a tuple of rows), so the
closed-loop right-hand side allocates nothing on this path.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cooplift import disturbances as dist
from cooplift import sensing as sense
from cooplift import vec3 as v3
from cooplift.control.force import commanded_force, consensus, mass_estimate_rate
from cooplift.control.laws import feedforward_acceleration, log_command
from cooplift.geometry import R_to_euler
from cooplift.jit import inline, jit
from cooplift.plant import delivered_thrust
from cooplift.models import contact
from cooplift.params import P_CB, P_CP, P_CRATIO, P_GAIN, P_GAMMA, P_J, P_M
from cooplift.signals import (G_SH, G_VD, NS_AGENT, S_FRE, S_MH1, S_OMD, S_RD1, S_RD2, S_SQ,
                              S_Z)
from cooplift.state import ATT, V, VC
from cooplift.status import ATTITUDE_UNDEFINED, fail
from cooplift.vec3 import at3, get3, mat3, put3

# Status bits of desired_attitude. A nonzero status means Rd was built from a fallback and
# its derivatives are those of the fallback, so the caller must report it.
STATUS_OK = 0
STATUS_SMALL_FORCE = 1  # |F| < F_MIN: b3d is undefined, e3 is used
STATUS_HEADING_PARALLEL = 2  # b1d within BETA_MIN of b3d: another heading axis is used

# Below these the quotient rules of (2.41), (2.45), (2.48), (2.49) divide by (nearly) zero.
F_MIN = 1e-6  # N
BETA_MIN = 1e-6  # sine of the angle between b1d and b3d

_jit = jit


class GeometricLoop(NamedTuple):
    """The geometric SE(3) loop's settings (gains of (2.28), thrust map, heading, feed-forward)."""

    k_R: float
    k_Omega: float
    eps: float
    thrust_mode: int      # 0: T = |F| (2.20); 1: T = F . R e3 (2.6.1)
    thrust_clip: int      # 1: T >= 0 (rotors cannot pull)
    heading_rate: float   # b1d = [cos(w t), sin(w t), 0], w in rad/s (2.33: w = pi)
    feedforward: int      # 1: exact Omega_d, Omega_d' (2.29), (2.31); 0: both zero

    @classmethod
    def of(cls, att) -> "GeometricLoop":
        """The record of a scenario's ``[attitude]`` settings (schema.Attitude)."""
        return cls(k_R=float(att.k_R), k_Omega=float(att.k_Omega), eps=float(att.epsilon),
                   thrust_mode=0 if att.thrust == "norm" else 1,
                   thrust_clip=int(att.thrust_clip), heading_rate=float(att.heading_rate),
                   feedforward=int(att.feedforward == "exact"))
_ZERO = (0.0, 0.0, 0.0)
_E3 = (0.0, 0.0, 1.0)


@_jit
def heading(t, omega_b1):
    """Desired heading b1d(t) = [cos(w t), sin(w t), 0] and two derivatives (2.33), (2.42).

    ``omega_b1`` in rad/s; 0 gives the constant [1, 0, 0] of 3.2.3, pi gives (2.33).
    Returns ``(b1, b1_dot, b1_ddot)``.
    """
    c = np.cos(omega_b1 * t)
    s = np.sin(omega_b1 * t)
    w = omega_b1
    return (c, s, 0.0), (-w * s, w * c, 0.0), (-w * w * c, -w * w * s, 0.0)


@_jit
def unit_vector_derivatives(v, v_dot, v_ddot):
    """u = v/|v| and its first two time derivatives (2.41), (2.45), (2.48), (2.49).

    One formula serves b3d = F/|F| ((2.41), (2.48)) and b2d = beta/|beta| ((2.45), (2.49)):

    u'  = v'/|v| - v (v.v')/|v|^3
    u'' = v''/|v| - (2 v'(v.v') + v(v'.v') + v(v.v''))/|v|^3 + 3 v (v.v')^2/|v|^5
    (the final lines of (2.48)-(2.49); their quotient-rule lines have typos). Needs |v| > 0.
    """
    n = v3.norm(v)
    vv1 = v3.dot(v, v_dot)
    v1v1 = v3.dot(v_dot, v_dot)
    vv2 = v3.dot(v, v_ddot)
    u = v3.scale(1.0 / n, v)
    u_dot = v3.lin(1.0 / n, v_dot, -vv1 / n**3, v)
    u_ddot = v3.lin3(1.0 / n, v_ddot, -2.0 * vv1 / n**3, v_dot,
                     -(v1v1 + vv2) / n**3 + 3.0 * vv1 * vv1 / n**5, v)
    return u, u_dot, u_ddot


@_jit
def beta_derivatives(b3, b3_dot, b3_ddot, b1, b1_dot, b1_ddot):
    """beta = b3d x b1d and its first two time derivatives (2.36)-(2.38)."""
    beta = v3.cross(b3, b1)
    beta_dot = v3.add(v3.cross(b3_dot, b1), v3.cross(b3, b1_dot))
    beta_ddot = v3.lin3(1.0, v3.cross(b3_ddot, b1), 2.0, v3.cross(b3_dot, b1_dot),
                        1.0, v3.cross(b3, b1_ddot))
    return beta, beta_dot, beta_ddot


@_jit
def _least_aligned_axis(b3):
    a0, a1, a2 = abs(b3[0]), abs(b3[1]), abs(b3[2])
    if a0 <= a1 and a0 <= a2:
        return (1.0, 0.0, 0.0)
    return (0.0, 1.0, 0.0) if a1 <= a2 else (0.0, 0.0, 1.0)


@_jit
def desired_attitude(F, F_dot, F_ddot, b1, b1_dot, b1_ddot):
    """Desired attitude Rd = [b2d x b3d, b2d, b3d] and its exact Rd', Rd'' (2.21), (2.32)-(2.50).

    b3d = F/|F| (2.21, 2.34); b2d = beta/|beta| with beta = b3d x b1d (2.35)-(2.39);
    Rd' columns from (2.40), Rd'' columns from (2.47), the first columns being
    b2d' x b3d + b2d x b3d' and b2d'' x b3d + 2 b2d' x b3d' + b2d x b3d'' (the first columns
    beta', beta'' printed in (2.46), (2.50) are wrong, docs/thesis-notes.md).

    Returns ``(Rd, Rd_dot, Rd_ddot, status)``; ``status`` is a bitwise OR of
    STATUS_SMALL_FORCE (|F| < F_MIN: b3d = e3 held still) and STATUS_HEADING_PARALLEL
    (|b3d x b1d| <= BETA_MIN |b1d|: the inertial axis least aligned with b3d, held still,
    replaces b1d). Either way Rd is a finite rotation, but not the law's, so the caller
    reports a nonzero status as a failure of the commanded force or heading.
    """
    status = STATUS_OK
    if v3.norm(F) < F_MIN:
        b3, b3_dot, b3_ddot = _E3, _ZERO, _ZERO
        status |= STATUS_SMALL_FORCE
    else:
        b3, b3_dot, b3_ddot = unit_vector_derivatives(F, F_dot, F_ddot)

    beta, beta_dot, beta_ddot = beta_derivatives(b3, b3_dot, b3_ddot, b1, b1_dot, b1_ddot)
    if v3.norm(beta) <= BETA_MIN * v3.norm(b1):
        # The inertial axis with the smallest |b3d component| is at least 54.7 degrees
        # from b3d, so the fallback beta is far from singular.
        beta, beta_dot, beta_ddot = beta_derivatives(b3, b3_dot, b3_ddot,
                                                     _least_aligned_axis(b3), _ZERO, _ZERO)
        status |= STATUS_HEADING_PARALLEL

    b2, b2_dot, b2_ddot = unit_vector_derivatives(beta, beta_dot, beta_ddot)
    Rd = v3.from_cols(v3.cross(b2, b3), b2, b3)
    Rd_dot = v3.from_cols(v3.add(v3.cross(b2_dot, b3), v3.cross(b2, b3_dot)), b2_dot, b3_dot)
    Rd_ddot = v3.from_cols(v3.lin3(1.0, v3.cross(b2_ddot, b3), 2.0, v3.cross(b2_dot, b3_dot),
                                   1.0, v3.cross(b2, b3_ddot)), b2_ddot, b3_ddot)
    return Rd, Rd_dot, Rd_ddot, status


@_jit
def desired_rates(Rd, Rd_dot, Rd_ddot):
    """Desired body rate and its derivative (2.29), (2.31).

    Omega_d = (Rd^T Rd')^vee,  Omega_d' = (Rd^T Rd'' - hat(Omega_d)^2)^vee, in rad/s, rad/s^2.

    Both matrices are skew in exact arithmetic; their skew parts are taken so that rounding
    in Rd' and Rd'' does not leak into the vee map. Returns ``(Omega_d, Omega_d_dot)``.
    """
    Omega_d = v3.vee_skew(v3.mtm(Rd, Rd_dot))
    W = v3.hat(Omega_d)
    Omega_d_dot = v3.vee_skew(v3.msub(v3.mtm(Rd, Rd_ddot), v3.mm(W, W)))
    return Omega_d, Omega_d_dot


@_jit
def attitude_errors(R, Omega, Rd, Omega_d):
    """Attitude and rate errors (2.23).

    e_R = 0.5 (Rd^T R - R^T Rd)^vee,  e_Omega = Omega - R^T Rd Omega_d.

    Returns ``(e_R, e_Omega)``; rad-like (dimensionless) and rad/s.
    """
    e_R = v3.vee_skew(v3.mtm(Rd, R))
    e_Omega = v3.sub(Omega, v3.mtv(R, v3.mv(Rd, Omega_d)))
    return e_R, e_Omega


@_jit
def geometric_moment(R, Omega, Rd, Omega_d, Omega_d_dot, J, k_R, k_Omega, eps):
    """Moment of the geometric attitude law (2.28), in N m, body frame.

    M = -k_R/eps^2 e_R - k_Omega/eps e_Omega + Omega x J Omega
        - J (hat(Omega) R^T Rd Omega_d - R^T Rd Omega_d')
    with e_R, e_Omega of (2.23); ``J`` is the 3x3 inertia matrix in kg m^2.
    """
    e_R, e_Omega = attitude_errors(R, Omega, Rd, Omega_d)
    RtRd = v3.mtm(R, Rd)
    ff = v3.mv(J, v3.sub(v3.cross(Omega, v3.mv(RtRd, Omega_d)), v3.mv(RtRd, Omega_d_dot)))
    M = v3.lin3(-k_R / eps**2, e_R, -k_Omega / eps, e_Omega, 1.0,
                v3.cross(Omega, v3.mv(J, Omega)))
    return v3.sub(M, ff)


@_jit
def thrust(F, R, mode, clip):
    """Collective thrust T in N from the commanded force F.

    ``mode`` 0: T = |F|, (2.20) as printed. ``mode`` 1 (any nonzero): T = F . R e3, the
    projection on the body axis of 2.6.1 and Lee et al. (the two differ;
    docs/thesis-notes.md). With ``clip`` nonzero a negative T becomes 0, because rotors cannot
    pull. Pass both flags as ints, so that one compiled specialization serves every caller.
    """
    T = v3.norm(F) if mode == 0 else v3.dot(F, v3.col(R, 2))
    if clip != 0 and T < 0.0:
        T = 0.0
    return T


@_jit
def thrust_rate(F, F_dot, R, Omega, mode, clip):
    """Time derivative T' in N/s of :func:`thrust`, along R' = R hat(Omega) (2.25).

    ``mode`` 0: T' = F . F' / |F| (0 at F = 0, where |F| has no derivative).
    ``mode`` 1: T' = F' . R e3 + F . R (Omega x e3).
    Where ``clip`` holds T at 0, T' = 0. Needs F' only, not the thrust being differentiated,
    so there is no algebraic loop (docs/geometric.md).
    """
    if mode == 0:
        n = v3.norm(F)
        T = n
        T_dot = v3.dot(F, F_dot) / n if n > 0.0 else 0.0
    else:
        b3 = v3.col(R, 2)
        T = v3.dot(F, b3)
        T_dot = v3.dot(F_dot, b3) + v3.dot(F, v3.mv(R, v3.cross(Omega, _E3)))
    if clip != 0 and T < 0.0:
        T_dot = 0.0
    return T_dot


@_jit
def force_rate(Gamma, x_dk1, v_d_dk, f_d_dk):
    """k-th time derivative, k >= 1, of (2.19): F^(k) = -Gamma (x^(k+1) - v_d^(k)) + f_d^(k).

    k = 1: pass the agent's acceleration x'' = (T R e3 - f)/m - g e3 (2.8)-(2.9), v_d', f_d'.
    k = 2: pass its jerk x''' = (T' R e3 + T R hat(Omega) e3 - f')/m, v_d'', f_d'', where f'
    is the contact-force rate Hessian(P)(z)(x' - x_c') (it carries the spring rate k).
    """
    return v3.sub(f_d_dk, v3.mv(Gamma, v3.sub(x_dk1, v_d_dk)))


@_jit
def force_derivatives(Gamma, m, g, x_dot, x_ddot, x_dddot, v_d, v_d_dot, v_d_ddot,
                      f_d, f_d_dot, f_d_ddot):
    """F (2.19), F' and F'' at once, for when x'' and x''' are already known (e.g. logging).

    Inside a right-hand side F' is needed before x''' exists (x''' contains T', which
    contains F'); there use :func:`cooplift.control.force.commanded_force` and
    :func:`force_rate` in the order of the module docstring.
    Returns ``(F, F_dot, F_ddot)`` in N, N/s, N/s^2.
    """
    F = commanded_force(Gamma, x_dot, v_d, f_d, m, g)
    F_dot = force_rate(Gamma, x_ddot, v_d_dot, f_d_dot)
    F_ddot = force_rate(Gamma, x_dddot, v_d_ddot, f_d_ddot)
    return F, F_dot, F_ddot


@inline
def geometric_agent(t, i, y, u, sig, status, log, core, loop, adaptive, law, hooks, F, f_d,
                    f_d1, lift, lift1, rotors, sensed):
    """Agent i under the geometric SE(3) loop: thrust, exact F' and F'' from the model (the
    jerk contains the contact-force rate f' = Hess P(z) (x_i' - x_c')), desired attitude,
    moment (2.28); into u_i = [T, M].

    Beyond the thesis: the rotors deliver at most ``max_thrust`` (the thrust is clipped, with
    a zero rate while clipped) and the fraction ``eta`` of it after a thrust-loss fault; the
    desired attitude still follows the command F. With sensors (``sensed``) the loop sees
    the measured R, Omega and contact force (in its feed-forward acceleration). On ``rotors``
    the feed-forward acceleration takes the thrust the rotor speeds give
    (plant.delivered_thrust), not the command.
    """
    A, b, o, k, tb = core.agent, i * core.na, i * NS_AGENT, i * core.nu, core.n * NS_AGENT
    g, m = core.g, A[i, P_M]
    R_true = (get3(y, b + ATT), get3(y, b + ATT + 3), get3(y, b + ATT + 6))   # for the logs
    R = sense.reading_R(sensed, i, R_true)
    Omega = sense.reading(sensed, i, sense.M_OM, get3(y, b + ATT + 9))
    v_d1, v_d2 = get3(sig, tb + G_VD + 3), get3(sig, tb + G_VD + 6)
    Gamma = mat3(A, i, P_GAMMA)
    T = thrust(F, R, loop.thrust_mode, loop.thrust_clip)
    T_max, eta = np.inf, 1.0
    if hooks is not None:
        T_max, eta = hooks[dist.D_LIMITS], dist.thrust_factor(t, hooks, i)
    capped = T > T_max
    T_cmd = T_max if capped else T
    T = eta * delivered_thrust(y, i, core, rotors, T_cmd)   # the thrust acting now
    b3 = v3.col(R, 2)
    a = feedforward_acceleration(t, i, v3.scale(T, b3), sig, core, hooks, sensed)
    F1 = commanded_force(Gamma, a, v_d1, f_d1, 0.0, g)
    T1 = 0.0 if capped else eta * thrust_rate(F, F1, R, Omega, loop.thrust_mode, loop.thrust_clip)
    # Contact-force rate f' = Hess P(z) z' with z' = x_i' - x_c' (3.14), and the agent's jerk
    # (T' R e3 + T R hat(Omega) e3 - f') / m.
    K = contact.stiffness(core.contact_kind, A[i, P_CB], A[i, P_CP], get3(sig, o + S_Z))
    df = v3.mv(K, v3.sub(get3(y, b + V), get3(y, core.payload_at + VC)))
    if hooks is not None:
        if hooks[dist.D_FRATE] == sense.FRATE_LEVANT:   # f' estimated from measured forces
            df = get3(sig, o + S_FRE)
    jerk = v3.lin3(T1 / m, b3, T / m, v3.mv(R, v3.cross(Omega, _E3)), -1.0 / m, df)
    # Second derivative of the setpoint: squeeze, plus (s lift) differentiated twice; with an
    # adaptive estimate the lift's second derivative is g times that of M_hat.
    lift2 = 0.0
    if adaptive is not None:
        lift2 = g * mass_estimate_rate(A[i, P_GAIN], adaptive.sign, a[2] - v_d1[2],
                                       A[i, P_CRATIO],
                                       consensus(adaptive, t, sig, S_MH1, NS_AGENT, i))
    sq2 = get3(sig, o + S_SQ + 6)
    s, s1, s2 = sig[tb + G_SH], sig[tb + G_SH + 3], sig[tb + G_SH + 6]
    f_d2 = (sq2[0], sq2[1], sq2[2] + s2 * lift + 2.0 * s1 * lift1 + s * lift2)
    F2 = commanded_force(Gamma, jerk, v_d2, f_d2, 0.0, g)
    b1, b1_1, b1_2 = heading(t, loop.heading_rate)
    Rd, Rd1, Rd2, st = desired_attitude(F, F1, F2, b1, b1_1, b1_2)
    if st != 0:
        fail(status, ATTITUDE_UNDEFINED, i, st)
    Om_d, Om_d1 = desired_rates(Rd, Rd1, Rd2)
    if loop.feedforward == 0:   # the shortcut Omega_d = Omega_d' = 0
        Om_d, Om_d1 = _ZERO, _ZERO
    Jd = at3(A, i, P_J)
    J = ((Jd[0], 0.0, 0.0), (0.0, Jd[1], 0.0), (0.0, 0.0, Jd[2]))
    M = geometric_moment(R, Omega, Rd, Om_d, Om_d1, J, loop.k_R, loop.k_Omega, loop.eps)
    u[k] = T_cmd
    put3(u, k + 1, M)
    if log:   # Euler angles of R and Rd, for the logs only (Fig. 3.14)
        for r in range(3):
            put3(sig, o + S_RD1 + 3 * r, Rd1[r])
            put3(sig, o + S_RD2 + 3 * r, Rd2[r])
        put3(sig, o + S_OMD, Om_d)
        log_command(t, i, y, sig, core, law, hooks, F, F1, f_d, f_d1, R_to_euler(R_true),
                    R_to_euler(Rd), (np.nan, np.nan, np.nan), M, R_true, Rd,
                    dist.SAT_THRUST if capped else 0, sensed)
