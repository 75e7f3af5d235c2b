"""The signal registry: every logged quantity of a run, with its unit and size.

A run logs one row of signals per output time: per-agent blocks, then the team block. Plots,
exports, the report and the batch metrics read signals by name through this registry; the
offsets the compiled code uses are derived from it. The same buffer is the workspace of one
closed-loop evaluation: the plant's outputs (contact forces, the payload's accelerations) and
the controller's intermediates (setpoints, commands) pass through it, so nothing allocates.
"""

from __future__ import annotations

import functools
from typing import NamedTuple


class Signal(NamedTuple):
    name: str
    unit: str
    size: int
    description: str


#: Per-agent signals, in buffer order.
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
    Signal("q_rate", "m/s, rad/s", 8, "q_i': from the partial inverse (6.54) at the kinematic "
           "level, the state q_i' on the full dynamics (6.41)"),
    Signal("joint_angles", "rad", 2, "arm joint angles eta_1, eta_2"),
    Signal("arm_points", "m", 9, "joint 1, joint 2 and end effector, inertial (rows of 3)"),
    Signal("sigma_min", "m/rad", 1, "smallest singular value of the partial Jacobian (6.53)"),
    Signal("J_column", "m/rad", 3, "the column of J_t (6.19) the partial inverse (6.53) moves"),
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
    Signal("b3", "1", 3, "thrust direction R_i e3 (2.9): the body z axis"),
    Signal("cos_tilt", "1", 2, "cos phi_i and cos theta_i (Euler angles): b3_z is their product"),
    # cables (models/cable.py); NaN without cables
    Signal("tension", "N", 1, "cable tension T_i = max(0, k_c (|d_i| - L_i) + c_c |d_i|')"),
    Signal("taut", "1", 1, "1 while cable i is taut (|d_i| > L_i, T_i > 0), else 0"),
    Signal("cable_length", "m", 1, "distance |d_i| from agent i to its attachment point"),
    # aerial manipulators on their full dynamics (control/manipulator_dynamic.py); NaN otherwise
    Signal("rotor_forces", "N", 4, "rotor forces f_1..f_4 applied, after the rotor limit (6.45)"),
    Signal("joint_torques", "N m", 2, "joint torques applied, after the servo limit (6.41)"),
    # rotors ([agent.rotors], models/rotors.py); NaN without
    Signal("rotor_speed", "rad/s", 4, "rotor speeds omega_1..omega_4 (states)"),
    Signal("rotor_cmd", "rad/s", 4, "the mixer's rotor-speed commands (rotors.mix)"),
    Signal("wrench_cmd", "N, N m", 4, "thrust and body moment the attitude loop commands, "
           "[T, M_x, M_y, M_z]"),
    Signal("wrench", "N, N m", 4, "thrust (body z force) and body moment the rotors give, "
           "[T, M_x, M_y, M_z], drag included with aero"),
    Signal("rotor_sat", "1", 1, "the mixer's saturation code: 0 none, 1 yaw, 2 roll and "
           "pitch, 3 thrust (rotors.SAT_*)"),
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
    Signal("floor_force", "N", 3, "the floor's force on the payload (cables with a floor)"),
    Signal("x_d", "m", 9, "payload position reference x^d and its two time derivatives "
           "(rows of 3; waypoints)"),
)

AGENT_NAMES = frozenset(s.name for s in AGENT_SIGNALS)
_names = [s.name for s in AGENT_SIGNALS + TEAM_SIGNALS]
assert len(set(_names)) == len(_names), "signal names must be unique: traj[name] reads them"
NAMES = frozenset(_names)


def offsets(items):
    """Offsets of consecutive (name, size) blocks, and the total size."""
    out, k = {}, 0
    for name, size in items:
        out[name] = k
        k += size
    return out, k


AGENT_OFFSET, NS_AGENT = offsets((s.name, s.size) for s in AGENT_SIGNALS)
TEAM_OFFSET, NS_TEAM = offsets((s.name, s.size) for s in TEAM_SIGNALS)


def width(n: int) -> int:
    """Length of one signal row of an n-agent team."""
    return n * NS_AGENT + NS_TEAM


def column(col: int, n: int) -> tuple:
    """(agent from 0, or None for the team, signal name) of column ``col`` of a signal row."""
    agent, offset, table, items = col // NS_AGENT, col % NS_AGENT, AGENT_OFFSET, AGENT_SIGNALS
    if col >= n * NS_AGENT:
        agent, offset, table, items = None, col - n * NS_AGENT, TEAM_OFFSET, TEAM_SIGNALS
    return agent, next(s.name for s in items if table[s.name] <= offset < table[s.name] + s.size)


@functools.lru_cache(maxsize=64)
def column_ids(n: int):
    """For each column of a signal row of n agents, the index of its signal (agent by agent,
    then the team's), as an int array."""
    import numpy as np  # noqa: PLC0415 (the registry itself needs no numpy)

    ids = np.empty(width(n), dtype=np.int64)
    for col in range(ids.size):
        agent, name = column(col, n)
        ids[col] = _names.index(name) + (0 if agent is None else agent * len(_names))
    return ids


def info(name: str) -> Signal:
    """The registry entry (unit, size, description) of a signal."""
    for sig in AGENT_SIGNALS + TEAM_SIGNALS:
        if sig.name == name:
            return sig
    raise KeyError(name)


# Offsets for the compiled code (numba freezes module-level ints as constants).
S_X, S_V, S_Z, S_F, S_FD, S_FD1, S_FC, S_FC1, S_FA, S_T, S_ACC = (
    AGENT_OFFSET[k] for k in ("x", "v", "z", "f", "f_d", "f_d_rate", "F_cmd", "F_cmd_rate", "F",
                              "thrust", "acc"))
S_EUL, S_EULD, S_EULD1, S_EULE, S_TAU, S_MH, S_MH1, S_XI, S_FE, S_PSI, S_SQ = (
    AGENT_OFFSET[k] for k in ("euler", "euler_des", "euler_des_rate", "euler_error", "torque",
                              "M_hat", "M_hat_rate", "xi", "f_error", "psi_att", "squeeze"))
S_R, S_RD, S_RD1, S_RD2, S_OMD = (
    AGENT_OFFSET[k] for k in ("R", "R_des", "R_des_rate", "R_des_accel", "Omega_des"))
S_Q, S_QD, S_JA, S_ARM, S_SIG, S_JC = (
    AGENT_OFFSET[k] for k in ("q", "q_rate", "joint_angles", "arm_points", "sigma_min",
                              "J_column"))
S_F1, S_FD2, S_ZT, S_XIF = (AGENT_OFFSET[k] for k in ("f_rate", "f_d_accel", "z_tilde", "xi_f"))
S_VM, S_FM, S_FRE, S_DRAG, S_SAT, S_B3, S_CT = (
    AGENT_OFFSET[k] for k in ("v_meas", "f_meas", "f_rate_est", "drag", "saturated", "b3",
                              "cos_tilt"))
G_T, G_VD, G_SH, G_XC, G_VC, G_AC, G_FS, G_V1, G_V2 = (
    TEAM_OFFSET[k] for k in ("t_ref", "v_d", "shape", "x_c", "v_c", "acc_c", "f_sum", "V", "V2"))
G_Q, G_QVE, G_OMC, G_OMC1, G_XIC = (
    TEAM_OFFSET[k] for k in ("q_c", "q_v_e", "Omega_c", "Omega_c_rate", "xi_c"))
G_WIND, G_DRAGC = TEAM_OFFSET["wind"], TEAM_OFFSET["drag_c"]
S_TEN, S_TAUT, S_CL = (AGENT_OFFSET[k] for k in ("tension", "taut", "cable_length"))
G_FLOOR, G_XD = TEAM_OFFSET["floor_force"], TEAM_OFFSET["x_d"]
S_ROT, S_TJ = AGENT_OFFSET["rotor_forces"], AGENT_OFFSET["joint_torques"]
S_RSPD, S_RCMD, S_WCMD, S_WR, S_RSAT = (
    AGENT_OFFSET[k] for k in ("rotor_speed", "rotor_cmd", "wrench_cmd", "wrench", "rotor_sat"))
