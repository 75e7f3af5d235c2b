"""The plant: the team's physics, apart from any controller.

At a time t and state y the plant has

* **outputs** (:func:`outputs`), functions of the state alone that sensors read and the
  dynamics use: contact deformations and forces (2.3)-(2.4), each agent's thrust direction
  R_i e3 and drag, the payload's accelerations; written to the signal workspace;
* **rates** under an input u (state.INPUT_BLOCKS): :func:`agent_rates` for each agent's
  translation (2.8)-(2.9) and attitude ((2.14) with the PD loop, (2.25)-(2.27) with the
  geometric loop, none when the attitude follows the command at once), or the generalized
  velocities of a kinematic-level aerial manipulator (6.52)-(6.54); :func:`payload_rates`
  for the payload, a point mass (2.7) or a rigid body (5.1)-(5.9).

An agent's attitude model is ``euler`` (models.quadrotor.EulerAttitude), ``rotation``
(RotationAttitude) or neither (the attitude follows the command at once). Disturbances that
act on the plant (drag in the wind, thrust loss, a detached contact) come from ``hooks``
(disturbances.py). Nothing here reads a controller's state or setpoints.
"""

from __future__ import annotations

import numpy as np

from . import disturbances as dist
from . import vec3 as v3
from .geometry import (R_to_euler, euler_body_rates, euler_rot, gimbal_margin, quat_rate,
                       quat_rot)
from .jit import inline, jit
from .models import cable as cm
from .models import contact
from .models.payload import deformation, point_mass_acceleration
from .models.quadrotor import (contact_torque_body, euler_attitude_acceleration,
                               translational_acceleration)
from .models import arm_dynamics as arm_dyn
from .models.manipulator import kinematics
from .models.rigid_payload import angular_acceleration
from .models.rotors import SAT_NONE, body_wrench, mix, motor_rates
from .params import P_CB, P_CP, P_J, P_M, P_R, P_RHO
from .signals import (G_AC, G_DRAGC, G_FS, G_OMC, G_OMC1, G_Q, G_VC, G_WIND, G_XC, NS_AGENT,
                      S_ACC, S_ARM, S_B3, S_DRAG, S_EUL, S_F, S_F1, S_FA, S_JA, S_JC, S_Q, S_QD,
                      S_R, S_T, S_V, S_X, S_Z, S_CT, S_TEN, S_TAUT, S_CL, G_FLOOR, S_ROT,
                      S_RCMD, S_RSAT, S_RSPD, S_WCMD, S_WR)
from .state import AQ, AQD, ATT, OMC, QC, V, VC, X, XC
from .status import BOUND, GIMBAL_LOCK, JOINT_LIMIT, NONFINITE, fail
from .vec3 import ZERO, at3, get3, put3

IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@inline
def payload_attitude(y, core, rigid):
    """R_c, Omega_c and q of the payload (the identity, zero and [1, 0, 0, 0] for a point mass)."""
    if rigid is not None:
        k = core.payload_at + QC
        q = (y[k], y[k + 1], y[k + 2], y[k + 3])
        return quat_rot(q), get3(y, core.payload_at + OMC), q
    return IDENTITY, ZERO, (1.0, 0.0, 0.0, 0.0)


@inline
def outputs(t, y, sig, log, core, euler, rotation, rigid, arms, hooks, cable):
    """The plant's outputs at (t, y), into the workspace ``sig``.

    Per agent: the contact deformation z_i = x_i - a_i with a_i = x_c + R_c r_i (2.3), (5.5),
    (5.7), and force f_i = grad P(z_i) (2.4) (zero after a detach fault); the thrust direction
    R_i e3 (2.9); the drag in the wind; for an aerial manipulator its end effector
    x_i = k(q_i) (6.13), joints and the column of J_t (6.19) its law moves; for a rigid payload
    the contact-force rate f_i' = Hess P(z_i) z_i' (5.6). For the payload: its acceleration
    (2.7)/(5.8) under the contact forces, gravity and drag, and Omega_c' (corrected (5.9)).
    With ``cable`` the contact is a cable (models/cable.py): f_i = T_i d_i / |d_i| with
    d_i = z_i, and the floor's force joins the payload's.
    """
    n, A, pay, tb = core.n, core.agent, core.payload_at, core.n * NS_AGENT
    x_c, v_c = get3(y, pay + XC), get3(y, pay + VC)
    Rc, Om, q = payload_attitude(y, core, rigid)
    w = ZERO
    if hooks is not None:
        w = dist.wind(t, hooks, n)
        put3(sig, tb + G_WIND, w)   # the rotor layer's airspeed reads it (rotor_layer)
    fs0 = fs1 = fs2 = 0.0
    for i in range(n):
        b, o = i * core.na, i * NS_AGENT
        if arms is not None:
            x, j1, j2, c = kinematics(arms.arm, i, y, b + AQ, arms.column)
            put3(sig, o + S_X, x)
            put3(sig, o + S_JC, c)
            if log:
                put3(sig, o + S_ARM, j1)
                put3(sig, o + S_ARM + 3, j2)
                put3(sig, o + S_ARM + 6, x)
        else:
            x = get3(y, b + X)
        r_i = at3(A, i, P_R)
        if rigid is not None:
            r_i = v3.mv(Rc, r_i)
        z = deformation(x, x_c, r_i)
        if cable is not None:   # d_i' = x_i' - (x_c' + Omega_c x R_c r_i) (5.7)
            z1 = v3.sub(get3(y, b + V), v3.add(v_c, v3.cross(Om, r_i)))
            f, T, length = cm.force(cable.k, cable.c, cable.L[i], z, z1)
            if log:
                sig[o + S_TEN], sig[o + S_CL] = T, length
                sig[o + S_TAUT] = 1.0 if T > 0.0 else 0.0
        else:
            f = contact.force(core.contact_kind, A[i, P_CB], A[i, P_CP], z)
        if hooks is not None:
            f = v3.scale(dist.attached(t, hooks, i), f)   # 0 after a contact-detach fault
            if arms is None:
                put3(sig, o + S_DRAG, dist.drag(dist.agent_row(hooks, i, dist.A_DRAG), w,
                                                get3(y, b + V)))
        put3(sig, o + S_Z, z)
        put3(sig, o + S_F, f)
        fs0, fs1, fs2 = fs0 + f[0], fs1 + f[1], fs2 + f[2]
        if euler is not None:   # R(Phi) e3 of (2.9), (2.11)
            k = b + ATT
            sf, cf = np.sin(y[k]), np.cos(y[k])
            st, ct = np.sin(y[k + 1]), np.cos(y[k + 1])
            sp, cp = np.sin(y[k + 2]), np.cos(y[k + 2])
            put3(sig, o + S_B3, (sf * sp + cf * cp * st, cf * sp * st - cp * sf, cf * ct))
            sig[o + S_CT], sig[o + S_CT + 1] = cf, ct
        elif rotation is not None:   # the third column of R
            k = b + ATT
            put3(sig, o + S_B3, (y[k + 2], y[k + 5], y[k + 8]))
    f_sum = (fs0, fs1, fs2)
    drag_c = ZERO
    if hooks is not None:
        drag_c = dist.drag(dist.agent_row(hooks, n, dist.A_DRAG), w, v_c)
    ext = drag_c   # external forces on the payload besides gravity
    if cable is not None:
        floor = ZERO
        if cable.floor:
            floor = cm.floor_force(cable.floor_k, cable.floor_c, cable.floor_mu, cable.height,
                                   x_c, v_c)
        ext = v3.add(drag_c, floor)
        if log:
            put3(sig, tb + G_FLOOR, floor)
    put3(sig, tb + G_AC, point_mass_acceleration(v3.add(f_sum, ext), core.M_c, core.g))
    if rigid is not None:
        tau = ZERO
        for i in range(n):
            o = i * NS_AGENT
            rho = v3.mv(Rc, at3(A, i, P_R))
            z, f = get3(sig, o + S_Z), get3(sig, o + S_F)
            if cable is None:   # (5.6); cables: no law uses f_i'
                z1 = v3.sub(v3.sub(get3(y, i * core.na + V), v_c), v3.cross(Om, rho))
                put3(sig, o + S_F1, contact.force_rates(core.contact_kind, A[i, P_CB],
                                                        A[i, P_CP], z, z1, ZERO)[0])
            tau = v3.add(tau, v3.cross(rho, f))
        put3(sig, tb + G_OMC1, angular_acceleration(Rc, Om, tau, rigid.I_c, rigid.I_c_inv)[0])
    if log:
        put3(sig, tb + G_XC, x_c)
        put3(sig, tb + G_VC, v_c)
        put3(sig, tb + G_FS, f_sum)
        put3(sig, tb + G_WIND, w)
        put3(sig, tb + G_DRAGC, drag_c)
        if rigid is not None:
            for j in range(4):
                sig[tb + G_Q + j] = q[j]
            put3(sig, tb + G_OMC, Om)


@inline
def rotor_force(t, i, T, sig, euler, hooks):
    """Rotor force F_i = eta T_i R_i e3 (2.9) of a commanded thrust T_i; eta is the fraction
    of thrust agent i has left after a thrust-loss fault (1 without). With Euler angles the
    vertical part is formed as (eta T cos phi) cos theta, the order of (2.9) with (2.11)."""
    eta = 1.0
    if hooks is not None:
        eta = dist.thrust_factor(t, hooks, i)
    o = i * NS_AGENT
    T = eta * T
    if euler is not None:
        return (T * sig[o + S_B3], T * sig[o + S_B3 + 1], T * sig[o + S_CT] * sig[o + S_CT + 1])
    return v3.scale(T, get3(sig, o + S_B3))


@inline
def speeds_thrust(y, w0, rotors):
    """k_eta sum_j omega_j^2: the collective thrust of the rotor speeds at y[w0:]."""
    s = 0.0
    for j in range(rotors.arms.shape[0]):
        s += y[w0 + j] * y[w0 + j]
    return rotors.k_eta * s


@inline
def delivered_thrust(y, i, core, rotors, T):
    """The collective thrust of agent i that the loops' feed-forward takes: the commanded T,
    or with ``[agent.rotors] feedforward = "speeds"`` k_eta sum_j omega_j^2 of the rotor
    speeds (what speed-reporting ESCs tell the controller). The commanded T overstates the
    thrust wherever the motors lag a noisy command: the mean of omega^2 falls short of the
    commanded omega_c^2 by var(omega_c) - var(omega) (docs/vehicles.md, "Rotors and
    sensors together")."""
    if rotors is None:
        return T
    if rotors.speeds_feedforward == 0:
        return T
    return speeds_thrust(y, i * core.na + rotors.at, rotors)


@inline
def rotor_layer(t, i, y, u, dydt, sig, log, core, R, Omega, rotors, hooks):
    """Agent i on its rotors (models/rotors.py) under its command u_i = [T, M]: the mixer's
    rotor-speed commands for (T, M) (rotors.mix, its saturation policy), the motors' lag
    omega' = (omega_c - omega) / tau_m into ``dydt``, and the rotor force in the inertial
    frame and the body moment the rotor speeds omega give now (rotors.body_wrench: the
    allocation; with ``aero`` the rotor and frame drag in the airspeed v_b = R^T (v - w),
    w the wind). R is the agent's attitude, Omega its body rate. A thrust-loss fault scales
    the force, as it scales T without rotors.

    With ``thrust_trim`` the mixer is given T + T_trim, and the trim integrates what the
    rotor speeds fall short of the command, T_trim' = k_trim (T - k_eta sum omega_j^2): a
    thrust loop on the speeds the ESCs report, for lagging motors under a noisy command,
    which deliver less than its mean. Held while the mixer saturates, where the shortfall is
    the limits' and not the noise's (against windup). docs/vehicles.md, "Rotors and sensors
    together"."""
    b, o, k = i * core.na, i * NS_AGENT, i * core.nu
    w0 = b + rotors.at
    cmd = sig[o + S_RCMD:o + S_RCMD + 4]   # the workspace of the commands
    M = get3(u, k + 1)
    T = u[k]
    if rotors.trim_at >= 0:
        T += y[b + rotors.trim_at]
    code = mix(T, M, rotors.mixer, rotors.k_eta, rotors.omega_min, rotors.omega_max, cmd)
    motor_rates(y, w0, cmd, rotors.tau_m, rotors.omega_min, rotors.omega_max, dydt, w0)
    if rotors.trim_at >= 0:
        short = u[k] - speeds_thrust(y, w0, rotors)
        dydt[b + rotors.trim_at] = 0.0 if code != SAT_NONE else rotors.trim_rate * short
    w = ZERO
    eta = 1.0
    if hooks is not None:
        w = get3(sig, core.n * NS_AGENT + G_WIND)   # outputs' wind at t
        eta = dist.thrust_factor(t, hooks, i)
    v_b = v3.mtv(R, v3.sub(get3(y, b + V), w))
    F_b, M_b = body_wrench(y, w0, rotors.arms, rotors.directions, rotors.k_eta, rotors.k_m,
                           rotors.k_d, rotors.k_z, rotors.k_flap, rotors.c_d, v_b, Omega,
                           rotors.aero)
    if log:
        sig[o + S_WCMD] = u[k]
        sig[o + S_WR] = F_b[2]
        for j in range(3):
            sig[o + S_WCMD + 1 + j] = M[j]
            sig[o + S_WR + 1 + j] = M_b[j]
        for j in range(4):
            sig[o + S_RSPD + j] = y[w0 + j]
        sig[o + S_RSAT] = code
    return v3.scale(eta, v3.mv(R, F_b)), M_b


@inline
def acceleration(t, i, F, sig, core, hooks):
    """Agent i's acceleration under the rotor force F: m_i x_i'' = F_i - f_i - m_i g e3 (2.8),
    with the drag in the wind added to the contact force's reaction. The controllers' exact
    feed-forward (the desired-angle rates, the geometric loop's F') uses it too: the
    acceleration an ideal accelerometer would give."""
    o = i * NS_AGENT
    f = get3(sig, o + S_F)
    if hooks is not None:
        f = v3.sub(f, get3(sig, o + S_DRAG))   # contact force minus drag: what (2.8) feels
    return translational_acceleration(F, f, core.agent[i, P_M], core.g)


@inline
def agent_rates(t, i, y, u, dydt, sig, status, log, core, euler, rotation, rigid, arms,
                hooks, cable, dynamic, rotors):
    """Rates of agent i's plant states under its input ``u_i`` (state.INPUT_BLOCKS).

    Quadrotors: m_i x_i'' = F_i - f_i - m_i g e3 (2.8), less the drag, with the rotor force
    F_i = eta T_i R_i e3 (2.9) (eta: the fraction of thrust left after a thrust-loss fault),
    and the attitude: Euler angles (2.14) under the torques plus the felt contact torque
    (5.14), or R_i' = R_i hat(Omega_i), J Omega_i' = M_i - Omega_i x J Omega_i (2.25), (2.27);
    with the attitude following the command at once, u_i is the rotor force itself. With
    ``rotors`` u_i is the thrust and moment the rotors are commanded (rotor_layer): the
    rotors' force drives (2.8) and their body moment stands for tau in (2.14) (its
    small-angle reading) or is M_i of (2.27). Aerial
    manipulators at the kinematic level: q_i' = u_i; on their full dynamics (``dynamic``):
    M q'' + C q' + G = Xi f_u - J_a^T f_i (6.41), (6.45) under the rotor forces and joint
    torques u_i, limited (models/arm_dynamics.py), stopped when a joint leaves its travel.
    """
    A, b, o, k = core.agent, i * core.na, i * NS_AGENT, i * core.nu
    if arms is not None:
        if dynamic is not None:
            ad = dynamic.plant
            arm_dyn.rates(arms.arm, i, y, b + AQ, get3(sig, o + S_F), u, k, ad.rotor_max,
                          ad.torque_max, dydt, sig, o + S_ROT)
            for j in range(2):
                eta = y[b + AQ + 6 + j]
                if not (ad.joint_lo[j] <= eta <= ad.joint_hi[j]):
                    fail(status, JOINT_LIMIT, i, eta)
            if gimbal_margin(y[b + AQ + 4]) < 1e-3:
                fail(status, GIMBAL_LOCK, i, y[b + AQ + 4])
        else:
            for j in range(8):
                dydt[b + AQ + j] = u[k + j]
        if log:
            for j in range(8):
                sig[o + S_Q + j] = y[b + AQ + j]
                sig[o + S_QD + j] = u[k + j] if dynamic is None else y[b + AQD + j]
            sig[o + S_JA], sig[o + S_JA + 1] = y[b + AQ + 6], y[b + AQ + 7]
            Phi = (y[b + AQ + 3], y[b + AQ + 4], y[b + AQ + 5])
            put3(sig, o + S_EUL, Phi)
            R = euler_rot(Phi)
            for r in range(3):
                put3(sig, o + S_R + 3 * r, R[r])
        return
    v = get3(y, b + V)
    if euler is not None:
        Phi, Phi_dot = get3(y, b + ATT), get3(y, b + ATT + 3)
        if rotors is not None:
            F_app, tau = rotor_layer(t, i, y, u, dydt, sig, log, core, euler_rot(Phi),
                                     euler_body_rates(Phi, Phi_dot), rotors, hooks)
        else:
            F_app = rotor_force(t, i, u[k], sig, euler, hooks)
            tau = get3(u, k + 1)
        if euler.felt:   # tau_{i,f} of (5.14)
            tau = v3.add(tau, contact_torque_body(euler_rot(Phi), at3(A, i, P_RHO),
                                                  get3(sig, o + S_F)))
        put3(dydt, b + ATT, Phi_dot)
        put3(dydt, b + ATT + 3, euler_attitude_acceleration(Phi_dot, tau, at3(A, i, P_J)))
        if abs(sig[o + S_CT + 1]) < 1e-3:   # gimbal_margin(theta) = |cos theta|, by outputs
            fail(status, GIMBAL_LOCK, i, Phi[1])
    elif rotation is not None:
        R = (get3(y, b + ATT), get3(y, b + ATT + 3), get3(y, b + ATT + 6))
        Omega = get3(y, b + ATT + 9)
        if rotors is not None:
            F_app, M = rotor_layer(t, i, y, u, dydt, sig, log, core, R, Omega, rotors, hooks)
        else:
            F_app = rotor_force(t, i, u[k], sig, euler, hooks)
            M = get3(u, k + 1)
        Jd = at3(A, i, P_J)
        J = ((Jd[0], 0.0, 0.0), (0.0, Jd[1], 0.0), (0.0, 0.0, Jd[2]))
        # Rigid-body attitude (2.25), (2.27); project() keeps R on SO(3) between steps.
        RH = v3.mm(R, v3.hat(Omega))
        for r in range(3):
            put3(dydt, b + ATT + 3 * r, RH[r])
        gyro = v3.cross(Omega, v3.mv(J, Omega))
        put3(dydt, b + ATT + 9, ((M[0] - gyro[0]) / Jd[0], (M[1] - gyro[1]) / Jd[1],
                                 (M[2] - gyro[2]) / Jd[2]))
    else:
        F_app = get3(u, k)
        if hooks is not None:
            F_app = v3.scale(dist.thrust_factor(t, hooks, i), F_app)
    a = acceleration(t, i, F_app, sig, core, hooks)
    put3(dydt, b + X, v)
    put3(dydt, b + V, a)
    speed = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if not speed <= core.max_speed:
        fail(status, BOUND if speed > core.max_speed else NONFINITE, i, speed)
    if log:
        put3(sig, o + S_X, get3(y, b + X))
        put3(sig, o + S_V, v)
        put3(sig, o + S_FA, F_app)
        sig[o + S_T] = np.sqrt(F_app[0] ** 2 + F_app[1] ** 2 + F_app[2] ** 2)
        put3(sig, o + S_ACC, a)
        if euler is not None:
            put3(sig, o + S_EUL, Phi)
            R = euler_rot(Phi)
        if rotation is not None:
            put3(sig, o + S_EUL, R_to_euler(R))
        if euler is not None or rotation is not None:
            for r in range(3):
                put3(sig, o + S_R + 3 * r, R[r])
        if rigid is None and cable is None:   # the rigid payload's f_i' is in already
            K = contact.stiffness(core.contact_kind, A[i, P_CB], A[i, P_CP], get3(sig, o + S_Z))
            f_rate = v3.mv(K, v3.sub(v, get3(y, core.payload_at + VC)))
            if hooks is not None:
                f_rate = v3.scale(dist.attached(t, hooks, i), f_rate)
            put3(sig, o + S_F1, f_rate)
        if hooks is None:
            put3(sig, o + S_DRAG, ZERO)


@inline
def payload_rates(y, dydt, sig, core, rigid):
    """x_c' and x_c'' (2.7)/(5.8), and for a rigid payload q' (5.3)-(5.4) and Omega_c'
    (corrected (5.9)), from the accelerations :func:`outputs` computed."""
    pay, tb = core.payload_at, core.n * NS_AGENT
    put3(dydt, pay + XC, get3(y, pay + VC))
    put3(dydt, pay + VC, get3(sig, tb + G_AC))
    if rigid is not None:
        q = (y[pay + QC], y[pay + QC + 1], y[pay + QC + 2], y[pay + QC + 3])
        dq = quat_rate(q, get3(y, pay + OMC))
        for j in range(4):
            dydt[pay + QC + j] = dq[j]
        put3(dydt, pay + OMC, get3(sig, tb + G_OMC1))


@jit
def project(y, core, rotation, rigid):
    """Put every integrated rotation back on SO(3) after an integrator step, and the payload
    quaternion back on the unit sphere.

    One Newton-Schulz step of the polar decomposition, R <- R (3 I - R^T R) / 2, which is the
    nearest rotation to second order in the drift E = R^T R - I (RK4 leaves E ~ 1e-7 per
    violent transient at 2 ms; after the step it is ~1e-14).
    """
    if rigid is not None:   # back to a unit quaternion (RK4 drifts ~1e-9 per step)
        k = core.payload_at + QC
        nq = np.sqrt(y[k] ** 2 + y[k + 1] ** 2 + y[k + 2] ** 2 + y[k + 3] ** 2)
        for j in range(4):
            y[k + j] /= nq
    if rotation is None or not rotation.reproject:
        return
    for i in range(core.n):
        b = i * core.na + ATT
        R = (get3(y, b), get3(y, b + 3), get3(y, b + 6))
        E = v3.mtm(R, R)
        C = ((1.5 - 0.5 * E[0][0], -0.5 * E[0][1], -0.5 * E[0][2]),
             (-0.5 * E[1][0], 1.5 - 0.5 * E[1][1], -0.5 * E[1][2]),
             (-0.5 * E[2][0], -0.5 * E[2][1], 1.5 - 0.5 * E[2][2]))
        RC = v3.mm(R, C)
        for r in range(3):
            put3(y, b + 3 * r, RC[r])
