"""Rotations: hat/vee, ZYX Euler angles (2.11), unit quaternions (5.1)-(5.4), SO(3) errors.

Conventions: Euler angles are stored as ``Phi = (phi, theta, psi)``
(roll, pitch, yaw) and compose as ``R = Rz(psi) Ry(theta) Rx(phi)``; quaternions are scalar
first, ``q = [q0, qv]``. Every function is compiled with numba and also runs uncompiled
under ``NUMBA_DISABLE_JIT=1``.
"""

from __future__ import annotations

import numpy as np
from .jit import jit

from . import vec3 as v3

E3 = np.array([0.0, 0.0, 1.0])


@jit
def hat(w):
    """Skew-symmetric matrix of a 3-vector, ``hat(w) @ v == cross(w, v)`` (2.26)."""
    out = np.zeros((3, 3))
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    return out


@jit
def vee(S):
    """Inverse of :func:`hat` for a skew-symmetric 3x3 matrix (the vee map of 2.23)."""
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@jit
def cross(a, b):
    """Cross product of two 3-vectors (allocation-light, compiled)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@jit
def euler_rot(Phi):
    """Rotation matrix of ZYX Euler angles ``Phi = (phi, theta, psi)`` (2.11), tuple of rows."""
    sf, cf = np.sin(Phi[0]), np.cos(Phi[0])
    st, ct = np.sin(Phi[1]), np.cos(Phi[1])
    sp, cp = np.sin(Phi[2]), np.cos(Phi[2])
    return ((cp * ct, cp * sf * st - cf * sp, sf * sp + cf * cp * st),
            (ct * sp, cf * cp + sf * sp * st, cf * sp * st - cp * sf),
            (-st, ct * sf, cf * ct))


@jit
def euler_body_rates(Phi, Phi_dot):
    """Body angular velocity Omega = W(Phi) Phi' of ZYX Euler angles and their rates (2.11):
    p = phi' - psi' sin theta, q = theta' cos phi + psi' sin phi cos theta,
    r = psi' cos phi cos theta - theta' sin phi."""
    sf, cf = np.sin(Phi[0]), np.cos(Phi[0])
    st, ct = np.sin(Phi[1]), np.cos(Phi[1])
    return (Phi_dot[0] - Phi_dot[2] * st, Phi_dot[1] * cf + Phi_dot[2] * sf * ct,
            Phi_dot[2] * cf * ct - Phi_dot[1] * sf)


def euler_rates(Phi, Omega):
    """Euler-angle rates Phi' = W(Phi)^-1 Omega, the inverse of :func:`euler_body_rates` (2.11)
    (numpy; the sensors' conversion of a gyroscope's body rates)."""
    sf, cf = np.sin(Phi[0]), np.cos(Phi[0])
    tt, ct = np.tan(Phi[1]), np.cos(Phi[1])
    p, q, r = Omega
    return np.array([p + (q * sf + r * cf) * tt, q * cf - r * sf, (q * sf + r * cf) / ct])


@jit
def rotate_zyx(Phi, v):
    """R(Phi) v (2.11) by the three elementary rotations, Rx(phi), then Ry(theta), then
    Rz(psi): cheaper than forming R when one vector is turned."""
    cf, sf = np.cos(Phi[0]), np.sin(Phi[0])
    ct, st = np.cos(Phi[1]), np.sin(Phi[1])
    cp, sp = np.cos(Phi[2]), np.sin(Phi[2])
    x, y, z = v[0], cf * v[1] - sf * v[2], sf * v[1] + cf * v[2]     # Rx(phi)
    x, z = ct * x + st * z, -st * x + ct * z                          # Ry(theta)
    return (cp * x - sp * y, sp * x + cp * y, z)                      # Rz(psi)


@jit
def euler_to_R(Phi):
    """Rotation matrix of ZYX Euler angles ``Phi = (phi, theta, psi)`` (2.11), an array."""
    return v3.to_array(euler_rot(Phi))


@jit
def R_to_euler(R):
    """ZYX Euler angles ``(phi, theta, psi)`` of a rotation (3x3 array or tuple of rows), the
    inverse of (2.11), as a tuple.

    At gimbal lock (theta = +/-90 degrees, section 2.3.1) roll and yaw are not separable;
    this returns psi = 0 there. Callers that must not pass through it check
    :func:`gimbal_margin` first.
    """
    st = min(1.0, max(-1.0, -R[2][0]))
    theta = np.arcsin(st)
    if abs(st) > 1.0 - 1e-12:
        return np.arctan2(-R[1][2], R[1][1]) * (1.0 if st > 0 else -1.0), theta, 0.0
    return np.arctan2(R[2][1], R[2][2]), theta, np.arctan2(R[1][0], R[0][0])


@jit
def gimbal_margin(theta):
    """Distance |cos(theta)| from the ZYX gimbal-lock singularity theta = +/-pi/2 (2.3.1)."""
    return abs(np.cos(theta))


@jit
def quat_rot(q):
    """Rotation matrix of a unit quaternion ``q = [q0, qv]`` (scalar first), (5.1), tuple of rows."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    return ((1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2)),
            (2.0 * (q1 * q2 + q0 * q3), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 - q0 * q1)),
            (2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2)))


@jit
def quat_to_R(q):
    """Rotation matrix of a unit quaternion ``q = [q0, qv]`` (scalar first), (5.1), an array."""
    return v3.to_array(quat_rot(q))


@jit
def qmul(p, q):
    """Hamilton product ``p * q`` of scalar-first quaternions, as a 4-tuple."""
    return (p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
            p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
            p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
            p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0])


@jit
def quat_rate(q, omega):
    """Quaternion kinematics with the angular velocity in the inertial frame (5.3)-(5.4).

    ``q' = 0.5 * [0, omega] * q``, i.e. ``q0' = -0.5 qv.omega`` and
    ``qv' = 0.5 (q0 omega + omega x qv)``; a 4-tuple.
    """
    r = qmul((0.0, omega[0], omega[1], omega[2]), q)
    return (0.5 * r[0], 0.5 * r[1], 0.5 * r[2], 0.5 * r[3])


@jit
def psi_thesis(R, Rd):
    """Attitude error of Fig. 3.13, ``0.5 ||R - Rd||_F^2 = tr(I - Rd^T R)``.

    This is twice the error function ``Psi = 0.5 tr(I - Rd^T R)`` of Lee et al.
    (see :func:`psi_lee`); docs/thesis-notes.md.
    """
    return 3.0 - v3.trace(v3.mtm(Rd, R))


@jit
def psi_lee(R, Rd):
    """Attitude error function of Lee et al., ``0.5 tr(I - Rd^T R)``, in [0, 2]."""
    return 0.5 * (3.0 - v3.trace(v3.mtm(Rd, R)))
