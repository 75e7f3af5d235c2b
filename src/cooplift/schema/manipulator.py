"""``[manipulator]``: aerial manipulators at the kinematic or the dynamic level (Ch. 6)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal, Union

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..models import manipulator_params as am_model
from .base import Pos, Vec3, _Model

if TYPE_CHECKING:   # only an annotation: team imports nothing of this module
    from .team import Agent

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_COLUMNS = {"phi": 3, "eta1": 6, "eta2": 7}   # q-index of the third coordinate of (6.53)


class DynamicLevel(_Model):
    """``[manipulator.dynamic]``: the full dynamics (6.41) under rotor forces and joint
    torques, and the inner loop that tracks the kinematic law's references
    (control/manipulator_dynamic.py, models/arm_dynamics.py).

    Actuators assumed: rotors push only, up to ``rotor_thrust_limit`` each; joint servos are
    ideal torque sources up to ``torque_limit`` (the default is the HS-77BB of Ch. 7, 5.5 kg cm
    at 6 V) over the travel ``joint_limits`` (default +/- 90 deg, the HS-77BB's as
    hardware/protocol.py assumes). The controller's model has its link masses scaled by
    ``1 + mass_error`` and its contact-force feed-forward by ``1 + payload_error``.
    """

    bandwidth: Pos = 3.0              # w_n of the position/velocity loops (rad/s)
    attitude_bandwidth: Pos = 12.0    # w_a of the roll/pitch loop (rad/s)
    yaw_bandwidth: Pos = 5.0          # w_y of the yaw loop (rad/s)
    joint_bandwidth: Pos = 40.0       # w_j of the joint loops (rad/s)
    max_tilt: Annotated[float, Field(gt=0, lt=np.pi / 2)] = 0.3   # on phi_d, theta_d (rad)
    damping: Pos = 1.0                # zeta of both
    rotor_thrust_limit: Pos = 60.0    # per rotor (N)
    torque_limit: Pos = 5.5 * 9.80665 / 100.0   # per joint (N m), HS-77BB at 6 V
    joint_limits: Annotated[list[Annotated[list[float], Field(min_length=2, max_length=2)]],
                            Field(min_length=2, max_length=2)] = [[-np.pi / 2, np.pi / 2],
                                                                  [-np.pi / 2, np.pi / 2]]
    mass_error: Annotated[float, Field(gt=-1.0)] = 0.0
    payload_error: Annotated[float, Field(gt=-1.0)] = 0.0

    @field_validator("joint_limits")
    @classmethod
    def _ordered(cls, v):
        for j, (lo, hi) in enumerate(v):
            if not lo < hi:
                raise ValueError(f"joint {j + 1}: [{lo}, {hi}] must have lower < upper (rad)")
        return v


class Manipulator(_Model):
    """The agents are aerial manipulators (Ch. 6), quadrotors with a two-link arm whose end
    effector touches the payload, driven at the kinematic level (6.52)-(6.54): the attitude and
    force blocks of the scenario do not apply; ``agents[].q0`` gives each initial configuration.

    ``joint_axes``: "x,x" (6.1.1), "x,y" (6.4.1), "-x,-x" (the axes that make 6.4.2's printed
    q(0) touch the payload), any two of x, y, z with an optional sign, or two unit vectors
    (a_1 in the body frame, a_2 in the link-1 frame). ``q0_order``: "thesis" reads q0 as (6.1)
    prints it, [x, y, z, psi, theta, phi, eta_1, eta_2]; "project" as [x, y, z, phi, theta, psi,
    eta_1, eta_2]. ``redundancy``: the coordinate the partial inverse moves besides x_c and y_c
    (the thesis: the roll phi).
    """

    quadrotor_mass: Pos = 5.0                       # m_b (kg), 6.4.1
    quadrotor_inertia: Annotated[list[Pos], Field(min_length=3, max_length=3)] = [
        0.0820, 0.0845, 0.1377]                     # (kg m^2), not given in Ch. 6
    link_masses: Annotated[list[Pos], Field(min_length=2, max_length=2)] = [0.5, 0.5]
    link_lengths: Annotated[list[Pos], Field(min_length=2, max_length=2)] = [0.2, 0.2]
    joint_axes: Annotated[list[Vec3], Field(min_length=2, max_length=2)] = "x,x"
    joint_offset: Vec3 = [0.0, 0.0, 0.0]            # P_c1: joint 1 in the body frame (m)
    gain: Pos = 0.1                                 # K_i of (6.52) (m/(N s))
    q0_order: Literal["thesis", "project"] = "thesis"
    # "joints": x_c, eta_1 and eta_2 move, the base carried along at v^d (the arm takes the rest)
    redundancy: Literal["phi", "eta1", "eta2", "joints"] = "phi"
    singular_threshold: Pos = am_model.SINGULAR_THRESHOLD   # on sigma_min of (6.53) (m/rad)
    # "kinematic": q_i' commanded (6.52)-(6.54), as the thesis; "dynamic": the Euler-Lagrange
    # model (6.41) driven by rotor forces and joint torques ([manipulator.dynamic])
    level: Literal["kinematic", "dynamic"] = "kinematic"
    dynamic: DynamicLevel = DynamicLevel()

    @field_validator("joint_axes", mode="before",
                     json_schema_input_type=Union[str, list[list[float]]])
    @classmethod
    def _axes(cls, v):
        """A name such as "x,-y" becomes two unit vectors; vectors pass on to the schema."""
        if not isinstance(v, str):
            return v
        names = [a.strip() for a in v.split(",")]
        if len(names) != 2:
            raise ValueError(f"'{v}' must name two axes, e.g. \"x,x\", \"x,y\" or \"-x,-x\"")
        axes = []
        for a in names:
            sign, key = (-1.0, a[1:]) if a.startswith("-") else (1.0, a.lstrip("+"))
            if key not in _AXES:
                raise ValueError(f"unknown axis '{a}' (use x, y, z with an optional sign, or "
                                 "two unit vectors)")
            axes.append([sign * c + 0.0 for c in _AXES[key]])
        return axes

    @model_validator(mode="after")
    def _physical(self):
        self.params(9.81)   # the model's own checks: unit axes, no joint along its link, ...
        if self.level == "dynamic" and self.redundancy == "phi":
            raise ValueError("manipulator.redundancy: at the dynamic level the base's roll and "
                             "pitch move its translation; the partial inverse (6.53) moves a "
                             "joint: use 'eta1', 'eta2' or 'joints'")
        return self

    def params(self, g: float) -> am_model.ManipulatorParams:
        return am_model.ManipulatorParams(
            m_b=self.quadrotor_mass, I_b=tuple(self.quadrotor_inertia),
            m_links=tuple(self.link_masses), l_links=tuple(self.link_lengths),
            joint_axes=tuple(map(tuple, self.joint_axes)), p_c1=tuple(self.joint_offset), g=g)

    def q0(self, agent: "Agent") -> np.ndarray:
        """Agent's initial q in the project's order."""
        if self.q0_order == "thesis":
            return am_model.q_from_thesis_order(agent.q0)
        return np.array(agent.q0, dtype=float)
