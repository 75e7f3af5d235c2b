"""Kinematic-level cooperative control of aerial manipulators (6.46)-(6.54), in the closed loop.

The end effector is driven at x_i' = K_i (f_hat_i^d - f_i) + v^d (6.52) and that velocity is
turned into generalized velocities by the partial inverse (6.53)-(6.54): only x_c, y_c and one
more coordinate ``k`` move (the thesis: the roll phi; here also a joint angle may be chosen),

    x' = J_s [x_c', y_c', q_k'],    J_s = [e1, e2, c],    c = dx/dq_k, the column k of J_t (6.19).

Because the first two columns are e1 and e2 the inverse and the smallest singular value have
closed forms (no 3x3 SVD per evaluation). The arm's kinematics, x_i = k(q_i) (6.13) and the
column c, are the model's (models/manipulator.kinematics), evaluated in the plant's outputs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import sensing as sense
from .. import vec3 as v3
from ..params import P_CRATIO, P_GAIN, P_LIFT
from ..models.arm_dynamics import ee_velocity as dynamic_ee_velocity
from ..signals import (G_SH, G_VD, NS_AGENT, S_EULD, S_F, S_FD, S_FD1, S_FE, S_FM, S_JC, S_MH,
                       S_MH1, S_SIG, S_SQ, S_V, S_VM, S_XI)
from ..state import AQ, MHAT
from ..status import BOUND, NONFINITE, SINGULAR_JACOBIAN, fail
from ..jit import inline, jit
from ..vec3 import get3, put3
from .force import consensus, mass_estimate_rate
from .manipulator_dynamic import inner_loop, joints_inverse

class Manipulators(NamedTuple):
    """Aerial manipulators at the kinematic level (6.46)-(6.54)."""

    arm: np.ndarray       # (N, manipulator.N_PARAMS) arm parameters, models/manipulator.py
    gain: np.ndarray      # (N,) K_i of (6.52) (m/(N s))
    column: int           # third coordinate of the partial inverse (6.53), index in q
    threshold: float      # smallest admissible sigma_min of (6.53) (m/rad)

@jit
def ee_velocity(K, f_d, f, v_d):
    """End-effector velocity of the kinematic-level law, x_i' = K_i (f_hat_i^d - f_i) + v^d (6.52)."""
    return (K * (f_d[0] - f[0]) + v_d[0], K * (f_d[1] - f[1]) + v_d[1],
            K * (f_d[2] - f[2]) + v_d[2])


@jit
def partial_inverse(c, x_dot):
    """Rates (x_c', y_c', q_k') = J_s^-1 x' of (6.54), J_s = [e1, e2, c], and sigma_min(J_s).

    J_s^T J_s has the eigenvalue 1 (eigenvector (c_y, -c_x, 0)) and, on the rest, eigenvalues
    with sum s = 1 + |c|^2 and product c_z^2; the smaller of these is at most 1, so
    sigma_min^2 = 2 c_z^2 / (s + sqrt(s^2 - 4 c_z^2)).
    """
    u = x_dot[2] / c[2]
    s = 1.0 + v3.dot(c, c)
    sigma = np.sqrt(2.0 * c[2] * c[2] / (s + np.sqrt(max(s * s - 4.0 * c[2] * c[2], 0.0))))
    return (x_dot[0] - c[0] * u, x_dot[1] - c[1] * u, u), sigma


@inline
def control(t, y, u, sig, status, log, core, adaptive, arms, hooks, dynamic):
    """Aerial manipulators at the kinematic level carrying the point-mass payload (6.46)-(6.54):
    q_i' into u_i.

    Setpoint f_hat_i^d = squeeze_i + s(t) M_hat_i g e3 (6.48, not 6.4.2's 0.5 M_hat g:
    docs/thesis-notes.md); x_i' = K_i (f_hat_i^d - f_i) + v^d (6.52) with the measured
    contact force; M_hat_i' = -gamma_i (x_i' - v^d)^T e3 (6.46 with the sign the proof needs,
    or as printed); q_i' by the partial inverse (6.53)-(6.54), which moves only x_c, y_c and
    q[column]. A partial Jacobian whose smallest singular value is below ``threshold`` stops
    the run (SINGULAR_JACOBIAN), as does an end-effector speed above ``max_speed``.

    With ``dynamic`` (the full dynamics, control/manipulator_dynamic.py) q_i' is not set but
    tracked: the reference q_i^r integrates it and the inner loop writes the rotor forces and
    joint torques into u_i; the estimate (6.46) keeps the law's x_i' (6.52), the logged x_i'
    (``v``, ``xi``) is the end effector's velocity J_a q_i' (6.24).
    """
    n, A, g, tb = core.n, core.agent, core.g, core.n * NS_AGENT
    v_d = get3(sig, tb + G_VD)
    s, s1 = sig[tb + G_SH], sig[tb + G_SH + 3]
    rates = n * core.nu
    for i in range(n):
        o, k, c = i * NS_AGENT, i * core.nu, i * core.nc
        f = get3(sig, o + S_F)
        fm = f
        if hooks is not None:
            fm = sense.measured(t, hooks, n, i, 3, f)   # what the law (6.52) sees
        if adaptive is not None:
            M_hat = y[core.control_at + c + MHAT]
            lift = M_hat * g
        else:
            lift = A[i, P_LIFT]
        sq, sq1 = get3(sig, o + S_SQ), get3(sig, o + S_SQ + 3)
        f_d = (sq[0], sq[1], sq[2] + s * lift)
        x_dot = ee_velocity(arms.gain[i], f_d, fm, v_d)
        v_ee = x_dot
        if dynamic is not None:
            v_ee = dynamic_ee_velocity(arms.arm, i, y, i * core.na + AQ)
        dM = 0.0
        if adaptive is not None:
            dM = mass_estimate_rate(A[i, P_GAIN], adaptive.sign, x_dot[2] - v_d[2],
                                    A[i, P_CRATIO],
                                    consensus(adaptive, t, y, core.control_at + MHAT, core.nc, i))
            u[rates + c + MHAT] = dM
        if arms.column < 0:   # "joints": x_c, eta_1, eta_2 move (control/manipulator_dynamic.py)
            w, sigma = joints_inverse(arms.arm, i, y, i * core.na + AQ, v3.sub(x_dot, v_d))
        else:
            w, sigma = partial_inverse(get3(sig, o + S_JC), x_dot)
        if not sigma >= arms.threshold:
            fail(status, SINGULAR_JACOBIAN, i, sigma)
        qd_d = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if arms.column < 0:   # the base moves with v^d, the arm takes the rest
            qd_d = (v_d[0] + w[0], v_d[1], v_d[2], 0.0, 0.0, 0.0, w[1], w[2])
            if dynamic is None:
                for j in range(8):
                    u[k + j] = qd_d[j]
        if dynamic is not None:
            col = arms.column
            if col >= 0:
                qd_d = (w[0], w[1], 0.0, 0.0, 0.0, 0.0, w[2] if col == 6 else 0.0,
                        w[2] if col == 7 else 0.0)
            ref = c + dynamic.loop.reference_at
            for j in range(8):
                u[rates + ref + j] = qd_d[j]
            a_ff = get3(sig, tb + G_VD + 3) if col < 0 else v3.ZERO   # v^d'
            tilt = inner_loop(dynamic.loop.model, i, y, i * core.na + AQ, core.control_at + ref,
                              qd_d, a_ff, v3.scale(dynamic.loop.contact_scale, fm),
                              dynamic.loop.gains, u, k)
            if log:
                sig[o + S_EULD], sig[o + S_EULD + 1] = tilt[0], tilt[1]
                sig[o + S_EULD + 2] = y[core.control_at + ref + 5]
        elif arms.column >= 0:
            for j in range(8):
                u[k + j] = 0.0
            u[k], u[k + 1], u[k + arms.column] = w[0], w[1], w[2]
        speed = v3.norm(x_dot)
        if not speed <= core.max_speed:
            fail(status, BOUND if speed > core.max_speed else NONFINITE, i, speed)
        if log:
            put3(sig, o + S_V, v_ee)
            put3(sig, o + S_FD, f_d)
            put3(sig, o + S_FD1, (sq1[0], sq1[1], sq1[2] + s1 * lift + s * dM * g))
            if adaptive is not None:
                sig[o + S_MH] = M_hat
                sig[o + S_MH1] = dM
            for j in range(3):
                sig[o + S_XI + j] = v_ee[j] - v_d[j]
                sig[o + S_FE + j] = f[j] - f_d[j]
            sig[o + S_SIG] = sigma
            put3(sig, o + S_FM, fm)
            put3(sig, o + S_VM, v_ee)   # kinematic level: no sensor, the estimator uses the command
