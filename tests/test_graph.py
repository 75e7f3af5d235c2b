"""The consensus graph's checks (4.2.1)."""

import numpy as np
import pytest

from cooplift.graph import laplacian
from cooplift.schema import Graph


def test_connectivity_does_not_depend_on_the_scale_of_the_weights():
    w = 1e-10   # lambda_2 of this path is 1e-10: a threshold on it would call it disconnected
    L = laplacian(Graph(adjacency=[[0, w, 0], [w, 0, w], [0, w, 0]]), 3)
    assert np.array_equal(L, [[w, -w, 0], [-w, 2 * w, -w], [0, -w, w]])
    with pytest.raises(ValueError, match="graph: disconnected; the consensus law needs a "
                                         r"connected graph \(4.2.1\)"):
        laplacian(Graph(adjacency=[[0, w, 0], [w, 0, 0], [0, 0, 0]]), 3)


def test_a_single_agent_is_connected():
    assert laplacian(Graph(edges=[]), 1).tolist() == [[0.0]]


def test_weighted_edges_give_the_laplacian_of_their_adjacency():
    """[i, j, w] puts w in a_ij = a_ji; [i, j] puts 1 (4.21)."""
    L = laplacian(Graph(edges=[[1, 2, 0.5], [2, 3]]), 3)
    A = np.array([[0, 0.5, 0], [0.5, 0, 1.0], [0, 1.0, 0]])
    assert np.array_equal(L, np.diag(A.sum(axis=1)) - A)


@pytest.mark.parametrize("edges, text", [
    ([[1, 2, 0.0]], "the weight must be positive"),
    ([[1, 2, -1.0]], "the weight must be positive"),
    ([[1.5, 2]], "agents are numbered by integers from 1"),
])
def test_bad_weighted_edges_are_refused_by_the_schema(edges, text):
    with pytest.raises(ValueError, match=text):
        Graph(edges=edges)


def test_an_edge_given_twice_is_refused():
    with pytest.raises(ValueError, match="graph.edges: edge 2-1 is given twice"):
        laplacian(Graph(edges=[[1, 2, 1.0], [2, 1, 3.0], [2, 3]]), 3)
