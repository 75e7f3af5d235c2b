"""Decentralized force laws: known mass (3.1)-(3.3), adaptive mass (4.1)-(4.3), lift consensus
(4.16)-(4.24)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from ..jit import jit


class Adaptive(NamedTuple):
    """Payload-mass estimation (4.1), with lift consensus (4.16) over a graph; the gains
    gamma_i (lambda_i) are per agent, in ``Core.agent``.

    The Laplacian (4.21) in compressed rows (diagonal included, columns ascending), so that
    the consensus term costs one product per edge: agent i's row is ``indices[indptr[i]:
    indptr[i + 1]]``; ``weights[k]`` holds its entries after the k-th link drop, at
    ``drops[k - 1]`` (row 0: the initial graph; no graph, no entries).
    """

    sign: float           # -1: the sign the proof needs; +1: as printed in (4.1)
    indptr: np.ndarray    # (N + 1,) int64
    indices: np.ndarray   # (nnz,) int64
    weights: np.ndarray   # (drops + 1, nnz)
    drops: np.ndarray     # (drops,) link-drop times (s), ascending


@jit
def commanded_force(Gamma, v, v_d, f_d, m, g):
    """Force command F_i = -Gamma_i (x_i' - v^d) + f_i^d + m_i g e3 (3.1), (4.2), (4.22).

    ``Gamma`` is a 3x3 array (or nested tuple); vectors are arrays or tuples; returns a tuple.
    """
    e0, e1, e2 = v[0] - v_d[0], v[1] - v_d[1], v[2] - v_d[2]
    return (f_d[0] - (Gamma[0][0] * e0 + Gamma[0][1] * e1 + Gamma[0][2] * e2),
            f_d[1] - (Gamma[1][0] * e0 + Gamma[1][1] * e1 + Gamma[1][2] * e2),
            f_d[2] - (Gamma[2][0] * e0 + Gamma[2][1] * e1 + Gamma[2][2] * e2) + m * g)


@jit
def mass_estimate_rate(gain, sign, xi_z, ratio, consensus):
    """Rate of agent i's payload-mass estimate, ``lambda_i sign xi_z - mu_i (L M_hat)_i``,
    with the consensus gain mu_i = ratio lambda_i.

    ``xi_z = (x_i' - v^d)^T e3`` and ``consensus = (L M_hat)_i`` with L the graph Laplacian
    (4.21). With sign = -1 and no graph this is the adaptive law (4.1) with the sign its proof
    (4.14) needs (the thesis prints +gamma, which diverges: docs/thesis-notes.md); with the
    graph it is the lift-consensus law (4.16), since sum_{j in N_i} (M_j - M_i) = -(L M)_i,
    which has mu_i = lambda_i (ratio 1, and then these are its bits).
    """
    return gain * (sign * xi_z - ratio * consensus)


@jit
def consensus(law, t, x, base, stride, i):
    """(L x)_i of (4.16) for the values x[base + stride j] of the agents j, with the graph in
    force at t (after the link drops before t), over agent i's neighbours only."""
    k = 0
    for j in range(law.drops.size):
        if t >= law.drops[j]:
            k = j + 1
    total = 0.0
    for e in range(law.indptr[i], law.indptr[i + 1]):
        total += law.weights[k, e] * x[base + stride * law.indices[e]]
    return total
