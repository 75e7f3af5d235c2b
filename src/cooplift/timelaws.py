"""Time laws of the reference signals, and reference tables (references.py compiles them).

A reference is a sum of terms ``value * s(t)`` where ``value`` is a 3-vector and ``s`` one of a
few scalar time laws, each active on a window ``t_from <= t < t_until``. Piecewise signals are
terms with adjacent windows. This is expressive enough for every reference in the thesis
(exponential ramps ``1 - exp(-t/tau)``, piecewise constants, sinusoidal turns) and it lets a
scenario file state them without Python code. Each term is one row of a float array:

    [law, t_from, t_until, a, b, v_x, v_y, v_z]

and a scenario's references are one table of such rows, each naming in an extra column the
offset of its reference's block [value (3), rate (3), second rate (3)] in the signal row.
``law`` is one of the constants below and ``a``, ``b`` its parameters:

* CONST : s = 1
* RAMP  : s = 1 - exp(-(t - t_from)/a)           (the (1 - e^-t) of 3.2.2 for a = 1, t_from = 0)
* DECAY : s = exp(-(t - t_from)/a)
* SIN   : s = sin(a t + b)                        (a: angular frequency rad/s, b: phase rad)
* COS   : s = cos(a t + b)
* LINEAR: s = t - t_from
* POWER : s = (t - t_from)^a                      (a a whole number: a polynomial's monomial,
                                                   the pieces of a waypoint path, waypoints.py)

Plain Python and numpy: the schema evaluates references with it when it validates a scenario,
the compiled core through references.py.
"""

from __future__ import annotations

import numpy as np

CONST, RAMP, DECAY, SIN, COS, LINEAR, POWER = 0, 1, 2, 3, 4, 5, 6
LAW_NAMES = {"const": CONST, "ramp": RAMP, "decay": DECAY, "sin": SIN, "cos": COS, "linear": LINEAR}
ROW = 8          # columns of a term
TARGET = ROW     # the extra column of a scenario's reference table


def law(kind, t, t0, a, b):
    """Scalar law s(t) and its first two derivatives (t a float, or an array in Python)."""
    if kind == CONST:
        return 1.0, 0.0, 0.0
    if kind == RAMP:
        e = np.exp(-(t - t0) / a)
        return 1.0 - e, e / a, -e / (a * a)
    if kind == DECAY:
        e = np.exp(-(t - t0) / a)
        return e, -e / a, e / (a * a)
    if kind == SIN:
        s, c = np.sin(a * t + b), np.cos(a * t + b)
        return s, a * c, -a * a * s
    if kind == COS:
        s, c = np.sin(a * t + b), np.cos(a * t + b)
        return c, -a * s, -a * a * c
    if kind == LINEAR:
        return t - t0, 1.0, 0.0
    d = t - t0   # POWER; the rates' factors written so that a = 0, 1 divide nothing by d = 0
    if a == 0.0:
        return 1.0 + 0.0 * d, 0.0 * d, 0.0 * d
    if a == 1.0:
        return d, 1.0 + 0.0 * d, 0.0 * d
    return d ** a, a * d ** (a - 1.0), a * (a - 1.0) * d ** (a - 2.0)


def table(targets) -> np.ndarray:
    """One table of every term of ``[(offset, rows), ...]`` (rows as :data:`ROW` floats),
    sorted by law so that shared laws are evaluated once; a reference without terms gets a
    zero row so that its block is still written."""
    out = []
    for offset, rows in targets:
        zero = [CONST, 0.0, np.inf, 0.0, 0.0, 0.0, 0.0, 0.0]
        out += [list(r) + [offset] for r in rows] or [zero + [offset]]
    out.sort(key=lambda r: (r[0], r[1], r[3], r[4]))
    return np.array(out, dtype=float)


def values(rows, times) -> np.ndarray:
    """The reference of ``rows`` (terms) at ``times``, (K, 3): its value, not its rates."""
    times = np.asarray(times, dtype=float)
    out = np.zeros((times.size, 3))
    for r in rows:
        active = (times >= r[1]) & (times < r[2])
        with np.errstate(all="ignore"):   # the unused rates may overflow (tau = 1e-300)
            s = np.broadcast_to(law(int(r[0]), times, r[1], r[3], r[4])[0], times.shape)
        out += np.where(active, s, 0.0)[:, None] * np.asarray(r[5:8])
    return out


def final_value(rows) -> np.ndarray:
    """The limit of the reference of ``rows`` as t -> inf, (3,): the terms that never end
    (``t_until = inf``) give their value (const, ramp) or zero (decay); a component whose
    never-ending terms oscillate or grow (sin, cos, linear) has no limit: NaN."""
    out = np.zeros(3)
    for r in rows:
        if r[2] != np.inf or int(r[0]) == DECAY:
            continue
        v = np.asarray(r[5:8], dtype=float)
        out += v if int(r[0]) in (CONST, RAMP) else np.where(v != 0, np.nan, 0.0)
    return out
