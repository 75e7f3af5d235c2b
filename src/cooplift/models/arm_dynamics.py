"""The aerial manipulator as a plant on its full dynamics: the Euler-Lagrange model (6.41) with
the contact force on the end effector as the external generalized force, under rotor forces and
joint torques through the input map (6.45), with the actuators' limits.

State of agent i: ``q`` (8) and ``q_dot`` (8), order (6.1) as in models/manipulator.py.
Input: rotor forces f_1..f_4 [N] and joint torques tau_1, tau_2 [N m] (state.INPUT_BLOCKS).

Actuators, as assumed here (the thesis gives the servo, Ch. 7, but no dynamic-level limits):

* a rotor pushes only, 0 <= f_k <= ``rotor_max`` (first-order rotor lag neglected);
* a joint servo delivers |tau_j| <= ``torque_max`` at once (an ideal torque source; the
  HS-77BB of Ch. 7 is position-controlled and gives at most 5.5 kg cm = 0.539 N m at 6 V);
* a joint has the travel ``joint_lo[j] <= eta_j <= joint_hi[j]``; leaving it stops the run
  (status.JOINT_LIMIT) instead of modelling an end stop.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..jit import jit
from .manipulator import (N_Q, am_dynamics_ext, ee_jacobian, generalized_ee_force,
                          gravity_vector, input_matrix, kinetic_energy, potential_energy)

#: The HS-77BB's stall torque at 6 V, 5.5 kg cm (thesis Ch. 7) [N m].
HS77BB_TORQUE = 5.5 * 9.80665 / 100.0


class ArmDynamics(NamedTuple):
    """Actuator limits of the dynamic-level plant (see the module docstring)."""

    rotor_max: float      # largest force of one rotor [N]
    torque_max: float     # largest joint torque [N m]
    joint_lo: tuple       # (eta_1, eta_2) lower ends of the joints' travel [rad]
    joint_hi: tuple       # upper ends [rad]


@jit
def clip(x, lo, hi):
    return min(max(x, lo), hi)


@jit
def rates(P, i, y, b, f, u, k, rotor_max, torque_max, dydt, applied, at):
    """q' and q'' of agent i, M q'' + C q' + G = Xi f_u + J_a^T (-f) (6.41), (6.45), (6.25).

    ``y[b:b + 16]`` is (q, q'); ``f`` the contact force the end effector exerts on the payload
    (2.4), so the payload pushes back with -f; ``u[k:k + 6]`` the commanded rotor forces and
    joint torques, clipped to the limits and written to ``applied[at:at + 6]``. Writes
    ``dydt[b:b + 16]``.
    """
    q = y[b:b + N_Q]
    q_dot = y[b + N_Q:b + 2 * N_Q]
    rotor = np.empty(4)
    for j in range(4):
        rotor[j] = clip(u[k + j], 0.0, rotor_max)
        applied[at + j] = rotor[j]
    joint = np.empty(2)
    for j in range(2):
        joint[j] = clip(u[k + 4 + j], -torque_max, torque_max)
        applied[at + 4 + j] = joint[j]
    tau_ext = generalized_ee_force(q, np.array((-f[0], -f[1], -f[2])), P[i])
    q_ddot = am_dynamics_ext(q, q_dot, rotor, joint, tau_ext, P[i])
    for j in range(N_Q):
        dydt[b + j] = q_dot[j]
        dydt[b + N_Q + j] = q_ddot[j]


@jit
def ee_velocity(P, i, y, b):
    """End-effector velocity x' = J_a q' (6.24) of agent i, as a tuple."""
    v = ee_jacobian(y[b:b + N_Q], P[i]) @ y[b + N_Q:b + 2 * N_Q]
    return v[0], v[1], v[2]


def energy(q, q_dot, params) -> float:
    """Total energy K + U (6.30), (6.40) [J]: conserved with zero inputs and no contact."""
    q, q_dot = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
    return float(kinetic_energy(q, q_dot, params) + potential_energy(q, params))


def static_inputs(q, params, f_contact=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Rotor forces and joint torques that hold the configuration q at rest,
    Xi f_u = G(q) + J_a^T f (6.41) with q' = q'' = 0, by least squares (exact where the base
    is level: the rows x, y of both sides are then zero)."""
    q = np.asarray(q, dtype=float)
    rhs = gravity_vector(q, params) + ee_jacobian(q, params).T @ np.asarray(f_contact, float)
    return np.linalg.lstsq(input_matrix(q, params), rhs, rcond=None)[0]

