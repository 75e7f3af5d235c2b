"""Scenario schema (pydantic), TOML loading, validation, and assembly into compiled parameters.

A scenario file states every parameter it changes from the defaults; the defaults live here,
once. Every rejection names the field and the rule (:class:`ScenarioError`), so bad input never
reaches the compiled core.
"""

from __future__ import annotations

import copy
import json
import math
import re
import sys
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import references, system
from .control.attitude import PD_CORRECTED, PD_PRINTED
from .control.payload_attitude import (FD_RATE_EXACT, FD_RATE_ZERO, attachment_geometry,
                                       check_attachments)
from .geometry import euler_to_R, quat_to_R
from .models import contact
from .models import manipulator as am_model

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Pos = Annotated[float, Field(gt=0)]


class ScenarioError(ValueError):
    """A scenario was rejected; the message names the field and the rule, on one line."""


class ScenarioWarning(UserWarning):
    """A valid scenario that may not do what its author expects (e.g. a disconnected graph)."""


def _length(v) -> float:
    """Euclidean length of a short vector; math.hypot scales, so 1e300 entries do not overflow."""
    return math.hypot(*v)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class Term(_Model):
    """One term ``value * s(t)`` of a reference, active for ``start <= t < stop``."""

    value: Vec3
    law: Literal["const", "ramp", "decay", "sin", "cos", "linear"] = "const"
    tau: Pos = 1.0          # time constant of ramp/decay (s)
    omega: float = 0.0      # angular frequency of sin/cos (rad/s)
    phase: float = 0.0      # phase of sin/cos (rad)
    start: float = 0.0
    stop: float = float("inf")

    @model_validator(mode="after")
    def _window(self):
        if not self.stop > self.start:
            raise ValueError("stop must be greater than start")
        return self

    def row(self) -> list[float]:
        a, b = (self.tau, 0.0) if self.law in ("ramp", "decay") else (self.omega, self.phase)
        return [references.LAW_NAMES[self.law], self.start, self.stop, a, b, *self.value]


def _terms(v):
    """A reference is a list of terms; a bare vector is a constant, a bare term a list of one."""
    if isinstance(v, dict):
        return [v]
    if isinstance(v, (list, tuple)) and len(v) == 3 and all(isinstance(c, (int, float)) for c in v):
        return [{"value": list(v)}]
    return v


Reference = list[Term]


def reference_table(targets) -> np.ndarray:
    """One table of every term of ``[(offset, terms), ...]`` for references.evaluate_into,
    sorted by law so that shared laws are evaluated once; a reference without terms gets a
    zero row so that its block is still written."""
    rows = []
    for offset, terms in targets:
        zero = [references.CONST, 0.0, np.inf, 0.0, 0.0, 0.0, 0.0, 0.0]
        rows += [t.row() + [offset] for t in terms] or [zero + [offset]]
    rows.sort(key=lambda r: (r[0], r[1], r[3], r[4]))
    return np.array(rows, dtype=float)


MAX_STEPS = 1e9   # integrator steps of one run (about 40 min of RK4 for three agents)
MAX_ROWS = 1e6    # logged rows of one run (a few GB of signals for six agents)


class Simulation(_Model):
    t_final: Pos = 20.0
    dt: Pos = 0.002                 # step of rk4 and rk8, first step of dopri5 (s)
    output_dt: Pos = 0.01           # logging interval (s)
    # fixed-step RK4 or RK8 (integrate.TABLEAUX), or adaptive Dormand-Prince 5(4) at rtol, atol
    method: Literal["rk4", "rk8", "dopri5"] = "rk4"
    rtol: Pos = 1e-8
    atol: Pos = 1e-10
    gravity: Pos = 9.81
    max_speed: Pos = 100.0          # stop the run if any agent is faster (m/s)
    seed: Annotated[int, Field(ge=0)] = 0   # seed of every random draw of the run

    @model_validator(mode="after")
    def _grid(self):
        ratio = self.output_dt / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError("output_dt must be a whole multiple of dt")
        if self.output_dt > self.t_final:
            raise ValueError("output_dt must not exceed t_final")
        # bounds that keep a run finishable and its log in memory (a 20 s thesis run: 1e4
        # steps, 2e3 rows)
        if self.t_final / self.dt > MAX_STEPS:
            raise ValueError(f"t_final / dt = {self.t_final / self.dt:.3g} steps exceed "
                             f"{MAX_STEPS:.0e}")
        if self.t_final / self.output_dt > MAX_ROWS:
            raise ValueError(f"t_final / output_dt = {self.t_final / self.output_dt:.3g} logged "
                             f"rows exceed {MAX_ROWS:.0e}")
        return self


def _matrix3(v, what):
    """A 3x3 symmetric positive-definite matrix from 3 diagonal entries or 3 rows."""
    M = np.array(v, dtype=float)
    if M.shape == (3,):
        M = np.diag(M)
    if M.shape != (3, 3):
        raise ValueError("must be 3 diagonal entries or a 3x3 matrix")
    if not np.allclose(M, M.T, atol=1e-12):
        raise ValueError(f"must be symmetric ({what})")
    if np.linalg.eigvalsh(M).min() <= 0:
        raise ValueError(f"must be positive definite ({what})")
    return M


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

    @property
    def p(self) -> float:
        return contact.LAWS[self.law][1] or self.exponent


class Graph(_Model):
    """Communication graph of the consensus law: an edge list (agents numbered from 1), an
    adjacency matrix or a Laplacian (4.21). It must be undirected and connected (4.2.1)."""

    edges: Optional[list[Annotated[list[int], Field(min_length=2, max_length=2)]]] = None
    directed: bool = False
    adjacency: Optional[list[list[float]]] = None
    laplacian: Optional[list[list[float]]] = None

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("edges", "adjacency", "laplacian") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of edges, adjacency or laplacian")
        return self


class Estimation(_Model):
    gain: Pos = 1.0                 # gamma_i of (4.1), lambda_i of (4.16)
    sign: Literal["proof", "printed"] = "proof"
    graph: Optional[Graph] = None


class PayloadAttitude(_Model):
    """Payload attitude by force setpoints (5.15)-(5.21): target, gains of (5.16), f^d' choice."""

    q_v_d: Optional[Vec3] = None    # desired vector quaternion q_v^d; q_0^d = +sqrt(1 - |q_v^d|^2)
    axis: Optional[Vec3] = None     # or a rotation axis ...
    angle: Optional[float] = None   # ... and angle (rad); neither: level (q^d = [1, 0, 0, 0])
    k_q: Pos = 0.1                  # k_qv of (5.16) (N m)
    k_Omega: Pos = 0.2              # k_Omega_c of (5.16) (N m s)
    fd_rate: Literal["exact", "zero"] = "exact"   # f^d' in u_i' of (5.19)

    @field_validator("q_v_d")
    @classmethod
    def _vector_part(cls, v):
        if v is not None and _length(v) > 1.0:
            raise ValueError(f"|q_v^d| = {_length(v):.6g} > 1: not the vector part of a "
                             "unit quaternion")
        return v

    @model_validator(mode="after")
    def _one(self):
        if self.q_v_d is not None and (self.axis is not None or self.angle is not None):
            raise ValueError("give q_v_d or axis and angle, not both")
        if (self.axis is None) != (self.angle is None):
            raise ValueError("axis and angle go together")
        if self.axis is not None and _length(self.axis) == 0:
            raise ValueError("axis must not be zero")
        return self

    @property
    def q_d(self) -> np.ndarray:
        """The desired attitude q^d = [q0, qv] (scalar first)."""
        if self.q_v_d is not None:
            qv = np.array(self.q_v_d, dtype=float)
            return np.concatenate([[np.sqrt(max(0.0, 1.0 - qv @ qv))], qv])
        if self.axis is not None:
            u = np.array(self.axis, dtype=float) / _length(self.axis)
            return np.concatenate([[np.cos(self.angle / 2)], np.sin(self.angle / 2) * u])
        return np.array([1.0, 0.0, 0.0, 0.0])


class Control(_Model):
    law: Literal["known", "adaptive", "consensus", "attitude"] = "known"
    # (3.1): velocity gain (N s/m); (5.18) with law = "attitude": Gamma_i (m/(N s))
    Gamma: list = [10.0, 10.0, 10.0]  # diagonal (3) or full 3x3
    K: Optional[list] = None          # K_i of (5.19) (N s/m), law = "attitude" only
    payload_attitude: PayloadAttitude = PayloadAttitude()
    velocity: Annotated[Reference, Field(default_factory=list)]
    setpoint_shape: Annotated[Reference, Field(default_factory=lambda: [Term(value=[1, 0, 0])])]
    estimation: Estimation = Estimation()

    _refs = field_validator("velocity", "setpoint_shape", mode="before")(lambda v: _terms(v))

    @field_validator("Gamma")
    @classmethod
    def _gamma(cls, v):
        try:
            G = np.array(v, dtype=float)
        except (TypeError, ValueError):   # nested non-numbers, ragged rows
            raise ValueError("must be 3 diagonal entries or a 3x3 matrix of numbers") from None
        if G.shape == (3,):
            G = np.diag(G)
        if G.shape != (3, 3):
            raise ValueError("must be 3 diagonal entries or a 3x3 matrix")
        if not np.allclose(G, G.T, atol=1e-12):
            raise ValueError("must be symmetric (Gamma = Gamma^T > 0, (3.1))")
        if np.linalg.eigvalsh(G).min() <= 0:
            raise ValueError("must be positive definite (Gamma = Gamma^T > 0, (3.1))")
        return G.tolist()

    @field_validator("K")
    @classmethod
    def _gain(cls, v):
        return None if v is None else _matrix3(v, "K_i = K_i^T > 0, (5.19)").tolist()

    @model_validator(mode="after")
    def _graph(self):
        if self.law == "consensus" and self.estimation.graph is None:
            raise ValueError("law = 'consensus' needs estimation.graph")
        if self.law == "attitude" and self.K is None:
            raise ValueError("law = 'attitude' needs K (K_i of (5.19))")
        if self.law != "attitude" and self.K is not None:
            raise ValueError("K is the gain of law = 'attitude' (5.19) only")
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
    start_at_desired: bool = False  # quadcopters start at their desired attitude (5.5.1)


class AgentDefaults(_Model):
    mass: Pos = 0.75
    inertia: Annotated[list[Pos], Field(min_length=3, max_length=3)] = [0.0820, 0.0845, 0.1377]


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_COLUMNS = {"phi": 3, "eta1": 6, "eta2": 7}   # q-index of the third coordinate of (6.53)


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
    redundancy: Literal["phi", "eta1", "eta2"] = "phi"
    singular_threshold: Pos = am_model.SINGULAR_THRESHOLD   # on sigma_min of (6.53) (m/rad)

    @field_validator("joint_axes", mode="before")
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


class Agent(_Model):
    mass: Optional[Pos] = None
    inertia: Optional[Annotated[list[Pos], Field(min_length=3, max_length=3)]] = None
    attachment: Vec3                              # r_i (m)
    squeeze: Annotated[Reference, Field(default_factory=list)]
    mass_estimate: Annotated[float, Field(ge=0)] = 0.0   # M_hat_i(0) (kg)
    euler: Vec3 = [0.0, 0.0, 0.0]                 # initial (phi, theta, psi) (rad)
    q0: Optional[Annotated[list[float], Field(min_length=8, max_length=8)]] = None  # Ch. 6

    _refs = field_validator("squeeze", mode="before")(lambda v: _terms(v))

    @field_validator("attachment")
    @classmethod
    def _nonzero(cls, v):
        if _length(v) == 0:
            raise ValueError("must not have zero length (a_i = x_c + r_i, (2.1))")
        return v


class Claim(_Model):
    """A thesis claim checked on the run: a signal, a reduction, an expected value."""

    name: str
    signal: str
    agent: Optional[Union[Annotated[int, Field(ge=1)], Literal["sum"]]] = None  # None: each
    component: Optional[Annotated[int, Field(ge=0)]] = None
    norm: bool = False
    kind: Literal["final", "settle", "monotone", "max"] = "final"
    expected: float = 0.0
    tolerance: Annotated[float, Field(ge=0)]
    after: Annotated[float, Field(ge=0)] = 0.0
    erratum: Optional[str] = None     # a thesis claim this project shows not to hold: why


NonNeg = Annotated[float, Field(ge=0)]
MAX_SAMPLES = 2e7   # values of precomputed turbulence or sensor noise (160 MB)
Vec3Pos = Annotated[list[Pos], Field(min_length=3, max_length=3)]


class Gust(_Model):
    """Discrete 1-cos gust w = A (1 - cos(2 pi (t - start) / duration)) / 2 (MIL-F-8785C)."""

    start: NonNeg = 0.0             # (s)
    duration: Pos = 1.0             # (s)
    amplitude: Vec3                 # A, peak gust velocity (m/s)


class Turbulence(_Model):
    """Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797), axes u, v, w along inertial x, y, z.
    Defaults: the low-altitude model at h = 10 m with a light 7.7 m/s wind at 20 ft."""

    intensity: Vec3Pos = [1.45, 1.45, 0.77]   # sigma_u, sigma_v, sigma_w (m/s)
    scale: Vec3Pos = [67.0, 33.5, 5.0]        # L_u, L_v, L_w (m)
    airspeed: Pos = 5.0             # V of the spectra, the team's speed through the air (m/s)
    rate: Pos = 100.0               # sample rate of the seeded white noise (Hz)

    @model_validator(mode="after")
    def _time_constants(self):
        # The filters hold 1/tau and 1/tau^2 with tau = L/V: keep them representable.
        for axis, L in zip("uvw", self.scale):
            tau = L / self.airspeed
            if not 1e-6 <= tau <= 1e6:
                raise ValueError(f"filter time constant scale/airspeed = {tau:.3g} s ({axis} "
                                 "axis) is outside [1e-6, 1e6] s")
        return self


class Wind(_Model):
    mean: Vec3 = [0.0, 0.0, 0.0]    # constant wind (m/s)
    gust: Optional[Gust] = None
    turbulence: Optional[Turbulence] = None
    drag: NonNeg = 0.03             # c = rho C_D A / 2 of each agent (N s^2/m^2)
    payload_drag: NonNeg = 0.02     # of the payload (N s^2/m^2)


class Differentiator(_Model):
    """Levant's robust exact differentiator of the measured contact forces (sensing.py)."""

    lipschitz: Pos = 2000.0         # L, bound on |f_i''| (N/s^2)
    use: Literal["exact", "levant"] = "exact"   # the f_i' the geometric jerk or (5.19) uses


class Sensing(_Model):
    rate: Pos = 200.0               # sensor sample rate (Hz)
    velocity_noise: NonNeg = 0.0    # standard deviation per component (m/s)
    force_noise: NonNeg = 0.0       # standard deviation per component (N)
    differentiator: Optional[Differentiator] = None


class Limits(_Model):
    max_thrust: Optional[Pos] = None                    # per quadcopter (N)
    max_tilt: Optional[Annotated[float, Field(gt=0, lt=np.pi / 2)]] = None   # from e3 (rad)

    @model_validator(mode="after")
    def _some(self):
        if self.max_thrust is None and self.max_tilt is None:
            raise ValueError("give max_thrust and/or max_tilt")
        return self


class Fault(_Model):
    """A fault at ``time``: agent ``agent`` loses ``fraction`` of its thrust (thrust_loss), the
    consensus link ``link`` = [i, j] drops (link_drop), or a contact detaches (detach)."""

    kind: Literal["thrust_loss", "link_drop", "detach"]
    time: NonNeg
    agent: Optional[Annotated[int, Field(ge=1)]] = None
    fraction: Optional[Annotated[float, Field(gt=0, le=1)]] = None
    link: Optional[Annotated[list[Annotated[int, Field(ge=1)]],
                             Field(min_length=2, max_length=2)]] = None

    @model_validator(mode="after")
    def _fields(self):
        need = {"thrust_loss": ("agent", "fraction"), "link_drop": ("link",),
                "detach": ("agent",)}[self.kind]
        for k in ("agent", "fraction", "link"):
            if k in need and getattr(self, k) is None:
                raise ValueError(f"{k} is required for kind = '{self.kind}'")
            if k not in need and getattr(self, k) is not None:
                raise ValueError(f"{k} does not apply to kind = '{self.kind}'")
        return self


class Scenario(_Model):
    name: str = "unnamed"
    title: str = ""
    description: str = ""
    thesis: Optional[str] = None
    figures: list[str] = []
    simulation: Simulation = Simulation()
    payload: Payload = Payload()
    contact: Contact = Contact()
    control: Control = Control()
    attitude: Attitude = Attitude()
    agent: AgentDefaults = AgentDefaults()
    manipulator: Optional[Manipulator] = None
    agents: Annotated[list[Agent], Field(min_length=1)]
    claims: list[Claim] = []
    # beyond the thesis (disturbances.py, sensing.py)
    wind: Optional[Wind] = None
    sensing: Optional[Sensing] = None
    limits: Optional[Limits] = None
    faults: list[Fault] = []

    @model_validator(mode="after")
    def _robustness(self):
        """Cross-field rules of the wind, sensing, limits and faults blocks."""
        if self.manipulator is not None:
            self._check_manipulator_robustness()
        geometric = self.attitude.loop == "geometric"
        if geometric and self.limits is not None and self.limits.max_tilt is not None:
            raise ValueError("limits.max_tilt: needs attitude.loop = 'pd' or 'ideal' (the "
                             "geometric law's desired attitude follows F (2.32): limiting its "
                             "tilt needs F'' of the limited command); max_thrust is accepted")
        d = self.sensing.differentiator if self.sensing else None
        if d is not None and d.use == "levant" and not (geometric or
                                                        self.control.law == "attitude"):
            raise ValueError("sensing.differentiator.use: 'levant' feeds the geometric law's "
                             "jerk or the f_i' of (5.19); needs attitude.loop = 'geometric' "
                             "or control.law = 'attitude'")
        T, n = self.simulation.t_final, len(self.agents)
        rates = [("wind.turbulence.rate", 3, self.wind.turbulence.rate if self.wind
                  and self.wind.turbulence else 0.0),
                 ("sensing.rate", 6 * n, self.sensing.rate if self.sensing else 0.0)]
        for where, channels, rate in rates:   # seeded sequences are drawn in advance
            if T * rate * channels > MAX_SAMPLES:
                raise ValueError(f"{where}: t_final * rate = {T * rate:.3g} samples of "
                                 f"{channels} signals exceed {MAX_SAMPLES:.0e} values")
        seen = set()
        for k, f in enumerate(self.faults):
            where = f"faults.{k}"
            if f.agent is not None and f.agent > n:
                raise ValueError(f"{where}.agent: {f.agent} is not in 1..{n}")
            if f.kind == "link_drop":
                i, j = f.link
                if self.control.law != "consensus":
                    raise ValueError(f"{where}.kind: link_drop needs control.law = 'consensus'")
                if max(i, j) > n or i == j:
                    raise ValueError(f"{where}.link: must be two different agents in 1..{n}")
                from .graph import laplacian, link_dropped  # noqa: PLC0415
                try:
                    link_dropped(laplacian(self.control.estimation.graph, n), i, j)
                except ValueError as e:
                    raise ValueError(f"{where}.link: {e}") from None
            key = (f.kind, f.agent or tuple(sorted(f.link)))
            if key in seen:
                raise ValueError(f"{where}: a second {f.kind} fault of the same agent or link")
            seen.add(key)
        return self

    def _check_manipulator_robustness(self):
        """What the kinematic-level aerial manipulators (6.52) refuse: the law sets end-effector
        velocities, so no thrust, tilt, velocity sensor, force rate or drag on the arms exists."""
        why = "aerial manipulators ([manipulator]) are driven at the kinematic level (6.52)"
        if self.limits is not None:
            raise ValueError(f"limits: {why}: no thrust or tilt is modelled; remove [limits]")
        if self.wind is not None and "drag" in self.wind.model_fields_set and self.wind.drag:
            raise ValueError(f"wind.drag: {why}: drag on the arms has no force balance to "
                             "enter; only wind.payload_drag acts (on the payload)")
        if self.sensing is not None and self.sensing.velocity_noise:
            raise ValueError(f"sensing.velocity_noise: {why}: the law measures no velocity "
                             "(x_i' is its own command); use force_noise")
        if self.sensing is not None and self.sensing.differentiator is not None:
            raise ValueError(f"sensing.differentiator: {why}: the law uses no force rate f_i'")
        for k, f in enumerate(self.faults):
            if f.kind == "thrust_loss":
                raise ValueError(f"faults.{k}.kind: thrust_loss: {why}: no thrust is modelled")

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.agents)
        rigid = self.payload.kind == "rigid"
        if rigid and self.manipulator is not None:
            raise ValueError("payload.kind: aerial manipulators ([manipulator], Ch. 6) carry a "
                             "point-mass payload, not 'rigid'")
        if rigid:
            self._check_rigid()
        elif self.control.law == "attitude":
            raise ValueError("control.law: 'attitude' (5.19) needs payload.kind = 'rigid'")
        # (3.3)/(4.4): the squeeze setpoints cancel in x and y at all times.
        grid = np.linspace(0.0, self.simulation.t_final, 257)
        table = reference_table([(9 * i, a.squeeze) for i, a in enumerate(self.agents)])
        total = references.evaluate_grid(table, grid, 9 * n).reshape(-1, n, 9)[:, :, :3].sum(1)
        worst = np.abs(total).max(axis=0)
        if not rigid and worst[:2].max() > 1e-9:
            raise ValueError(
                "agents.squeeze: x and y components must sum to zero over the agents at all "
                f"times (3.3), largest sum {worst[:2].max():.3g} N")
        if not rigid and worst[2] > 1e-9:
            raise ValueError("agents.squeeze: z components must sum to zero over the agents "
                             "(the lift share comes from the force law, (3.2))")
        if self.control.estimation.graph is not None:
            from .graph import laplacian  # noqa: PLC0415 (graph imports this module's types)
            laplacian(self.control.estimation.graph, n)
        for i, a in enumerate(self.agents):
            if self.manipulator is not None and a.q0 is None:
                raise ValueError(f"agents.{i}.q0: required for aerial manipulators "
                                 "([manipulator] is set): 8 initial coordinates")
            if self.manipulator is None and a.q0 is not None:
                raise ValueError(f"agents.{i}.q0: only for aerial manipulators (add [manipulator])")
            if a.q0 is not None and abs(np.cos(self.manipulator.q0(a)[4])) < 1e-3:
                raise ValueError(f"agents.{i}.q0: pitch theta at gimbal lock (|cos theta| < 1e-3)")
        for c in self.claims:
            if isinstance(c.agent, int) and c.agent > n:
                raise ValueError(f"claims: agent {c.agent} of claim '{c.name}' is not in 1..{n}")
        return self

    def _check_rigid(self):
        """Rigid payload (Ch. 5): law, loop, attachments (rank of Lambda (5.20)), squeeze."""
        if self.control.law != "attitude":
            raise ValueError("control.law: a rigid payload is carried with law = 'attitude' "
                             "(5.15)-(5.21)")
        if self.attitude.loop == "geometric":
            raise ValueError("attitude.loop: law = 'attitude' runs with the 'pd' loop "
                             "(Table 5.1) or 'ideal'")
        if self.attitude.loop != "pd" and any(self.attitude.contact_offset):
            raise ValueError("attitude.contact_offset: the contact torque (5.14) is modelled "
                             "with the 'pd' loop only")
        r = np.array([a.attachment for a in self.agents], dtype=float)
        try:
            check_attachments(r)
        except ValueError as e:
            raise ValueError(f"agents.attachment: {e}") from None
        # Squeeze inputs are projected on the null space of Lambda (5.21); check Lambda f_N = 0
        # where they are largest (a near-collinear layout would leave a residual).
        table = reference_table([(9 * i, a.squeeze) for i, a in enumerate(self.agents)])
        out = np.empty(9 * len(self.agents))
        r_bar, G_inv = attachment_geometry(r)
        worst = 0.0
        for t in np.linspace(0.0, self.simulation.t_final, 65):
            references.evaluate_into(table, t, out)
            s = out.reshape(-1, 9)[:, :3]
            F, tau = s.sum(axis=0), np.cross(r, s).sum(axis=0)
            omega = G_inv @ (tau - np.cross(r_bar, F))
            f_N = s - F / len(r) - np.cross(omega, r - r_bar)
            res = max(np.abs(f_N.sum(axis=0)).max(), np.abs(np.cross(r, f_N).sum(axis=0)).max())
            worst = max(worst, res / max(1.0, np.abs(s).max()))
        if worst > 1e-9:
            raise ValueError(f"agents.squeeze: the null-space projection leaves Lambda f_N = "
                             f"{worst:.3g} (relative): the attachments are nearly collinear")

    @property
    def n(self) -> int:
        return len(self.agents)


# ---------------------------------------------------------------------------------- loading

def _format(err: ValidationError, source: str) -> str:
    e = err.errors()[0]
    # a key that is not a plain name (an unknown key can be any string) is quoted, so the
    # message stays on one line
    loc = ".".join(str(p) if re.fullmatch(r"[\w-]+", str(p)) else json.dumps(str(p))
                   for p in e["loc"] if not str(p).startswith("function-"))
    msg = " ".join(e["msg"].removeprefix("Value error, ").split())
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    return f"{source}: {loc or 'scenario'}: {msg}"


def from_dict(data: dict, source: str = "scenario") -> Scenario:
    """Validate a scenario document; raises :class:`ScenarioError` naming the field."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(_format(err, source)) from None
    except ScenarioError:
        raise
    except ValueError as err:  # raised by cross-field checks outside pydantic's wrapping
        raise ScenarioError(f"{source}: {err}") from None


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, e.g. ``thesis/3.2.2``."""
    root = resources.files("cooplift") / "scenarios"
    names = []
    for path in sorted(Path(str(root)).rglob("*.toml")):
        names.append(path.relative_to(Path(str(root))).with_suffix("").as_posix())
    return names


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(f"{p}: no such scenario file")
        return p
    builtin = Path(str(resources.files("cooplift") / "scenarios")) / f"{name_or_path}.toml"
    if not builtin.is_file():
        raise ScenarioError(
            f"{name_or_path}: no such built-in scenario (see `cooplift list`) or file")
    return builtin


def read_document(name_or_path: str | Path, _chain: tuple = ()) -> tuple[dict, str]:
    """The raw TOML document of a scenario and the name to report errors under.

    ``extends = "thesis/5.5.3-a"`` starts from another scenario: its tables are merged key by
    key, any other value (lists such as ``agents`` or ``claims`` included) replaced.
    """
    path = _resolve(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{name_or_path}: malformed TOML: {err}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{name_or_path}: not a UTF-8 text file") from None
    base = data.pop("extends", None)
    if base is not None:
        if not isinstance(base, str):
            raise ScenarioError(f"{name_or_path}: extends: must be a scenario name or file")
        if str(base) in _chain or str(base) == str(name_or_path):
            raise ScenarioError(f"{name_or_path}: extends: cycle through {base}")
        parent, _ = read_document(base, _chain + (str(name_or_path),))
        data = _merge(parent, data)
    return data, str(name_or_path)


def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_scenario(name_or_path: str | Path, overrides: dict | None = None) -> Scenario:
    """A built-in scenario by name (``"thesis/3.2.2"``) or a TOML file, validated.

    ``overrides`` maps paths such as ``"attitude.form"`` or ``"agents[*].mass"`` to values.
    """
    data, source = read_document(name_or_path)
    return from_dict(apply_overrides(data, overrides or {}), source)


def variant(sc: Scenario, overrides: dict) -> Scenario:
    """A copy of ``sc`` with parameters changed by path (see :func:`apply_overrides`)."""
    data = sc.model_dump(exclude_unset=True)
    return from_dict(apply_overrides(data, overrides), sc.name)


_STEP = re.compile(r"([A-Za-z_][A-Za-z_0-9]*)(?:\[(\*|\d+)\])?$")


def apply_overrides(data: dict, overrides: dict) -> dict:
    """Set values in a scenario document by path: ``a.b``, ``agents[0].mass``, ``agents[*].x``.

    ``data`` is left as it is: the containers along each path are copied and the rest is
    shared with it (a sweep derives thousands of variants from one document).
    """
    data = dict(data)
    for path, value in overrides.items():
        targets = [data]
        steps = path.split(".")
        for depth, step in enumerate(steps):
            m = _STEP.match(step)
            if not m:
                raise ScenarioError(f"override {path}: malformed path step '{step}'")
            key, index = m.groups()
            last = depth == len(steps) - 1
            nxt = []
            for t in targets:
                if index is None:
                    if last:
                        t[key] = copy.deepcopy(value)
                    else:
                        sub = t.get(key, {})
                        if not isinstance(sub, dict):
                            raise ScenarioError(f"override {path}: '{key}' is not a table")
                        t[key] = dict(sub)
                        nxt.append(t[key])
                    continue
                seq = t.get(key)
                if not isinstance(seq, list):
                    raise ScenarioError(f"override {path}: '{key}' is not a list")
                seq = t[key] = list(seq)
                idx = range(len(seq)) if index == "*" else [int(index)]
                for j in idx:
                    if j >= len(seq):
                        raise ScenarioError(f"override {path}: index {j} out of range")
                    if last:
                        seq[j] = copy.deepcopy(value)
                    elif not isinstance(seq[j], dict):
                        raise ScenarioError(f"override {path}: '{key}[{j}]' is not a table")
                    else:
                        seq[j] = dict(seq[j])
                        nxt.append(seq[j])
            targets = nxt
    return data


# ---------------------------------------------------------------------------------- assembly

def build(sc: Scenario) -> tuple[system.Params, np.ndarray]:
    """Compiled parameters and initial state of a validated scenario."""
    from .graph import laplacian  # noqa: PLC0415

    n = sc.n
    att = {"ideal": system.ATT_IDEAL, "pd": system.ATT_PD,
           "geometric": system.ATT_GEOMETRIC}[sc.attitude.loop]
    arm_spec = sc.manipulator
    if arm_spec is not None:   # kinematic-level aerial manipulators: no attitude loop
        att = system.ATT_IDEAL
    na = system.agent_states(att) if arm_spec is None else system.AM_STATES
    masses = np.array([a.mass or sc.agent.mass for a in sc.agents])
    inertia = np.array([a.inertia or sc.agent.inertia for a in sc.agents], dtype=float)
    law = {"known": system.LAW_KNOWN, "adaptive": system.LAW_ADAPTIVE,
           "consensus": system.LAW_ADAPTIVE, "attitude": system.LAW_ATTITUDE}[sc.control.law]
    L = np.zeros((n, n))
    if sc.control.law == "consensus":
        L = laplacian(sc.control.estimation.graph, n)
    team = n * system.NS_AGENT
    refs = reference_table([(team + system.G_VD, sc.control.velocity),
                            (team + system.G_SH, sc.control.setpoint_shape)]
                           + [(i * system.NS_AGENT + system.S_SQ, a.squeeze)
                              for i, a in enumerate(sc.agents)])
    att_c = sc.attitude
    tile = lambda v: np.tile(np.asarray(v, dtype=float), (n, 1))  # noqa: E731
    columns = {
        "m": masses, "J": inertia,
        "Gamma": np.tile(np.array(sc.control.Gamma).ravel(), (n, 1)),
        "r": np.array([a.attachment for a in sc.agents], dtype=float),
        "contact_b": np.full(n, sc.contact.stiffness), "contact_p": np.full(n, float(sc.contact.p)),
        "est_gain": np.full(n, sc.control.estimation.gain), "psi_des": np.full(n, att_c.yaw),
        "cos_psi": np.full(n, np.cos(att_c.yaw)), "sin_psi": np.full(n, np.sin(att_c.yaw)),
        "K": tile(att_c.K), "Kp": tile(att_c.Kp), "Kd": tile(att_c.Kd),
        "K_f": tile(np.ravel(sc.control.K if sc.control.K is not None else np.zeros((3, 3)))),
        "rho": tile(att_c.contact_offset)}
    agent = np.column_stack([np.reshape(columns[name], (n, size))
                             for name, size in system.AGENT_PARAMS])
    p = system.Params(
        n=n, na=na, attitude=att,
        pd_form=PD_CORRECTED if att_c.form == "corrected" else PD_PRINTED,
        law=law, g=sc.simulation.gravity, M_c=sc.payload.mass, agent=agent,
        contact_kind=contact.LAWS[sc.contact.law][0],
        est_sign=-1.0 if sc.control.estimation.sign == "proof" else 1.0,
        laplacian=L, refs=refs, pd_length=att_c.length,
        k_R=att_c.k_R, k_Omega=att_c.k_Omega, eps=att_c.epsilon,
        thrust_mode=0 if att_c.thrust == "norm" else 1, thrust_clip=int(att_c.thrust_clip),
        heading_rate=att_c.heading_rate, feedforward=int(att_c.feedforward == "exact"),
        max_speed=sc.simulation.max_speed,
        plant=system.PLANT_QUADROTOR if arm_spec is None else system.PLANT_AM_KINEMATIC,
        arm=np.tile(arm_spec.params(sc.simulation.gravity).to_array(), (n, 1))
        if arm_spec else np.zeros((n, am_model.N_PARAMS)),
        arm_gain=np.full(n, arm_spec.gain if arm_spec else 0.0),
        arm_column=_COLUMNS[arm_spec.redundancy] if arm_spec else 0,
        arm_threshold=arm_spec.singular_threshold if arm_spec else 0.0,
        **_rigid_params(sc),
        **_robustness_params(sc, L),
    )
    y0 = np.zeros(system.state_size(p))
    x_c = np.array(sc.payload.position, dtype=float)
    for i, a in enumerate(sc.agents):
        b = i * na
        if arm_spec is not None:
            y0[b + system.AM_Q:b + system.AM_Q + 8] = arm_spec.q0(a)
            y0[b + system.AM_MHAT] = a.mass_estimate
            continue
        y0[b + system.X:b + system.X + 3] = x_c + a.attachment   # undeformed: x_i(0) = a_i(0)
        y0[b + system.V:b + system.V + 3] = sc.payload.velocity
        y0[b + system.MHAT] = a.mass_estimate
        if att == system.ATT_PD:
            y0[b + system.ATT:b + system.ATT + 3] = a.euler
        elif att == system.ATT_GEOMETRIC:   # R row by row, then Omega = 0
            y0[b + system.ATT:b + system.ATT + 9] = euler_to_R(np.array(a.euler)).ravel()
    pay = n * na
    y0[pay:pay + 3] = x_c
    y0[pay + 3:pay + 6] = sc.payload.velocity
    if p.payload == system.PAYLOAD_RIGID:   # a_i = x_c + R_c r_i (5.5)
        q0 = np.array(sc.payload.attitude)
        y0[pay + system.Q:pay + system.Q + 4] = q0
        y0[pay + system.OMEGA_C:pay + system.OMEGA_C + 3] = sc.payload.angular_velocity
        for i, a in enumerate(sc.agents):
            y0[i * na + system.X:i * na + system.X + 3] = x_c + quat_to_R(q0) @ a.attachment
    if sc.payload.preload:
        _preload(p, y0)
    if p.n_extra:
        _start_differentiator(p, y0)
    if att_c.start_at_desired:
        _start_at_desired_attitude(p, y0)
    return p, y0


def _rigid_params(sc: Scenario) -> dict:
    """The rigid-payload fields of system.Params (zeros for a point-mass payload)."""
    B = np.zeros((1, system.NP_RIGID))
    cols = {}
    if sc.payload.kind == "rigid":
        I_c = np.array(sc.payload.inertia)
        pa = sc.control.payload_attitude
        r_bar, G0_inv = attachment_geometry(np.array([a.attachment for a in sc.agents], float))
        cols = {"I_c": I_c, "I_c_inv": np.linalg.inv(I_c), "q_d": pa.q_d,
                "R_d": quat_to_R(pa.q_d), "r_bar": r_bar, "G0_inv": G0_inv,
                "k_q": pa.k_q, "k_Omega": pa.k_Omega}
    for name, v in cols.items():
        k = system.RIGID_OFFSET[name]
        B[0, k:k + dict(system.RIGID_PARAMS)[name]] = np.ravel(v)
    offset = sc.attitude.contact_offset
    torque = (system.TORQUE_NONE if not any(offset) else system.TORQUE_CANCELLED
              if sc.attitude.cancel_contact_torque else system.TORQUE_FELT)
    return {"payload": system.PAYLOAD_RIGID if sc.payload.kind == "rigid" else system.PAYLOAD_POINT,
            "rigid": B, "contact_torque": torque,
            "fd_rate": FD_RATE_EXACT if sc.control.payload_attitude.fd_rate == "exact"
            else FD_RATE_ZERO}


def _preload(p, y0):
    """Move each agent to where its contact force equals its setpoint f_i^d(0): x_i = a_i + z_i^d,
    evaluated by the compiled closed loop itself."""
    from . import integrate  # noqa: PLC0415 (the compiled core, loaded only when needed)

    S = integrate.signals(np.zeros(1), y0[None, :], 1, system.signal_size(p), p)[0]
    for i in range(p.n):
        o = i * system.NS_AGENT
        z = S[o + system.S_Z:o + system.S_Z + 3]
        kind, b, e = p.contact_kind, p.agent[i, system.P_CB], p.agent[i, system.P_CP]
        z_d = contact.deformation(kind, b, e, S[o + system.S_FD:o + system.S_FD + 3])
        y0[i * p.na + system.X:i * p.na + system.X + 3] += np.array(z_d) - z


def _start_differentiator(p, y0):
    """Start Levant's differentiator at the first force measurement, z0 = f_i(0) measured,
    with z1 = 0: from z0 = 0 it first has to slew across the newtons of the preload, which
    doubles its start-up error in f_i' (robustness/attitude-levant: 38 against 18 N/s)."""
    from . import integrate, sensing  # noqa: PLC0415

    S = integrate.signals(np.zeros(1), y0[None, :], 1, system.signal_size(p), p)[0]
    k = p.n * p.na + (system.RIGID_STATES if p.payload == system.PAYLOAD_RIGID
                      else system.PAYLOAD_STATES)
    for i in range(p.n):
        o = i * system.NS_AGENT
        b = k + sensing.DIFF_STATES * i
        y0[b:b + 3] = S[o + system.S_FM:o + system.S_FM + 3]


def _start_at_desired_attitude(p, y0):
    """Set each quadcopter's attitude to the one its force law asks for at t = 0, at rest."""
    from . import integrate  # noqa: PLC0415

    S = integrate.signals(np.zeros(1), y0[None, :], 1, system.signal_size(p), p)[0]
    for i in range(p.n):
        o, b = i * system.NS_AGENT, i * p.na + system.ATT
        if p.attitude == system.ATT_PD:
            y0[b:b + 3] = S[o + system.S_EULD:o + system.S_EULD + 3]
        elif p.attitude == system.ATT_GEOMETRIC:
            y0[b:b + 9] = S[o + system.S_RD:o + system.S_RD + 9]


def _robustness_params(sc: Scenario, L: np.ndarray) -> dict:
    """Params.dist and n_extra of the wind, sensing, limits and faults blocks (neutral without
    them); random sequences seeded by simulation.seed, one stream each."""
    from . import disturbances as dist, sensing  # noqa: PLC0415
    from .graph import link_dropped  # noqa: PLC0415

    n, sim = sc.n, sc.simulation
    w, se, lim = sc.wind, sc.sensing, sc.limits
    parts, n_extra = {}, 0
    rows = np.tile(dist.NO_FAULT, (n + 1, 1))
    if w is not None:
        rows[:, dist.A_DRAG] = [w.drag] * n + [w.payload_drag]
        parts["wind_mean"] = w.mean
        if w.gust is not None:
            parts["gust"] = [w.gust.start, w.gust.duration, *w.gust.amplitude]
        if w.turbulence is not None:
            tu = w.turbulence
            dt = 1.0 / tu.rate
            parts.update(turb_dt=dt, turb=dist.dryden_samples(
                tu.intensity, tu.scale, tu.airspeed, dt, int(np.floor(sim.t_final / dt)) + 2,
                np.random.default_rng([sim.seed, 1])))
    if se is not None:
        dt = 1.0 / se.rate
        parts.update(sense_on=1, noise_dt=dt, noise=sensing.noise_samples(
            se.velocity_noise, se.force_noise, n, sim.t_final, dt,
            np.random.default_rng([sim.seed, 2])))
        if se.differentiator is not None:
            n_extra = sensing.DIFF_STATES * n
            parts.update(levant_L=se.differentiator.lipschitz, f_rate_mode=(
                sensing.FRATE_LEVANT if se.differentiator.use == "levant"
                else sensing.FRATE_EXACT))
    if lim is not None:
        parts["limits"] = [lim.max_thrust or np.inf,
                           np.tan(lim.max_tilt) if lim.max_tilt else np.inf]
    drops, lap = [], L
    for f in sorted((f for f in sc.faults if f.kind == "link_drop"), key=lambda f: f.time):
        lap = link_dropped(lap, *f.link)
        drops.append((f.time, lap))
    for f in sc.faults:
        if f.kind == "thrust_loss":
            rows[f.agent - 1, [dist.A_LOSS_TIME, dist.A_LOSS]] = f.time, f.fraction
        elif f.kind == "detach":
            rows[f.agent - 1, dist.A_DETACH] = f.time
    return {"dist": dist.pack(n, rows=rows, drops=drops, **parts), "n_extra": n_extra}


def warnings_of(sc: Scenario) -> list[str]:
    """Warnings about a valid scenario: a link drop that disconnects the consensus graph."""
    from .graph import is_connected, laplacian, link_dropped  # noqa: PLC0415

    if sc.control.law != "consensus":
        return []
    L, out = laplacian(sc.control.estimation.graph, sc.n), []
    for f in sorted((f for f in sc.faults if f.kind == "link_drop"), key=lambda f: f.time):
        L = link_dropped(L, *f.link)
        if not is_connected(L):
            out.append(f"faults: after link {f.link[0]}-{f.link[1]} drops at t = {f.time:g} s "
                       "the consensus graph is disconnected: the estimates of each part "
                       "converge separately and their sum is no longer guaranteed (4.2.1)")
    return out
