"""The state and input registries: what each model integrates and what each plant takes in.

The state vector of a run is one flat float64 array in three parts, each a sequence of named
blocks from the registry below:

    plant       agent 1 .. agent N (each: ``AGENT_BLOCKS[model]``), then the payload
    controller  agent 1 .. agent N (each: the law's states, e.g. the mass estimate)

and the plant's input ``u`` is, per agent, ``INPUT_BLOCKS[model]``. :class:`Layout` derives
every offset from the blocks a scenario uses; the compiled code's constant offsets (``X``,
``V``, ``ATT``, ...) are derived from the same tuples, so no offset is written by hand.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .signals import offsets


class Block(NamedTuple):
    name: str
    size: int
    unit: str
    description: str


TRANSLATION = (Block("x", 3, "m", "position x_i of the agent (its contact point)"),
               Block("v", 3, "m/s", "velocity x_i'"))
EULER = (Block("Phi", 3, "rad", "ZYX Euler angles (phi, theta, psi) (2.11)"),
         Block("Phi_rate", 3, "rad/s", "their rates Phi_i' (2.14)"))
ROTATION = (Block("R", 9, "1", "attitude R_i, body to inertial, row by row (2.25)"),
            Block("Omega", 3, "rad/s", "body angular velocity Omega_i (2.27)"))
ARM = (Block("q", 8, "m, rad", "aerial manipulator coordinates [x_c, y_c, z_c, phi, theta, "
                                 "psi, eta_1, eta_2] (6.1)"),)
ARM_DYNAMIC = ARM + (Block("q_dot", 8, "m/s, rad/s", "generalized velocities q_i' of the "
                                                   "Euler-Lagrange model (6.41)"),)
#: Agent models: their plant states.
AGENT_BLOCKS = {
    "ideal": TRANSLATION,                  # attitude follows the command at once
    "euler": TRANSLATION + EULER,          # Euler-angle attitude dynamics (2.14)
    "rotation": TRANSLATION + ROTATION,    # rigid-body attitude on SO(3) (2.25)-(2.27)
    "arm": ARM,                            # kinematic-level aerial manipulator (6.52)-(6.54)
    "arm_dynamic": ARM_DYNAMIC,            # aerial manipulator on its full dynamics (6.41)
}
#: Appended to a quadcopter's blocks with ``[agent.rotors]`` (models/rotors.py).
ROTOR_SPEEDS = (Block("rotor_speed", 4, "rad/s", "rotor speeds omega_1..omega_4 of the "
                      "agent's quad, lagging the mixer's commands (models/rotors.py)"),)
#: And after them with ``[agent.rotors] thrust_trim`` (plant.rotor_layer).
THRUST_TRIM = (Block("thrust_trim", 1, "N", "the thrust loop's trim, added to the collective "
                     "thrust command so that the rotor speeds deliver the commanded mean"),)
POINT = (Block("x_c", 3, "m", "payload position (2.7)"),
         Block("v_c", 3, "m/s", "payload velocity"))
RIGID = POINT + (Block("q_c", 4, "1", "payload attitude, unit quaternion [q0, qv] (5.1)"),
                 Block("Omega_c", 3, "rad/s", "payload angular velocity, inertial frame (5.3)"))
PAYLOAD_BLOCKS = {"point": POINT, "rigid": RIGID}
#: Controller states, per agent.
ESTIMATE = (Block("M_hat", 1, "kg", "payload-mass estimate M_hat_i (4.1), (4.16)"),)
LEVANT = (Block("z0", 3, "N", "Levant differentiator: estimate of f_i (sensing.py)"),
          Block("z1", 3, "N/s", "Levant differentiator: estimate of f_i'"))
REFERENCE = (Block("q_ref", 8, "m, rad", "dynamic-level reference q_i^r, the integral of the "
                   "kinematic law's q_i'^d (6.54) (control/manipulator_dynamic.py)"),)

#: Plant inputs per agent, by agent model.
INPUT_BLOCKS = {
    "ideal": (Block("F", 3, "N", "rotor force T_i R_i e3, realized at once (2.9)"),),
    "euler": (Block("T", 1, "N", "collective thrust T_i"),
              Block("tau", 3, "N m", "attitude torques (tau_phi, tau_theta, tau_psi) (2.14)")),
    "rotation": (Block("T", 1, "N", "collective thrust T_i"),
                 Block("M", 3, "N m", "body moment M_i (2.27)")),
    "arm": (Block("q_rate", 8, "m/s, rad/s", "generalized velocities q_i' (6.54)"),),
    "arm_dynamic": (Block("rotor", 4, "N", "rotor forces f_1..f_4 (6.45)"),
                    Block("joint_torque", 2, "N m", "joint torques (6.41)")),
}


def _at(blocks, name):
    return offsets((b.name, b.size) for b in blocks)[0][name]


# Constant offsets for the compiled code.
X, V = _at(TRANSLATION, "x"), _at(TRANSLATION, "v")
ATT = sum(b.size for b in TRANSLATION)          # first attitude state of an agent
XC, VC, QC, OMC = (_at(RIGID, k) for k in ("x_c", "v_c", "q_c", "Omega_c"))
AQ = _at(ARM, "q")
AQD = _at(ARM_DYNAMIC, "q_dot")
MHAT = _at(ESTIMATE, "M_hat")                   # first controller state, when estimated
T_IN, TAU_IN = _at(INPUT_BLOCKS["euler"], "T"), _at(INPUT_BLOCKS["euler"], "tau")


def _size(blocks) -> int:
    return sum(b.size for b in blocks)


class Layout:
    """Where every state of a run is: blocks per agent (plant and controller) and the
    payload's, with their offsets in the flat state vector."""

    def __init__(self, n: int, agent: str, payload: str, estimate: bool, levant: bool,
                 reference: bool = False, rotors: bool = False, trim: bool = False):
        self._spec = {"n": n, "agent": agent, "payload": payload, "estimate": estimate,
                      "levant": levant}
        if reference:
            self._spec["reference"] = True
        if rotors:
            self._spec["rotors"] = True
        if trim:
            self._spec["trim"] = True
        self.n = n
        self.agent = (AGENT_BLOCKS[agent] + (ROTOR_SPEEDS if rotors else ())
                      + (THRUST_TRIM if trim else ()))
        self.payload = PAYLOAD_BLOCKS[payload]
        self.control = ((ESTIMATE if estimate else ()) + (LEVANT if levant else ())
                        + (REFERENCE if reference else ()))
        self.inputs = INPUT_BLOCKS[agent]
        self.na, self.nc, self.nu = _size(self.agent), _size(self.control), _size(self.inputs)
        self.payload_at = n * self.na
        self.control_at = self.payload_at + _size(self.payload)
        self.size = self.control_at + n * self.nc
        self.levant_at = _size(ESTIMATE) * estimate if levant else -1
        self.reference_at = (_size(ESTIMATE) * estimate + _size(LEVANT) * levant
                             if reference else -1)

    def spec(self) -> dict:
        """The arguments that make this layout (saved with a trajectory)."""
        return dict(self._spec)

    def slices(self) -> dict:
        """Every block by name: ``{name: (base, offset, stride, size, per_agent)}``: block
        ``name`` of agent i is at ``base + i * stride + offset`` (the payload's: stride 0)."""
        out = {}
        for base, stride, blocks, per_agent in (
                (0, self.na, self.agent, True), (self.payload_at, 0, self.payload, False),
                (self.control_at, self.nc, self.control, True)):
            for b in blocks:
                out[b.name] = (base, _at(blocks, b.name), stride, b.size, per_agent)
        return out

    def index(self, name: str, agent: int | None = None) -> np.ndarray:
        """Indices in the state vector of block ``name`` (of ``agent``, from 0, for per-agent
        blocks)."""
        base, offset, stride, size, per_agent = self._slice(name)
        if per_agent and agent is None:
            raise ValueError(f"state '{name}' is per agent: give the agent")
        start = base + offset + (agent * stride if per_agent else 0)
        return np.arange(start, start + size)

    def view(self, Y: np.ndarray, name: str) -> np.ndarray:
        """Block ``name`` of states ``Y`` (..., size): (..., N, size) per agent (size 1
        dropped), (..., size) for the payload; a view, not a copy."""
        base, offset, stride, size, per_agent = self._slice(name)
        if not per_agent:
            return Y[..., base + offset:base + offset + size]
        part = Y[..., base:base + self.n * stride]
        part = part.reshape(part.shape[:-1] + (self.n, stride))[..., offset:offset + size]
        return part[..., 0] if size == 1 else part

    def labels(self) -> list[str]:
        """A name for each state, e.g. ``agent 2 v[1]`` or ``x_c[0]``."""
        out = [""] * self.size
        for name, (base, offset, stride, size, per_agent) in self.slices().items():
            for i in range(self.n if per_agent else 1):
                who = f"agent {i + 1} " if per_agent else ""
                for j in range(size):
                    out[base + i * stride + offset + j] = (f"{who}{name}[{j}]" if size > 1
                                                           else f"{who}{name}")
        return out

    def _slice(self, name):
        try:
            return self.slices()[name]
        except KeyError:
            raise KeyError(f"no state '{name}'; states: {', '.join(self.slices())}") from None
