"""Time-varying reference signals (v^d(t), f^d(t), setpoint shapes) as compiled term tables.

A reference is a sum of terms ``value * s(t)`` where ``value`` is a 3-vector and ``s`` one of a
few scalar time laws, each active on a window ``t_from <= t < t_until``. Piecewise signals are
terms with adjacent windows. This is expressive enough for every reference in the thesis
(exponential ramps ``1 - exp(-t/tau)``, piecewise constants, sinusoidal turns) and it lets a
scenario file state them without Python code. Each term is one row of a float array:

    [law, t_from, t_until, a, b, v_x, v_y, v_z]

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
ROW = 8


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


@njit(cache=True, error_model="numpy")
def evaluate(terms, t, out):
    """Value, first and second time derivative of a reference at time t, into ``out[0:3]``,
    ``out[3:6]``, ``out[6:9]``. Derivatives are those of the active pieces: a jump between
    windows has no impulse."""
    for j in range(9):
        out[j] = 0.0
    for k in range(terms.shape[0]):
        if t < terms[k, 1] or t >= terms[k, 2]:
            continue
        s, s1, s2 = _law(int(terms[k, 0]), t, terms[k, 1], terms[k, 3], terms[k, 4])
        for j in range(3):
            v = terms[k, 5 + j]
            out[j] += v * s
            out[3 + j] += v * s1
            out[6 + j] += v * s2
