"""``[control]``: the force law, its estimator and graph, the payload-attitude law, the cable
controller and its path."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, field_validator, model_validator

from .base import (
    REFERENCE_INPUT,
    Pos,
    Reference,
    Term,
    Vec3,
    _gain_matrix,
    _length,
    _Model,
    _terms,
)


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
