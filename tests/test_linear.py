"""cl.linearize against closed forms (docs/linear-analysis.md), settling times against runs."""

import numpy as np
import pytest

import cooplift as cl
from cooplift import linear

K_SPRING, G = 2.5e4, 9.81
GAMMA = [10.0, 12.0, 25.0]   # distinct per axis: no eigenvalue repeated across axes


def ideal(name, squeezes, **more):
    """``name`` with the ideal attitude, gains GAMMA, constant v^d and setpoints."""
    over = {"attitude.loop": "ideal", "control.Gamma": GAMMA,
            "control.velocity": [1.0, 0.0, 0.0], "control.setpoint_shape": [1.0, 0.0, 0.0]}
    over.update({f"agents[{i}].squeeze": s for i, s in enumerate(squeezes)})
    over.update(more)
    return cl.variant(cl.load_scenario(name), over)


def assert_same_spectrum(found, expected, rtol=1e-6):
    """Each expected eigenvalue has a found one within rtol (relative), one to one."""
    found = list(found)
    assert len(found) == len(expected)
    for lam in expected:
        k = int(np.argmin([abs(x - lam) for x in found]))
        assert abs(found[k] - lam) <= rtol * abs(lam), (lam, found[k])
        found.pop(k)


def team_spectrum(m, M, N, gammas, extra=None):
    """Known-mass law (3.1), ideal attitude, isotropic springs: per axis with gain Gamma,
    N - 1 squeeze pairs of m s^2 + Gamma s + k and the team cubic
    M m s^3 + M Gamma s^2 + k (M + N m) s + N k Gamma (docs/linear-analysis.md, (L2), (L3))."""
    out = []
    for Gm in gammas:
        out += list(np.roots([m, Gm, K_SPRING])) * (N - 1)
        out += list(np.roots([M * m, M * Gm, K_SPRING * (M + N * m), N * K_SPRING * Gm]))
    return out


def test_two_agents_on_a_spring_match_the_closed_form():
    sc = ideal("thesis/3.2.2", [[0.0, 2.0, 0.0], [0.0, -2.0, 0.0]])
    lin = linear.linearize(sc, at="equilibrium")
    assert lin.removed["translation"] == ["x", "y", "z"]
    assert lin.residual < 1e-10 and not lin.neutral
    assert_same_spectrum(lin.eigenvalues, team_spectrum(0.75, 1.5, 2, GAMMA))
    # the slowest mode is the team's x velocity, shared by agents and payload
    assert {name for name, _ in lin.slowest.states} >= {"v_c[0]", "agent 1 v[0]",
                                                        "agent 2 v[0]"}
    # the held-input split: J = A + B K, and dv_i/dF_i = 1/m_i
    assert np.abs(lin.J - (lin.A_open + lin._B_all @ lin.K)).max() < 1e-8 * np.abs(lin.J).max()
    v = sc and lin.labels.index("agent 1 v[0]")
    assert lin.B[v, lin.input_labels.index("agent 1 F[0]")] == pytest.approx(1 / 0.75, rel=1e-9)


@pytest.mark.parametrize("kappa", [None, 2.5])
def test_consensus_rates_follow_the_laplacians_eigenvalues(kappa):
    """Lift consensus (4.16) on the graph of Fig. 4.8 (Laplacian eigenvalues 0, 1, 3), with
    the velocity term's gain gam and the consensus term's kappa (the thesis: kappa = gam):
    along z, each eigenvector a of L with mu != 0 gives the cubic (L5)
    m s^3 + (m kappa mu + Gz) s^2 + (Gz kappa mu + g gam + k) s + k kappa mu, whose slow
    root is the consensus rate (near -kappa mu), and mu = 0 the quartic (L6) with the
    payload, which kappa does not enter."""
    gam, m, M, N = 0.7, 0.75, 1.5, 3
    more = {"control.estimation.gain": gam}
    if kappa is not None:
        more["control.estimation.consensus_gain"] = kappa
    sc = ideal("thesis/4.2.5", [[0.0, -2.0, 0.0], [2.0, 1.0, 0.0], [-2.0, 1.0, 0.0]], **more)
    kap = gam if kappa is None else kappa
    mus = np.linalg.eigvalsh(np.array(sc.control.estimation.graph.laplacian, dtype=float))
    assert mus == pytest.approx([0.0, 1.0, 3.0], abs=1e-12)
    lin = linear.linearize(sc, at="equilibrium", inputs=False)
    Gz = GAMMA[2]
    expected = team_spectrum(m, M, N, GAMMA[:2])
    for mu in mus[1:]:
        expected += list(np.roots([m, m * kap * mu + Gz, Gz * kap * mu + G * gam + K_SPRING,
                                   K_SPRING * kap * mu]))
    expected += list(np.roots([m * M, Gz * M, m * N * K_SPRING + G * gam * M + K_SPRING * M,
                               Gz * N * K_SPRING, G * gam * N * K_SPRING]))
    assert_same_spectrum(lin.eigenvalues, expected)
    consensus = sorted((md for md in lin.modes if md.states[0][0].endswith("M_hat")
                        and md.eigenvalue.imag == 0), key=lambda md: md.rate)
    rates = [md.rate for md in consensus]
    assert rates[1] == pytest.approx(kap * 1.0, rel=5e-3)     # -0.69981 against -0.7
    assert rates[2] == pytest.approx(kap * 3.0, rel=5e-3)     # -2.0994 against -2.1


def test_predicted_settling_time_matches_a_linear_run():
    """A step of v^d from rest: the payload's velocity settles with the slowest mode (a real
    team mode, the next ones 3 times faster), to 1 % and 2 % within 5 % of the prediction
    (measured 2e-5 relative)."""
    sc = ideal("thesis/3.2.2", [[0.0, 2.0, 0.0], [0.0, -2.0, 0.0]],
               **{"control.Gamma": [4.0, 4.0, 4.0], "payload.mass": 6.0, "agent.mass": 0.5,
                  "simulation.t_final": 8.0, "simulation.dt": 0.001,
                  "simulation.output_dt": 0.001})
    lin = linear.linearize(sc, at="equilibrium", inputs=False)
    assert lin.slowest.eigenvalue.imag == 0 and lin.slowest.damping == 1.0
    run = cl.simulate(sc)
    v_c = run.state("v_c")[:, 0]
    for fraction in (0.01, 0.02):
        measured = linear.measured_settling(run.t, v_c, fraction, final=1.0)
        assert measured == pytest.approx(lin.settling(fraction), rel=0.05)
        assert measured == pytest.approx(lin.settling(fraction), rel=1e-3)
    assert lin.settling_1 == pytest.approx(np.log(100) / lin.slowest.rate)


def test_a_point_that_is_not_an_equilibrium_is_refused():
    sc = cl.load_scenario("thesis/5.5.3-b")      # diverges: no steady state to run to
    with pytest.raises(linear.NotAnEquilibrium, match="run to steady state failed"):
        linear.linearize(sc, at="steady")


def test_reproduce_compares_the_slowest_mode_with_the_run():
    """linear.convergence, the report's predicted-against-measured entry: on 5.5.3-a the
    slowest mode (the attitude law's, tau = 6.27 s) is what the run's distance to its
    equilibrium decays with, within 1 %; a run whose references still change at its end
    (3.2.3-rotating's turning heading) is refused at once, with the reason."""
    sc = cl.load_scenario("thesis/5.5.3-a")
    out = linear.convergence(sc, cl.simulate(sc))
    assert out["predicted_tau_s"] == pytest.approx(6.266, rel=1e-3)
    assert out["measured_tau_s"] == pytest.approx(out["predicted_tau_s"], rel=0.01)
    assert out["note"] == ""
    sc = cl.load_scenario("thesis/3.2.3-rotating")
    out = linear.convergence(sc, cl.simulate(sc))
    assert out["predicted_tau_s"] is None and "depends on time" in out["note"]


def test_convergence_names_an_unexcited_mode_and_a_forced_response():
    """6.4.3's slowest mode (tau 0.280 s) has a share of 1e-6 of the run: it is compared on
    the slowest mode the run excites (tau 0.200 s), within 2 %. 3.2.2 decays at the rate of
    its references' ramps (1 1/s), not its slowest mode's 0.207: a forced response."""
    sc = cl.load_scenario("thesis/6.4.3")
    out = linear.convergence(sc, cl.simulate(sc))
    assert out["predicted_tau_s"] == pytest.approx(0.2803, rel=1e-3)
    assert out["slowest_share"] < 1e-4 and "hardly excites the slowest mode" in out["note"]
    assert out["compared_tau_s"] == pytest.approx(0.2, rel=1e-3)
    assert out["measured_tau_s"] == pytest.approx(out["compared_tau_s"], rel=0.02)
    sc = cl.load_scenario("thesis/3.2.2")
    out = linear.convergence(sc, cl.simulate(sc))
    assert out["measured_tau_s"] == pytest.approx(1.0, rel=0.2)
    assert "follows its references" in out["note"]
