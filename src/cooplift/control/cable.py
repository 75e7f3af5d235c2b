"""A geometric cooperative controller for a cable-suspended payload (``control.law = "cable"``).

The structure of Lee, Sreenath and Kumar, "Geometric control of cooperating multiple quadrotor
UAVs with a suspended payload" (CDC 2013), simplified for elastic cables and an ideal attitude
(docs/cables.md says what is simplified and why):

1. **Payload wrench.** Position tracking of the reference x^d (waypoints.py) and, for a rigid
   payload, attitude tracking of a fixed R^d on SO(3):

       F^d = M_c (a^c + g e3),   a^c = x^d'' - k_x e_x - k_v e_v,   e_x = x_c - x^d,
       e_v = x_c' - x^d',
       M^d = I_c (-k_R e_R - k_Omega Omega_b) + Omega_b x I_c Omega_b   (payload frame),
       e_R = vee(R^dT R_c - R_c^T R^d) / 2,   Omega_b = R_c^T Omega_c.

2. **Tension distribution.** The cable forces mu_i on the payload (payload frame) with
   sum mu_i = R_c^T F^d and sum r_i x mu_i = M^d: the wrench map P = [I ... I; hat(r_1) ...
   hat(r_N)] (a point mass: its force rows only), solved by the pseudo-inverse plus a
   null-space term that spreads the cables: mu = P^+ W + (I - P^+ P) mu_s, mu_s pointing each
   cable outward from the centroid of the attachments at the angle ``spread`` from vertical
   at hover (the same structure as the thesis's (5.21), whose Lambda is this P). P^+ and the
   projected spread are constants of the layout, computed once (cable_statics.distribution).

3. **Agents.** Agent i flies to where its cable pulls with mu_i, the point
   x_i^d = a_i + (L_i + |mu_i| / k_c) mu_i / |mu_i| above its attachment point a_i, by

       F_i = s_i mu_i + m_i (a^c + g e3) - k_p (x_i - x_i^d) - k_d (x_i' - a_i'),

   in place of the paper's cable-direction controller on S^2 for inextensible cables: with an
   elastic cable, holding x_i^d holds both the direction and the tension. s_i = 1 while the
   cable pulls (the measured cable force is not zero) and 0 while it is slack: a slack cable
   does not hold the agent down, and with the feed-forward mu_i it would climb into the
   taut cable with speed and jerk the payload; without it the agent closes in on x_i^d under
   the PD terms alone and the tension builds up gradually. The agent's feed-forward is the
   payload's commanded acceleration a^c, not x^d'': an agent holding its cable's far end
   moves with the payload, and the force to accelerate its own mass must not come out of the
   tension (with x^d'' alone the payload loop's gains shrink by M_c / (M_c + sum m_i)).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import vec3 as v3
from ..geometry import quat_rot
from ..jit import inline
from ..params import P_M, P_R
from ..signals import G_XD, NS_AGENT, S_F, S_FD, S_FD1, S_VM
from ..state import OMC, QC, VC, X, XC
from ..vec3 import ZERO, at3, get3, put3


class CableLaw(NamedTuple):
    """Gains and the constant tension distribution of the cable controller."""

    kx: float            # payload position gain k_x (1/s^2)
    kv: float            # payload velocity gain k_v (1/s)
    kR: float            # payload attitude gain k_R (1/s^2), rigid payload
    kOm: float           # payload angular-velocity gain k_Omega (1/s), rigid payload
    kp: float            # agent position gain k_p (N/m)
    kd: float            # agent velocity gain k_d (N s/m)
    P_pinv: np.ndarray   # (3N, 6) pseudo-inverse of the wrench map P, payload frame
    mu_s: np.ndarray     # (3N,) spread term (I - P^+ P) mu_s, payload frame, at hover
    R_d: tuple           # desired payload attitude R^d (rows)


@inline
def payload_command(y, sig, core, carry):
    """The payload's commanded acceleration x^d'' - k_x e_x - k_v e_v (module docstring, 1.)."""
    pay, tb = core.payload_at, core.n * NS_AGENT
    e_x = v3.sub(get3(y, pay + XC), get3(sig, tb + G_XD))
    e_v = v3.sub(get3(y, pay + VC), get3(sig, tb + G_XD + 3))
    a = get3(sig, tb + G_XD + 6)
    return (a[0] - carry.kx * e_x[0] - carry.kv * e_v[0],
            a[1] - carry.kx * e_x[1] - carry.kv * e_v[1],
            a[2] - carry.kx * e_x[2] - carry.kv * e_v[2])


@inline
def team(t, y, sig, core, rigid, carry):
    """The payload wrench (F^d, M^d) and each cable's force mu_i (inertial frame) into the
    force-setpoint block f_d of the signal row."""
    n, pay = core.n, core.payload_at
    a = payload_command(y, sig, core, carry)
    F = (core.M_c * a[0], core.M_c * a[1], core.M_c * (a[2] + core.g))
    W = (F[0], F[1], F[2], 0.0, 0.0, 0.0)
    Rc = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    if rigid is not None:
        Rc = quat_rot((y[pay + QC], y[pay + QC + 1], y[pay + QC + 2], y[pay + QC + 3]))
        Om_b = v3.mtv(Rc, get3(y, pay + OMC))
        E = v3.msub(v3.mtm(carry.R_d, Rc), v3.mtm(Rc, carry.R_d))   # R^dT R - R^T R^d
        e_R = (0.5 * E[2][1], 0.5 * E[0][2], 0.5 * E[1][0])
        alpha = (-carry.kR * e_R[0] - carry.kOm * Om_b[0], -carry.kR * e_R[1] - carry.kOm * Om_b[1],
                 -carry.kR * e_R[2] - carry.kOm * Om_b[2])
        Mo = v3.add(v3.mv(rigid.I_c, alpha), v3.cross(Om_b, v3.mv(rigid.I_c, Om_b)))
        Fb = v3.mtv(Rc, F)
        W = (Fb[0], Fb[1], Fb[2], Mo[0], Mo[1], Mo[2])
    for i in range(n):
        o = i * NS_AGENT
        put3(sig, o + S_FD, v3.mv(Rc, (_row(carry, 3 * i, W), _row(carry, 3 * i + 1, W),
                                       _row(carry, 3 * i + 2, W))))
        put3(sig, o + S_FD1, ZERO)


@inline
def _row(carry, k, W):
    """Component k of mu = P^+ W + mu_s."""
    s = carry.mu_s[k]
    for c in range(6):
        s += carry.P_pinv[k, c] * W[c]
    return s


@inline
def agent_force(i, y, sig, core, rigid, carry, cable):
    """Agent i's force command F_i (module docstring, 3.), with mu_i from :func:`team`."""
    A, b, o, pay = core.agent, i * core.na, i * NS_AGENT, core.payload_at
    mu = get3(sig, o + S_FD)
    r_i, Om = at3(A, i, P_R), ZERO
    if rigid is not None:
        r_i = v3.mv(quat_rot((y[pay + QC], y[pay + QC + 1], y[pay + QC + 2], y[pay + QC + 3])),
                    r_i)
        Om = get3(y, pay + OMC)
    a_i = v3.add(get3(y, pay + XC), r_i)
    va_i = v3.add(get3(y, pay + VC), v3.cross(Om, r_i))
    T = np.sqrt(mu[0] * mu[0] + mu[1] * mu[1] + mu[2] * mu[2])
    reach = (cable.L[i] + T / cable.k) / max(T, 1e-12)
    x, v = get3(y, b + X), get3(sig, o + S_VM)
    acc = payload_command(y, sig, core, carry)
    m = A[i, P_M]
    e = v3.sub(x, v3.add(a_i, v3.scale(reach, mu)))   # x_i - x_i^d
    f = get3(sig, o + S_F)
    taut = f[0] != 0.0 or f[1] != 0.0 or f[2] != 0.0
    F = v3.sub(v3.add(v3.scale(1.0 if taut else 0.0, mu),
                      v3.scale(m, (acc[0], acc[1], acc[2] + core.g))),
               v3.add(v3.scale(carry.kp, e), v3.scale(carry.kd, v3.sub(v, va_i))))
    return F, mu, ZERO
