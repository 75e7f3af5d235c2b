"""The team: ``[payload]``, ``[contact]``, ``[attitude]``, ``[agent]`` (with ``[agent.rotors]``)
and ``[[agents]]``."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, field_validator, model_validator

from .base import (
    REFERENCE_INPUT,
    NonNeg,
    Pos,
    Reference,
    Vec3,
    _gain_matrix,
    _length,
    _matrix3,
    _Model,
    _terms,
)


class Payload(_Model):
    mass: Pos = 1.5
    radius: Pos = 0.15
    position: Vec3 = [0.0, 0.0, 0.0]
    velocity: Vec3 = [0.0, 0.0, 0.0]
    # rigid body (Ch. 5): inertia I_c about the centre of mass in the payload frame (kg m^2),
    # initial attitude q = [q0, qv] (5.1) and inertial angular velocity Omega_c (rad/s)
    kind: Literal["point", "rigid"] = "point"
    inertia: Optional[list] = None
    attitude: Annotated[list[float], Field(min_length=4, max_length=4)] = [1.0, 0.0, 0.0, 0.0]
    angular_velocity: Vec3 = [0.0, 0.0, 0.0]
    preload: bool = False   # agents start where their contact forces equal f_i^d(0)

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, v):
        if v is None:
            return v
        I_c = _matrix3(v, "I_c, (5.9)")
        m = np.linalg.eigvalsh(I_c)
        if m[0] + m[1] < m[2] * (1 - 1e-9):
            raise ValueError("principal moments violate the triangle inequality I1 + I2 >= I3 "
                             "(no rigid body has this inertia)")
        return I_c.tolist()

    @field_validator("attitude")
    @classmethod
    def _unit(cls, v):
        if abs(_length(v) - 1.0) > 1e-6:
            raise ValueError(f"must be a unit quaternion [q0, qv] (5.1), |q| = {_length(v):.6g}")
        return (np.array(v) / _length(v)).tolist()

    @model_validator(mode="after")
    def _rigid(self):
        if self.kind == "rigid" and self.inertia is None:
            raise ValueError("inertia is required for kind = 'rigid' (I_c of (5.9))")
        return self


class Contact(_Model):
    law: Literal["linear", "cubic", "power", "none"] = "linear"   # none: no contact force
    stiffness: Pos = 2.5e4          # b of f = b |z|^(p-1) z; k of (3.17) (N/m)
    exponent: Optional[Annotated[float, Field(ge=1)]] = None   # p, for law = "power"

    @model_validator(mode="after")
    def _exponent(self):
        if self.law == "power" and self.exponent is None:
            raise ValueError("exponent is required for law = 'power'")
        if self.law != "power" and self.exponent is not None:
            raise ValueError(f"exponent is fixed by law = '{self.law}'")
        return self


class Attitude(_Model):
    loop: Literal["pd", "ideal", "geometric"] = "pd"
    # PD Euler-angle law (2.16)
    form: Literal["corrected", "printed"] = "corrected"
    length: Pos = 0.1               # L of (2.16), not given by the thesis (m)
    K: Vec3 = [21.93, 21.93, 18.0]  # Table 3.1
    Kp: Vec3 = [4.65, 4.65, 3.76]
    Kd: Vec3 = [0.19, 0.19, 0.15]
    yaw: float = 0.0                # psi_des (rad)
    # geometric SE(3) law (2.19)-(2.50), gains of 3.2.3
    k_R: Pos = 1.5
    k_Omega: Pos = 1.0
    epsilon: Pos = 1.0
    thrust: Literal["norm", "projection"] = "norm"   # T = |F| (2.20) or F . R e3 (2.6.1)
    thrust_clip: bool = False       # T >= 0: rotors cannot pull
    heading_rate: float = 0.0       # b1d = [cos(w t), sin(w t), 0]; (2.33) has w = pi rad/s
    feedforward: Literal["exact", "zero"] = "exact"  # Omega_d, Omega_d' of (2.29), (2.31)
    # contact torque (5.14): the contact acts at rho_i of the body frame (m, from the centre of
    # mass; zero: no torque), cancelled by M_i = M_bar_i - tau_{i,f} when f_i is measured
    contact_offset: Vec3 = [0.0, 0.0, 0.0]
    cancel_contact_torque: bool = True
    # Quadcopters start at the attitude their force law asks for at t = 0, at rest (5.5.1), or
    # (false) at agents[].euler. Unset: true for control.law = "attitude" (Ch. 5: started
    # level, 5.5.3-a's PD transient tips the payload over, |q_v^e| = 0.98), false otherwise
    # (Ch. 3-4 start level); assembly.starts_at_desired resolves it.
    start_at_desired: Optional[bool] = None


class Rotors(_Model):
    """``[agent.rotors]``: every agent flies on four rotors (models/rotors.py, docs/vehicles.md)
    of the named vehicle set (vehicles.py), with fields replaced: the attitude loop's thrust
    and moment are mixed into rotor-speed commands, the motors lag them, and the rotor speeds'
    force and moment drive the agent. ``aero``: rotor drag, flapping and frame drag in the
    airspeed (the wind's too). The agents keep the scenario's mass and inertia (agent.mass,
    agents[].mass); the set gives rotors, motors and drag coefficients. The checks are the
    vehicle set's (vehicles.Vehicle), left unset here so that the set reports them."""

    vehicle: Literal["thesis", "crazyflie"] = "thesis"
    layout: Optional[Literal["x", "+"]] = None   # unset: the set's (both X quads)
    arm: Optional[float] = None         # hub distance from the centre of mass (m)
    k_eta: Optional[float] = None       # thrust coefficient (N/(rad/s)^2)
    k_m: Optional[float] = None         # drag-torque coefficient (N m/(rad/s)^2)
    tau_m: Optional[float] = None       # motor time constant (s)
    omega_min: Optional[float] = None   # rotor speed limits (rad/s)
    omega_max: Optional[float] = None
    aero: bool = False
    # the thrust in the attitude loops' exact feed-forward acceleration: the commanded one, or
    # the one the rotor speeds give (read from speed-reporting ESCs), which stays right when
    # the motors lag a noisy command (docs/vehicles.md, "Rotors and sensors together")
    feedforward: Literal["command", "speeds"] = "command"
    # a thrust loop on the reported rotor speeds: the integral gain (1/s) of the trim that
    # makes the speeds' mean thrust the commanded one (plant.rotor_layer); unset: none; 0: its
    # state kept at zero, the bits of none (a sweep over the gain compiles one kernel)
    thrust_trim: Optional[NonNeg] = None

    @model_validator(mode="after")
    def _valid(self):
        try:
            self.vehicle_set()
        except ValueError as e:   # "vehicle 'thesis': tau_m must be > 0": name the field
            name, _, rule = str(e).partition(": ")
            field, _, rest = rule.partition(" ")
            if field in type(self).model_fields:
                raise ValueError(f"{field}: {rest} ({name})") from None
            raise
        return self

    def vehicle_set(self):
        """The vehicle (vehicles.Vehicle) of the named set with this block's fields."""
        from .. import vehicles  # noqa: PLC0415 (only when used)
        from ..models import rotor_layout as rot  # noqa: PLC0415

        base = vehicles.VEHICLES[self.vehicle]
        changes = {k: getattr(self, k) for k in ("k_eta", "k_m", "tau_m", "omega_min",
                                                 "omega_max") if getattr(self, k) is not None}
        if self.arm is not None and not self.arm > 0.0:
            raise ValueError(f"arm: must be > 0, got {self.arm}")
        if self.layout is not None or self.arm is not None:
            arm = self.arm if self.arm is not None else float(np.linalg.norm(base.arms[0]))
            layout = rot.plus_layout if self.layout == "+" else rot.x_layout
            changes["arms"], changes["directions"] = layout(arm)
        return vehicles.vehicle(self.vehicle, **changes)


class AgentDefaults(_Model):
    mass: Pos = 0.75
    inertia: Annotated[list[Pos], Field(min_length=3, max_length=3)] = [0.0820, 0.0845, 0.1377]
    rotors: Optional[Rotors] = None


class Agent(_Model):
    mass: Optional[Pos] = None
    inertia: Optional[Annotated[list[Pos], Field(min_length=3, max_length=3)]] = None
    attachment: Vec3                              # r_i (m)
    squeeze: Annotated[Reference, Field(default_factory=list)]
    # this agent's own gains, in place of the team's control.Gamma, control.K,
    # control.estimation.gain and consensus_gain
    Gamma: Optional[list] = None
    K: Optional[list] = None
    estimation_gain: Optional[Pos] = None
    consensus_gain: Optional[Pos] = None
    # known-mass law: this agent's lift f_z^d = s(t) lift (N) in place of the equal share
    # M_c g / N of (3.2); every agent's or none, summing to M_c g
    lift: Optional[Pos] = None
    mass_estimate: Annotated[float, Field(ge=0)] = 0.0   # M_hat_i(0) (kg)
    euler: Vec3 = [0.0, 0.0, 0.0]                 # initial (phi, theta, psi) (rad)
    q0: Optional[Annotated[list[float], Field(min_length=8, max_length=8)]] = None  # Ch. 6
    # with [cable]: the rest length L_i of this agent's cable (m; unset: cable.length) and
    # where the agent starts (unset: L_i straight above its attachment point, just taut)
    cable_length: Optional[Pos] = None
    position: Optional[Vec3] = None

    _refs = field_validator("squeeze", mode="before",
                            json_schema_input_type=REFERENCE_INPUT)(lambda v: _terms(v))

    _gamma = field_validator("Gamma")(_gain_matrix("Gamma_i = Gamma_i^T > 0, (3.1)"))
    _gain = field_validator("K")(_gain_matrix("K_i = K_i^T > 0, (5.19)"))

    @field_validator("attachment")
    @classmethod
    def _nonzero(cls, v):
        if _length(v) == 0:
            raise ValueError("must not have zero length (a_i = x_c + r_i, (2.1))")
        return v
