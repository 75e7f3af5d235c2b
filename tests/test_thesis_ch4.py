"""Thesis Ch. 4: adaptive mass estimation (4.1) and lift consensus (4.16)."""

import numpy as np
import pytest

import cooplift as cl
from cooplift.schema import ScenarioError

from _support import path, ring, star, team

G = 9.81


@pytest.fixture(scope="module")
def runs():
    return {n: cl.simulate(cl.load_scenario(f"thesis/{n}")) for n in ("4.1.3", "4.2.5", "4.2.6")}


def test_adaptive_law_recovers_the_mass_in_sum(runs):
    M = runs["4.1.3"]["M_hat"][-1]
    assert M.sum() == pytest.approx(1.5, abs=2e-3)
    # without consensus each keeps its initial offset (Remark 4.1; docs/thesis-notes.md, Ch. 4)
    assert np.allclose(M, [0.6, 0.9], atol=2e-3)
    assert np.allclose(runs["4.1.3"]["f"][-1, :, 2], M * G, atol=1e-3)  # f_i -> M_hat_i g (4.3)


@pytest.mark.parametrize("name", ["4.2.5", "4.2.6"])
def test_consensus_shares_the_mass_equally(runs, name):
    r = runs[name]
    assert np.allclose(r["M_hat"][-1], 0.5, atol=2e-3)
    assert np.allclose(r["v"][-1], r["v_d"][-1, 0], atol=1e-3)
    assert np.allclose(r["f"][-1], r["f_d"][-1], atol=5e-3)


def test_printed_sign_of_the_adaptive_law_diverges():
    sc = cl.variant(cl.load_scenario("thesis/4.1.3"), {"control.estimation.sign": "printed"})
    r = cl.simulate(sc)
    assert (not r.ok) or abs(r["M_hat"][-1].sum() - 1.5) > 1.0
    good = cl.simulate(cl.load_scenario("thesis/4.1.3"))
    assert good.ok and abs(good["M_hat"][-1].sum() - 1.5) < 2e-3


def test_without_consensus_the_sum_converges_but_estimates_stay_apart():
    """Remark 4.1."""
    sc = cl.variant(cl.load_scenario("thesis/4.2.5"), {"control.law": "adaptive"})
    M = cl.simulate(sc)["M_hat"][-1]
    assert M.sum() == pytest.approx(1.5, abs=5e-3)
    assert M.max() - M.min() > 0.3


@pytest.mark.parametrize("n,graph", [(2, path), (3, path), (3, star), (6, ring), (6, path),
                                     (6, star)])
def test_W_never_increases_with_ideal_actuation(n, graph):
    traj = cl.simulate(team(n, graph(n), dt=0.0005, output_dt=0.001, t_final=8.0))
    W = traj["V"] + traj["V2"]
    assert W[-1] < 0.2 * W[0]
    assert np.diff(W).max() < 1e-9 * W[0]


def test_six_agents_with_a_cubic_contact_law_converge():
    sc = team(6, ring(6), contact={"law": "cubic", "stiffness": 1e6}, loop="pd", t_final=40.0,
              constant=False)
    r = cl.simulate(sc)
    assert r.ok
    assert np.allclose(r["M_hat"][-1], 1.5 / 6, atol=2e-3)
    assert np.allclose(r["v"][-1], [1.0, 0.5, 0.0], atol=1e-3)
    assert np.abs(r["f_error"][-1]).max() < 0.01


BAD_GRAPHS = [
    ({"edges": [[1, 2]]}, "disconnected"),
    ({"edges": [[1, 2], [1, 3]], "directed": True}, "undirected"),
    ({"edges": [[1, 1], [1, 2], [2, 3]]}, "self-loop"),
    ({"edges": [[1, 2], [2, 4]]}, "node 4 is outside 1..3"),
    ({"laplacian": [[1, -1, 0], [0, 1, -1], [-1, 0, 1]]}, "symmetric"),
    ({"adjacency": [[0, 1, 1], [1, 0, 0], [1, 0, 0]], "edges": [[1, 2]]}, "exactly one"),
]


@pytest.mark.parametrize("graph,message", BAD_GRAPHS)
def test_bad_graphs_are_rejected_with_the_rule(graph, message):
    with pytest.raises(ScenarioError, match=message) as e:
        cl.load_scenario("thesis/4.2.5", {"control.estimation.graph": graph})
    assert "\n" not in str(e.value) and "graph" in str(e.value)


@pytest.mark.parametrize("gain", [-1.0, 0.0])
def test_non_positive_estimation_gain_is_rejected(gain):
    with pytest.raises(ScenarioError, match="control.estimation.gain: Input should be greater"):
        cl.load_scenario("thesis/4.2.5", {"control.estimation.gain": gain})
