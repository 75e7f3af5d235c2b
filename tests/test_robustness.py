"""Beyond the thesis (issue 9): wind, sensing noise, actuator limits, faults, the Levant
differentiator, determinism, and one-line errors for the new scenario blocks."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cooplift as cl
from cooplift import disturbances as dist
from cooplift import sensing
from cooplift.batch import simulate_batch
from cooplift.assembly import build

from cooplift.schema import ScenarioError, ScenarioWarning

from _support import cooplift

G = 9.81


def run(name, **overrides):
    sc = cl.load_scenario(f"robustness/{name}")
    return cl.simulate(cl.variant(sc, overrides) if overrides else sc)


@pytest.fixture(scope="module")
def runs():
    names = ("wind-constant", "gust", "limits", "thrust-loss", "detach", "differentiator")
    return {n: run(n) for n in names}


# ------------------------------------------------------------------------ wind models

def test_dryden_samples_have_the_handbook_variance_and_correlation():
    """Output variance sigma^2 (analytic and sampled) and the MIL-F-8785C autocorrelations
    R_u = sigma^2 e^(-x/L), R_v = R_w = sigma^2 (1 - x/(2L)) e^(-x/L) at lag x = L."""
    sigma, scale, V, dt = [1.0, 0.8, 0.5], [5.0, 5.0, 5.0], 5.0, 0.01
    assert np.allclose(dist.dryden_variance(sigma, scale, V), np.square(sigma), rtol=1e-10)
    u = dist.dryden_samples(sigma, scale, V, dt, 400_000, np.random.default_rng(7))
    assert np.allclose(u.var(axis=0), np.square(sigma), rtol=0.1)
    lag = int(round(scale[0] / V / dt))   # one correlation length
    rho = [np.mean(u[:-lag, k] * u[lag:, k]) / u[:, k].var() for k in range(3)]
    assert rho[0] == pytest.approx(np.exp(-1.0), abs=0.05)
    assert rho[1] == pytest.approx(0.5 * np.exp(-1.0), abs=0.05)
    assert rho[2] == pytest.approx(0.5 * np.exp(-1.0), abs=0.05)


def test_wind_is_constant_plus_one_minus_cosine_gust():
    sc = cl.load_scenario("robustness/gust")
    sc = cl.variant(sc, {"wind.mean": [1.0, 0.0, 0.0]})
    p, _ = build(sc)
    for t in (0.0, 11.99, 12.5, 13.0, 13.7, 14.01, 20.0):
        s = 0.5 * (1 - np.cos(2 * np.pi * (t - 12.0) / 2.0)) if 12.0 <= t <= 14.0 else 0.0
        assert dist.wind(t, p.hooks, p.n) == pytest.approx((1.0, 4.0 * s, 0.0), abs=1e-12)
    assert dist.wind(13.0, p.hooks, p.n)[1] == pytest.approx(4.0)   # the peak, mid-gust


# ----------------------------------------------------------------------- actuator limits

def test_saturation_keeps_limits_and_its_rate_matches_finite_differences():
    sc = cl.load_scenario("robustness/limits")
    p, _ = build(sc)
    T_max, tan_tilt = p.hooks[dist.D_LIMITS:dist.D_LIMITS + 2]
    rng = np.random.default_rng(3)
    flags_seen = set()
    for _ in range(200):
        F = tuple(rng.normal([0, 0, 14], [8, 8, 6]))
        F1 = tuple(rng.normal(0, 20, 3))
        if F[2] <= 0.5:
            continue
        Fs, F1s, flags = dist.saturate(F, F1, p.hooks)
        flags_seen.add(flags)
        assert np.linalg.norm(Fs) <= T_max * (1 + 1e-12)
        assert np.hypot(Fs[0], Fs[1]) <= tan_tilt * Fs[2] * (1 + 1e-12)
        h = 1e-6   # central difference along F1, where the active limits do not change
        Fp, _, fp = dist.saturate(tuple(np.add(F, h * np.array(F1))), F1, p.hooks)
        Fm, _, fm = dist.saturate(tuple(np.subtract(F, h * np.array(F1))), F1, p.hooks)
        if fp == flags == fm:
            assert np.allclose((np.array(Fp) - Fm) / (2 * h), F1s, rtol=1e-5, atol=1e-5)
    assert flags_seen == {0, 1, 2, 3}


def test_limited_run_never_exceeds_thrust_and_tilt_and_counts_saturation(runs):
    """16 N, 0.3 rad: the tilt saturates only in the first second; agent 2 would need 16.3 N
    and stays at its thrust limit, agent 1 lifts the rest and the team holds the payload."""
    r = runs["limits"]
    assert r.ok
    assert r["thrust"].max() <= 16.0 + 1e-9
    F = r["F_cmd"]
    tilt = np.arctan2(np.hypot(F[..., 0], F[..., 1]), F[..., 2])
    assert tilt.max() <= 0.3 + 1e-9
    sat = r.summary()["robustness"]["saturation"]
    assert 0 < min(sat["tilt_samples"]) and max(sat["tilt_samples"]) < 100   # < 1 s
    assert sat["thrust_samples"][0] == 0 and sat["thrust_samples"][1] > 2500  # of 3001
    assert r["thrust"][-1, 1] == pytest.approx(16.0, abs=1e-9)
    # the lift the team still needs comes from agent 1: f_z1 + f_z2 = M_c g
    assert r["f"][-1, :, 2].sum() == pytest.approx(1.5 * G, abs=0.01)
    assert r["M_hat"][-1, 0] > 0.62 and r.summary()["robustness"]["holds_payload"]
    assert np.linalg.norm(r["xi"][-1], axis=-1).max() < 0.01


# --------------------------------------------------------------------------------- wind

def test_constant_wind_bias_is_bounded_and_equals_drag_over_gain(runs):
    """3 m/s cross wind: the velocity error stays bounded and settles at the bias
    (sum of agent and payload drags) / (sum of Gamma) that the force balance predicts; the
    vertical estimate is unaffected."""
    r = runs["wind-constant"]
    assert r.ok
    xi = np.linalg.norm(r["xi"], axis=-1)
    assert xi[r.t > 5].max() < 0.2
    rob = r.summary()["robustness"]
    bias = np.array(rob["steady_state_bias"])
    drag = r["drag"][-1].sum(axis=0) + r["drag_c"][-1]
    gamma_sum = 2 * 10.0
    assert np.allclose(bias[:, :2], drag[:2] / gamma_sum, rtol=0.01, atol=1e-4)
    assert np.linalg.norm(bias[0]) == pytest.approx(0.13, abs=0.005)
    assert rob["holds_payload"]
    assert r["M_hat"][-1].sum() == pytest.approx(1.5, abs=2e-3)


def test_gust_peak_is_bounded_and_the_team_recovers(runs):
    r = runs["gust"]
    assert r.ok
    xi = r["xi"][:, 0]
    before = xi[(r.t > 11.0) & (r.t < 12.0)].mean(axis=0)   # still-air bias at 5 m/s
    peak = np.linalg.norm(xi - before, axis=-1)[(r.t >= 12) & (r.t <= 16)].max()
    assert 0.02 < peak < 0.2
    after = np.linalg.norm(xi - before, axis=-1)[r.t >= 19.0]
    assert after.max() < 1e-3                                # recovered 5 s after the gust
    assert r["M_hat"][-1].sum() == pytest.approx(1.5, abs=2e-3)


# ------------------------------------------------------------------------------- faults

def test_thirty_percent_thrust_loss_redistributes_the_estimates_and_holds(runs):
    """Agent 1 loses 30 % of its thrust at 10 s: the consensus estimates move from M_c/3 to the
    equal share the weakened team needs, (3 m + M_c) / (0.7 + 2) - m, and the team holds."""
    r = runs["thrust-loss"]
    m, M = 0.75, 1.5
    assert np.allclose(r["M_hat"][r.t <= 10.0][-1], M / 3, atol=0.015)   # near M_c/3
    assert np.allclose(r["M_hat"][-1], (3 * m + M) / 2.7 - m, atol=2e-3)
    rob = r.summary()["robustness"]
    assert rob["holds_payload"]
    # the weakened agent lifts less: 0.7 (m + M_hat) g - m g
    assert r["f"][-1, 0, 2] == pytest.approx(0.7 * (m + r["M_hat"][-1, 0]) * G - m * G, abs=0.02)
    assert r["thrust"][-1, 0] / r["thrust"][-1, 1] < 0.9


def test_geometric_loop_clips_its_thrust_and_feels_a_thrust_loss():
    """3.2.3 (geometric SE(3) law, known mass). A 16 N rotor limit clips the start-up peak
    (17.9 N) and nothing after it; 30 % thrust loss on agent 1 at 8 s scales its rotor force
    by 0.7 exactly, and with the law's fixed lift the team sinks at the velocity error the
    force balance predicts, (1 - 0.7) F_1z / (Gamma_z1 + Gamma_z2), reported as not holding."""
    base = cl.variant(cl.load_scenario("thesis/3.2.3"), {"simulation.t_final": 14.0})
    r = cl.simulate(cl.variant(base, {"limits": {"max_thrust": 16.0}}))
    assert r.ok and r["thrust"].max() <= 16.0 + 1e-9
    rob = r.summary()["robustness"]
    assert all(0 < k < 100 for k in rob["saturation"]["thrust_samples"])   # the first second
    assert rob["holds_payload"] and np.linalg.norm(r["xi"][-1], axis=-1).max() < 1e-6
    r = cl.simulate(cl.variant(base, {"faults": [
        {"kind": "thrust_loss", "time": 8.0, "agent": 1, "fraction": 0.3}]}))
    ratio = r["thrust"] / np.linalg.norm(r["F_cmd"], axis=-1)   # thrust = |F| in 3.2.3
    after = r.t >= 8.0   # a fault acts from its time on
    assert np.allclose(ratio[after, 0], 0.7, rtol=1e-12)
    assert np.allclose(ratio[~after, 0], 1.0, rtol=1e-12) and np.allclose(ratio[:, 1], 1.0)
    sink = -(1 - 0.7) * r["F_cmd"][-1, 0, 2] / (2 * 5.0)
    assert r["xi"][-1, :, 2] == pytest.approx([sink, sink], rel=0.01)
    assert r["f"][-1, :, 2].sum() == pytest.approx(1.5 * G, abs=0.01)   # still carried
    assert not r.summary()["robustness"]["holds_payload"]


def test_link_drop_warns_when_the_graph_disconnects_and_the_rest_agree():
    with pytest.warns(ScenarioWarning, match="disconnected"):
        r = run("link-drop", **{"simulation.t_final": 20.0})
    assert r.meta["warnings"] and "1-2" in r.meta["warnings"][0]
    M = r["M_hat"][-1]
    assert M[0] == pytest.approx(M[2], abs=1e-3)          # agents 1 and 3 still agree
    assert abs(M[1] - M[0]) > 0.03                        # agent 2 is cut off
    assert M.sum() == pytest.approx(1.5, abs=5e-3)


def test_connected_link_drop_does_not_warn():
    sc = cl.variant(cl.load_scenario("robustness/link-drop"), {
        "control.estimation.graph": {"edges": [[1, 2], [2, 3], [1, 3]]}})
    assert cl.schema.warnings_of(sc) == []


def test_detached_contact_carries_no_force_and_the_team_cannot_hold(runs):
    r = runs["detach"]
    assert r.ok
    assert np.all(r["f"][r.t >= 10.0, 2] == 0.0)
    assert np.abs(r["f"][r.t < 10.0, 2]).max() > 1.0
    rob = r.summary()["robustness"]
    assert not rob["holds_payload"]
    assert r["v_c"][-1, 2] - r["v_d"][-1, 0, 2] < -0.05   # it sinks


# ------------------------------------------------------------------------ differentiator

def test_levant_differentiator_on_a_known_signal():
    """f = 3 sin(2 t) (|f''| <= 12 = L): z1 -> f' = 6 cos(2 t) in finite time; with RK4 at
    1 ms the residual chattering is O(L dt)."""
    L, dt = 15.0, 1e-3

    def f(s):
        return (3 * np.sin(2 * s), 0.0, 0.0)

    y, K = np.zeros(6), np.empty((4, 6))
    errs = []
    for n in range(8000):   # classical RK4 over the differentiator alone
        t = n * dt
        sensing.levant_rates(y, 0, f(t), L, K[0], 0)
        sensing.levant_rates(y + 0.5 * dt * K[0], 0, f(t + dt / 2), L, K[1], 0)
        sensing.levant_rates(y + 0.5 * dt * K[1], 0, f(t + dt / 2), L, K[2], 0)
        sensing.levant_rates(y + dt * K[2], 0, f(t + dt), L, K[3], 0)
        y = y + dt / 6 * (K[0] + 2 * K[1] + 2 * K[2] + K[3])
        errs.append(abs(y[3] - 6 * np.cos(2 * (t + dt))))
    errs = np.array(errs)
    assert errs[:100].max() > 1.0          # starts far off
    assert errs[4000:].max() < 0.1         # then follows f' within 0.1 (1.7 % of 6)


def test_differentiator_converges_to_the_exact_force_rate_on_a_noiseless_run():
    """Open loop (the geometric law uses the exact f_i'): after the start-up transient, whose
    force rates reach 1000 N/s, the estimate is within 1 N/s of the exact f_i'."""
    r = run("differentiator", **{"sensing.differentiator.use": "exact",
                                 "sensing.differentiator.lipschitz": 500.0})
    err = np.linalg.norm(r["f_rate_est"] - r["f_rate"], axis=-1).max(axis=1)
    assert np.linalg.norm(r["f_rate"], axis=-1).max() > 500.0
    assert err[r.t >= 5.0].max() < 1.0


def test_geometric_law_with_estimated_force_rate_still_converges(runs):
    """Closed loop with L = 5e4 N/s^2: velocity errors below 1e-3 m/s and no contact-force
    oscillation above 0.05 N (with L = 500 a 0.5 N, ~40 Hz oscillation remains)."""
    r = runs["differentiator"]
    assert r.ok
    assert np.linalg.norm(r["xi"][-1], axis=-1).max() < 1e-3
    assert np.abs(r["f"][r.t > 15.0][..., 0]).max() < 0.05


# ------------------------------------------------------------------------------ sensing

def test_controllers_see_noisy_measurements_and_the_plant_the_truth():
    r = run("noise", **{"simulation.t_final": 10.0})
    dv = r["v_meas"] - r["v"]
    df = r["f_meas"] - r["f"]
    assert dv.std() == pytest.approx(0.02, rel=0.05)
    assert df.std() == pytest.approx(0.05, rel=0.05)
    # noise held between samples: 200 Hz sensor, 100 Hz log -> a fresh draw every row
    assert np.all(np.abs(np.diff(dv[:, 0, 0])) > 0)
    assert np.allclose(r["M_hat"][-1], 0.5, atol=0.03)


# ---------------------------------------------------------------------------- determinism

SHORT = {"simulation.t_final": 3.0}


def _noisy(seed):
    sc = cl.variant(cl.load_scenario("robustness/turbulence"),
                    {**SHORT, "simulation.seed": seed, "sensing": {"velocity_noise": 0.02,
                                                                   "force_noise": 0.05}})
    return sc


def test_same_seed_is_bit_identical_in_one_process_across_processes_and_in_a_batch(tmp_path):
    """Same scenario and seed: the same bits twice here, in a child process that compiles
    the integrator afresh (an empty numba cache) and in one that loads that cache, and in a
    batch next to other seeds. The children run simulate's own chunks (one compiled kernel)."""
    a, b = cl.simulate(_noisy(5)), cl.simulate(_noisy(5))
    assert np.array_equal(a.states, b.states)
    here = str(Path(__file__).parent)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    for run in ("fresh", "cached"):
        code = (f"import numpy as np, sys; sys.path.insert(0, {here!r}); "
                f"from test_robustness import _noisy; from cooplift.assembly import build; "
                f"from cooplift.simulate import _integrate; "
                f"sc = _noisy(5); p, y0 = build(sc); "
                f"Y = _integrate(p, y0, sc.simulation, 0, None)[1]; "
                f"np.save({str(tmp_path / run)!r}, Y)")
        subprocess.run([sys.executable, "-c", code], check=True, timeout=900, env=env)
        assert np.array_equal(np.load(tmp_path / f"{run}.npy"), a.states), run
    batch = simulate_batch([_noisy(6), _noisy(5), _noisy(5)], [], every=1)
    assert np.array_equal(batch.states[1], a.states) and np.array_equal(batch.states[2], a.states)
    assert not np.array_equal(batch.states[0], a.states)


def test_different_seed_gives_different_noise_and_turbulence():
    a, b = cl.simulate(_noisy(5)), cl.simulate(_noisy(6))
    assert not np.array_equal(a["wind"], b["wind"])
    assert not np.array_equal(a["v_meas"] - a["v"], b["v_meas"] - b["v"])
    assert not np.array_equal(a.states, b.states)


NEUTRAL = [
    # zero wind and drag, zero noise, unreachable limits
    pytest.param("thesis/3.2.2", {"simulation.t_final": 2.0},
                 {"wind": {"drag": 0.0, "payload_drag": 0.0}, "sensing": {"rate": 100.0},
                  "limits": {"max_thrust": 1e9, "max_tilt": 1.5}}, id="3.2.2"),
    # a [sensing] block without noise and with the exact f_i': the Ch. 5 law's measured
    # forces, torques and setpoint rates are then the true ones
    pytest.param("thesis/5.5.3-a", {"simulation.t_final": 10.0}, {"sensing": {"rate": 200.0}},
                 id="5.5.3-a"),
    # aerial manipulators: zero force noise, zero payload drag, a detach after the end
    pytest.param("thesis/6.4.2", {},
                 {"sensing": {"rate": 100.0}, "wind": {"payload_drag": 0.0},
                  "faults": [{"kind": "detach", "time": 99.0, "agent": 1}]}, id="6.4.2"),
]


@pytest.mark.parametrize("name,shorten,neutral", NEUTRAL)
def test_neutral_blocks_leave_the_run_bit_identical(name, shorten, neutral):
    """Robustness blocks that change nothing (see NEUTRAL) on a thesis scenario, shortened by
    ``shorten``: the hooks are exact no-ops, every bit of the states is the same."""
    sc = cl.variant(cl.load_scenario(name), shorten)
    a, b = cl.simulate(sc), cl.simulate(cl.variant(sc, neutral))
    assert np.array_equal(a.states, b.states)


# ------------------------------------------------------------------------------ bad input

BAD = [
    ({"wind": {"mean": [0, 3]}}, "wind.mean: List should have at least 3 items"),
    ({"wind": {"drag": -1}}, "wind.drag: Input should be greater than or equal to 0"),
    ({"wind": {"gust": {"amplitude": [0, 1, 0], "duration": 0}}},
     "wind.gust.duration: Input should be greater than 0"),
    ({"wind": {"turbulence": {"scale": [1, -1, 1]}}}, "wind.turbulence.scale.1"),
    ({"sensing": {"rate": 0}}, "sensing.rate: Input should be greater than 0"),
    ({"sensing": {"differentiator": {"use": "levant"}}},
     "sensing.differentiator.use: 'levant' feeds the geometric law"),
    ({"limits": {}}, "limits: give max_thrust and/or max_tilt"),
    ({"limits": {"max_tilt": 2.0}}, "limits.max_tilt: Input should be less than"),
    ({"attitude": {"loop": "geometric"}, "limits": {"max_tilt": 0.3}},
     "limits.max_tilt: needs attitude.loop = 'pd' or 'ideal'"),
    ({"faults": [{"kind": "thrust_loss", "time": 1.0, "agent": 1}]},
     "faults.0: fraction is required for kind = 'thrust_loss'"),
    ({"faults": [{"kind": "thrust_loss", "time": 1.0, "agent": 4, "fraction": 0.3}]},
     "faults.0.agent: 4 is not in 1..3"),
    ({"faults": [{"kind": "detach", "time": 1.0, "agent": 1, "link": [1, 2]}]},
     "faults.0: link does not apply to kind = 'detach'"),
    ({"faults": [{"kind": "link_drop", "time": 1.0, "link": [2, 3]}]},
     "faults.0.link: link 2-3 is not in the consensus graph"),
    ({"faults": [{"kind": "explode", "time": 1.0}]}, "faults.0.kind: Input should be"),
    ({"faults": [{"kind": "detach", "time": -1.0, "agent": 1}]},
     "faults.0.time: Input should be greater than or equal to 0"),
]


@pytest.mark.parametrize("change,message", BAD, ids=[m.split(":")[0] + str(i)
                                                      for i, (_, m) in enumerate(BAD)])
def test_bad_robustness_blocks_get_one_line_naming_the_field(change, message):
    data, _ = cl.loading.read_document("thesis/4.2.5")
    with pytest.raises(ScenarioError) as e:
        cl.from_dict({**data, **change}, "s.toml")
    assert message in str(e.value) and "\n" not in str(e.value)


def test_cli_prints_the_disconnection_warning_on_one_line(tmp_path):
    src = cl.loading._resolve("robustness/link-drop").read_text()
    f = tmp_path / "s.toml"
    f.write_text(src.replace("t_final = 30.0", "t_final = 3.0"))
    r = cooplift("run", f, "--out", tmp_path / "o")
    assert r.returncode == 0, r.stderr
    # a cold cache adds the compile notice on its own line
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and "first run only" not in ln]
    assert len(lines) == 1 and lines[0].startswith("warning: faults: after link 1-2 drops")
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["warnings"][0].startswith("faults: after link 1-2 drops")
    assert "saturation" in s["robustness"]


# ------------------------------------------------------------------------ numerical trouble

def test_nonfinite_state_stops_the_run_with_time_signal_and_value():
    """Stiff springs at a 10 ms step with no speed bound: the state overflows to NaN; the run
    stops at the first non-finite step and keeps the finite trajectory before it. The step
    was warned about (16,000 rad/s spring modes)."""
    sc = cl.variant(cl.load_scenario("thesis/3.2.2"), {
        "attitude.loop": "ideal", "contact.stiffness": 1e8, "simulation.dt": 0.01,
        "simulation.max_speed": float("inf"), "simulation.t_final": 5.0})
    with pytest.warns(ScenarioWarning, match="simulation.dt: rk8 at 0.01 s multiplies a mode"):
        r = cl.simulate(sc)
    st = r.meta["status"]
    assert not r.ok and st["code"] == cl.status.NONFINITE and st["signal"] == "state"
    assert 0.0 < st["time"] < 1.0 and not np.isfinite(st["value"])
    assert r.t[-1] <= st["time"] + 1e-12 and np.all(np.isfinite(r.states))
    assert f"t = {st['time']:.4f} s" in st["message"]


def test_cli_exits_1_on_a_non_positive_vertical_force_and_keeps_the_trajectory(tmp_path):
    """The printed PD law (2.16) drives F_z through zero at 0.746 s (docs/thesis-notes.md);
    the run stops at the start of the step in which that happens."""
    src = cl.loading._resolve("thesis/3.2.2").read_text()
    f = tmp_path / "s.toml"
    f.write_text(src.replace('form = "corrected"', 'form = "printed"'))
    r = cooplift("run", f, "--out", tmp_path / "o")
    assert r.returncode == 1
    stop = re.search(r"run stopped at t = (\S+) s: agent 1: the commanded vertical force", r.stderr)
    dt = cl.load_scenario("thesis/3.2.2").simulation.dt
    assert stop and 0.746 - dt < float(stop.group(1)) <= 0.746, r.stderr
    assert "F_cmd = -" in r.stderr and "Traceback" not in r.stderr
    assert "warning" not in r.stderr   # the law fails, not the step: no step warning
    traj = cl.Trajectory.load(tmp_path / "o" / "trajectory.npz")
    assert traj.t[-1] == pytest.approx(float(stop.group(1))) and not traj.ok
    assert np.all(np.isfinite(traj.states))
