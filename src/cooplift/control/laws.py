"""The team's force laws in the closed loop: what each agent measures, estimates and commands.

:func:`team` evaluates the parts that need the whole team before any agent commands: the
references, the measurements (sensing.py), the estimators' rates (the mass estimate (4.1) or
lift consensus (4.16), Levant's differentiator) and, for a rigid payload, the setpoints
(5.15)-(5.21). :func:`commanded_force` is agent i's force law, (3.1), (4.2) or (5.19), and
:func:`limited` its actuator limits. The attitude loops (attitude.py, geometric.py) turn the
command into the plant's input.

Controller states (the estimates, the differentiator) are integrated like the plant's; their
rates go to the controller part of the output ``u``, after the plant inputs
(``u[N * nu + i * nc + k]``), so that a held input holds them too.
"""

from __future__ import annotations

from .. import disturbances as dist
from .. import references
from .. import sensing as sense
from .. import vec3 as v3
from ..geometry import psi_thesis, quat_rot
from ..jit import inline
from ..models import contact
from ..models.quadrotor import translational_acceleration
from ..models.rigid_payload import angular_accelerations
from ..plant import acceleration
from ..params import P_CB, P_CP, P_CRATIO, P_GAIN, P_GAMMA, P_KF, P_LIFT, P_M, P_R
from ..signals import (G_AC, G_OMC1, G_QVE, G_SH, G_T, G_VD, G_XIC, NS_AGENT, S_EULD,
                       S_EULD1, S_EULE, S_F, S_F1, S_FC, S_FC1, S_FD, S_FD1, S_FD2, S_FE, S_FM,
                       S_FRE, S_MH, S_MH1, S_PSI, S_RD, S_SAT, S_SQ, S_TAU, S_VM, S_XI, S_XIF,
                       S_Z, S_ZT)
from ..state import MHAT, V, VC
from ..vec3 import ZERO, at3, get3, mat3, put3
from .force import commanded_force as force_law, consensus, mass_estimate_rate
from .payload_attitude import (FD_RATE_EXACT, agent_setpoint, attitude_force,
                               attitude_force_rate, setpoint_terms, setpoint_wrenches)



@inline
def team(t, y, u, sig, log, core, adaptive, rigid, law, arms, hooks, sensed):
    """Team part of the controllers at (t, y): references v^d, s(t) and the squeeze
    setpoints into ``sig``, each agent's measured velocity (from ``sensed`` with sensors),
    the estimators' rates into the controller part of ``u``, and the Ch. 5 setpoints
    (:func:`attitude_setpoints`)."""
    n, A, tb = core.n, core.agent, core.n * NS_AGENT
    if sig[tb + G_T] != t:   # RK4's two midpoint stages share a time: evaluate once
        references.evaluate_into(core.refs, t, sig)
        sig[tb + G_T] = t
    if arms is not None:   # the kinematic-level law measures no velocity (manipulator.py)
        return
    v_d = get3(sig, tb + G_VD)
    rates = n * core.nu
    for i in range(n):
        b, o, c = i * core.na, i * NS_AGENT, i * core.nc
        vm = sense.reading(sensed, i, sense.M_V, get3(y, b + V))
        if hooks is not None:
            vm = sense.measured(t, hooks, n, i, 0, vm)   # what the controllers see
            if core.levant_at >= 0:
                k = c + core.levant_at
                put3(sig, o + S_FRE, sense.levant_rates(
                    y, core.control_at + k,
                    sense.measured(t, hooks, n, i, 3, measured_force(i, sig, sensed)),
                    hooks[dist.D_LEVANT], u, rates + k))
        put3(sig, o + S_VM, vm)
        if adaptive is not None:   # (4.1)/(4.16)
            dM = mass_estimate_rate(A[i, P_GAIN], adaptive.sign, vm[2] - v_d[2], A[i, P_CRATIO],
                                    consensus(adaptive, t, y, core.control_at + MHAT, core.nc, i))
            sig[o + S_MH1] = dM
            u[rates + c + MHAT] = dM
            if log:
                sig[o + S_MH] = y[core.control_at + c + MHAT]
    if law is not None:
        attitude_setpoints(t, y, sig, log, core, rigid, law, hooks, sensed)


@inline
def measured_force(i, sig, sensed):
    """Agent i's contact force f_i as the controllers see it: the force sensor's output with
    sensors, else the plant's (before [sensing]'s noise)."""
    return sense.reading(sensed, i, sense.M_F, get3(sig, i * NS_AGENT + S_F))


@inline
def feedforward_acceleration(t, i, F, sig, core, hooks, sensed):
    """The acceleration x_i'' under the rotor force F that the loops' exact feed-forward uses:
    the plant's (2.8) (an ideal accelerometer), or with sensors the same model (2.8) with the
    measured contact force (and no drag, which no sensor measures)."""
    if sensed is not None:
        return translational_acceleration(F, measured_force(i, sig, sensed),
                                          core.agent[i, P_M], core.g)
    return acceleration(t, i, F, sig, core, hooks)


@inline
def law_force_rate(sig, o, hooks):
    """The f_i' a law uses (signal block o): Levant's estimate from the measured contact
    forces with ``f_rate = "levant"``, else the exact Hess P(z_i) z_i' (5.6)."""
    if hooks is not None:
        if hooks[dist.D_FRATE] == sense.FRATE_LEVANT:
            return get3(sig, o + S_FRE)
    return get3(sig, o + S_F1)


@inline
def attitude_setpoints(t, y, sig, log, core, rigid, law, hooks, sensed):
    """Setpoints f_i^d (5.21) with their exact first and second rates, into ``sig``, for the
    rigid payload's attitude (5.15)-(5.16).

    Omega_c' and Omega_c'' come from what the law sees: the measured f_i (written to ``sig``
    too) and the f_i' of :func:`law_force_rate`, through the payload model (5.9).
    """
    n, A, pay, tb = core.n, core.agent, core.payload_at, core.n * NS_AGENT
    q, Om, _ = sense.payload_reading(sensed, n, y, pay)
    Rc = quat_rot(q)
    tau, tau1 = ZERO, ZERO
    sF, st, sF1, st1, sF2, st2 = ZERO, ZERO, ZERO, ZERO, ZERO, ZERO
    for i in range(n):
        o = i * NS_AGENT
        r_b = at3(A, i, P_R)
        rho = v3.mv(Rc, r_b)
        fm = measured_force(i, sig, sensed)
        if hooks is not None:
            fm = sense.measured(t, hooks, n, i, 3, fm)
        put3(sig, o + S_FM, fm)
        # Moment on the payload and its rate, d/dt (R_c r_i) = Omega_c x R_c r_i.
        tau = v3.add(tau, v3.cross(rho, fm))
        tau1 = v3.add(tau1, v3.add(v3.cross(v3.cross(Om, rho), fm),
                                   v3.cross(rho, law_force_rate(sig, o, hooks))))
        # Net wrench Lambda_0 s of the payload-frame squeeze input and of its rates.
        s, s1, s2 = get3(sig, o + S_SQ), get3(sig, o + S_SQ + 3), get3(sig, o + S_SQ + 6)
        sF, st = v3.add(sF, s), v3.add(st, v3.cross(r_b, s))
        sF1, st1 = v3.add(sF1, s1), v3.add(st1, v3.cross(r_b, s1))
        sF2, st2 = v3.add(sF2, s2), v3.add(st2, v3.cross(r_b, s2))
    Om1, Om2, w, w1 = angular_accelerations(Rc, Om, tau, tau1, rigid.I_c, rigid.I_c_inv)
    q_e, h_F, h_t, w_F, w_t, w1_F, w1_t = setpoint_wrenches(
        q, law.q_d, law.R_d, Om, Om1, Om2, core.M_c, core.g, law.k_Omega, law.k_q, law.moment)
    c0, o0, c1, o1, c2, o2 = setpoint_terms(Rc, Om, h_F, h_t, w_F, w_t, w1_F, w1_t, (sF, st),
                                            (sF1, st1), (sF2, st2), law.r_bar, law.G0_inv, n)
    for i in range(n):
        o = i * NS_AGENT
        s, s1, s2 = get3(sig, o + S_SQ), get3(sig, o + S_SQ + 3), get3(sig, o + S_SQ + 6)
        f_d, f_d1, f_d2 = agent_setpoint(Rc, w, w1, v3.sub(at3(A, i, P_R), law.r_bar), s, s1,
                                         s2, c0, o0, c1, o1, c2, o2)
        put3(sig, o + S_FD, f_d)
        put3(sig, o + S_FD1, f_d1)
        put3(sig, o + S_FD2, f_d2)
    if log:
        put3(sig, tb + G_QVE, (q_e[1], q_e[2], q_e[3]))
        put3(sig, tb + G_XIC, v3.sub(get3(y, pay + VC), get3(sig, tb + G_VD)))


@inline
def lift(i, y, sig, core, adaptive):
    """The lift the force law asks of agent i, and its rate: the known-mass lift (the equal
    share M_c g / N of (3.2), or agents[i].lift), or M_hat_i g with the estimate (4.3)."""
    if adaptive is not None:
        return (y[core.control_at + i * core.nc + MHAT] * core.g,
                sig[i * NS_AGENT + S_MH1] * core.g)
    return core.agent[i, P_LIFT], 0.0


@inline
def commanded_force(i, y, sig, core, adaptive, law, hooks):
    """Agent i's force command F_i and setpoint f_i^d with its rate.

    (3.1)/(4.2): F_i = -Gamma_i (x_i' - v^d) + f_i^d + m_i g e3, f_i^d = squeeze_i + s(t) lift
    (the lift of :func:`lift`); (5.19) with the setpoints (5.21) for a rigid payload, with
    f^d' = 0 in u_i' as the shortcut at the end of 5.5.3. The law sees measured quantities.
    """
    A, o, tb = core.agent, i * NS_AGENT, core.n * NS_AGENT
    v_d = get3(sig, tb + G_VD)
    m, g = A[i, P_M], core.g
    Gamma = mat3(A, i, P_GAMMA)
    vm = get3(sig, o + S_VM)
    if law is not None:
        f_d, f_d1 = get3(sig, o + S_FD), get3(sig, o + S_FD1)
        F = attitude_force(mat3(A, i, P_KF), Gamma, vm, v_d, get3(sig, o + S_FM),
                           law_force_rate(sig, o, hooks), f_d,
                           f_d1 if law.fd_rate == FD_RATE_EXACT else ZERO, m, g)[0]
        return F, f_d, f_d1
    L, L1 = lift(i, y, sig, core, adaptive)
    s, s1 = sig[tb + G_SH], sig[tb + G_SH + 3]
    sq, sq1 = get3(sig, o + S_SQ), get3(sig, o + S_SQ + 3)
    f_d = (sq[0], sq[1], sq[2] + s * L)
    f_d1 = (sq1[0], sq1[1], sq1[2] + s1 * L + s * L1)
    return force_law(Gamma, vm, v_d, f_d, m, g), f_d, f_d1


@inline
def limited(F, F1, hooks):
    """The command within the actuator limits of ``hooks`` (disturbances.saturate), with the
    rate of the limited command, and the saturation flags; unchanged without limits."""
    if hooks is not None:
        return dist.saturate(F, F1, hooks)
    return F, F1, 0


@inline
def attitude_command_rate(i, y, sig, core, law, hooks, a, v_d1, Gamma, f_d1, sensed):
    """F_i' of the Ch. 5 law (5.19), for the exact desired-angle rates of the PD loop: needs
    f_i'' from z_i'' = x_i'' - a_i'', a_i'' = x_c'' + Omega_c' x rho + Omega_c x (Omega_c x rho),
    rho = R_c r_i, and the rate of the f^d' the law uses (f^d'', or zero). With Levant's
    estimate of f_i' in (5.19) it is also the f_i' here; f_i'' stays the model's. With
    sensors the velocities and the payload's attitude are the measured ones; x_c'' and
    Omega_c' stay the plant's."""
    A, pay, tb, o = core.agent, core.payload_at, core.n * NS_AGENT, i * NS_AGENT
    q, Om, v_c = sense.payload_reading(sensed, core.n, y, pay)
    Rc = quat_rot(q)
    a_c, Om1 = get3(sig, tb + G_AC), get3(sig, tb + G_OMC1)
    f_d2 = get3(sig, o + S_FD2) if law.fd_rate == FD_RATE_EXACT else ZERO
    rho = v3.mv(Rc, at3(A, i, P_R))
    v = sense.reading(sensed, i, sense.M_V, get3(y, i * core.na + V))
    z1 = v3.sub(v3.sub(v, v_c), v3.cross(Om, rho))
    z2 = v3.sub(v3.sub(a, a_c), v3.add(v3.cross(Om1, rho), v3.cross(Om, v3.cross(Om, rho))))
    f1, f2 = contact.force_rates(core.contact_kind, A[i, P_CB], A[i, P_CP], get3(sig, o + S_Z),
                                 z1, z2)
    if hooks is not None:
        if hooks[dist.D_FRATE] == sense.FRATE_LEVANT:
            f1 = get3(sig, o + S_FRE)
    return attitude_force_rate(mat3(A, i, P_KF), Gamma, a, v_d1, f1, f2, f_d1, f_d2, A[i, P_M])


@inline
def log_command(t, i, y, sig, core, law, hooks, F, F1, f_d, f_d1, Phi, Phi_des, Phi_des_dot,
                tau, R, Rd, sat, sensed):
    """Agent i's controller signals at an output time; the errors are those of the true
    state (``Phi``, ``R``: the plant's), the measured force ``f_meas`` the one the law saw."""
    A, b, o, tb = core.agent, i * core.na, i * NS_AGENT, core.n * NS_AGENT
    v, f, v_d = get3(y, b + V), get3(sig, o + S_F), get3(sig, tb + G_VD)
    put3(sig, o + S_FD, f_d)
    put3(sig, o + S_FD1, f_d1)
    put3(sig, o + S_FC, F)
    put3(sig, o + S_FC1, F1)
    put3(sig, o + S_EULD, Phi_des)
    put3(sig, o + S_EULD1, Phi_des_dot)
    put3(sig, o + S_TAU, tau)
    for j in range(3):
        sig[o + S_XI + j] = v[j] - v_d[j]
        sig[o + S_EULE + j] = Phi_des[j] - Phi[j]
        sig[o + S_FE + j] = f[j] - f_d[j]
    for r in range(3):
        put3(sig, o + S_RD + 3 * r, Rd[r])
    sig[o + S_PSI] = psi_thesis(R, Rd)
    if law is not None:
        z_d = contact.deformation(core.contact_kind, A[i, P_CB], A[i, P_CP], f_d)
        put3(sig, o + S_ZT, v3.sub(z_d, get3(sig, o + S_Z)))
        put3(sig, o + S_XIF, attitude_force(mat3(A, i, P_KF), mat3(A, i, P_GAMMA), v, v_d, f, f,
                                            f_d, f_d, A[i, P_M], core.g)[1])
    else:
        fm = measured_force(i, sig, sensed)
        if hooks is not None:
            fm = sense.measured(t, hooks, core.n, i, 3, fm)
        put3(sig, o + S_FM, fm)
    sig[o + S_SAT] = sat
