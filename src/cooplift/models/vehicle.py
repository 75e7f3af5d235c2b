"""One quadcopter open loop: rigid body, motors and (optionally) aerodynamics, driven by
rotor-speed commands, the physics of RotorPy's ``Multirotor`` (Folk et al. 2023) in cooplift's
conventions (checked against it, tests/test_vehicles.py).

State s (13 + n): position x (3, inertial, m), velocity v (3, inertial, m/s), attitude
quaternion q (4, scalar first [q0, qv] as geometry.py; RotorPy stores [qv, q0]), body rates
w (3, rad/s), rotor speeds omega (n, rad/s).

    x' = v
    v' = -g e3 + R(q) F_b / m
    q' = 1/2 q * (0, w) - 2 (|q|^2 - 1) q
    w' = J^-1 (M_b - w x J w)
    omega' = (clip(omega_c) - omega) / tau_m

(F_b, M_b) = rotors.body_wrench(omega, ..., v_b, w) with the airspeed v_b = R^T (v - v_wind).
R(q) is the rotation of q / |q|; the term -2 (|q|^2 - 1) q (RotorPy's too) pulls the
integrated quaternion back onto the unit sphere (|q|^2 - 1 decays at rate 4) and is zero on it.
"""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
from .. import vec3 as v3
from ..jit import jit
from . import rotors as rot

# layout of the state
S_X, S_V, S_Q, S_W, S_OMEGA = 0, 3, 6, 10, 13

# layout of the coefficient vector c (coefficients())
(C_MASS, C_G, C_KETA, C_KM, C_KD, C_KZ, C_KFLAP, C_TAU, C_WMIN, C_WMAX, C_CD,
 C_AERO) = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13
C_SIZE = 14


def coefficients(vehicle, aero=True, g=9.81):
    """The vehicle's scalars as the vector c the compiled right-hand side reads (C_*)."""
    c = np.zeros(C_SIZE)
    c[C_MASS], c[C_G] = vehicle.mass, g
    c[C_KETA], c[C_KM], c[C_KD], c[C_KZ], c[C_KFLAP] = (vehicle.k_eta, vehicle.k_m, vehicle.k_d,
                                                       vehicle.k_z, vehicle.k_flap)
    c[C_TAU], c[C_WMIN], c[C_WMAX] = vehicle.tau_m, vehicle.omega_min, vehicle.omega_max
    c[C_CD:C_CD + 3] = vehicle.c_d
    c[C_AERO] = 1.0 if aero else 0.0
    return c


def pack(x=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0),
         omega=(0.0, 0.0, 0.0, 0.0)):
    """A state vector from its parts."""
    return np.concatenate([x, v, q, w, omega]).astype(float)


@jit
def rates(s, command, wind, c, J, J_inv, arms, directions, out):
    """The right-hand side s' (module docstring) written to ``out``, for rotor-speed commands
    ``command`` (n, rad/s) and the wind ``wind`` (3, inertial, m/s). Allocates nothing."""
    q0, q1, q2, q3 = s[S_Q], s[S_Q + 1], s[S_Q + 2], s[S_Q + 3]
    qq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    r = 1.0 / np.sqrt(qq)
    R = geo.quat_rot((q0 * r, q1 * r, q2 * r, q3 * r))   # of q / |q|, as RotorPy's
    w = (s[S_W], s[S_W + 1], s[S_W + 2])
    v_b = v3.mtv(R, (s[S_V] - wind[0], s[S_V + 1] - wind[1], s[S_V + 2] - wind[2]))
    F, M = rot.body_wrench(s, S_OMEGA, arms, directions, c[C_KETA], c[C_KM], c[C_KD], c[C_KZ],
                           c[C_KFLAP], (c[C_CD], c[C_CD + 1], c[C_CD + 2]), v_b, w, c[C_AERO])
    a = v3.mv(R, F)
    m = c[C_MASS]
    for k in range(3):
        out[S_X + k] = s[S_V + k]
        out[S_V + k] = a[k] / m
    out[S_V + 2] -= c[C_G]
    # q' = 1/2 q * (0, w) - 2 (|q|^2 - 1) q
    e = 2.0 * (qq - 1.0)
    out[S_Q] = -0.5 * (q1 * w[0] + q2 * w[1] + q3 * w[2]) - e * q0
    out[S_Q + 1] = 0.5 * (q0 * w[0] + q2 * w[2] - q3 * w[1]) - e * q1
    out[S_Q + 2] = 0.5 * (q0 * w[1] + q3 * w[0] - q1 * w[2]) - e * q2
    out[S_Q + 3] = 0.5 * (q0 * w[2] + q1 * w[1] - q2 * w[0]) - e * q3
    # w' = J^-1 (M - w x J w)
    Jw = (J[0, 0] * w[0] + J[0, 1] * w[1] + J[0, 2] * w[2],
          J[1, 0] * w[0] + J[1, 1] * w[1] + J[1, 2] * w[2],
          J[2, 0] * w[0] + J[2, 1] * w[1] + J[2, 2] * w[2])
    t = v3.sub(M, v3.cross(w, Jw))
    for k in range(3):
        out[S_W + k] = J_inv[k, 0] * t[0] + J_inv[k, 1] * t[1] + J_inv[k, 2] * t[2]
    rot.motor_rates(s, S_OMEGA, command, c[C_TAU], c[C_WMIN], c[C_WMAX], out, S_OMEGA)


class OpenLoop:
    """The vehicle's right-hand side with numpy in and out, for scipy's integrators:
    ``OpenLoop(vehicle, aero)(t, s, command, wind)`` -> s'."""

    def __init__(self, vehicle, aero=True, g=9.81):
        self.c = coefficients(vehicle, aero, g)
        self.J = np.ascontiguousarray(vehicle.inertia)
        self.J_inv = np.linalg.inv(self.J)
        self.arms = np.ascontiguousarray(vehicle.arms)
        self.directions = np.ascontiguousarray(vehicle.directions)

    def __call__(self, t, s, command, wind=np.zeros(3)):
        out = np.empty_like(s)
        rates(s, np.asarray(command, dtype=float), np.asarray(wind, dtype=float), self.c,
              self.J, self.J_inv, self.arms, self.directions, out)
        return out
