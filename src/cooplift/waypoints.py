"""A payload path through waypoints: minimum-snap or minimum-jerk piecewise polynomials.

Through waypoints p_0 .. p_S at times t_0 < ... < t_S, the path that minimizes the integral of
the squared r-th derivative (r = 4, snap; r = 3, jerk) is, on each segment, a polynomial of
degree 2r - 1 (its Euler-Lagrange equation is p^(2r) = 0), continuous with its derivatives up
to order 2r - 2 at the interior waypoints, starting and ending at rest (derivatives 1 .. r - 1
zero). These conditions are 2rS linear equations for the 2rS coefficients; they are solved per
axis in each segment's normalized time s = (t - t_k) / h_k, which keeps the system well
conditioned for segments of any length. Minimum snap gives a path continuous to the sixth
derivative, minimum jerk to the fourth: both more than the controllers use (the cable
controller x^d'', the thesis's laws v^d'' = x^d''').

With ``stops`` the path instead comes to rest at every waypoint (each segment is the
two-waypoint problem): no overshoot between waypoints, at the cost of stopping.

Before t_0 the path rests at p_0, after t_S at p_S. The path enters the reference table
(timelaws.py) as terms c_j (t - t_k)^j of the POWER law, one per coefficient and segment:
:func:`rows` gives those of the position and of the velocity.
"""

from __future__ import annotations

from math import comb, factorial

import numpy as np

from . import timelaws

ORDERS = {"snap": 4, "jerk": 3}


def _basis(deg, s, k):
    """Row of the k-th derivative (in s) of [1, s, ..., s^deg] at s."""
    return np.array([factorial(j) / factorial(j - k) * s ** (j - k) if j >= k else 0.0
                     for j in range(deg + 1)])


def coefficients(times, points, order: str = "snap", stops: bool = False) -> np.ndarray:
    """Coefficients (S, 2r, 3) of each segment's polynomial in t - t_k (SI units); with
    ``stops`` the path comes to rest at every waypoint (each segment rest to rest)."""
    if stops and len(times) > 2:
        return np.concatenate([coefficients(times[k:k + 2], points[k:k + 2], order)
                               for k in range(len(times) - 1)])
    t = np.asarray(times, dtype=float)
    P = np.asarray(points, dtype=float)
    r = ORDERS[order]
    S, m = len(t) - 1, 2 * r
    h = np.diff(t)
    A = np.zeros((m * S, m * S))
    B = np.zeros((m * S, 3))
    row = 0
    for k in range(S):   # positions at both ends of each segment
        c = slice(m * k, m * k + m)
        A[row, c], B[row] = _basis(m - 1, 0.0, 0), P[k]
        A[row + 1, c], B[row + 1] = _basis(m - 1, 1.0, 0), P[k + 1]
        row += 2
    for k in range(S - 1):   # derivatives 1 .. 2r-2 continuous at interior waypoints (in t)
        for d in range(1, m - 1):
            A[row, m * k:m * k + m] = _basis(m - 1, 1.0, d) / h[k] ** d
            A[row, m * (k + 1):m * (k + 1) + m] = -_basis(m - 1, 0.0, d) / h[k + 1] ** d
            row += 1
    for d in range(1, r):   # at rest at both ends
        A[row, :m] = _basis(m - 1, 0.0, d)
        A[row + 1, m * (S - 1):] = _basis(m - 1, 1.0, d)
        row += 2
    X = np.linalg.solve(A, B).reshape(S, m, 3)
    return X / h[:, None, None] ** np.arange(m)[None, :, None]   # s^j = (t - t_k)^j / h^j


def evaluate(times, points, t, order: str = "snap", derivative: int = 0,
             stops: bool = False) -> np.ndarray:
    """The path's ``derivative``-th derivative at times t (K, 3), in plain numpy."""
    C = coefficients(times, points, order, stops)
    tk = np.asarray(times, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(C) - 1)
    tau = np.clip(t, tk[0], tk[-1]) - tk[k]
    out = np.zeros((t.size, 3))
    for j in range(derivative, C.shape[1]):
        out += (factorial(j) / factorial(j - derivative) * tau ** (j - derivative))[:, None] * C[k, j]
    if derivative:
        out[(t < tk[0]) | (t > tk[-1])] = 0.0
    return out


def rows(times, points, order: str = "snap", derivative: int = 0,
         stops: bool = False) -> list[list[float]]:
    """Reference-table terms (timelaws.ROW columns) of the path (``derivative`` = 0) or of its
    velocity (1): POWER terms on each segment, constants before and after."""
    C = coefficients(times, points, order, stops)
    t = [float(x) for x in times]
    out = []
    if derivative == 0:
        out.append([timelaws.CONST, -np.inf, t[0], 0.0, 0.0, *map(float, points[0])])
        out.append([timelaws.CONST, t[-1], np.inf, 0.0, 0.0, *map(float, points[-1])])
    for k in range(len(C)):
        for j in range(derivative, C.shape[1]):
            c = comb(j, derivative) * factorial(derivative) * C[k, j]
            out.append([timelaws.POWER, t[k], t[k + 1], float(j - derivative), 0.0,
                        *map(float, c)])
    return out
