"""The cable controller's tension distribution, in plain numpy (the schema checks it, the
assembly gives it to the compiled controller, control/cable.py).

The cable forces mu_i on the payload (payload frame) that make the wrench W = (F, M) are
mu = P^+ W + mu_s with the wrench map P = [I ... I; hat(r_1) ... hat(r_N)] (a point mass: its
force rows only) and mu_s a spread term projected on the null space of P, so that it changes
no wrench: the same pseudo-inverse-plus-null-space structure as the thesis's (5.21).
"""

from __future__ import annotations

import numpy as np


def wrench_map(r) -> np.ndarray:
    """P (6, 3N) of attachment points r (N, 3): force rows, then moment rows."""
    r = np.asarray(r, dtype=float)
    P = np.zeros((6, 3 * len(r)))
    for i, (x, y, z) in enumerate(r):
        P[:3, 3 * i:3 * i + 3] = np.eye(3)
        P[3:, 3 * i:3 * i + 3] = [[0, -z, y], [z, 0, -x], [-y, x, 0]]
    return P


def distribution(r, rigid: bool, spread: float, weight: float):
    """P^+ (3N, 6) and the spread term mu_s (3N,) of attachment points r (N, 3), payload
    frame. A point mass uses the force rows of P only (the moment columns of P^+ are zero).
    Before its projection the spread gives cable i the horizontal force tan(spread) weight / N
    outward from the centroid of the attachments (none where they coincide)."""
    r = np.asarray(r, dtype=float)
    n, rows = len(r), 6 if rigid else 3
    P = wrench_map(r)[:rows]
    pinv = np.zeros((3 * n, 6))
    pinv[:, :rows] = np.linalg.pinv(P)
    d = r - r.mean(axis=0)
    d[:, 2] = 0.0
    norm = np.linalg.norm(d, axis=1)
    out = np.zeros((n, 3))
    ok = norm > 1e-9 * max(1.0, np.abs(r).max())
    out[ok] = d[ok] / norm[ok, None] * np.tan(spread) * weight / n
    mu_s = out.ravel() - pinv[:, :rows] @ (P @ out.ravel())
    return pinv, mu_s


def hover_forces(r, rigid: bool, spread: float, weight: float, R_d=np.eye(3)) -> np.ndarray:
    """The cable forces (N, 3), inertial frame, that the distribution asks for to hold the
    payload's weight at rest at attitude R_d."""
    pinv, mu_s = distribution(r, rigid, spread, weight)
    W = np.concatenate([R_d.T @ [0.0, 0.0, weight], np.zeros(3)])
    return (pinv @ W + mu_s).reshape(-1, 3) @ R_d.T
