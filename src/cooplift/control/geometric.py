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

Corrections to the printed text (DESIGN.md section 6): the first columns of Rd' and Rd''
are those of (2.40) and (2.47), not beta' and beta'' as (2.46) and (2.50) print; the
quotient-rule lines of (2.48)-(2.49) are replaced by their (correct) final lines, which are
the same formula for b3 = F/|F| and b2 = beta/|beta| (see :func:`unit_vector_derivatives`).
Derivations and measured numbers: docs/geometric.md.

All functions are compiled with numba and take integer flags; vectors and matrices go in as
arrays or tuples and come out as tuples (vec3.py: a matrix is a tuple of rows), so the
closed-loop right-hand side allocates nothing on this path.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cooplift import vec3 as v3
from cooplift.control.force import commanded_force

# Status bits of desired_attitude. A nonzero status means Rd was built from a fallback and
# its derivatives are those of the fallback, so the caller must report it.
STATUS_OK = 0
STATUS_SMALL_FORCE = 1  # |F| < F_MIN: b3d is undefined, e3 is used
STATUS_HEADING_PARALLEL = 2  # b1d within BETA_MIN of b3d: another heading axis is used

# Below these the quotient rules of (2.41), (2.45), (2.48), (2.49) divide by (nearly) zero.
F_MIN = 1e-6  # N
BETA_MIN = 1e-6  # sine of the angle between b1d and b3d

_jit = njit(cache=True, error_model="numpy")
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
    beta', beta'' printed in (2.46), (2.50) are wrong, DESIGN.md section 6).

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
    projection on the body axis of 2.6.1 and Lee et al. (the two differ; DESIGN.md section
    6). With ``clip`` nonzero a negative T becomes 0, because rotors cannot pull. Pass both
    flags as ints, so that one compiled specialization serves every caller.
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
