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

All functions are compiled with numba, take and return float64 arrays, and take integer
flags, so a compiled closed-loop right-hand side can call them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cooplift.control.force import commanded_force
from cooplift.geometry import E3, cross, hat, so3_error, vee

# Status bits of desired_attitude. A nonzero status means Rd was built from a fallback and
# its derivatives are those of the fallback, so the caller must report it.
STATUS_OK = 0
STATUS_SMALL_FORCE = 1  # |F| < F_MIN: b3d is undefined, e3 is used
STATUS_HEADING_PARALLEL = 2  # b1d within BETA_MIN of b3d: another heading axis is used

# Below these the quotient rules of (2.41), (2.45), (2.48), (2.49) divide by (nearly) zero.
F_MIN = 1e-6  # N
BETA_MIN = 1e-6  # sine of the angle between b1d and b3d


@njit(cache=True, error_model="numpy")
def heading(t, omega_b1):
    """Desired heading b1d(t) = [cos(w t), sin(w t), 0] and two derivatives (2.33), (2.42).

    ``omega_b1`` in rad/s; 0 gives the constant [1, 0, 0] of 3.2.3, pi gives (2.33).
    Returns ``(b1, b1_dot, b1_ddot)``.
    """
    c = np.cos(omega_b1 * t)
    s = np.sin(omega_b1 * t)
    b1 = np.array([c, s, 0.0])
    b1_dot = omega_b1 * np.array([-s, c, 0.0])
    b1_ddot = -omega_b1 * omega_b1 * b1
    return b1, b1_dot, b1_ddot


@njit(cache=True, error_model="numpy")
def unit_vector_derivatives(v, v_dot, v_ddot):
    """u = v/|v| and its first two time derivatives (2.41), (2.45), (2.48), (2.49).

    One formula serves b3d = F/|F| ((2.41), (2.48)) and b2d = beta/|beta| ((2.45), (2.49)):

    u'  = v'/|v| - v (v.v')/|v|^3
    u'' = v''/|v| - (2 v'(v.v') + v(v'.v') + v(v.v''))/|v|^3 + 3 v (v.v')^2/|v|^5
    (the final lines of (2.48)-(2.49); their quotient-rule lines have typos). Needs |v| > 0.
    """
    n = np.sqrt(v @ v)
    vv1 = v @ v_dot
    v1v1 = v_dot @ v_dot
    vv2 = v @ v_ddot
    u = v / n
    u_dot = v_dot / n - v * vv1 / n**3
    u_ddot = (v_ddot / n
              - (2.0 * v_dot * vv1 + v * v1v1 + v * vv2) / n**3
              + 3.0 * v * vv1 * vv1 / n**5)
    return u, u_dot, u_ddot


@njit(cache=True, error_model="numpy")
def beta_derivatives(b3, b3_dot, b3_ddot, b1, b1_dot, b1_ddot):
    """beta = b3d x b1d and its first two time derivatives (2.36)-(2.38)."""
    beta = cross(b3, b1)
    beta_dot = cross(b3_dot, b1) + cross(b3, b1_dot)
    beta_ddot = cross(b3_ddot, b1) + 2.0 * cross(b3_dot, b1_dot) + cross(b3, b1_ddot)
    return beta, beta_dot, beta_ddot


@njit(cache=True, error_model="numpy")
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
    if np.sqrt(F @ F) < F_MIN:
        b3 = E3.copy()
        b3_dot = np.zeros(3)
        b3_ddot = np.zeros(3)
        status |= STATUS_SMALL_FORCE
    else:
        b3, b3_dot, b3_ddot = unit_vector_derivatives(F, F_dot, F_ddot)

    beta, beta_dot, beta_ddot = beta_derivatives(b3, b3_dot, b3_ddot, b1, b1_dot, b1_ddot)
    if np.sqrt(beta @ beta) <= BETA_MIN * np.sqrt(b1 @ b1):
        # The inertial axis with the smallest |b3d component| is at least 54.7 degrees
        # from b3d, so the fallback beta is far from singular.
        c = np.zeros(3)
        c[np.argmin(np.abs(b3))] = 1.0
        zero = np.zeros(3)
        beta, beta_dot, beta_ddot = beta_derivatives(b3, b3_dot, b3_ddot, c, zero, zero)
        status |= STATUS_HEADING_PARALLEL

    b2, b2_dot, b2_ddot = unit_vector_derivatives(beta, beta_dot, beta_ddot)

    Rd = np.empty((3, 3))
    Rd_dot = np.empty((3, 3))
    Rd_ddot = np.empty((3, 3))
    Rd[:, 0] = cross(b2, b3)
    Rd[:, 1] = b2
    Rd[:, 2] = b3
    Rd_dot[:, 0] = cross(b2_dot, b3) + cross(b2, b3_dot)
    Rd_dot[:, 1] = b2_dot
    Rd_dot[:, 2] = b3_dot
    Rd_ddot[:, 0] = cross(b2_ddot, b3) + 2.0 * cross(b2_dot, b3_dot) + cross(b2, b3_ddot)
    Rd_ddot[:, 1] = b2_ddot
    Rd_ddot[:, 2] = b3_ddot
    return Rd, Rd_dot, Rd_ddot, status


@njit(cache=True, error_model="numpy")
def desired_rates(Rd, Rd_dot, Rd_ddot):
    """Desired body rate and its derivative (2.29), (2.31).

    Omega_d = (Rd^T Rd')^vee,  Omega_d' = (Rd^T Rd'' - hat(Omega_d)^2)^vee, in rad/s, rad/s^2.

    Both matrices are skew in exact arithmetic; their skew parts are taken so that rounding
    in Rd' and Rd'' does not leak into the vee map. Returns ``(Omega_d, Omega_d_dot)``.
    """
    A = Rd.T @ Rd_dot
    Omega_d = vee(0.5 * (A - A.T))
    W = hat(Omega_d)
    B = Rd.T @ Rd_ddot - W @ W
    Omega_d_dot = vee(0.5 * (B - B.T))
    return Omega_d, Omega_d_dot


@njit(cache=True, error_model="numpy")
def attitude_errors(R, Omega, Rd, Omega_d):
    """Attitude and rate errors (2.23).

    e_R = 0.5 (Rd^T R - R^T Rd)^vee,  e_Omega = Omega - R^T Rd Omega_d.

    Returns ``(e_R, e_Omega)``; rad-like (dimensionless) and rad/s.
    """
    e_R = so3_error(R, Rd)
    e_Omega = Omega - R.T @ (Rd @ Omega_d)
    return e_R, e_Omega


@njit(cache=True, error_model="numpy")
def geometric_moment(R, Omega, Rd, Omega_d, Omega_d_dot, J, k_R, k_Omega, eps):
    """Moment of the geometric attitude law (2.28), in N m, body frame.

    M = -k_R/eps^2 e_R - k_Omega/eps e_Omega + Omega x J Omega
        - J (hat(Omega) R^T Rd Omega_d - R^T Rd Omega_d')
    with e_R, e_Omega of (2.23); ``J`` is the 3x3 inertia matrix in kg m^2.
    """
    e_R, e_Omega = attitude_errors(R, Omega, Rd, Omega_d)
    RtRd = R.T @ Rd
    return (-k_R / eps**2 * e_R - k_Omega / eps * e_Omega + cross(Omega, J @ Omega)
            - J @ (cross(Omega, RtRd @ Omega_d) - RtRd @ Omega_d_dot))


@njit(cache=True, error_model="numpy")
def thrust(F, R, mode, clip):
    """Collective thrust T in N from the commanded force F.

    ``mode`` 0: T = |F|, (2.20) as printed. ``mode`` 1 (any nonzero): T = F . R e3, the
    projection on the body axis of 2.6.1 and Lee et al. (the two differ; DESIGN.md section
    6). With ``clip`` nonzero a negative T becomes 0, because rotors cannot pull. Pass both
    flags as ints, so that one compiled specialization serves every caller.
    """
    if mode == 0:
        T = np.sqrt(F @ F)
    else:
        T = F @ (R @ E3)
    if clip != 0 and T < 0.0:
        T = 0.0
    return T


@njit(cache=True, error_model="numpy")
def thrust_rate(F, F_dot, R, Omega, mode, clip):
    """Time derivative T' in N/s of :func:`thrust`, along R' = R hat(Omega) (2.25).

    ``mode`` 0: T' = F . F' / |F| (0 at F = 0, where |F| has no derivative).
    ``mode`` 1: T' = F' . R e3 + F . R (Omega x e3).
    Where ``clip`` holds T at 0, T' = 0. Needs F' only, not the thrust being differentiated,
    so there is no algebraic loop (docs/geometric.md).
    """
    if mode == 0:
        n = np.sqrt(F @ F)
        T = n
        T_dot = F @ F_dot / n if n > 0.0 else 0.0
    else:
        b3 = R @ E3
        T = F @ b3
        T_dot = F_dot @ b3 + F @ (R @ cross(Omega, E3))
    if clip != 0 and T < 0.0:
        T_dot = 0.0
    return T_dot


@njit(cache=True, error_model="numpy")
def force_rate(Gamma, x_dk1, v_d_dk, f_d_dk):
    """k-th time derivative, k >= 1, of (2.19): F^(k) = -Gamma (x^(k+1) - v_d^(k)) + f_d^(k).

    k = 1: pass the agent's acceleration x'' = (T R e3 - f)/m - g e3 (2.8)-(2.9), v_d', f_d'.
    k = 2: pass its jerk x''' = (T' R e3 + T R hat(Omega) e3 - f')/m, v_d'', f_d'', where f'
    is the contact-force rate Hessian(P)(z)(x' - x_c') (it carries the spring rate k).
    """
    return -Gamma @ (x_dk1 - v_d_dk) + f_d_dk


@njit(cache=True, error_model="numpy")
def force_derivatives(Gamma, m, g, x_dot, x_ddot, x_dddot, v_d, v_d_dot, v_d_ddot,
                      f_d, f_d_dot, f_d_ddot):
    """F (2.19), F' and F'' at once, for when x'' and x''' are already known (e.g. logging).

    Inside a right-hand side F' is needed before x''' exists (x''' contains T', which
    contains F'); there use :func:`cooplift.control.force.commanded_force` and
    :func:`force_rate` in the order of the module docstring.
    Returns ``(F, F_dot, F_ddot)`` in N, N/s, N/s^2.
    """
    F = np.array(commanded_force(Gamma, x_dot, v_d, f_d, m, g))
    F_dot = force_rate(Gamma, x_ddot, v_d_dot, f_d_dot)
    F_ddot = force_rate(Gamma, x_dddot, v_d_ddot, f_d_ddot)
    return F, F_dot, F_ddot
