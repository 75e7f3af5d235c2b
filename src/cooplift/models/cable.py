"""Massless elastic cables between the agents and the payload, and a floor under the payload.

Cable i joins agent i at x_i to its attachment point a_i = x_c + R_c r_i (2.1), (5.5) with
rest length L_i. With d_i = x_i - a_i (the deformation z_i of (2.3)) its tension is

    T_i = max(0, k_c (|d_i| - L_i) + c_c d/dt |d_i|)   when |d_i| > L_i,   else 0,

and it pulls the payload along d_i: f_i = T_i d_i / |d_i| (the agent feels -f_i, (2.8)). A
cable pulls but never pushes. The damping acts only while the cable is stretched: as printed
for all |d_i|, a slack cable being straightened fast (d/dt |d_i| > 0) would pull before it is
taut. The stiffness is that of the axial mode only; there is no bending stiffness and no cable
mass (docs/cables.md: the choice against RotorTM's inextensible cables with an impulse at the
slack-to-taut transition).

The floor is a plane z = 0 under the payload, a penalty contact on its lowest point (its
centre of mass less ``height``): a normal force k_f p - c_f p' for a penetration p > 0
(never pulling), and viscous friction -mu_f v_t on the tangential velocity. It acts at the
centre of mass (no moment on a rigid payload: a plate resting flat stays flat).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..jit import jit


class Cables(NamedTuple):
    """The cables and the floor of a run (``system.Params.cable``)."""

    k: float            # axial stiffness k_c (N/m)
    c: float            # axial damping c_c (N s/m), while stretched
    L: np.ndarray       # (N,) rest lengths L_i (m)
    floor: int          # 1: a floor at z = 0 holds the payload
    floor_k: float      # its stiffness k_f (N/m)
    floor_c: float      # its damping c_f (N s/m)
    floor_mu: float     # its viscous friction mu_f (N s/m)
    height: float       # the payload's lowest point below its centre of mass (m)


@jit
def tension(k, c, L, d, d_rate):
    """Tension T >= 0 of a cable of rest length L along d with d' = ``d_rate``, and |d|."""
    n = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    if n <= L:
        return 0.0, n
    T = k * (n - L) + c * (d[0] * d_rate[0] + d[1] * d_rate[1] + d[2] * d_rate[2]) / n
    return max(T, 0.0), n


@jit
def force(k, c, L, d, d_rate):
    """Cable force on the payload f = T d / |d|, the tension T and the length |d|."""
    T, n = tension(k, c, L, d, d_rate)
    if T == 0.0:
        return (0.0, 0.0, 0.0), 0.0, n
    s = T / n
    return (s * d[0], s * d[1], s * d[2]), T, n


@jit
def potential(k, L, n):
    """Elastic energy of a cable of length n: k (n - L)^2 / 2 when stretched, else 0."""
    s = n - L
    return 0.5 * k * s * s if s > 0.0 else 0.0


@jit
def floor_force(k, c, mu, height, x_c, v_c):
    """The floor's force on the payload: normal k p - c p' (>= 0) for the penetration
    p = height - z_c > 0 of its lowest point, and friction -mu v_t while in contact."""
    p = height - x_c[2]
    if p <= 0.0:
        return (0.0, 0.0, 0.0)
    N = max(k * p - c * v_c[2], 0.0)   # p' = -z_c'
    return (-mu * v_c[0], -mu * v_c[1], N)
