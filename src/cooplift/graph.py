"""Communication topology of the lift-consensus law: Laplacian (4.21) and its checks."""

from __future__ import annotations

import numpy as np


def laplacian(graph, n: int) -> np.ndarray:
    """Laplacian L of (4.21) of an undirected, connected graph on agents 1..n.

    ``graph`` has one of ``edges`` (pairs of agent numbers from 1, with an optional third
    entry, the edge's weight a_ij > 0; 1 without), ``adjacency`` or
    ``laplacian``. Raises ``ValueError`` naming the rule for a directed or disconnected graph,
    a self-loop, or a node outside 1..n: the consensus proof (4.35)-(4.36) needs L symmetric
    with a null space spanned by 1_N.
    """
    if graph.edges is not None:
        if graph.directed:
            raise ValueError("graph.directed: the consensus law (4.16) needs an undirected graph")
        A = np.zeros((n, n))
        for edge in graph.edges:
            i, j, a = int(edge[0]), int(edge[1]), edge[2] if len(edge) == 3 else 1.0
            for k in (i, j):
                if not 1 <= k <= n:
                    raise ValueError(f"graph.edges: node {k} is outside 1..{n}")
            if i == j:
                raise ValueError(f"graph.edges: self-loop at node {i}")
            if A[i - 1, j - 1]:
                raise ValueError(f"graph.edges: edge {i}-{j} is given twice")
            A[i - 1, j - 1] = A[j - 1, i - 1] = a
        L = np.diag(A.sum(axis=1)) - A
    else:
        field = "adjacency" if graph.adjacency is not None else "laplacian"
        M = np.array(getattr(graph, field), dtype=float)
        if M.shape != (n, n):
            raise ValueError(f"graph.{field}: must be {n}x{n} for {n} agents, got {M.shape}")
        if not np.allclose(M, M.T):
            raise ValueError(f"graph.{field}: must be symmetric (undirected graph)")
        if field == "adjacency":
            if np.any(np.diag(M) != 0):
                raise ValueError("graph.adjacency: self-loop (non-zero diagonal)")
            if np.any(M < 0):
                raise ValueError("graph.adjacency: weights must be non-negative")
            L = np.diag(M.sum(axis=1)) - M
        else:
            off = M - np.diag(np.diag(M))
            if np.any(off > 0) or not np.allclose(M.sum(axis=1), 0.0):
                raise ValueError("graph.laplacian: off-diagonal entries must be <= 0 and rows "
                                 "must sum to zero (4.21)")
            L = M
    if not is_connected(L):
        raise ValueError("graph: disconnected; the consensus law needs a connected graph (4.2.1)")
    return L


def is_connected(L: np.ndarray) -> bool:
    """Whether the graph of a Laplacian is connected: one component of its non-zero pattern,
    whatever the scale of the weights (a threshold on lambda_2 is not scale-free). The diagonal
    adds only self-loops, which connect nothing."""
    # imported here: scipy.sparse is 0.3 s of importing the core, and only graphs need it
    from scipy.sparse import csr_array  # noqa: PLC0415
    from scipy.sparse.csgraph import connected_components  # noqa: PLC0415

    return connected_components(csr_array(L != 0), directed=False, return_labels=False) == 1


def link_dropped(L: np.ndarray, i: int, j: int) -> np.ndarray:
    """The Laplacian after the link between agents i and j (from 1) drops; ValueError if they
    were not linked."""
    a = -L[i - 1, j - 1]
    if a == 0:
        raise ValueError(f"link {i}-{j} is not in the consensus graph")
    out = L.copy()
    out[i - 1, j - 1] = out[j - 1, i - 1] = 0.0
    out[i - 1, i - 1] -= a
    out[j - 1, j - 1] -= a
    return out
