"""Issue 9 for the aerial manipulators (Ch. 6): force noise, link drops, contact detach and wind
on the payload in the kinematic-level loop (6.52)-(6.54), and one-line refusals of what a
kinematic-level plant cannot mean (thrust, tilt, velocity sensors, drag on the arms)."""


import numpy as np
import pytest
import tomli_w
from scipy.optimize import fsolve

import cooplift as cl
from cooplift.schema import ScenarioError, ScenarioWarning

from _support import cooplift

G, K, N, M_C = 9.81, 0.1, 2, 0.5     # 6.4.2: gain K_i of (6.52), two agents, payload mass
V_D = np.array([0.2, 0.0, 0.0])


@pytest.fixture(scope="module")
def base():
    return cl.load_scenario("thesis/6.4.2")


@pytest.fixture(scope="module")
def noiseless(base):
    return cl.simulate(base)


@pytest.fixture(scope="module")
def noisy():
    return cl.simulate(cl.load_scenario("robustness/manipulator-noise"))


# ------------------------------------------------------------------------------- sensing

def test_law_sees_noisy_forces_the_payload_the_truth_and_the_team_still_converges(
        noisy, noiseless):
    """0.05 N force noise at 200 Hz: the measured forces carry it, the payload and x_i' follow
    the truth of a kinematic plant; payload velocity within 6 mm/s of v_d and the sum of the
    estimates within 6 g of 0.5 kg from 10 s on (measured 3.6 mm/s and 3.5 g), each estimate
    within 5 g of its noiseless share (the split of (6.46) is set by its invariant)."""
    r = noisy
    assert r.ok and all(c["status"] == "pass" for c in r.summary()["claims"])
    df = r["f_meas"] - r["f"]
    assert df.std() == pytest.approx(0.05, rel=0.05)
    assert np.all(np.abs(np.diff(df[:, 0, 0])) > 0)       # a fresh draw every 10 ms row
    assert np.array_equal(r["v_meas"], r["v"])           # no velocity sensor: x_i' is the command
    # the law saw the measured force: x_i' = K (f_d - f_meas) + v_d (6.52)
    assert np.allclose(r["v"], K * (r["f_d"] - r["f_meas"]) + V_D, atol=1e-12)
    late = r.t >= 10.0
    assert np.abs(r["v_c"][late] - V_D).max() < 0.006
    assert np.abs(r["M_hat"][late].sum(axis=1) - M_C).max() < 0.006
    assert np.allclose(r["M_hat"][-1], noiseless["M_hat"][-1], atol=0.005)
    assert np.abs(r["M_hat"][-1] - noiseless["M_hat"][-1]).max() > 1e-5   # the noise is felt


def _short_noisy(seed):
    sc = cl.variant(cl.load_scenario("robustness/manipulator-noise"),
                    {"simulation.t_final": 3.0, "simulation.seed": seed})
    return cl.simulate(sc)


def test_force_noise_is_reproducible_by_seed():
    a, b, c = _short_noisy(5), _short_noisy(5), _short_noisy(6)
    assert np.array_equal(a.states, b.states)
    assert np.array_equal(a["f_meas"], b["f_meas"])
    assert not np.array_equal(a["f_meas"] - a["f"], c["f_meas"] - c["f"])
    assert not np.array_equal(a.states, c.states)


# -------------------------------------------------------------------------------- faults

@pytest.fixture(scope="module")
def link_runs():
    sc = cl.load_scenario("robustness/manipulator-link-drop")
    return {"drop": cl.simulate(sc), "intact": cl.simulate(cl.variant(sc, {"faults": []})),
            "no consensus": cl.simulate(cl.variant(sc, {"faults": [],
                                                        "control.law": "adaptive"}))}


def test_connected_link_drop_slows_but_keeps_the_consensus(link_runs):
    """Three manipulators, triangle graph, link 1-2 drops at 1 s: no warning (the path 1-3-2
    is left), every estimate within 1e-5 kg of M_c / 3 at 20 s (measured 2.4e-7); the drop
    slows the agreement (spread at 10 s: 6.7e-5 kg against 8.8e-8 kg intact); without the
    consensus term the estimates stay apart (spread 0.126 kg)."""
    sc = cl.load_scenario("robustness/manipulator-link-drop")
    assert cl.schema.warnings_of(sc) == []
    r = link_runs["drop"]
    assert r.ok and all(c["status"] == "pass" for c in r.summary()["claims"])
    assert np.allclose(r["M_hat"][-1], M_C / 3, atol=1e-5)
    k = np.searchsorted(r.t, 10.0)
    spread = lambda run: np.ptp(run["M_hat"][k])   # noqa: E731
    assert spread(r) > 100 * spread(link_runs["intact"])
    assert np.ptp(link_runs["no consensus"]["M_hat"][-1]) > 0.1
    assert np.allclose(r["v_c"][-1], V_D, atol=1e-6)


def test_disconnecting_link_drop_warns_and_isolates_the_agent():
    """Links 1-2 and 1-3 drop: the run warns; agents 2 and 3 agree, agent 1 keeps its own
    estimate (0.1609 kg against 0.1695 kg), the sum still M_c (driven by the common x_i')."""
    sc = cl.variant(cl.load_scenario("robustness/manipulator-link-drop"), {"faults": [
        {"kind": "link_drop", "time": 1.0, "link": [1, 2]},
        {"kind": "link_drop", "time": 1.0, "link": [1, 3]}]})
    with pytest.warns(ScenarioWarning, match="disconnected"):
        r = cl.simulate(sc)
    M = r["M_hat"][-1]
    assert M[1] == pytest.approx(M[2], abs=1e-6)
    assert abs(M[0] - M[1]) > 0.005
    assert M.sum() == pytest.approx(M_C, abs=1e-6)


def test_detached_contact_carries_no_force_and_the_other_takes_the_whole_mass(base):
    """Agent 1 detaches at 5 s: its force is exactly 0 from then on; agent 2 alone must lift
    the payload, so its estimate goes to M_c and its unbalanced squeeze pushes the payload at
    v_d + K squeeze_2 = [0.2, -0.2, 0] m/s (6.52 with f_2 = M_c g e3)."""
    r = cl.simulate(cl.variant(base, {"faults": [{"kind": "detach", "time": 5.0, "agent": 1}],
                                      "simulation.t_final": 10.0}))
    assert r.ok
    assert np.all(r["f"][r.t >= 5.0, 0] == 0.0)
    before = r["f"][r.t < 5.0][-1, 0]                     # at its setpoint until then
    assert np.allclose(before, [0.0, 2.0, r["M_hat"][r.t < 5.0][-1, 0] * G], atol=1e-3)
    assert r["M_hat"][-1, 1] == pytest.approx(M_C, abs=1e-3)
    assert r["M_hat"][-1, 0] == pytest.approx(0.0, abs=1e-3)
    assert np.allclose(r["v_c"][-1], [0.2, -0.2, 0.0], atol=1e-3)
    assert not r.summary()["robustness"]["holds_payload"]


# ---------------------------------------------------------------------------------- wind

@pytest.mark.parametrize("w,c", [([0.0, 3.0, 0.0], 0.2), ([3.0, 0.0, 0.0], 0.02)])
def test_constant_wind_on_the_payload_gives_the_predicted_steady_state(base, w, c):
    """Kinematic agents all move at the payload's velocity v in steady state, so (6.52) summed
    over the agents and the payload's balance give v = v^d + (K / N) D(v) with the drag
    D(v) = c |w - v| (w - v), and the contact forces' horizontal sum is -D: both within 1e-6
    of that fixed point (solved here by scipy), the sum of the estimates unaffected."""
    r = cl.simulate(cl.variant(base, {"wind": {"mean": w, "payload_drag": c}}))
    assert r.ok
    w = np.array(w)
    drag = lambda v: c * np.linalg.norm(w - v) * (w - v)   # noqa: E731
    v = fsolve(lambda v: v - V_D - K / N * drag(v), V_D, xtol=1e-12)
    assert np.abs(v - V_D).max() > 5e-3                    # a real bias
    assert np.allclose(r["v_c"][-1], v, atol=1e-6)
    assert np.allclose(r["v"][-1], v, atol=1e-6)
    assert np.allclose(r["drag_c"][-1], drag(v), atol=1e-6)
    assert np.allclose(r["f_sum"][-1, :2], -drag(v)[:2], atol=1e-6)
    assert r["M_hat"][-1].sum() == pytest.approx(M_C, abs=1e-6)
    assert np.allclose(r.summary()["robustness"]["steady_state_bias"], v - V_D, atol=1e-6)
    assert np.isnan(r["drag"]).all()                       # none on the kinematic arms


# ------------------------------------------------------------------------------ refusals

WHY = "aerial manipulators ([manipulator]) are driven at the kinematic level (6.52): "
REFUSED = [
    ({"limits": {"max_thrust": 20.0}}, f"limits: {WHY}no thrust or tilt is modelled"),
    ({"faults": [{"kind": "thrust_loss", "time": 1.0, "agent": 1, "fraction": 0.3}]},
     f"faults.0.kind: thrust_loss: {WHY}no thrust is modelled"),
    ({"wind": {"mean": [3.0, 0.0, 0.0], "drag": 0.03}},
     f"wind.drag: {WHY}drag on the arms has no force balance to enter"),
    ({"sensing": {"velocity_noise": 0.02}},
     f"sensing.velocity_noise: {WHY}the law measures no velocity"),
    ({"sensing": {"differentiator": {"use": "exact"}}},
     f"sensing.differentiator: {WHY}the law uses no force rate"),
]


@pytest.mark.parametrize("change,message", REFUSED, ids=[m.split(":")[0] for _, m in REFUSED])
def test_refused_blocks_get_one_line_through_the_loader_and_the_cli(tmp_path, change, message):
    data, _ = cl.loading.read_document("thesis/6.4.2")
    with pytest.raises(ScenarioError) as e:
        cl.from_dict({**data, **change}, "s.toml")
    assert message in str(e.value) and "\n" not in str(e.value)
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps({"extends": "thesis/6.4.2", **change}))
    r = cooplift("run", f, "--out", tmp_path / "o", timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert not (tmp_path / "o").exists()


def test_accepted_blocks_without_arm_terms(base):
    """What a kinematic-level plant can mean loads: force noise, wind with the default arm drag
    (not applied), an explicit zero arm drag, detach and link-drop faults."""
    for change in ({"sensing": {"force_noise": 0.05}}, {"wind": {"mean": [3.0, 0.0, 0.0]}},
                   {"wind": {"drag": 0.0}},
                   {"faults": [{"kind": "detach", "time": 1.0, "agent": 2}]}):
        cl.variant(base, change)
