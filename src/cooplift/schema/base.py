"""Shared pieces of the scenario schema: the base model, its errors, vectors, gain matrices
and the time-law terms of references."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from .. import timelaws

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]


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
