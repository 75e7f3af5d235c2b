"""PD Euler-angle attitude law (2.16)-(2.17), and the closed-loop evaluation of an agent
under it (:func:`pd_agent`) or with its attitude following the command at once
(:func:`ideal_agent`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


from .. import sensing as sense
from .. import vec3 as v3
from ..geometry import euler_rot
from ..jit import inline, jit
from ..params import P_CPSI, P_GAMMA, P_J, P_K, P_KD, P_KP, P_PSI, P_RHO, P_SPSI
from ..plant import acceleration, delivered_thrust, rotor_force
from ..signals import G_VD, NS_AGENT, S_EUL, S_R
from ..state import ATT
from ..status import FZ_NONPOSITIVE, fail
from ..vec3 import ZERO, at3, get3, mat3, put3
from ..models.quadrotor import contact_torque_body
from .allocation import attitude_rates, force_to_attitude
from .external import rate as ext_rate
from .force import commanded_force
from .laws import (attitude_command_rate, feedforward_acceleration, limited, log_command,
                   measured_force)


#: ``form`` values of :func:`pd_torque`.
PD_CORRECTED, PD_PRINTED = 0, 1


class PDLoop(NamedTuple):
    """The PD Euler-angle loop (2.16) with the force-to-attitude map (3.4)-(3.8); its gains
    K, Kp, Kd are per agent, in ``Core.agent``."""

    form: int       # PD_CORRECTED | PD_PRINTED
    length: float   # L of (2.16) (m)
    cancel: int     # 1: M_i = M_bar_i - tau_{i,f} with f_i measured (5.14)

    @classmethod
    def of(cls, att) -> "PDLoop":
        """The record of a scenario's ``[attitude]`` settings (schema.Attitude)."""
        return cls(form=PD_CORRECTED if att.form == "corrected" else PD_PRINTED,
                   length=float(att.length),
                   cancel=int(any(att.contact_offset) and att.cancel_contact_torque))


@jit
def _axis(form, j, gyro, Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L):
    e = Phi_des[j] - Phi[j]
    e_dot = Phi_des_dot[j] - Phi_dot[j]
    w = Phi_dot[j] - Phi_des_dot[j] if form == PD_CORRECTED else Phi_dot[j]
    return J[j] / L * (-K[j] * w - gyro + Kp[j] * e + Kd[j] * e_dot)


@jit
def pd_torque(form, Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L):
    """Attitude torques (tau_phi, tau_theta, tau_psi) of the PD law (2.16), errors (2.17).

    Row j: ``I_j / L (-K_j w_j - gyro_j + Kp_j e_j + Kd_j e_j')`` with e = Phi_des - Phi.
    As printed (``PD_PRINTED``) the K term damps the rate itself, w = Phi'; the thesis's
    behaviour needs it on the rate error, w = Phi' - Phi_des' (``PD_CORRECTED``,
    docs/thesis-notes.md). The gyroscopic terms are those of (2.14), third row over Iz.
    Returns a tuple.
    """
    Ix, Iy, Iz = J[0], J[1], J[2]
    gyro = ((Iy - Iz) / Ix * Phi_dot[1] * Phi_dot[2], (Iz - Ix) / Iy * Phi_dot[0] * Phi_dot[2],
            (Ix - Iy) / Iz * Phi_dot[0] * Phi_dot[1])
    return (_axis(form, 0, gyro[0], Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L),
            _axis(form, 1, gyro[1], Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L),
            _axis(form, 2, gyro[2], Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L))


@inline
def pd_agent(t, i, y, u, sig, status, log, core, pd, law, hooks, F, F_raw, f_d, f_d1, sat,
             external, rotors, sensed):
    """Agent i under the PD loop: thrust and desired angles of the command F (3.4)-(3.8),
    their exact rates from F' = -Gamma (x'' - v^d') + f^d' with x'' of the agent's model
    (independent reimplementations found that a filtered or zero one destabilizes the stiff
    contact modes; this code has no such option, docs/thesis-notes.md), and the
    torques (2.16), less the contact torque (5.14) when it is cancelled; into u_i = [T, tau].
    ``F_raw`` is the command before the actuator limits, ``F`` after; with ``external`` its
    rate is the external one (control/external.py). With sensors (``sensed``) the loop sees
    the measured angles, rates and contact force, and its feed-forward acceleration is the
    model's with them (laws.feedforward_acceleration)."""
    A, b, k, tb = core.agent, i * core.na, i * core.nu, core.n * NS_AGENT
    cpsi, spsi = A[i, P_CPSI], A[i, P_SPSI]
    T, phi_d, theta_d, ok = force_to_attitude(F, cpsi, spsi)
    Phi_des = (phi_d, theta_d, A[i, P_PSI])
    if not ok:
        fail(status, FZ_NONPOSITIVE, i, F[2])
    Phi, Phi_dot = get3(y, b + ATT), get3(y, b + ATT + 3)   # the truth, for the logs
    Phi_m = sense.reading(sensed, i, sense.M_EUL, Phi)
    Phi_dot_m = sense.reading(sensed, i, sense.M_EUL1, Phi_dot)
    T_now = delivered_thrust(y, i, core, rotors, T)
    if sensed is not None:   # along the measured thrust axis, formed as plant.rotor_force
        b3 = v3.col(euler_rot(Phi_m), 2)
        F_rotor = (T_now * b3[0], T_now * b3[1], T_now * np.cos(Phi_m[0]) * np.cos(Phi_m[1]))
        a = feedforward_acceleration(t, i, F_rotor, sig, core, hooks, sensed)
    else:
        a = acceleration(t, i, rotor_force(t, i, T_now, sig, pd, hooks), sig, core, hooks)
    v_d1 = get3(sig, tb + G_VD + 3)
    Gamma = mat3(A, i, P_GAMMA)
    F1 = commanded_force(Gamma, a, v_d1, f_d1, 0.0, core.g)
    if law is not None:
        F1 = attitude_command_rate(i, y, sig, core, law, hooks, a, v_d1, Gamma, f_d1, sensed)
    if external is not None:
        F1 = ext_rate(i, F1, external)
    if hooks is not None:
        F1 = limited(F_raw, F1, hooks)[1]   # the rate of the limited command
    phi_d1, theta_d1 = attitude_rates(F, F1, cpsi, spsi)
    Phi_des_dot = (phi_d1, theta_d1, 0.0)
    tau = pd_torque(pd.form, Phi_m, Phi_dot_m, Phi_des, Phi_des_dot, at3(A, i, P_J),
                    at3(A, i, P_K), at3(A, i, P_KP), at3(A, i, P_KD), pd.length)
    if pd.cancel:   # M_i = M_bar_i - tau_{i,f}, f_i measured
        f = measured_force(i, sig, sensed)
        if hooks is not None:
            f = sense.measured(t, hooks, core.n, i, 3, f)
        tau = v3.sub(tau, contact_torque_body(euler_rot(Phi_m), at3(A, i, P_RHO), f))
    u[k] = T
    put3(u, k + 1, tau)
    if log:
        log_command(t, i, y, sig, core, law, hooks, F, F1, f_d, f_d1, Phi, Phi_des,
                    Phi_des_dot, tau, euler_rot(Phi), euler_rot(Phi_des), sat, sensed)


@inline
def ideal_agent(t, i, y, u, sig, log, core, law, hooks, F, f_d, f_d1, sat, sensed):
    """Agent i with its attitude following the command at once: u_i = F_i. The attitude it
    then has, for the logs, is the desired one of (3.6)-(3.8)."""
    A, o = core.agent, i * NS_AGENT
    put3(u, i * core.nu, F)
    if log:
        _, phi_d, theta_d, _ = force_to_attitude(F, A[i, P_CPSI], A[i, P_SPSI])
        Phi = (phi_d, theta_d, A[i, P_PSI])
        R = euler_rot(Phi)
        put3(sig, o + S_EUL, Phi)
        for r in range(3):
            put3(sig, o + S_R + 3 * r, R[r])
        log_command(t, i, y, sig, core, law, hooks, F, ZERO, f_d, f_d1, Phi, Phi, ZERO,
                    ZERO, R, R, sat, sensed)
