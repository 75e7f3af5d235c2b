"""The dynamic-level aerial manipulator at rest, in plain numpy: what the scenario schema checks
before a run (actuators that cannot hold the team at hover are refused) without compiling the
model. models/arm_dynamics.py has the compiled plant; its ``static_inputs`` is the reference
the tests hold these to."""

from __future__ import annotations

import numpy as np

from ._manipulator_generated import PARAM_NAMES, gravity_vector_generated
from .manipulator_params import ManipulatorParams

_M_B, _M_1, _M_2, _G = (PARAM_NAMES.index(name) for name in ("m_b", "m_1", "m_2", "g"))


def weight(params: ManipulatorParams) -> float:
    """Weight of one aerial manipulator, (m_b + m_1 + m_2) g [N]."""
    return (params.m_b + sum(params.m_links)) * params.g


def hover_joint_torques(q, params: ManipulatorParams, pull: float) -> np.ndarray:
    """Joint torques [N m] that hold the configuration q at rest under a vertical force ``pull``
    [N] on the end effector: the joint rows of Xi f_u = G(q) + J_a^T f (6.41), (6.45) with
    q' = q'' = 0 and f = (0, 0, pull), which the joint torques balance alone (tau_j enters
    only row 6 + j of Xi, the rotor forces none of them).

    J_a^T f = pull dz/dq of the end effector. Each link's centre of mass sits at its middle,
    so z_ee = 2 z_2 - 2 z_1 + z_o1 (z_o1, joint 1, fixed to the body, does not move with the
    joints), and the gradient dz_j/dq of link j's centre of mass is the gravity vector (6.44)
    of that link alone with unit mass and unit g.
    """
    P = params.to_array()
    q = np.asarray(q, dtype=float)

    def link_height_gradient(link):
        unit = P.copy()
        unit[[_M_B, _M_1, _M_2]] = 0.0
        unit[link], unit[_G] = 1.0, 1.0
        return gravity_vector_generated(q, unit)[6:8]

    dz_ee = 2.0 * (link_height_gradient(_M_2) - link_height_gradient(_M_1))
    return gravity_vector_generated(q, P)[6:8] + pull * dz_ee
