"""Time-varying reference signals (v^d(t), f^d(t), setpoint shapes) as compiled term tables.

A reference is a sum of terms ``value * s(t)`` where ``value`` is a 3-vector and ``s`` one of a
few scalar time laws, each active on a window ``t_from <= t < t_until``. Piecewise signals are
terms with adjacent windows. This is expressive enough for every reference in the thesis
(exponential ramps ``1 - exp(-t/tau)``, piecewise constants, sinusoidal turns) and it lets a
scenario file state them without Python code. Each term is one row of a float array:

    [law, t_from, t_until, a, b, v_x, v_y, v_z]

and a scenario's references are one table of such rows, each naming its reference in an extra
column (:func:`evaluate_into`).

with ``law`` one of the constants below and ``a``, ``b`` its parameters:

* CONST : s = 1
* RAMP  : s = 1 - exp(-(t - t_from)/a)           (the (1 - e^-t) of 3.2.2 for a = 1, t_from = 0)
* DECAY : s = exp(-(t - t_from)/a)
* SIN   : s = sin(a t + b)                        (a: angular frequency rad/s, b: phase rad)
* COS   : s = cos(a t + b)
* LINEAR: s = t - t_from
"""

from __future__ import annotations

import numpy as np
from numba import njit

CONST, RAMP, DECAY, SIN, COS, LINEAR = 0, 1, 2, 3, 4, 5
LAW_NAMES = {"const": CONST, "ramp": RAMP, "decay": DECAY, "sin": SIN, "cos": COS, "linear": LINEAR}
ROW = 8          # columns of a term
TARGET = ROW     # the extra column of a scenario's reference table (evaluate_into)


@njit(cache=True, error_model="numpy")
def _law(law, t, t0, a, b):
    """Scalar law s(t) and its first two derivatives."""
    if law == CONST:
        return 1.0, 0.0, 0.0
    if law == RAMP:
        e = np.exp(-(t - t0) / a)
        return 1.0 - e, e / a, -e / (a * a)
    if law == DECAY:
        e = np.exp(-(t - t0) / a)
        return e, -e / a, e / (a * a)
    if law == SIN:
        s, c = np.sin(a * t + b), np.cos(a * t + b)
        return s, a * c, -a * a * s
    if law == COS:
        s, c = np.sin(a * t + b), np.cos(a * t + b)
        return c, -a * s, -a * a * c
    return t - t0, 1.0, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def evaluate_into(table, t, out):
    """Every reference of a scenario at time t, in one pass over one table.

    Each row is a term (layout above) plus, in column TARGET, the offset in ``out`` of its
    reference's block [value (3), rate (3), second rate (3)]. Every block named by a row is
    zeroed, then each active term adds to its block. Consecutive rows with the same law and
    parameters share one evaluation (the thesis drives all its references with one ramp), so
    sort the table by law. Derivatives are those of the active pieces: a jump between windows
    has no impulse.
    """
    for k in range(table.shape[0]):
        o = int(table[k, TARGET])
        for j in range(9):
            out[o + j] = 0.0
    law, t0, a, b = -1.0, 0.0, 0.0, 0.0
    s = s1 = s2 = 0.0
    for k in range(table.shape[0]):
        if t < table[k, 1] or t >= table[k, 2]:
            continue
        if table[k, 0] != law or table[k, 1] != t0 or table[k, 3] != a or table[k, 4] != b:
            law, t0, a, b = table[k, 0], table[k, 1], table[k, 3], table[k, 4]
            s, s1, s2 = _law(int(law), t, t0, a, b)
        o = int(table[k, TARGET])
        for j in range(3):
            v = table[k, 5 + j]
            out[o + j] += v * s
            out[o + 3 + j] += v * s1
            out[o + 6 + j] += v * s2


@njit(cache=True, error_model="numpy")
def evaluate_grid(table, times, width):
    """:func:`evaluate_into` at each of ``times``, one row of ``width`` values each."""
    out = np.zeros((times.size, width))
    for k in range(times.size):
        evaluate_into(table, times[k], out[k])
    return out
