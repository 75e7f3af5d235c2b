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


@njit(cache=True, error_model="numpy", inline="always")
def evaluate(terms, t, first, stop):
    """Value, first and second time derivative (three 3-tuples) at time t of the reference
    made of rows ``first:stop`` of ``terms``.

    Derivatives are those of the active pieces: a jump between windows has no impulse.
    """
    v0 = v1 = v2 = d0 = d1 = d2 = a0 = a1 = a2 = 0.0
    for k in range(first, stop):
        if t < terms[k, 1] or t >= terms[k, 2]:
            continue
        s, s1, s2 = _law(int(terms[k, 0]), t, terms[k, 1], terms[k, 3], terms[k, 4])
        x, y, z = terms[k, 5], terms[k, 6], terms[k, 7]
        v0, v1, v2 = v0 + x * s, v1 + y * s, v2 + z * s
        d0, d1, d2 = d0 + x * s1, d1 + y * s1, d2 + z * s1
        a0, a1, a2 = a0 + x * s2, a1 + y * s2, a2 + z * s2
    return (v0, v1, v2), (d0, d1, d2), (a0, a1, a2)
