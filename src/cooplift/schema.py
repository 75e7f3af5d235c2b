"""The scenario schema (pydantic): every parameter of a run, its default and its rules.

A scenario file states every parameter it changes from the defaults; the defaults live here,
once. Every rejection names the field and the rule (:class:`ScenarioError`), so bad input never
reaches the compiled core. This module validates only: loading files is loading.py, turning a
valid scenario into the compiled core's parameters is assembly.py, and nothing here imports
the compiled core.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import (BaseModel, BeforeValidator, ConfigDict, Field, field_validator,
                      model_validator)

from . import signals, timelaws
from .models import manipulator_params as am_model

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Pos = Annotated[float, Field(gt=0)]


def _not_nan(v):
    if isinstance(v, float) and math.isnan(v):
        raise ValueError("must be a number (inf: none), got nan")
    return v


#: A number where inf means "none" (no end, no bound); NaN is refused like everywhere else.
OrInf = Annotated[float, Field(allow_inf_nan=True), BeforeValidator(_not_nan)]


class ScenarioError(ValueError):
    """A scenario was rejected; the message names the field and the rule, on one line."""


class ScenarioWarning(UserWarning):
    """A valid scenario that may not do what its author expects (e.g. a disconnected graph)."""


def check_attachments(r, rtol=1e-6):
    """Reject attachment vectors for which ``Lambda`` of (5.20) has rank < 6.

    ``Lambda^T [y1; y2] = 0`` means ``y1 + y2 x a_i = 0`` for all i, which has a solution
    with ``y2 != 0`` exactly when all contact points lie on one line (parallel to ``y2``, not
    necessarily through the centre of mass): no set of contact forces then makes a moment
    about that line. Fewer than three points are always collinear. The rank does not depend
    on ``R_c``, so checking the body-frame ``r`` once suffices. Points are treated as collinear
    when the second singular value of the centred points is below ``rtol`` times the first.

    Raises ``ValueError`` naming the cause; returns None.
    """
    r = np.asarray(r, dtype=float)
    if r.ndim != 2 or r.shape[1] != 3 or r.shape[0] == 0:
        raise ValueError(f"attachment vectors r must have shape (N, 3) with N >= 1, got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("attachment vectors r contain non-finite values")
    n = r.shape[0]
    if n < 3:
        raise ValueError(
            f"{n} attachment point(s): at least 3 non-collinear points are needed; with {n} "
            "the points lie on one line, Lambda of (5.20) has rank < 6 and no moment about "
            "that line can be produced"
        )
    _, sv, vt = np.linalg.svd(r - r.mean(axis=0))
    if sv[0] <= rtol * max(np.abs(r).max(), 1.0):
        raise ValueError(
            "all attachment points r_i coincide: Lambda of (5.20) has rank 3 < 6 and the "
            "contact forces can produce no moment at all"
        )
    if sv[1] <= rtol * sv[0]:
        raise ValueError(
            "attachment points r_i are collinear (all on the line through "
            f"{np.array2string(r.mean(axis=0), precision=4)} along "
            f"{np.array2string(vt[0], precision=4)}): Lambda of (5.20) has rank 5 < 6, "
            "no contact forces can produce a moment about that line, and Lambda Lambda^T "
            "of (5.21) is singular"
        )


def _length(v) -> float:
    """Euclidean length of a short vector; math.hypot scales, so 1e300 entries do not overflow."""
    return math.hypot(*v)


#: Keys of a table that exclude others: a child scenario (``extends``) that gives the key
#: replaces the parent's values of the keys it excludes (loading.py), so that choosing an
#: edge list in a child drops the parent's Laplacian instead of conflicting with it.
EXCLUDES = {
    "control.estimation.graph": {"edges": ("adjacency", "laplacian"),
                                 "adjacency": ("edges", "directed", "laplacian"),
                                 "laplacian": ("edges", "directed", "adjacency")},
    "control.payload_attitude": {"q_v_d": ("axis", "angle", "q_d"),
                                 "axis": ("q_v_d", "q_d"), "angle": ("q_v_d", "q_d"),
                                 "q_d": ("q_v_d", "axis", "angle")},
    "contact": {"law": ("exponent",)},   # an exponent belongs to its law
}


class _Model(BaseModel):
    # every number is finite unless its field says otherwise (Term.stop = inf: no end)
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True,
                              allow_inf_nan=False)


class Term(_Model):
    """One term ``value * s(t)`` of a reference, active for ``start <= t < stop``."""

    value: Vec3
    law: Literal["const", "ramp", "decay", "sin", "cos", "linear"] = "const"
    # time constant of ramp/decay (s) and angular frequency of sin/cos (rad/s), bounded so
    # that the rates the laws log (1/tau^2, omega^2) stay finite; shorter is a step
    tau: Annotated[float, Field(ge=1e-6)] = 1.0
    omega: Annotated[float, Field(ge=-1e6, le=1e6)] = 0.0
    phase: float = 0.0      # phase of sin/cos (rad)
    start: float = 0.0
    stop: OrInf = float("inf")      # inf: the term never ends

    @model_validator(mode="after")
    def _window(self):
        if not self.stop > self.start:
            raise ValueError("stop must be greater than start")
        return self

    def row(self) -> list[float]:
        a, b = (self.tau, 0.0) if self.law in ("ramp", "decay") else (self.omega, self.phase)
        return [timelaws.LAW_NAMES[self.law], self.start, self.stop, a, b, *self.value]


def _terms(v):
    """A reference is a list of terms; a bare vector is a constant, a bare term a list of one."""
    if isinstance(v, dict):
        return [v]
    if isinstance(v, (list, tuple)) and len(v) == 3 and all(isinstance(c, (int, float)) for c in v):
        return [{"value": list(v)}]
    return v


Reference = list[Term]
#: What a reference field accepts in a file: a vector (a constant), a term, or a list of them
#: (the JSON Schema says so, `cooplift schema`)
REFERENCE_INPUT = Union[list[float], Term, list[Term]]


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
    max_speed: Annotated[OrInf, Field(gt=0)] = 100.0   # stop a run when an agent is faster
                                                        # (m/s; inf: no bound)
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
    try:
        M = np.array(v, dtype=float)
    except (TypeError, ValueError):   # nested non-numbers, ragged rows
        raise ValueError("must be 3 diagonal entries or a 3x3 matrix of numbers") from None
    if not np.all(np.isfinite(M)):
        raise ValueError(f"must be finite ({what})")
    if M.shape == (3,):
        M = np.diag(M)
    if M.shape != (3, 3):
        raise ValueError("must be 3 diagonal entries or a 3x3 matrix")
    if not np.allclose(M, M.T, atol=1e-12):
        raise ValueError(f"must be symmetric ({what})")
    if np.linalg.eigvalsh(M).min() <= 0:
        raise ValueError(f"must be positive definite ({what})")
    return M


def _gain_matrix(what):
    """A field validator: a gain matrix by :func:`_matrix3`, as nested lists; None passes."""
    return lambda v: None if v is None else _matrix3(v, what).tolist()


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



class Graph(_Model):
    """Communication graph of the consensus law: an edge list (agents numbered from 1, each
    edge [i, j] of weight 1 or [i, j, w] of weight w > 0), an adjacency matrix or a Laplacian
    (4.21). It must be undirected and connected (4.2.1)."""

    edges: Optional[list[Annotated[list[float], Field(min_length=2, max_length=3)]]] = None
    directed: bool = False
    adjacency: Optional[list[list[float]]] = None
    laplacian: Optional[list[list[float]]] = None

    @field_validator("edges")
    @classmethod
    def _edges(cls, v):
        for e in v or []:
            if e[0] != int(e[0]) or e[1] != int(e[1]):
                raise ValueError(f"edge {e}: agents are numbered by integers from 1")
            if len(e) == 3 and not e[2] > 0:
                raise ValueError(f"edge {e}: the weight must be positive")
        return v

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("edges", "adjacency", "laplacian") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of edges, adjacency or laplacian")
        return self


class Estimation(_Model):
    gain: Pos = 1.0                 # gamma_i of (4.1), lambda_i of (4.16) (kg s/m)
    # the consensus term's gain (1/s per unit edge weight) in (4.16) apart from the velocity
    # term's; unset: the same lambda_i, as the thesis has it
    consensus_gain: Optional[Pos] = None
    sign: Literal["proof", "printed"] = "proof"
    graph: Optional[Graph] = None


class PayloadAttitude(_Model):
    """Payload attitude by force setpoints (5.15)-(5.21): target, gains of (5.16), f^d' choice."""

    q_v_d: Optional[Vec3] = None    # desired vector quaternion q_v^d; q_0^d = +sqrt(1 - |q_v^d|^2)
    # or the full desired quaternion [q0, qv], unit, either hemisphere (q0 < 0: the law,
    # without a sign switch, turns the long way round to it)
    q_d: Optional[Annotated[list[float], Field(min_length=4, max_length=4)]] = None
    axis: Optional[Vec3] = None     # or a rotation axis ...
    angle: Optional[float] = None   # ... and angle (rad); neither: level (q^d = [1, 0, 0, 0])
    k_q: Pos = 0.1                  # k_qv of (5.16) (N m)
    k_Omega: Pos = 0.2              # k_Omega_c of (5.16) (N m s)
    fd_rate: Literal["exact", "zero"] = "exact"   # f^d' in u_i' of (5.19)
    # moment of (5.16): frame-consistent -k_Omega Omega_c - k_q R_c^d q_v^e, or as printed
    # -k_Omega Omega_c - k_q q_v^e (the erratum, docs/payload-attitude.md)
    moment: Literal["consistent", "printed"] = "consistent"

    @field_validator("q_v_d")
    @classmethod
    def _vector_part(cls, v):
        if v is not None and _length(v) > 1.0:
            raise ValueError(f"|q_v^d| = {_length(v):.6g} > 1: not the vector part of a "
                             "unit quaternion")
        return v

    @field_validator("q_d")
    @classmethod
    def _unit_q_d(cls, v):
        if v is None:
            return v
        n = math.sqrt(sum(x * x for x in v))
        if abs(n - 1.0) > 1e-6:
            raise ValueError(f"q_d must be a unit quaternion [q0, qv], |q_d| = {n:.6g}")
        # within rounding of unit: used as given (bit for bit); else normalized
        return list(v) if abs(n - 1.0) <= 1e-12 else [x / n for x in v]

    @model_validator(mode="after")
    def _one(self):
        if self.q_d is not None and (self.q_v_d is not None or self.axis is not None
                                     or self.angle is not None):
            raise ValueError("give q_d or q_v_d or axis and angle, only one")
        if self.q_v_d is not None and (self.axis is not None or self.angle is not None):
            raise ValueError("give q_v_d or axis and angle, not both")
        if (self.axis is None) != (self.angle is None):
            raise ValueError("axis and angle go together")
        if self.axis is not None and _length(self.axis) == 0:
            raise ValueError("axis must not be zero")
        return self

    @property
    def target(self) -> np.ndarray:
        """The desired attitude q^d = [q0, qv] (scalar first), of whichever form was given."""
        if self.q_d is not None:
            return np.array(self.q_d, dtype=float)
        if self.q_v_d is not None:
            qv = np.array(self.q_v_d, dtype=float)
            return np.concatenate([[np.sqrt(max(0.0, 1.0 - qv @ qv))], qv])
        if self.axis is not None:
            u = np.array(self.axis, dtype=float) / _length(self.axis)
            return np.concatenate([[np.cos(self.angle / 2)], np.sin(self.angle / 2) * u])
        return np.array([1.0, 0.0, 0.0, 0.0])


class Waypoints(_Model):
    """A payload path through waypoints (waypoints.py): a minimum-snap (or minimum-jerk)
    piecewise polynomial at rest at both ends. It sets the position reference x^d of the cable
    controller and the velocity reference v^d = x^d' of the thesis's laws."""

    law: Literal["waypoints"] = "waypoints"
    times: list[float]              # t_0 < t_1 < ... (s)
    points: list[Vec3]              # the waypoints (m)
    order: Literal["snap", "jerk"] = "snap"
    stops: bool = False             # come to rest at every waypoint (no overshoot)

    @field_validator("points")
    @classmethod
    def _two(cls, v):
        if len(v) < 2:
            raise ValueError(f"a path needs at least 2 waypoints, got {len(v)}")
        return v

    @field_validator("times")
    @classmethod
    def _increasing(cls, v):
        if v and v[0] < 0:
            raise ValueError(f"must start at t >= 0, got {v[0]:g}")
        bad = [k for k in range(1, len(v)) if not v[k] > v[k - 1]]
        if bad:
            raise ValueError(f"must increase strictly: times[{bad[0]}] = {v[bad[0]]:g} after "
                             f"{v[bad[0] - 1]:g}")
        return v

    @model_validator(mode="after")
    def _one_each(self):
        if len(self.times) != len(self.points):
            raise ValueError(f"times: one time per waypoint: {len(self.times)} times for "
                             f"{len(self.points)} points")
        return self


class CableControl(_Model):
    """Gains of the cable controller (control/cable.py, ``control.law = "cable"``)."""

    k_x: Pos = 4.0                  # payload position gain (1/s^2)
    k_v: Pos = 4.0                  # payload velocity gain (1/s)
    k_R: Pos = 16.0                 # payload attitude gain (1/s^2), rigid payload
    k_Omega: Pos = 8.0              # payload angular-velocity gain (1/s), rigid payload
    k_p: Pos = 40.0                 # agent position gain (N/m)
    k_d: Pos = 10.0                 # agent velocity gain (N s/m)
    # angle of each cable from the vertical at hover, set by the null-space term (rad)
    spread: Annotated[float, Field(ge=0, lt=1.4)] = 0.3


class Control(_Model):
    # cable: the cable controller (control/cable.py), with [cable]
    law: Literal["known", "adaptive", "consensus", "attitude", "cable"] = "known"
    # (3.1): velocity gain (N s/m); (5.18) with law = "attitude": Gamma_i (m/(N s))
    Gamma: list = [10.0, 10.0, 10.0]  # diagonal (3) or full 3x3
    K: Optional[list] = None          # K_i of (5.19) (N s/m), law = "attitude" only
    payload_attitude: PayloadAttitude = PayloadAttitude()
    velocity: Annotated[Reference, Field(default_factory=list)]
    setpoint_shape: Annotated[Reference, Field(default_factory=lambda: [Term(value=[1, 0, 0])])]
    estimation: Estimation = Estimation()
    # sample rate of the controllers (Hz), the input held between samples; none: continuous
    rate: Optional[Pos] = None
    # run setpoints that contradict what the law assumes (Scenario.setpoint_findings), with
    # a warning, instead of refusing them: for studies of what happens when it fails
    allow_unbalanced_setpoints: bool = False
    trajectory: Optional[Waypoints] = None   # payload path: x^d, and v^d = x^d'
    cable: CableControl = CableControl()

    _refs = field_validator("velocity", "setpoint_shape", mode="before",
                            json_schema_input_type=REFERENCE_INPUT)(lambda v: _terms(v))

    _gamma = field_validator("Gamma")(_gain_matrix("Gamma = Gamma^T > 0, (3.1)"))
    _gain = field_validator("K")(_gain_matrix("K_i = K_i^T > 0, (5.19)"))

    @model_validator(mode="after")
    def _graph(self):
        if self.trajectory is not None and self.velocity:
            raise ValueError("velocity: give velocity or trajectory (whose v^d = x^d'), "
                             "not both")
        if self.law == "cable" and self.trajectory is None:
            raise ValueError("law = 'cable' tracks a payload position: it needs trajectory")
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
        from . import vehicles  # noqa: PLC0415 (its models are compiled; only when used)
        from .models import rotors as rot  # noqa: PLC0415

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

    @model_validator(mode="after")
    def _signal(self):
        """The signal exists (signals.py) and the claim picks a number of it per row."""
        if self.signal not in signals.NAMES:
            raise ValueError(f"signal: no signal '{self.signal}' (see cooplift.signals)")
        size, per_agent = signals.info(self.signal).size, self.signal in signals.AGENT_NAMES
        if per_agent and size == 9:
            raise ValueError(f"signal: '{self.signal}' is a matrix per agent; claim on a "
                             "vector or scalar signal")
        if self.agent is not None and not per_agent:
            raise ValueError(f"agent: '{self.signal}' is a team signal, not one per agent")
        width = 3 if size == 9 else size
        if self.component is not None and not self.component < width:
            raise ValueError(f"component: '{self.signal}' has {width} component(s), got "
                             f"{self.component}")
        return self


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


class ImuSensor(_Model):
    """The IMU (sensors.Imu; densities as in IEEE Std 952): its gyroscope gives the loops' body
    rates, its accelerometer the velocity estimate between motion-capture samples."""

    rate: Pos = 500.0               # sample rate (Hz)
    gyro_noise: NonNeg = 0.0        # white-noise density N (rad/s/sqrt(Hz))
    gyro_random_walk: NonNeg = 0.0  # bias random-walk density K (rad/s^2/sqrt(Hz))
    gyro_bias: Vec3 = [0.0, 0.0, 0.0]    # initial bias (rad/s)
    accel_noise: NonNeg = 0.0       # white-noise density (m/s^2/sqrt(Hz))
    accel_random_walk: NonNeg = 0.0  # bias random-walk density (m/s^3/sqrt(Hz))
    accel_bias: Vec3 = [0.0, 0.0, 0.0]   # initial bias (m/s^2)


class MocapSensor(_Model):
    """Motion capture of each agent's position and attitude (sensors.Mocap); the velocity is
    the difference of successive positions, low-pass filtered, or with an IMU blended with the
    accelerometer's (a complementary filter, crossover ``velocity_cutoff``; sensor_loop.py)."""

    rate: Pos = 100.0               # sample rate (Hz)
    position_std: NonNeg = 0.0      # per axis (m)
    attitude_std: NonNeg = 0.0      # per body axis (rad)
    latency: NonNeg = 0.0           # from the sample to its release (s)
    # the velocity's low pass, or with an IMU the crossover to the accelerometer (Hz); none:
    # each new difference replaces the estimate
    velocity_cutoff: Optional[Pos] = None


class ForceSensor(_Model):
    """A force sensor at each contact (sensors.ForceSensor): noise, then a first-order low pass."""

    rate: Pos = 500.0               # sample rate (Hz)
    std: NonNeg = 0.0               # per axis (N)
    cutoff: Optional[Pos] = None    # of the low pass (Hz); none: no filter


class Sensors(_Model):
    """The sensors the controllers see instead of the state (sensor_loop.py). A sensor left
    out measures its quantities exactly at the controller's samples."""

    seed: Annotated[int, Field(ge=0)] = 0   # of every sensor's noise, per agent and sensor
    imu: Optional[ImuSensor] = None
    mocap: Optional[MocapSensor] = None
    force: Optional[ForceSensor] = None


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


class Cable(_Model):
    """Cables from the agents to the payload (models/cable.py) in place of the contact law:
    T_i = max(0, k_c (|d_i| - L_i) + c_c |d_i|'). The defaults are stiff and resolved at the
    2 ms RK4 step: the axial mode of a 0.75 kg agent on a 0.5 kg payload is
    sqrt(k_c / m_red) = 130 rad/s (omega dt = 0.26), damped to 0.13 of critical (docs/cables.md)."""

    length: Pos = 1.0               # rest length L_i of every cable (m), agents[].cable_length
    stiffness: Pos = 5000.0         # k_c (N/m)
    damping: NonNeg = 10.0          # c_c (N s/m), acting while the cable is stretched
    # a floor at z = 0 under the payload (its lowest point payload.radius below its centre),
    # a penalty contact: k_f p - c_f p' and viscous friction mu_f on the sliding velocity
    floor: bool = False
    floor_stiffness: Pos = 1.0e4    # k_f (N/m)
    floor_damping: NonNeg = 100.0   # c_f (N s/m)
    floor_friction: NonNeg = 5.0    # mu_f (N s/m)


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
    sensors: Optional[Sensors] = None   # the controllers see sensor outputs (sensor_loop.py)
    limits: Optional[Limits] = None
    faults: list[Fault] = []
    cable: Optional[Cable] = None   # cables in place of the contact law (models/cable.py)

    @model_validator(mode="after")
    def _cables(self):
        """What cables allow: the point-mass laws or the cable controller, the ideal attitude
        for the latter, no aerial manipulators; per-agent cable fields only with [cable]."""
        law = self.control.law
        for i, a in enumerate(self.agents):
            for k in ("cable_length", "position"):
                if self.cable is None and getattr(a, k) is not None:
                    raise ValueError(f"agents.{i}.{k}: only with cables (add [cable])")
        if self.cable is None:
            if law == "cable":
                raise ValueError("control.law: 'cable' drives cables: add [cable]")
            return self
        if self.manipulator is not None:
            raise ValueError("cable: aerial manipulators ([manipulator]) touch the payload; "
                             "cables are for quadrotors")
        if law == "attitude":
            raise ValueError("control.law: 'attitude' (5.19) needs the force rate of a "
                             "contact spring; with [cable] use 'cable' (or, for a point "
                             "mass, 'known', 'adaptive', 'consensus')")
        if law == "cable" and self.attitude.loop != "ideal":
            raise ValueError("attitude.loop: law = 'cable' runs with the 'ideal' attitude "
                             "(its command has no exact rate for the 'pd' or 'geometric' loop)")
        if self.payload.kind == "rigid" and law != "cable":
            raise ValueError("control.law: a rigid payload on cables is carried with 'cable'")
        if law == "cable":
            self._check_cable_tensions()
        return self

    def _check_cable_tensions(self):
        """The cable controller's hover forces (cable_statics.hover_forces) must pull every
        cable: a payload whose attachment points cannot balance its weight's moment with
        pulling cables (the centre of mass outside them, seen from above), or collinear ones,
        is refused."""
        from .cable_statics import hover_forces  # noqa: PLC0415

        r = np.array([a.attachment for a in self.agents], dtype=float)
        rigid = self.payload.kind == "rigid"
        R_d = np.eye(3)
        if rigid:
            try:
                check_attachments(r)
            except ValueError as e:
                raise ValueError(f"agents.attachment: {e}") from None
            R_d = _rotation(self.control.payload_attitude.target)
        weight = self.payload.mass * self.simulation.gravity
        f = hover_forces(r, rigid, self.control.cable.spread, weight, R_d)
        low = int(np.argmin(f[:, 2]))
        if not f[low, 2] > 1e-6 * weight:
            raise ValueError(
                f"agents.attachment: at hover the cable controller would ask cable {low + 1} "
                f"for a vertical force {f[low, 2]:.3g} N <= 0: cables only pull, and these "
                "attachment points cannot balance the weight's moment (put the centre of mass "
                "inside them, seen from above)")

    @model_validator(mode="after")
    def _robustness(self):
        """Cross-field rules of the wind, sensing, limits and faults blocks."""
        if self.manipulator is not None:
            self._check_manipulator_robustness()
            if self.manipulator.level == "dynamic":
                self._check_dynamic_level()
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

    def _check_dynamic_level(self):
        """Joint limits that hold q_i(0), and actuators that can hold the team at hover: the
        joint torques of G(q) + J_a^T f (6.41) at q_i(0) with the base level and f the
        payload's weight share, and the rotors' total against the weight."""
        from .models import arm_dynamics  # noqa: PLC0415 (compiled; only for this check)

        d, arm, g = self.manipulator.dynamic, self.manipulator, self.simulation.gravity
        P = arm.params(g).to_array()
        share = self.payload.mass * g / len(self.agents)
        need = arm_dynamics.weight(P) + share
        if 4 * d.rotor_thrust_limit < need:
            raise ValueError(f"manipulator.dynamic.rotor_thrust_limit: 4 x "
                             f"{d.rotor_thrust_limit:g} N is below the {need:.4g} N hover needs "
                             "(arm and payload share)")
        for i, a in enumerate(self.agents):
            if a.q0 is None:   # refused below, by the check that names it
                continue
            q = arm.q0(a)
            for j, (lo, hi) in enumerate(d.joint_limits):
                if not lo <= q[6 + j] <= hi:
                    raise ValueError(f"agents.{i}.q0: eta_{j + 1} = {q[6 + j]:.4g} rad is "
                                     f"outside manipulator.dynamic.joint_limits [{lo:.4g}, "
                                     f"{hi:.4g}]")
            level = q.copy()
            level[3:5] = 0.0
            tau = arm_dynamics.static_inputs(level, P, (0.0, 0.0, share))[4:6]
            j = int(np.argmax(np.abs(tau)))
            if abs(tau[j]) > d.torque_limit:
                raise ValueError(f"manipulator.dynamic.torque_limit: {d.torque_limit:.4g} N m is "
                                 f"below the {abs(tau[j]):.4g} N m joint {j + 1} of agent "
                                 f"{i + 1} needs at hover")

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
    def _rotors(self):
        """Rotors under the loops that command a moment (pd: its torque (2.16) is the body
        moment, geometric: (2.28)), strong enough to hover each agent with its share."""
        if self.agent.rotors is None:
            return self
        if self.manipulator is not None:
            raise ValueError("agent.rotors: aerial manipulators ([manipulator]) have their own "
                             "rotor model; remove [agent.rotors]")
        if self.attitude.loop == "ideal":
            raise ValueError("agent.rotors: attitude.loop = 'ideal' commands no moments to mix; "
                             "use 'pd' or 'geometric'")
        w = self.wind
        if self.agent.rotors.aero and w is not None and "drag" in w.model_fields_set and w.drag:
            raise ValueError("wind.drag: with agent.rotors.aero the rotor and frame drag are "
                             "the agents' drag (in the wind); remove wind.drag")
        v, g = self.agent.rotors.vehicle_set(), self.simulation.gravity
        most = v.n_rotors * v.k_eta * v.omega_max ** 2
        for i, a in enumerate(self.agents):
            need = ((a.mass or self.agent.mass) + self.payload.mass / len(self.agents)) * g
            if most <= need:
                raise ValueError(f"agent.rotors.omega_max: {v.n_rotors} rotors at "
                                 f"{v.omega_max:g} rad/s give {most:.4g} N, not above the "
                                 f"{need:.4g} N agent {i + 1} and its payload share weigh")
        return self

    @model_validator(mode="after")
    def _control_rate(self):
        """A sampled controller's period is a whole number of steps, and the output times are
        samples (so that the logged controller signals are those held)."""
        if self.control.rate is None:
            return self
        sim = self.simulation
        if sim.method == "dopri5":
            raise ValueError("control.rate: a sampled controller needs a fixed step "
                             "(simulation.method rk4 or rk8), not dopri5")
        period = 1.0 / self.control.rate
        for what, ratio in (("1 / control.rate must be a whole multiple of simulation.dt",
                             period / sim.dt),
                            ("simulation.output_dt must be a whole multiple of 1 / control.rate",
                             sim.output_dt / period)):
            if not (ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio):
                raise ValueError(f"control.rate: {what} ({ratio:.6g})")
        return self

    @model_validator(mode="after")
    def _sensors(self):
        """Sensors feed a sampled controller: each is sampled at the controller's samples, so
        its rate divides control.rate, which is at most the plant's step rate."""
        if self.sensors is None:
            return self
        if self.control.rate is None:
            raise ValueError("sensors: the controllers read the sensors at their samples; set "
                             "control.rate (Hz)")
        why = {"sensing": "[sensing]'s noise is the other measurement model; give one of them",
               "cable": "the cable controller reads the payload's state, which no sensor here "
                        "measures",
               "manipulator": "aerial manipulators' laws read no velocity or attitude"}
        for what, off in (("sensing", self.sensing is not None),
                          ("cable", self.control.law == "cable"),
                          ("manipulator", self.manipulator is not None)):
            if off:
                raise ValueError(f"sensors: not with {what}: {why[what]}")
        if self.sensors.imu is not None and self.attitude.loop == "ideal":
            raise ValueError("sensors.imu: attitude.loop = 'ideal' has no attitude loop to read "
                             "the gyroscope")
        step, control = 1.0 / self.simulation.dt, self.control.rate
        for name in ("imu", "mocap", "force"):
            sensor = getattr(self.sensors, name)
            if sensor is None:
                continue
            where, rate = f"sensors.{name}.rate", sensor.rate
            if rate > step * (1.0 + 1e-9):
                raise ValueError(f"{where}: {rate:g} Hz is above the plant's step rate {step:g} Hz "
                                 "(1 / simulation.dt)")
            ratio = control / rate
            if not (ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio):
                raise ValueError(f"{where}: {rate:g} Hz must be control.rate = {control:g} Hz "
                                 "divided by a whole number (the sensors are sampled at the "
                                 "controller's samples)")
        return self

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.agents)
        rigid = self.payload.kind == "rigid"
        if rigid and self.manipulator is not None:
            raise ValueError("payload.kind: aerial manipulators ([manipulator], Ch. 6) carry a "
                             "point-mass payload, not 'rigid'")
        if rigid and self.cable is None:
            self._check_rigid()
        elif self.control.law == "attitude":
            raise ValueError("control.law: 'attitude' (5.19) needs payload.kind = 'rigid'")
        shape = self.control.setpoint_shape
        if any(t.value[1] or t.value[2] for t in shape):
            raise ValueError("control.setpoint_shape: the shape s(t) of f_i^d is the first "
                             "component; the others are unused and must be 0")
        if rigid and [t.row() for t in shape] != [Term(value=[1.0, 0.0, 0.0]).row()]:
            raise ValueError("control.setpoint_shape: law = 'attitude' sets f^d by (5.21); "
                             "the shape applies to the point-mass laws only")
        self._check_agent_gains()
        findings = self.setpoint_findings()
        if findings and not self.control.allow_unbalanced_setpoints:
            raise ValueError(f"{findings[0]} (control.allow_unbalanced_setpoints = true runs "
                             "it anyway, to study what happens)")
        if self.control.estimation.graph is not None:
            from .graph import laplacian  # noqa: PLC0415 (graph imports this module's types)
            try:
                laplacian(self.control.estimation.graph, n)
            except ValueError as e:
                raise ValueError(f"control.estimation.{e}") from None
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

    def _check_agent_gains(self):
        """Per-agent gains and lifts only where the law has them; lifts for all or none."""
        uses = {"K": self.control.law == "attitude",
                "estimation_gain": self.control.law in ("adaptive", "consensus"),
                "consensus_gain": self.control.law == "consensus",
                "lift": self.control.law == "known"}
        for i, a in enumerate(self.agents):
            for name, used in uses.items():
                if getattr(a, name) is not None and not used:
                    raise ValueError(f"agents.{i}.{name}: not a gain of control.law = "
                                     f"'{self.control.law}'")
        if self.control.estimation.consensus_gain is not None and self.control.law != "consensus":
            raise ValueError("control.estimation.consensus_gain: only for control.law = "
                             "'consensus' (4.16)")
        given = [a.lift is not None for a in self.agents]
        if any(given) and not all(given):
            raise ValueError(f"agents.{given.index(False)}.lift: give every agent's lift or "
                             "none (none: the equal share M_c g / N)")

    def lifts(self) -> np.ndarray:
        """Each agent's lift f_z^d / s(t) of the known-mass law (N): as given, or the equal
        share M_c g / N (3.2)."""
        if self.agents[0].lift is not None:
            return np.array([a.lift for a in self.agents], dtype=float)
        return np.full(len(self.agents), self.payload.mass / len(self.agents)
                       * self.simulation.gravity)

    def setpoint_findings(self) -> list[str]:
        """The force setpoints' contradictions of what the law assumes, one line each: the
        point-mass laws' f_i^d = s(t) M_c g / N e3 + squeeze (3.2)-(3.3), (4.3) with squeezes
        that cancel and no z squeeze, carried weight s -> 1 (known mass) or s -> s_inf > 0
        (estimated mass); a rigid payload's squeezes with no net force or moment (5.21).
        Without a contact law nothing is carried and nothing is checked."""
        if self.contact.law == "none":
            return []
        grid = np.linspace(0.0, self.simulation.t_final, 257)
        s = np.stack([timelaws.values([t.row() for t in a.squeeze], grid) for a in self.agents],
                     axis=1)                                                   # (K, N, 3)
        out = []
        if self.payload.kind == "rigid":   # payload frame; with no net force the moment
            r = np.array([a.attachment for a in self.agents])   # is the same about any point
            F = np.abs(s.sum(axis=1)).max()
            tau = np.abs(np.cross(r, s).sum(axis=1)).max()
            if max(F, tau) > 1e-9 * max(1.0, np.abs(s).max()):
                out.append(f"agents.squeeze: squeeze forces on a rigid payload must be internal "
                           f"(no net force or moment, Lambda s = 0 (5.21)); found a net force "
                           f"up to {F:.3g} N and moment up to {tau:.3g} N m, which the law "
                           "would project away")
            return out
        total = np.abs(s.sum(axis=1)).max(axis=0)
        if total[:2].max() > 1e-9:
            out.append("agents.squeeze: x and y components must sum to zero over the agents "
                       f"at all times (3.3), largest sum {total[:2].max():.3g} N")
        z = np.abs(s[:, :, 2]).max()
        if z > 0:
            lift = ("s(t) M_c g / N (3.2), or s(t) agents[].lift" if self.control.law == "known"
                    else "s(t) M_hat_i g (4.3)")
            out.append("agents.squeeze: the z components must be 0: the force law gives each "
                       f"agent its lift f_z^d = {lift}; found {z:.3g} N")
        s_inf = timelaws.final_value([t.row() for t in self.control.setpoint_shape])[0]
        found = ("it oscillates or grows without end" if np.isnan(s_inf) else
                 f"it settles at {s_inf:.6g}")
        if self.control.law == "known" and not abs(s_inf - 1.0) <= 1e-9:
            out.append("control.setpoint_shape: the known-mass law needs sum_i f_z^d = M_c g "
                       f"(3.2), a shape s(t) that settles at 1; {found}")
        weight = self.payload.mass * self.simulation.gravity
        if self.control.law == "known" and not abs(self.lifts().sum() - weight) <= 1e-9 * weight:
            out.append(f"agents.lift: the lifts must sum to M_c g = {weight:.6g} N (3.2); they "
                       f"sum to {self.lifts().sum():.6g} N")
        if self.control.law != "known" and not s_inf > 0:
            out.append("control.setpoint_shape: with an estimated mass f_z^d = s(t) M_hat_i g "
                       "(4.3) carries the payload only if s(t) settles at a positive value; "
                       f"{found}")
        return out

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
        # Squeeze inputs are projected on the null space of Lambda (5.21) by the closed form
        # the core uses (payload_attitude.wrench_split: centroid r_bar, G = sum |d|^2 I - d d^T);
        # check Lambda f_N = 0 where they are largest: a near-collinear layout leaves a residual.
        grid = np.linspace(0.0, self.simulation.t_final, 65)
        s = np.stack([timelaws.values([t.row() for t in a.squeeze], grid) for a in self.agents],
                     axis=1)                                        # (K, N, 3), payload frame
        d = r - r.mean(axis=0)
        G = (d * d).sum() * np.eye(3) - d.T @ d
        F, tau = s.sum(axis=1), np.cross(r, s).sum(axis=1)
        omega = np.linalg.solve(G, (tau - np.cross(r.mean(axis=0), F)).T).T
        f_N = s - F[:, None, :] / len(r) - np.cross(omega[:, None, :], d)
        res = np.maximum(np.abs(f_N.sum(axis=1)).max(axis=1),
                         np.abs(np.cross(r, f_N).sum(axis=1)).max(axis=1))
        worst = (res / np.maximum(1.0, np.abs(s).max(axis=(1, 2)))).max()
        if worst > 1e-9:
            raise ValueError(f"agents.squeeze: the null-space projection leaves Lambda f_N = "
                             f"{worst:.3g} (relative): the attachments are nearly collinear")

    @property
    def n(self) -> int:
        return len(self.agents)


def warnings_of(sc: Scenario) -> list[str]:
    """Warnings about a valid scenario: setpoints let through by allow_unbalanced_setpoints,
    a link drop that disconnects the consensus graph."""
    from .graph import is_connected, laplacian, link_dropped  # noqa: PLC0415

    out = sc.setpoint_findings() if sc.control.allow_unbalanced_setpoints else []
    out += cable_findings(sc)
    if sc.control.law != "consensus":
        return out
    L = laplacian(sc.control.estimation.graph, sc.n)
    for f in sorted((f for f in sc.faults if f.kind == "link_drop"), key=lambda f: f.time):
        L = link_dropped(L, *f.link)
        if not is_connected(L):
            out.append(f"faults: after link {f.link[0]}-{f.link[1]} drops at t = {f.time:g} s "
                       "the consensus graph is disconnected: the estimates of each part "
                       "converge separately and their sum is no longer guaranteed (4.2.1)")
    return out


def _rotation(q) -> np.ndarray:
    """R of a unit quaternion [q0, qv] (5.1), by scipy (geometry.py's is compiled)."""
    from scipy.spatial.transform import Rotation  # noqa: PLC0415 (the schema loads fast)
    return Rotation.from_quat(np.roll(np.asarray(q, dtype=float), -1)).as_matrix()


def cable_start(sc: Scenario, i: int) -> np.ndarray:
    """Where agent i starts with cables: ``agents[i].position``, or its rest length L_i
    straight above its attachment point a_i = x_c + R_c r_i."""
    a = sc.agents[i]
    if a.position is not None:
        return np.array(a.position, dtype=float)
    R_c = _rotation(sc.payload.attitude) if sc.payload.kind == "rigid" else np.eye(3)
    L = a.cable_length or sc.cable.length
    return np.array(sc.payload.position) + R_c @ np.array(a.attachment) + [0.0, 0.0, L]


def cable_findings(sc: Scenario) -> list[str]:
    """Cables that start stretched (an agent farther from its attachment point than the rest
    length): valid, reported, so that the jerk of the first instant is no surprise."""
    if sc.cable is None:
        return []
    R_c = _rotation(sc.payload.attitude) if sc.payload.kind == "rigid" else np.eye(3)
    out = []
    for i, a in enumerate(sc.agents):
        L = a.cable_length or sc.cable.length
        d = np.linalg.norm(cable_start(sc, i) - np.array(sc.payload.position)
                           - R_c @ np.array(a.attachment))
        if d > L * (1 + 1e-12):
            out.append(f"agents.{i}.position: cable {i + 1} starts taut, stretched by "
                       f"{d - L:.3g} m (|d| = {d:.6g} m > L = {L:g} m): its tension starts at "
                       f"k_c (|d| - L) = {sc.cable.stiffness * (d - L):.3g} N")
    return out
