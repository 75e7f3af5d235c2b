"""Measurements the controllers see, and Levant's robust exact differentiator for f_i'.

The plant integrates the true state; the force law and the mass estimator see measured
velocities, and the differentiator measured contact forces: truth plus seeded Gaussian noise,
one draw per sensor sample, held between samples (zero-order hold of the noise, drawn once per
run in :func:`noise_samples`, so RK4 stages see a well-defined function of time). The sampling
delay of a real sensor is not modelled (docs/robustness.md).

With ``[sensors]`` the controllers read, instead of the state, the record :class:`Sensed`:
each agent's position, velocity, attitude, rates and contact force as the sensor models of
sensors.py give them, written from Python once per control period (sensor_loop.py);
:func:`reading` is the one seam, the truth itself when the record is absent.

Levant's first-order differentiator (A. Levant, Int. J. Control 76(9-10), 2003, n = 1):

    z0' = -lambda_1 L^(1/2) |z0 - f|^(1/2) sign(z0 - f) + z1,   z1' = -lambda_0 L sign(z0 - f)

converges in finite time to z0 = f, z1 = f' for any signal with |f''| <= L (lambda_1 = 1.5,
lambda_0 = 1.1). Its states are controller states, six per agent [z0 (3), z1 (3)]
(state.LEVANT).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from .jit import inline, jit

from . import disturbances as dist
from .signals import offsets
from .state import OMC, QC, VC
from .vec3 import get3

LAMBDA_0, LAMBDA_1 = 1.1, 1.5
FRATE_EXACT, FRATE_LEVANT = 0, 1

#: One agent's row of :class:`Sensed`: position (m), velocity (m/s), ZYX Euler angles (rad)
#: and their rates (rad/s) for the PD loop, R (rows, body to inertial) and the body rates
#: Omega (rad/s) for the geometric loop, contact force (N); the columns ``M_*`` derived.
MEASURED = (("x", 3), ("v", 3), ("Phi", 3), ("Phi_rate", 3), ("R", 9), ("Omega", 3), ("f", 3))
_AT, NM = offsets(MEASURED)
M_X, M_V, M_EUL, M_EUL1, M_R, M_OM, M_F = (_AT[name] for name, _ in MEASURED)


#: The payload's row, after the agents' (rigid payload; ``[sensors.payload]``): position (m),
#: velocity (m/s), attitude quaternion [q0, qv], angular velocity (rad/s, inertial frame).
PAYLOAD_MEASURED = (("x_c", 3), ("v_c", 3), ("q_c", 4), ("Omega_c", 3))
_PAT, NP = offsets(PAYLOAD_MEASURED)
MP_X, MP_V, MP_Q, MP_OM = (_PAT[name] for name, _ in PAYLOAD_MEASURED)


class Sensed(NamedTuple):
    """What the controllers measure, agent i's row at ``values[i * NM:(i + 1) * NM]``
    (columns ``M_*``), then the payload's (columns ``MP_*``), held over the control period
    (sensor_loop.py writes it in place)."""

    values: np.ndarray   # (N * NM,)


@inline
def reading(sensed, i, col, truth):
    """Agent i's measured 3-vector at column ``col`` of ``sensed``; ``truth`` without it."""
    if sensed is not None:
        return get3(sensed.values, i * NM + col)
    return truth


@inline
def payload_reading(sensed, n, y, pay):
    """The rigid payload's attitude quaternion, angular velocity and velocity the Ch. 5 law
    sees: measured with ``sensed`` (n agents' rows before the payload's), else the state's
    (at offset ``pay``)."""
    if sensed is not None:
        k, v = n * NM, sensed.values
        return ((v[k + MP_Q], v[k + MP_Q + 1], v[k + MP_Q + 2], v[k + MP_Q + 3]),
                get3(v, k + MP_OM), get3(v, k + MP_V))
    return ((y[pay + QC], y[pay + QC + 1], y[pay + QC + 2], y[pay + QC + 3]),
            get3(y, pay + OMC), get3(y, pay + VC))


@inline
def reading_R(sensed, i, truth):
    """Agent i's measured attitude R (tuple of rows); ``truth`` without ``sensed``."""
    if sensed is not None:
        k = i * NM + M_R
        return get3(sensed.values, k), get3(sensed.values, k + 3), get3(sensed.values, k + 6)
    return truth


def noise_samples(velocity_std, force_std, n_agents, t_final, dt, rng):
    """Noise of every sensor sample (K, N, 6): velocity (m/s) then contact force (N)."""
    k = int(np.floor(t_final / dt)) + 2
    std = np.array([velocity_std] * 3 + [force_std] * 3)
    return rng.standard_normal((k, n_agents, 6)) * std


@jit
def measured(t, d, n, i, c, x):
    """Agent i's measurement of x (tuple): truth plus its noise channels c:c+3 (0: velocity
    (m/s), 3: contact force (N)) of the current sample; x itself without [sensing]."""
    if d[dist.D_SENSE] == 0.0:
        return x
    k = min(max(int(np.floor(t / d[dist.D_NOISE_DT])), 0), int(d[dist.D_NNOISE]) - 1)
    b = dist.noise_at(d, n) + 6 * (n * k + i) + c
    return (x[0] + d[b], x[1] + d[b + 1], x[2] + d[b + 2])


@jit
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit
def levant_rates(y, k, f, L, out, ko):
    """Rates of the differentiator states y[k:k+6] = [z0, z1] driven by the signal f (tuple),
    written to out[ko:ko+6]; returns the estimate z1 of f'."""
    rootL = np.sqrt(L)
    for c in range(3):
        e = y[k + c] - f[c]
        s = _sign(e)
        out[ko + c] = -LAMBDA_1 * rootL * np.sqrt(abs(e)) * s + y[k + 3 + c]
        out[ko + 3 + c] = -LAMBDA_0 * L * s
    return (y[k + 3], y[k + 4], y[k + 5])
