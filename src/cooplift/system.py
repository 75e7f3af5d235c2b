"""The closed loop: where models, force laws and attitude loops meet (DESIGN.md section 3).

One compiled function, :func:`evaluate`, computes the state derivative and the signals of the
whole team at one instant. The signal buffer doubles as the workspace of the right-hand side
(the contact forces, setpoints and commands it needs anyway), so the hot path never allocates;
quantities needed only for logging (Lyapunov values, attitude error) are computed when ``log``
is set. The logger calls the same function at the output times, so the logged signals are
exactly those the dynamics used. Model and law are chosen by integer fields of
:class:`Params`: one compiled specialization serves every scenario (DESIGN.md section 4).

State layout (float64, flat). Agent i occupies ``y[i*na : (i+1)*na]``:

    [0:3] x_i   end-effector position (m)          [3:6] x_i' velocity (m/s)
    [6]   M_hat_i payload-mass estimate (kg; constant when the mass is known)
    [7:]  attitude states: none (ideal actuation); Phi_i, Phi_i' (Euler PD; rad, rad/s);
          or R_i row by row (9) and the body rate Omega_i (rad/s) (geometric, (2.25)-(2.27))

then the payload, ``y[N*na : N*na + 6]`` = [x_c (m), x_c' (m/s)] for a point mass; a rigid
payload (Ch. 5) adds its attitude and rate, ``y[N*na : N*na + 13]`` = [x_c (m), x_c' (m/s),
q = [q0, qv] (unit quaternion, scalar first, (5.1)), Omega_c (rad/s, inertial frame)]; then, with a
Levant differentiator configured (sensing.py), six states per agent [z0 (3) (N), z1 (3) (N/s)].

Aerial manipulators at the kinematic level (``plant = PLANT_AM_KINEMATIC``, Ch. 6) have their
own agent layout, ``na = AM_STATES = 9``:

    [0:8] q_i = [x_c, y_c, z_c (m), phi, theta, psi, eta_1, eta_2 (rad)] (6.1, project order)
    [8]   M_hat_i payload-mass estimate (kg)

and the end effector x_i = k(q_i) (6.13) and its velocity (6.52) are computed, not integrated.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import disturbances as dist
from . import references
from . import sensing as sense
from .control.allocation import attitude_rates, force_to_attitude
from .control.attitude import pd_torque
from .control import geometric as geo
from .control.force import commanded_force, mass_estimate_rate
from .control import manipulator as am
from .control.payload_attitude import (FD_RATE_EXACT, agent_setpoint, attitude_force,
                                       attitude_force_rate, contact_torque_body,
                                       setpoint_terms, setpoint_wrenches)
from . import vec3 as v3
from .geometry import E3, R_to_euler, euler_rot, gimbal_margin, psi_thesis, quat_rate, quat_rot
from .models import contact
from .models.payload import deformation, point_mass_acceleration
from .models.quadrotor import applied_force, euler_attitude_acceleration, translational_acceleration
from .models.rigid_payload import angular_accelerations

# Attitude loops and the number of attitude states each adds to an agent
ATT_IDEAL, ATT_PD, ATT_GEOMETRIC = 0, 1, 2
ATTITUDE_STATES = (0, 6, 12)
# Force laws
LAW_KNOWN, LAW_ADAPTIVE, LAW_ATTITUDE = 0, 1, 2   # LAW_ATTITUDE: (5.15)-(5.21), rigid payload
# Payload models: point mass (2.7) or rigid body (5.1)-(5.9)
PAYLOAD_POINT, PAYLOAD_RIGID = 0, 1
# Contact torque (5.14) on the quadcopters: none (contact at the centre of mass), felt, or
# felt and cancelled by M_i = M_bar_i - tau_{i,f} (f_i measured)
TORQUE_NONE, TORQUE_FELT, TORQUE_CANCELLED = 0, 1, 2

# Agent state offsets
X, V, MHAT, ATT = 0, 3, 6, 7
PAYLOAD_STATES = 6
# Plants: quadrotors (2.8)-(2.9) with an attitude loop, or aerial manipulators driven at the
# kinematic level (6.52)-(6.54), whose agent state is q_i (8) and M_hat_i
PLANT_QUADROTOR, PLANT_AM_KINEMATIC = 0, 1
AM_Q, AM_MHAT, AM_STATES = 0, 8, 9
ZERO3 = (0.0, 0.0, 0.0)
# Rigid payload: 13 states, quaternion and inertial angular velocity after x_c, x_c'
RIGID_STATES, Q, OMEGA_C = 13, 6, 10

# Status codes written by evaluate() and reported by the integrator
OK, NONFINITE, BOUND, FZ_NONPOSITIVE, GIMBAL_LOCK, STEP_LIMIT, ATTITUDE_UNDEFINED = (
    0, 1, 2, 3, 4, 5, 6)
SINGULAR_JACOBIAN = 7   # the partial Jacobian (6.53) of an aerial manipulator is near singular


class Signal(NamedTuple):
    name: str
    unit: str
    size: int
    description: str


#: Per-agent signals, in buffer order. The one registry of names, units and sizes: plots,
#: exports and the report read it; offsets below are derived from it.
AGENT_SIGNALS = (
    Signal("x", "m", 3, "end-effector position x_i"),
    Signal("v", "m/s", 3, "end-effector velocity x_i'"),
    Signal("z", "m", 3, "contact deformation z_i = x_i - a_i (2.3)"),
    Signal("f", "N", 3, "contact force on the payload f_i (2.4)"),
    Signal("f_d", "N", 3, "force setpoint f_i^d (estimated f_hat_i^d with unknown mass)"),
    Signal("f_d_rate", "N/s", 3, "time derivative of the force setpoint"),
    Signal("F_cmd", "N", 3, "commanded force F_i (3.1)/(4.2)"),
    Signal("F_cmd_rate", "N/s", 3, "time derivative of the commanded force"),
    Signal("F", "N", 3, "applied rotor force T_i R_i e3 (2.9)"),
    Signal("thrust", "N", 1, "thrust T_i"),
    Signal("acc", "m/s^2", 3, "end-effector acceleration x_i''"),
    Signal("euler", "rad", 3, "roll, pitch, yaw (phi, theta, psi)"),
    Signal("euler_des", "rad", 3, "desired roll, pitch, yaw (3.6)-(3.7)"),
    Signal("euler_des_rate", "rad/s", 3, "time derivative of the desired angles"),
    Signal("euler_error", "rad", 3, "attitude tracking error Phi_des - Phi (2.17)"),
    Signal("torque", "N m", 3, "attitude torques (tau_phi, tau_theta, tau_psi) (2.16)"),
    Signal("M_hat", "kg", 1, "payload-mass estimate M_hat_i"),
    Signal("M_hat_rate", "kg/s", 1, "rate of the mass estimate (4.1)/(4.16)"),
    Signal("xi", "m/s", 3, "velocity error xi_i = x_i' - v^d (3.9)"),
    Signal("f_error", "N", 3, "contact-force error f_i - f_i^d"),
    Signal("psi_att", "1", 1, "attitude error 0.5 ||R_i - R_i^d||^2 (Fig. 3.13)"),
    Signal("R", "1", 9, "attitude R_i (body to inertial), rows"),
    Signal("R_des", "1", 9, "desired attitude R_i^d, rows (2.32)"),
    Signal("R_des_rate", "1/s", 9, "its time derivative (2.40), rows; geometric loop only"),
    Signal("R_des_accel", "1/s^2", 9, "its second derivative (2.47), rows; geometric only"),
    Signal("Omega_des", "rad/s", 3, "desired body rate Omega_i^d (2.29); geometric loop only"),
    Signal("squeeze", "N", 9, "squeeze setpoint and its two time derivatives (rows of 3)"),
    # aerial manipulators (Ch. 6); NaN for quadrotors
    Signal("q", "m, rad", 8, "generalized coordinates q_i (6.1), order x_c, y_c, z_c, phi, "
           "theta, psi, eta_1, eta_2"),
    Signal("q_rate", "m/s, rad/s", 8, "q_i' from the partial inverse (6.54)"),
    Signal("joint_angles", "rad", 2, "arm joint angles eta_1, eta_2"),
    Signal("arm_points", "m", 9, "joint 1, joint 2 and end effector, inertial (rows of 3)"),
    Signal("sigma_min", "m/rad", 1, "smallest singular value of the partial Jacobian (6.53)"),
    Signal("f_rate", "N/s", 3, "exact contact-force rate f_i' = Hess P(z_i) z_i' (5.6)"),
    Signal("f_d_accel", "N/s^2", 3, "second time derivative of the setpoint f_i^d (5.21)"),
    Signal("z_tilde", "m", 3, "deformation error z_i^d - z_i, z_i^d = z(f_i^d) (5.4.1)"),
    Signal("xi_f", "m/s", 3, "xi_i = x_i' - v^d - Gamma_i (f_i^d - f_i) (5.18)"),
    # disturbances, sensing, limits (disturbances.py, sensing.py); aerial manipulators log
    # v_meas (their commanded x_i', no velocity sensor) and f_meas, not the rest
    Signal("v_meas", "m/s", 3, "measured velocity the controllers see (truth + noise)"),
    Signal("f_meas", "N", 3, "measured contact force (truth + noise)"),
    Signal("f_rate_est", "N/s", 3, "Levant differentiator's estimate of f_i' (NaN without)"),
    Signal("drag", "N", 3, "aerodynamic drag on the agent c_i |w - x_i'| (w - x_i')"),
    Signal("saturated", "1", 1, "actuator limit active: 1 thrust, 2 tilt, 3 both"),
)
#: Team-wide signals.
TEAM_SIGNALS = (
    Signal("t_ref", "s", 1, "time at which this row's references were evaluated"),
    Signal("v_d", "m/s", 9, "reference velocity v^d and its two time derivatives (rows of 3)"),
    Signal("shape", "1", 9, "setpoint shape s(t) and its derivatives (first column)"),
    Signal("x_c", "m", 3, "payload position"),
    Signal("v_c", "m/s", 3, "payload velocity"),
    Signal("acc_c", "m/s^2", 3, "payload acceleration"),
    Signal("f_sum", "N", 3, "sum of the contact forces"),
    Signal("V", "J", 1, "Lyapunov function V of (3.13) / V_1 of (4.7), (4.27)"),
    Signal("V2", "J", 1, "estimate Lyapunov term V_2 of (4.12) / (4.34)"),
    Signal("q_c", "1", 4, "payload attitude quaternion [q0, qv] (5.1) (rigid payload)"),
    Signal("q_v_e", "1", 3, "vector part of the attitude error q^e = (q^d)^* q (5.16)"),
    Signal("Omega_c", "rad/s", 3, "payload angular velocity, inertial frame (5.3)"),
    Signal("Omega_c_rate", "rad/s^2", 3, "payload angular acceleration, corrected (5.9)"),
    Signal("xi_c", "m/s", 3, "payload velocity error x_c' - v^d (5.23)"),
    Signal("wind", "m/s", 3, "wind velocity w(t): constant + 1-cos gust + Dryden turbulence"),
    Signal("drag_c", "N", 3, "aerodynamic drag on the payload"),
)

AGENT_NAMES = frozenset(s.name for s in AGENT_SIGNALS)
_names = [s.name for s in AGENT_SIGNALS + TEAM_SIGNALS]
assert len(set(_names)) == len(_names), "signal names must be unique: traj[name] reads them"


def _offsets(items):
    """Offsets of consecutive (name, size) blocks, and the total size."""
    out, k = {}, 0
    for name, size in items:
        out[name] = k
        k += size
    return out, k


AGENT_OFFSET, NS_AGENT = _offsets((s.name, s.size) for s in AGENT_SIGNALS)
TEAM_OFFSET, NS_TEAM = _offsets((s.name, s.size) for s in TEAM_SIGNALS)

#: Per-agent parameters, one row of ``Params.agent`` each (one array, so the hot path reads
#: every agent's numbers from one object instead of a dozen).
AGENT_PARAMS = (("m", 1), ("J", 3), ("Gamma", 9), ("r", 3), ("contact_b", 1),
                ("contact_p", 1), ("est_gain", 1), ("psi_des", 1), ("cos_psi", 1),
                ("sin_psi", 1), ("K", 3), ("Kp", 3), ("Kd", 3), ("K_f", 9), ("rho", 3))
AGENT_PARAM_OFFSET, NP_AGENT = _offsets(AGENT_PARAMS)
P_KF, P_RHO = AGENT_PARAM_OFFSET["K_f"], AGENT_PARAM_OFFSET["rho"]
#: Rigid-payload parameters, the one row of ``Params.rigid``: body inertia I_c and its inverse
#: (rows), desired attitude q^d and R_c^d, centroid r_bar of the body-frame r_i and G_0^-1 of
#: ``payload_attitude.attachment_geometry``, moment gains k_q, k_Omega of (5.16).
RIGID_PARAMS = (("I_c", 9), ("I_c_inv", 9), ("q_d", 4), ("R_d", 9), ("r_bar", 3),
                ("G0_inv", 9), ("k_q", 1), ("k_Omega", 1))
RIGID_OFFSET, NP_RIGID = _offsets(RIGID_PARAMS)
B_IC, B_ICI, B_QD, B_RD, B_RBAR, B_G0I, B_KQ, B_KOM = (RIGID_OFFSET[k] for k, _ in RIGID_PARAMS)
P_M, P_J, P_GAMMA, P_R, P_CB, P_CP, P_GAIN, P_PSI, P_CPSI, P_SPSI, P_K, P_KP, P_KD = (
    AGENT_PARAM_OFFSET[k] for k, _ in AGENT_PARAMS[:13])
# Compile-time constants for the compiled code (numba freezes module-level ints).
S_X, S_V, S_Z, S_F, S_FD, S_FD1, S_FC, S_FC1, S_FA, S_T, S_ACC = (
    AGENT_OFFSET[k] for k in ("x", "v", "z", "f", "f_d", "f_d_rate", "F_cmd", "F_cmd_rate", "F",
                              "thrust", "acc"))
S_EUL, S_EULD, S_EULD1, S_EULE, S_TAU, S_MH, S_MH1, S_XI, S_FE, S_PSI, S_SQ = (
    AGENT_OFFSET[k] for k in ("euler", "euler_des", "euler_des_rate", "euler_error", "torque",
                              "M_hat", "M_hat_rate", "xi", "f_error", "psi_att", "squeeze"))
S_R, S_RD, S_RD1, S_RD2, S_OMD = (
    AGENT_OFFSET[k] for k in ("R", "R_des", "R_des_rate", "R_des_accel", "Omega_des"))
S_Q, S_QD, S_JA, S_ARM, S_SIG = (
    AGENT_OFFSET[k] for k in ("q", "q_rate", "joint_angles", "arm_points", "sigma_min"))
G_T, G_VD, G_SH, G_XC, G_VC, G_AC, G_FS, G_V1, G_V2 = (
    TEAM_OFFSET[k] for k in ("t_ref", "v_d", "shape", "x_c", "v_c", "acc_c", "f_sum", "V", "V2"))
S_F1, S_FD2, S_ZT, S_XIF = (AGENT_OFFSET[k] for k in ("f_rate", "f_d_accel", "z_tilde", "xi_f"))
G_Q, G_QVE, G_OMC, G_OMC1, G_XIC = (
    TEAM_OFFSET[k] for k in ("q_c", "q_v_e", "Omega_c", "Omega_c_rate", "xi_c"))
S_VM, S_FM, S_FRE, S_DRAG, S_SAT = (
    AGENT_OFFSET[k] for k in ("v_meas", "f_meas", "f_rate_est", "drag", "saturated"))
G_WIND, G_DRAGC = TEAM_OFFSET["wind"], TEAM_OFFSET["drag_c"]


class Params(NamedTuple):
    """Every number the compiled closed loop needs (SI units), built by ``scenario.build``."""

    n: int                    # number of agents N
    na: int                   # states per agent
    attitude: int             # ATT_IDEAL | ATT_PD | ATT_GEOMETRIC
    pd_form: int              # PD_CORRECTED | PD_PRINTED
    law: int                  # LAW_KNOWN | LAW_ADAPTIVE
    g: float                  # gravity (m/s^2)
    M_c: float                # payload mass (kg)
    agent: np.ndarray         # (N, NP_AGENT) per-agent parameters, columns AGENT_PARAMS:
    #   m (kg), J = Ix, Iy, Iz (kg m^2), Gamma of (3.1) row by row (N s/m), r_i (m),
    #   contact-law b (k for a linear spring) and p, gamma_i of (4.1) or lambda_i of (4.16),
    #   psi_des (rad) with its cosine and sine, PD gains K, Kp, Kd of (2.16)
    contact_kind: int         # contact-law kind (models/contact.py)
    est_sign: float           # -1: the sign the proof needs; +1: as printed in (4.1)
    laplacian: np.ndarray     # (N, N) consensus Laplacian (4.21); zeros without consensus
    refs: np.ndarray          # every reference term (v^d, setpoint shape s(t) in its x
    #                           component, squeeze setpoints), each row naming its signal block
    #                           (references.evaluate_into)
    pd_length: float          # PD law length L (m)
    k_R: float                # geometric law (2.28) gains k_R, k_Omega, epsilon
    k_Omega: float
    eps: float
    thrust_mode: int          # 0: T = |F| (2.20); 1: T = F . R e3 (2.6.1)
    thrust_clip: int          # 1: T >= 0 (rotors cannot pull)
    heading_rate: float       # b1d = [cos(w t), sin(w t), 0], w in rad/s (2.33: w = pi)
    feedforward: int          # 1: exact Omega_d, Omega_d' (2.29), (2.31); 0: both zero
    max_speed: float          # any speed above this stops the run (m/s)
    # aerial manipulators (Ch. 6); placeholders for quadrotors
    plant: int                # PLANT_QUADROTOR | PLANT_AM_KINEMATIC
    arm: np.ndarray           # (N, manipulator.N_PARAMS) arm parameters, models/manipulator.py
    arm_gain: np.ndarray      # (N,) K_i of (6.52) (m/(N s))
    arm_column: int           # third coordinate of the partial inverse (6.53), index in q
    arm_threshold: float      # smallest admissible sigma_min of (6.53) (m/rad)
    payload: int              # PAYLOAD_POINT | PAYLOAD_RIGID
    rigid: np.ndarray         # (1, NP_RIGID) rigid-payload parameters, columns RIGID_PARAMS
    fd_rate: int              # f^d' in u_i' of (5.19): FD_RATE_ZERO | FD_RATE_EXACT
    contact_torque: int       # TORQUE_NONE | TORQUE_FELT | TORQUE_CANCELLED (5.14)
    # beyond the thesis: wind, sensing, limits, faults in ONE array (disturbances.pack), its
    # layout in disturbances.py; neutral unless the scenario sets them
    dist: np.ndarray
    n_extra: int              # states after the payload: Levant differentiator, 6 per agent


def agent_param(p: Params, name: str) -> np.ndarray:
    """One per-agent parameter of ``p`` by name, shape (N,) or (N, 3) or (N, 3, 3)."""
    k, size = AGENT_PARAM_OFFSET[name], dict(AGENT_PARAMS)[name]
    block = p.agent[:, k:k + size]
    return block[:, 0] if size == 1 else block.reshape(p.n, 3, 3) if size == 9 else block


def agent_states(attitude: int) -> int:
    """Number of states of one agent for an attitude loop."""
    return ATT + ATTITUDE_STATES[attitude]


@njit(cache=True, error_model="numpy")
def state_size(p):
    """Length of the state vector."""
    return p.n * p.na + (RIGID_STATES if p.payload == PAYLOAD_RIGID else PAYLOAD_STATES) + p.n_extra


@njit(cache=True, error_model="numpy")
def signal_size(p):
    """Length of one row of the signal buffer."""
    return p.n * NS_AGENT + NS_TEAM


@njit(cache=True, error_model="numpy")
def _fail(status, code, agent, value):
    if status[0] == OK:
        status[0] = code
        status[1] = agent
        status[2] = value


@njit(cache=True, error_model="numpy")
def _get3(a, k):
    """The 3-vector a[k:k+3] as a tuple (no array view: views cost refcount traffic)."""
    return (a[k], a[k + 1], a[k + 2])


@njit(cache=True, error_model="numpy")
def _put3(a, k, v):
    a[k], a[k + 1], a[k + 2] = v[0], v[1], v[2]


@njit(cache=True, error_model="numpy")
def _at3(A, i, k):
    """The 3-vector A[i, k:k+3] as a tuple."""
    return (A[i, k], A[i, k + 1], A[i, k + 2])


@njit(cache=True, error_model="numpy")
def _mat3(A, i, k):
    """The 3x3 matrix stored row by row in A[i, k:k+9], as a tuple of rows."""
    return (_at3(A, i, k), _at3(A, i, k + 3), _at3(A, i, k + 6))


@njit(cache=True, error_model="numpy", inline="always")
def _geometric_agent(t, y, p, i, sig, dydt, status, v, f, v_c, v_d1, v_d2, sq2, sh, sh1, sh2,
                     lift, lift1, Gamma, F, f_d1, eta):
    """Agent i under the geometric SE(3) law (2.19)-(2.50): thrust, exact F' and F'' from the
    model (the jerk contains the contact-force rate f' = Hess P(z) (x_i' - x_c')), desired
    attitude, moment (2.28), and the rigid-body attitude dynamics (2.25), (2.27).

    Beyond the thesis: the rotors deliver at most ``max_thrust`` (the thrust is clipped, with
    a zero rate while clipped) and the fraction ``eta`` of it after a thrust-loss fault; the
    desired attitude still follows the command F.

    Writes the attitude-state derivatives; returns the applied force, acceleration, F',
    moment, R, Rd, Rd', Rd'' (tuples, rows), Omega_d and the saturation flag.
    """
    A = p.agent
    n, na, g, m = p.n, p.na, p.g, A[i, P_M]
    b = i * na
    R = (_get3(y, b + ATT), _get3(y, b + ATT + 3), _get3(y, b + ATT + 6))
    Omega = _get3(y, b + ATT + 9)
    T = geo.thrust(F, R, p.thrust_mode, p.thrust_clip)
    capped = T > p.dist[dist.D_LIMITS]
    T = eta * (p.dist[dist.D_LIMITS] if capped else T)
    b3 = v3.col(R, 2)
    F_app = v3.scale(T, b3)
    a = translational_acceleration(F_app, f, m, g)
    F1 = commanded_force(Gamma, a, v_d1, f_d1, 0.0, g)
    T1 = 0.0 if capped else eta * geo.thrust_rate(F, F1, R, Omega, p.thrust_mode, p.thrust_clip)
    # Contact-force rate f' = Hess P(z) z' with z' = x_i' - x_c' (3.14), and the agent's jerk
    # (T' R e3 + T R hat(Omega) e3 - f') / m.
    K = contact.stiffness(p.contact_kind, A[i, P_CB], A[i, P_CP],
                          _get3(sig, i * NS_AGENT + S_Z))
    df = v3.mv(K, v3.sub(v, v_c))
    if p.dist[dist.D_FRATE] == sense.FRATE_LEVANT:   # f' estimated from measured forces
        df = _get3(sig, i * NS_AGENT + S_FRE)
    jerk = v3.lin3(T1 / m, b3, T / m, v3.mv(R, v3.cross(Omega, E3)), -1.0 / m, df)
    # Second derivative of the setpoint: squeeze, plus (s lift) differentiated twice; with an
    # adaptive estimate the lift's second derivative is g times that of M_hat.
    lift2 = 0.0
    if p.law == LAW_ADAPTIVE:
        consensus = 0.0
        kL = dist.laplacian_index(t, p.dist, n)
        for j in range(n):   # the Laplacian in force (link drops), read in place: see evaluate
            L_ij = p.laplacian[i, j] if kL < 0 else p.dist[kL + n * i + j]
            consensus += L_ij * sig[j * NS_AGENT + S_MH1]
        lift2 = g * A[i, P_GAIN] * (p.est_sign * (a[2] - v_d1[2]) - consensus)
    f_d2 = (sq2[0], sq2[1], sq2[2] + sh2[0] * lift + 2.0 * sh1[0] * lift1 + sh[0] * lift2)
    F2 = commanded_force(Gamma, jerk, v_d2, f_d2, 0.0, g)
    b1, b1_1, b1_2 = geo.heading(t, p.heading_rate)
    Rd, Rd1, Rd2, st = geo.desired_attitude(F, F1, F2, b1, b1_1, b1_2)
    if st != 0:
        _fail(status, ATTITUDE_UNDEFINED, i, st)
    Om_d, Om_d1 = geo.desired_rates(Rd, Rd1, Rd2)
    if p.feedforward == 0:   # the shortcut Omega_d = Omega_d' = 0
        Om_d, Om_d1 = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    Jd = _at3(A, i, P_J)
    J = ((Jd[0], 0.0, 0.0), (0.0, Jd[1], 0.0), (0.0, 0.0, Jd[2]))
    M = geo.geometric_moment(R, Omega, Rd, Om_d, Om_d1, J, p.k_R, p.k_Omega, p.eps)
    # Rigid-body attitude (2.25), (2.27); project() keeps R on SO(3) between steps.
    RH = v3.mm(R, v3.hat(Omega))
    for r in range(3):
        _put3(dydt, b + ATT + 3 * r, RH[r])
    gyro = v3.cross(Omega, v3.mv(J, Omega))
    _put3(dydt, b + ATT + 9, ((M[0] - gyro[0]) / Jd[0], (M[1] - gyro[1]) / Jd[1],
                              (M[2] - gyro[2]) / Jd[2]))
    return F_app, a, F1, M, R, Rd, Rd1, Rd2, Om_d, dist.SAT_THRUST if capped else 0


# Called, not inlined: inlined into evaluate() this block slowed the quadrotor loops by 40 %
# (3.2.2: 41 ms against 29 ms per 10000 RK4 steps); as a call the aerial manipulators run 10000
# RK4 steps in 27 ms.
@njit(cache=True, error_model="numpy")
def _manipulators(t, y, p, dydt, sig, status, log, v_d, s, s1):
    """Aerial manipulators at the kinematic level carrying the point-mass payload (6.46)-(6.54).

    End effector x_i = k(q_i) (6.13); contact force f_i (2.3)-(2.4); setpoint f_hat_i^d =
    squeeze_i + s(t) M_hat_i g e3 (6.48, not 6.4.2's 0.5 M_hat g: DESIGN.md section 6);
    x_i' = K_i (f_hat_i^d - f_i) + v^d (6.52); M_hat_i' = -gamma_i (x_i' - v^d)^T e3 (6.46 with
    the sign the proof needs, or as printed by ``est_sign``); q_i' by the partial inverse
    (6.53)-(6.54), which moves only x_c, y_c and q[arm_column]. A partial Jacobian whose
    smallest singular value is below ``arm_threshold`` stops the run (SINGULAR_JACOBIAN).

    Beyond the thesis (``p.dist``): the law sees the measured contact force (truth + noise),
    the payload feels the true one; a detached contact transmits no force; link drops switch
    the consensus Laplacian; wind drags the payload only (the arms are kinematic: no force
    balance for a drag to enter; docs/thesis-notes.md).
    """
    n, na, g = p.n, p.na, p.g
    A, P, D = p.agent, p.arm, p.dist
    x_c = _get3(y, n * na)
    kL = dist.laplacian_index(t, D, n)   # the consensus graph in force (link-drop faults)
    col = p.arm_column
    fs = (0.0, 0.0, 0.0)
    for i in range(n):
        b, o = i * na, i * NS_AGENT
        x, j1, j2, c = am.kinematics(P, i, y, b + AM_Q, col)
        z = deformation(x, x_c, _at3(A, i, P_R))
        f = contact.force(p.contact_kind, A[i, P_CB], A[i, P_CP], z)
        f = v3.scale(dist.attached(t, D, i), f)   # 0 after a contact-detach fault
        fs = v3.add(fs, f)
        fm = sense.measured(t, D, n, i, 3, f)     # what the law (6.52) sees
        M_hat = y[b + AM_MHAT]
        lift = M_hat * g if p.law == LAW_ADAPTIVE else p.M_c / n * g
        sq, sq1 = _get3(sig, o + S_SQ), _get3(sig, o + S_SQ + 3)
        f_d = (sq[0], sq[1], sq[2] + s * lift)
        x_dot = am.ee_velocity(p.arm_gain[i], f_d, fm, v_d)
        dM = 0.0
        if p.law == LAW_ADAPTIVE:
            consensus = 0.0
            for j in range(n):
                L_ij = p.laplacian[i, j] if kL < 0 else D[kL + n * i + j]
                consensus += L_ij * y[j * na + AM_MHAT]
            dM = mass_estimate_rate(A[i, P_GAIN], p.est_sign, x_dot[2] - v_d[2], consensus)
        u, sigma = am.partial_inverse(c, x_dot)
        if not sigma >= p.arm_threshold:
            _fail(status, SINGULAR_JACOBIAN, i, sigma)
        for k in range(AM_MHAT):
            dydt[b + k] = 0.0
        dydt[b + AM_Q], dydt[b + AM_Q + 1], dydt[b + AM_Q + col] = u[0], u[1], u[2]
        dydt[b + AM_MHAT] = dM
        speed = v3.norm(x_dot)
        if not speed <= p.max_speed:
            _fail(status, BOUND if speed > p.max_speed else NONFINITE, i, speed)
        if log:
            _put3(sig, o + S_X, x)
            _put3(sig, o + S_V, x_dot)
            _put3(sig, o + S_Z, z)
            _put3(sig, o + S_F, f)
            _put3(sig, o + S_FD, f_d)
            _put3(sig, o + S_FD1, (sq1[0], sq1[1], sq1[2] + s1 * lift + s * dM * g))
            sig[o + S_MH] = M_hat
            sig[o + S_MH1] = dM
            for k in range(3):
                sig[o + S_XI + k] = x_dot[k] - v_d[k]
                sig[o + S_FE + k] = f[k] - f_d[k]
            for k in range(AM_MHAT):
                sig[o + S_Q + k] = y[b + AM_Q + k]
                sig[o + S_QD + k] = dydt[b + AM_Q + k]
            sig[o + S_JA], sig[o + S_JA + 1] = y[b + AM_Q + 6], y[b + AM_Q + 7]
            Phi = (y[b + AM_Q + 3], y[b + AM_Q + 4], y[b + AM_Q + 5])
            _put3(sig, o + S_EUL, Phi)
            R = euler_rot(Phi)
            for r in range(3):
                _put3(sig, o + S_R + 3 * r, R[r])
            _put3(sig, o + S_ARM, j1)
            _put3(sig, o + S_ARM + 3, j2)
            _put3(sig, o + S_ARM + 6, x)
            sig[o + S_SIG] = sigma
            _put3(sig, o + S_FM, fm)
            _put3(sig, o + S_VM, x_dot)   # no velocity sensor: the estimator uses the command
    _point_payload(y, p, dydt, sig, log, s, fs, dist.wind(t, D, n), True)


@njit(cache=True, error_model="numpy", inline="always")
def _point_payload(y, p, dydt, sig, log, s, f_sum, w, drag):
    """Translation of the payload under the contact forces f_sum, gravity (2.7) and, with
    ``drag``, the wind's drag; its logged signals and the Lyapunov values (3.13), (4.12)."""
    pay, tb = p.n * p.na, p.n * NS_AGENT
    x_c, v_c = _get3(y, pay), _get3(y, pay + 3)
    drag_c = dist.drag(dist.agent_row(p.dist, p.n, dist.A_DRAG), w, v_c) if drag else ZERO3
    a_c = point_mass_acceleration(v3.add(f_sum, drag_c), p.M_c, p.g)
    _put3(dydt, pay, v_c)
    _put3(dydt, pay + 3, a_c)
    if log:
        _put3(sig, tb + G_XC, x_c)
        _put3(sig, tb + G_VC, v_c)
        _put3(sig, tb + G_AC, a_c)
        _put3(sig, tb + G_FS, f_sum)
        sig[tb + G_V1], sig[tb + G_V2] = lyapunov(y, p, sig, s)
        _put3(sig, tb + G_WIND, w)
        _put3(sig, tb + G_DRAGC, drag_c)


@njit(cache=True, error_model="numpy", inline="always")
def _rigid_payload(t, y, p, sig, dydt, log, v_c, q, Om, Rc, f_sum, v_d):
    """Rigid payload (5.1)-(5.9) and the team part of the Ch. 5 setpoints (5.15)-(5.21).

    Reads the contact deformations and forces already in ``sig``; writes into ``sig`` each
    contact-force rate f_i' = Hess P(z_i) z_i' with z_i' = x_i' - a_i' (5.6), each setpoint
    f_i^d with its exact first and second rates, the payload acceleration (5.8) and Omega_c'
    (the agents read them there: kept out of registers, they do not slow the point-mass path),
    and into ``dydt`` the derivatives of q (5.3)-(5.4) and Omega_c (corrected (5.9)).
    The setpoints' Omega_c' and Omega_c'' come from what the law sees: the measured f_i
    (written to ``sig`` too) and the f_i' of :func:`_law_force_rate` (the truth without
    [sensing]); the plant's from the true forces.
    """
    n, na, pay, A, B = p.n, p.na, p.n * p.na, p.agent, p.rigid
    tau, tau1, tau_m, tau1_m = ZERO3, ZERO3, ZERO3, ZERO3
    sF, st, sF1, st1, sF2, st2 = ZERO3, ZERO3, ZERO3, ZERO3, ZERO3, ZERO3
    for i in range(n):
        b, o = i * na, i * NS_AGENT
        r_b = _at3(A, i, P_R)
        rho = v3.mv(Rc, r_b)
        z, f = _get3(sig, o + S_Z), _get3(sig, o + S_F)
        z1 = v3.sub(v3.sub(_get3(y, b + V), v_c), v3.cross(Om, rho))
        f1 = contact.force_rates(p.contact_kind, A[i, P_CB], A[i, P_CP], z, z1, ZERO3)[0]
        _put3(sig, o + S_F1, f1)
        # Moment on the payload and its rate, d/dt (R_c r_i) = Omega_c x R_c r_i.
        tau = v3.add(tau, v3.cross(rho, f))
        tau1 = v3.add(tau1, v3.add(v3.cross(v3.cross(Om, rho), f), v3.cross(rho, f1)))
        fm = sense.measured(t, p.dist, n, i, 3, f)
        _put3(sig, o + S_FM, fm)
        tau_m = v3.add(tau_m, v3.cross(rho, fm))
        tau1_m = v3.add(tau1_m, v3.add(v3.cross(v3.cross(Om, rho), fm),
                                       v3.cross(rho, _law_force_rate(p, sig, o))))
        # Net wrench Lambda_0 s of the payload-frame squeeze input and of its rates.
        s, s1, s2 = _get3(sig, o + S_SQ), _get3(sig, o + S_SQ + 3), _get3(sig, o + S_SQ + 6)
        sF, st = v3.add(sF, s), v3.add(st, v3.cross(r_b, s))
        sF1, st1 = v3.add(sF1, s1), v3.add(st1, v3.cross(r_b, s1))
        sF2, st2 = v3.add(sF2, s2), v3.add(st2, v3.cross(r_b, s2))
    a_c = point_mass_acceleration(f_sum, p.M_c, p.g)
    Om1, Om2, w, w1 = angular_accelerations(Rc, Om, tau, tau1, _mat3(B, 0, B_IC),
                                            _mat3(B, 0, B_ICI))
    Om1_m, Om2_m, w1_m = Om1, Om2, w1   # the law's, from measured forces (same without them)
    if p.dist[dist.D_SENSE] != 0.0:
        Om1_m, Om2_m, _, w1_m = angular_accelerations(Rc, Om, tau_m, tau1_m, _mat3(B, 0, B_IC),
                                                      _mat3(B, 0, B_ICI))
    q_d = (B[0, B_QD], B[0, B_QD + 1], B[0, B_QD + 2], B[0, B_QD + 3])
    q_e, h_F, h_t, w_F, w_t, w1_F, w1_t = setpoint_wrenches(
        q, q_d, _mat3(B, 0, B_RD), Om, Om1_m, Om2_m, p.M_c, p.g, B[0, B_KOM], B[0, B_KQ])
    r_bar = _at3(B, 0, B_RBAR)
    c0, o0, c1, o1, c2, o2 = setpoint_terms(Rc, Om, h_F, h_t, w_F, w_t, w1_F, w1_t, (sF, st),
                                            (sF1, st1), (sF2, st2), r_bar, _mat3(B, 0, B_G0I), n)
    for i in range(n):
        o = i * NS_AGENT
        s, s1, s2 = _get3(sig, o + S_SQ), _get3(sig, o + S_SQ + 3), _get3(sig, o + S_SQ + 6)
        f_d, f_d1, f_d2 = agent_setpoint(Rc, w, w1_m, v3.sub(_at3(A, i, P_R), r_bar), s, s1, s2,
                                         c0, o0, c1, o1, c2, o2)
        _put3(sig, o + S_FD, f_d)
        _put3(sig, o + S_FD1, f_d1)
        _put3(sig, o + S_FD2, f_d2)
    dq = quat_rate(q, Om)
    for j in range(4):
        dydt[pay + Q + j] = dq[j]
    _put3(dydt, pay + OMEGA_C, Om1)
    tb = n * NS_AGENT
    _put3(sig, tb + G_AC, a_c)
    _put3(sig, tb + G_OMC1, Om1)
    if log:
        for j in range(4):
            sig[tb + G_Q + j] = q[j]
        _put3(sig, tb + G_QVE, (q_e[1], q_e[2], q_e[3]))
        _put3(sig, tb + G_OMC, Om)
        _put3(sig, tb + G_XIC, v3.sub(v_c, v_d))


@njit(cache=True, error_model="numpy", inline="always")
def _law_force_rate(p, sig, o):
    """The f_i' the Ch. 5 law uses (signal block o): Levant's estimate from the measured
    contact forces with ``f_rate = "levant"``, else the exact Hess P(z_i) z_i' (5.6)."""
    if p.dist[dist.D_FRATE] == sense.FRATE_LEVANT:
        return _get3(sig, o + S_FRE)
    return _get3(sig, o + S_F1)


@njit(cache=True, error_model="numpy", inline="always")
def _attitude_command_rate(p, i, sig, y, v, a, v_d1, Gamma, f_d1):
    """F_i' of the Ch. 5 law (5.19), for the exact desired-angle rates of the PD loop: needs
    f_i'' from z_i'' = x_i'' - a_i'', a_i'' = x_c'' + Omega_c' x rho + Omega_c x (Omega_c x rho),
    rho = R_c r_i, and the rate of the f^d' the law uses (f^d'', or zero). With Levant's
    estimate of f_i' in (5.19) it is also the f_i' here."""
    A, pay, tb, o = p.agent, p.n * p.na, p.n * NS_AGENT, i * NS_AGENT
    v_c, Om = _get3(y, pay + 3), _get3(y, pay + OMEGA_C)
    Rc = quat_rot((y[pay + Q], y[pay + Q + 1], y[pay + Q + 2], y[pay + Q + 3]))
    a_c, Om1 = _get3(sig, tb + G_AC), _get3(sig, tb + G_OMC1)
    f_d2 = _get3(sig, o + S_FD2) if p.fd_rate == FD_RATE_EXACT else ZERO3
    rho = v3.mv(Rc, _at3(A, i, P_R))
    z1 = v3.sub(v3.sub(v, v_c), v3.cross(Om, rho))
    z2 = v3.sub(v3.sub(a, a_c), v3.add(v3.cross(Om1, rho), v3.cross(Om, v3.cross(Om, rho))))
    f1, f2 = contact.force_rates(p.contact_kind, A[i, P_CB], A[i, P_CP], _get3(sig, o + S_Z),
                                 z1, z2)
    if p.dist[dist.D_FRATE] == sense.FRATE_LEVANT:   # f_i'' stays the model's: docs/robustness.md
        f1 = _get3(sig, o + S_FRE)
    return attitude_force_rate(_mat3(A, i, P_KF), Gamma, a, v_d1, f1, f2, f_d1, f_d2, A[i, P_M])


@njit(cache=True, error_model="numpy", inline="always")
def evaluate(t, y, p, dydt, sig, status, log):
    """State derivative ``dydt`` and signal row ``sig`` of the closed loop at time ``t``.

    Sets ``status = [code, agent, value]`` on the first failure (non-positive commanded vertical
    force, gimbal lock, excessive speed) so the integrator can stop and report.
    """
    n, na, g = p.n, p.na, p.g
    A = p.agent
    pay = n * na
    tb = n * NS_AGENT
    x_c = _get3(y, pay)
    v_c = _get3(y, pay + 3)
    if sig[tb + G_T] != t:   # RK4's two midpoint stages share a time: evaluate once
        references.evaluate_into(p.refs, t, sig)   # v^d, s(t), squeeze setpoints, into sig
        sig[tb + G_T] = t
    v_d, v_d1, v_d2 = _get3(sig, tb + G_VD), _get3(sig, tb + G_VD + 3), _get3(sig, tb + G_VD + 6)
    sh, sh1, sh2 = _get3(sig, tb + G_SH), _get3(sig, tb + G_SH + 3), _get3(sig, tb + G_SH + 6)
    s, s1 = sh[0], sh1[0]
    share = p.M_c / n  # the equal share M_c/N of (3.2) and (4.18)
    if p.plant == PLANT_AM_KINEMATIC:
        _manipulators(t, y, p, dydt, sig, status, log, v_d, s, s1)
        return
    rigid = p.payload == PAYLOAD_RIGID
    if rigid:
        q = (y[pay + Q], y[pay + Q + 1], y[pay + Q + 2], y[pay + Q + 3])
        Om = _get3(y, pay + OMEGA_C)
        Rc = quat_rot(q)
    else:
        q, Om = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        Rc = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    D = p.dist
    hooks = D[dist.D_ACTIVE] != 0.0   # wind, sensing, limits or faults (disturbances.pack)
    w = dist.wind(t, D, n) if hooks else ZERO3
    kL = dist.laplacian_index(t, D, n) if hooks else -1   # the graph after link-drop faults
    # Contact forces (2.3)-(2.4) first: the payload and, through sig, each agent need them.
    fs0 = fs1 = fs2 = 0.0
    for i in range(n):
        b, o = i * na, i * NS_AGENT
        r_i = _at3(A, i, P_R)
        z = deformation(_get3(y, b + X), x_c, v3.mv(Rc, r_i) if rigid else r_i)  # (5.5), (5.7)
        f = contact.force(p.contact_kind, A[i, P_CB], A[i, P_CP], z)
        vm = _get3(y, b + V)
        if hooks:
            f = v3.scale(dist.attached(t, D, i), f)   # 0 after a contact-detach fault
            vm = sense.measured(t, D, n, i, 0, vm)   # what the controllers see
        _put3(sig, o + S_VM, vm)
        if p.n_extra:
            _put3(sig, o + S_FRE, sense.levant_rates(
                y, pay + (RIGID_STATES if rigid else PAYLOAD_STATES) + sense.DIFF_STATES * i,
                sense.measured(t, D, n, i, 3, f),
                D[dist.D_LEVANT], dydt))
        _put3(sig, o + S_Z, z)
        _put3(sig, o + S_F, f)
        fs0, fs1, fs2 = fs0 + f[0], fs1 + f[1], fs2 + f[2]
        # Payload-mass estimate (4.1)/(4.16); every agent's rate, for the consensus term of
        # the geometric law's second setpoint derivative.
        dM = 0.0
        if p.law == LAW_ADAPTIVE:
            consensus = 0.0
            for j in range(n):
                # read in place: an array passed to a helper costs reference counting here
                L_ij = p.laplacian[i, j] if kL < 0 else D[kL + n * i + j]
                consensus += L_ij * y[j * na + MHAT]
            dM = mass_estimate_rate(A[i, P_GAIN], p.est_sign, vm[2] - v_d[2], consensus)
        sig[o + S_MH1] = dM

    if rigid:
        _rigid_payload(t, y, p, sig, dydt, log, v_c, q, Om, Rc, (fs0, fs1, fs2), v_d)

    for i in range(n):
        b, o = i * na, i * NS_AGENT
        v = _get3(y, b + V)
        f = _get3(sig, o + S_F)
        # The lift the force law asks for, (3.2) or (4.3).
        dM = sig[o + S_MH1]
        if p.law == LAW_ADAPTIVE:
            lift, lift1 = y[b + MHAT] * g, dM * g
        else:
            lift, lift1 = share * g, 0.0
        sq, sq1, sq2 = _get3(sig, o + S_SQ), _get3(sig, o + S_SQ + 3), _get3(sig, o + S_SQ + 6)
        f_d = (sq[0], sq[1], sq[2] + s * lift)
        f_d1 = (sq1[0], sq1[1], sq1[2] + s1 * lift + s * lift1)
        m, psi_des = A[i, P_M], A[i, P_PSI]
        Gamma = _mat3(A, i, P_GAMMA)
        F = commanded_force(Gamma, _get3(sig, o + S_VM), v_d, f_d, m, g)
        if p.law == LAW_ATTITUDE:   # setpoints (5.21) from the payload state, force law (5.19)
            f_d, f_d1 = _get3(sig, o + S_FD), _get3(sig, o + S_FD1)
            # f^d' = 0 in u_i' is the shortcut at the end of 5.5.3; the law sees the measured
            # f_i (S_FM, written by _rigid_payload) and its f_i', the plant the truth
            F = attitude_force(_mat3(A, i, P_KF), Gamma, _get3(sig, o + S_VM), v_d,
                               _get3(sig, o + S_FM), _law_force_rate(p, sig, o), f_d,
                               f_d1 if p.fd_rate == FD_RATE_EXACT else ZERO3, m, g)[0]
        F_raw, sat, eta, f_ext = F, 0, 1.0, f
        if hooks:
            if p.attitude != ATT_GEOMETRIC:   # the geometric loop limits its thrust itself
                F, _, sat = dist.saturate(F, F, D)   # within the actuator limits
            eta = dist.thrust_factor(t, D, i)   # 1 - lost fraction after a thrust-loss fault
            # contact force minus drag: what the agent's translation (2.8) feels
            f_ext = v3.sub(f, dist.drag(dist.agent_row(D, i, dist.A_DRAG), w, v))
        cpsi, spsi = A[i, P_CPSI], A[i, P_SPSI]
        T, phi_d, theta_d, ok = force_to_attitude(F, cpsi, spsi)
        Phi_des = (phi_d, theta_d, psi_des)
        if p.attitude == ATT_IDEAL:
            F_app = v3.scale(eta, F)
            Phi = Phi_des
            Phi_des_dot = (0.0, 0.0, 0.0)
            tau = (0.0, 0.0, 0.0)
            F1 = (0.0, 0.0, 0.0)
            a = translational_acceleration(F_app, f_ext, m, g)
        elif p.attitude == ATT_GEOMETRIC:
            F_app, a, F1, tau, R, Rd, Rd1, Rd2, Om_d, sat = _geometric_agent(
                t, y, p, i, sig, dydt, status, v, f_ext, v_c, v_d1, v_d2, sq2, sh, sh1, sh2,
                lift, lift1, Gamma, F, f_d1, eta)
            Phi_des_dot = (np.nan, np.nan, np.nan)
            Phi = (0.0, 0.0, 0.0)
            if log:   # Euler angles of R and Rd, for the logs only (Fig. 3.14)
                Phi, Phi_des = R_to_euler(R), R_to_euler(Rd)
                for r in range(3):
                    _put3(sig, o + S_RD1 + 3 * r, Rd1[r])
                    _put3(sig, o + S_RD2 + 3 * r, Rd2[r])
                _put3(sig, o + S_OMD, Om_d)
        else:
            if not ok:
                _fail(status, FZ_NONPOSITIVE, i, F[2])
            Phi = _get3(y, b + ATT)
            Phi_dot = _get3(y, b + ATT + 3)
            F_app = applied_force(eta * T, Phi)
            a = translational_acceleration(F_app, f_ext, m, g)
            # Exact rate of the command, F' = -Gamma (x'' - v^d') + f^d', with x'' of the model:
            # a filtered or zero desired-angle rate destabilizes the stiff contact modes.
            F1 = commanded_force(Gamma, a, v_d1, f_d1, 0.0, g)
            if p.law == LAW_ATTITUDE:
                F1 = _attitude_command_rate(p, i, sig, y, v, a, v_d1, Gamma, f_d1)
            if hooks:
                _, F1, _ = dist.saturate(F_raw, F1, D)   # the rate of the saturated command
            phi_d1, theta_d1 = attitude_rates(F, F1, cpsi, spsi)
            Phi_des_dot = (phi_d1, theta_d1, 0.0)
            J = _at3(A, i, P_J)
            tau = pd_torque(p.pd_form, Phi, Phi_dot, Phi_des, Phi_des_dot, J, _at3(A, i, P_K),
                            _at3(A, i, P_KP), _at3(A, i, P_KD), p.pd_length)
            tau_body = tau
            if p.contact_torque != TORQUE_NONE:   # tau_{i,f} of (5.14)
                R_i, rho_i = euler_rot(Phi), _at3(A, i, P_RHO)
                tau_f = contact_torque_body(R_i, rho_i, f)
                if p.contact_torque == TORQUE_CANCELLED:   # M_i = M_bar_i - tau_{i,f}, f_i measured
                    tau = v3.sub(tau, contact_torque_body(R_i, rho_i,
                                                          sense.measured(t, D, n, i, 3, f)))
                tau_body = v3.add(tau, tau_f)
            _put3(dydt, b + ATT, Phi_dot)
            _put3(dydt, b + ATT + 3, euler_attitude_acceleration(Phi_dot, tau_body, J))
            if gimbal_margin(Phi[1]) < 1e-3:
                _fail(status, GIMBAL_LOCK, i, Phi[1])
        _put3(dydt, b + X, v)
        _put3(dydt, b + V, a)
        dydt[b + MHAT] = dM
        speed = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if not speed <= p.max_speed:
            _fail(status, BOUND if speed > p.max_speed else NONFINITE, i, speed)
        if log:
            _put3(sig, o + S_X, _get3(y, b + X))
            _put3(sig, o + S_V, v)
            _put3(sig, o + S_FD, f_d)
            _put3(sig, o + S_FD1, f_d1)
            _put3(sig, o + S_FC, F)
            _put3(sig, o + S_FC1, F1)
            _put3(sig, o + S_FA, F_app)
            sig[o + S_T] = np.sqrt(F_app[0] ** 2 + F_app[1] ** 2 + F_app[2] ** 2)
            _put3(sig, o + S_ACC, a)
            _put3(sig, o + S_EUL, Phi)
            _put3(sig, o + S_EULD, Phi_des)
            _put3(sig, o + S_EULD1, Phi_des_dot)
            _put3(sig, o + S_TAU, tau)
            sig[o + S_MH] = y[b + MHAT]
            sig[o + S_MH1] = dM
            for j in range(3):
                sig[o + S_XI + j] = v[j] - v_d[j]
                sig[o + S_EULE + j] = Phi_des[j] - Phi[j]
                sig[o + S_FE + j] = f[j] - f_d[j]
            if p.attitude != ATT_GEOMETRIC:
                R, Rd = euler_rot(Phi), euler_rot(Phi_des)
                for j in range(9):
                    sig[o + S_RD1 + j] = np.nan
                    sig[o + S_RD2 + j] = np.nan
                _put3(sig, o + S_OMD, (np.nan, np.nan, np.nan))
            for r in range(3):
                _put3(sig, o + S_R + 3 * r, R[r])
                _put3(sig, o + S_RD + 3 * r, Rd[r])
            sig[o + S_PSI] = psi_thesis(R, Rd)
            if p.law == LAW_ATTITUDE:
                z_d = contact.deformation(p.contact_kind, A[i, P_CB], A[i, P_CP], f_d)
                _put3(sig, o + S_ZT, v3.sub(z_d, _get3(sig, o + S_Z)))
                _put3(sig, o + S_XIF, attitude_force(_mat3(A, i, P_KF), Gamma, v, v_d, f,
                                                     f, f_d, f_d, m, g)[1])
            if not rigid:   # the rigid payload's f_i' (with Omega_c x R_c r_i) is in already
                K = contact.stiffness(p.contact_kind, A[i, P_CB], A[i, P_CP], _get3(sig, o + S_Z))
                f_rate = v3.scale(dist.attached(t, D, i), v3.mv(K, v3.sub(v, v_c)))
                _put3(sig, o + S_F1, f_rate)
            _put3(sig, o + S_FM, sense.measured(t, D, n, i, 3, f))
            _put3(sig, o + S_DRAG, v3.sub(f, f_ext))
            sig[o + S_SAT] = sat
            if not p.n_extra:
                _put3(sig, o + S_FRE, (np.nan, np.nan, np.nan))

    _point_payload(y, p, dydt, sig, log, s, (fs0, fs1, fs2), w, hooks)
    if log and rigid:   # (3.13), (4.12) are about a point-mass payload
        sig[tb + G_V1] = sig[tb + G_V2] = np.nan


@njit(cache=True, error_model="numpy")
def project(y, p):
    """Put every integrated rotation back on SO(3) after an integrator step, and the payload
    quaternion back on the unit sphere.

    One Newton-Schulz step of the polar decomposition, R <- R (3 I - R^T R) / 2, which is the
    nearest rotation to second order in the drift E = R^T R - I (RK4 leaves E ~ 1e-7 per
    violent transient at 2 ms; after the step it is ~1e-14).
    """
    if p.payload == PAYLOAD_RIGID:   # back to a unit quaternion (RK4 drifts ~1e-9 per step)
        k = p.n * p.na + Q
        nq = np.sqrt(y[k] ** 2 + y[k + 1] ** 2 + y[k + 2] ** 2 + y[k + 3] ** 2)
        for j in range(4):
            y[k + j] /= nq
    if p.attitude != ATT_GEOMETRIC:
        return
    for i in range(p.n):
        b = i * p.na + ATT
        R = (_get3(y, b), _get3(y, b + 3), _get3(y, b + 6))
        E = v3.mtm(R, R)
        C = ((1.5 - 0.5 * E[0][0], -0.5 * E[0][1], -0.5 * E[0][2]),
             (-0.5 * E[1][0], 1.5 - 0.5 * E[1][1], -0.5 * E[1][2]),
             (-0.5 * E[2][0], -0.5 * E[2][1], 1.5 - 0.5 * E[2][2]))
        RC = v3.mm(R, C)
        for r in range(3):
            _put3(y, b + 3 * r, RC[r])


@njit(cache=True, error_model="numpy")
def lyapunov(y, p, sig, s):
    """Lyapunov functions along the run: V of (3.13) (= V_1 of (4.7), (4.27)) and V_2.

    V is taken about the true setpoint f_i^d = squeeze_i + s(t) M_c g / N e3; V_2 is (4.12)
    with Lambda_i = g / gamma_i, and (4.34) for the consensus law, about M_c / N.
    """
    n, na, g = p.n, p.na, p.g
    pay = n * na
    share = p.M_c / n
    vd = _get3(sig, n * NS_AGENT + G_VD)
    kinematic = p.plant == PLANT_AM_KINEMATIC   # agents without kinetic energy of their own
    mhat = AM_MHAT if kinematic else MHAT
    V1 = 0.0
    for i in range(n):
        o = i * NS_AGENT
        z = _get3(sig, o + S_Z)
        f_true = (sig[o + S_SQ], sig[o + S_SQ + 1], sig[o + S_SQ + 2] + s * share * g)
        kind, b, q = p.contact_kind, p.agent[i, P_CB], p.agent[i, P_CP]
        z_d = contact.deformation(kind, b, q, f_true)
        V1 += contact.potential(kind, b, q, z) - contact.potential(kind, b, q, z_d)
        for j in range(3):
            V1 -= f_true[j] * (z[j] - z_d[j])
            if not kinematic:
                V1 += 0.5 * p.agent[i, P_M] * (y[i * na + V + j] - vd[j]) ** 2
    for j in range(3):
        V1 += 0.5 * p.M_c * (y[pay + 3 + j] - vd[j]) ** 2
    V2 = 0.0
    if p.law == LAW_ADAPTIVE:
        for i in range(n):
            V2 += 0.5 * g * (y[i * na + mhat] - share) ** 2 / p.agent[i, P_GAIN]
    return V1, V2
