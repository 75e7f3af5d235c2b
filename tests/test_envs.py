"""The learning environments (docs/envs.md): the Gymnasium and PettingZoo APIs, seeded
randomized resets, the thesis law as a policy against cl.simulate, the vectorized copies
against single environments, and the errors of bad input. One structure (4.2.5: three
agents, PD loop, lift consensus) keeps the compiles to one kernel."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

import cooplift as cl  # noqa: E402
from cooplift.envs import (LawPolicy, TransportEnv, TransportParallelEnv,  # noqa: E402
                           TransportVectorEnv)

BASE = "thesis/4.2.5"
SHORT = {"simulation.t_final": 0.3}
RANDOM = [{"path": "payload.mass", "distribution": "uniform", "low": 1.0, "high": 2.0},
          {"path": "agents[*].mass_estimate", "grid": [0.2, 0.5, 0.8]}]


def _episode(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, terminated, truncated, _ = env.step(a)
        out.append(np.append(obs, r))
        if terminated or truncated:
            break
    return info, out


@pytest.mark.parametrize("action", ["force", "thrust_attitude", "residual"])
def test_gymnasium_env_checker_passes(action):
    from gymnasium.utils.env_checker import check_env
    env = TransportEnv(BASE, action=action, overrides=SHORT, randomize=RANDOM)
    check_env(env, skip_render_check=True)


def test_registered_id_makes_the_env():
    env = gym.make("cooplift/Transport-v0", overrides=SHORT)
    obs, info = env.reset(seed=1)
    assert obs.shape == (len(info["observation_names"]),) == env.observation_space.shape
    assert info["observation_names"][:3] == ["v_d[0]", "v_d[1]", "v_d[2]"]


def test_pettingzoo_parallel_api_test_passes():
    from pettingzoo.test import parallel_api_test
    env = TransportParallelEnv(BASE, overrides=SHORT)
    parallel_api_test(env, num_cycles=40)
    obs, infos = env.reset(seed=0)
    # agent 1 neighbours agents 2 and 3 (Fig. 4.8), agents 2 and 3 only agent 1: padded
    assert infos["quad_2"]["observation_names"][-2:] == ["neighbour 1 M_hat / 0.5",
                                                         "neighbour 2 M_hat / 0.5"]
    M0 = np.array([0.1, 0.5, 1.2]) / 0.5   # the initial estimates, normalized
    assert np.allclose(obs["quad_1"][-3:], M0)   # its own, then agents 2 and 3
    assert np.allclose(obs["quad_2"][-3:], [M0[1], M0[0], 0.0])


def test_a_state_beyond_float32_is_observed_finite_without_a_warning():
    """A step that diverges (the one that ends its episode; once under the API test's random
    actions) gave inf observations and numpy's overflow warning from the cast to float32: the
    observations are clipped to float32's range, NaN left NaN, in both APIs."""
    import warnings
    from cooplift.envs.team import float32
    top = np.finfo(np.float32).max
    single = TransportEnv(BASE, overrides=SHORT)
    parallel = TransportParallelEnv(BASE, overrides=SHORT)
    single.reset(seed=0)
    parallel.reset(seed=0)
    single.team.OBS[0] *= 1e40          # the readings and the state a diverging step leaves
    parallel.team.copies.Y[0] *= 1e40
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        o = float32(np.array([1e39, -1e300, 2.5, np.nan]))
        observed = [single.team.observe()[0], *parallel._observe().values()]
    assert o.dtype == np.float32 and list(o[:3]) == [top, -top, np.float32(2.5)]
    assert np.isnan(o[3])
    for obs in observed:
        assert obs.dtype == np.float32 and np.all(np.isfinite(obs)) and np.abs(obs).max() == top


def test_seeded_resets_give_identical_episodes():
    rng = np.random.default_rng(7)
    actions = rng.uniform(-0.05, 0.05, (30, 3, 3))
    a = TransportEnv(BASE, overrides=SHORT, randomize=RANDOM)
    b = TransportEnv(BASE, overrides=SHORT, randomize=RANDOM)
    info_a, ep_a = _episode(a, 3, actions)
    info_b, ep_b = _episode(b, 3, actions)
    assert info_a["parameters"] == info_b["parameters"]
    assert len(ep_a) == len(ep_b) == 31
    assert all(np.array_equal(x, y) for x, y in zip(ep_a, ep_b))
    info_c, ep_c = _episode(a, 4, actions)   # another seed: other draws, another episode
    assert info_c["parameters"]["payload.mass"] != info_a["parameters"]["payload.mass"]
    assert not np.array_equal(ep_c[-1], ep_a[-1])
    # the drawn mass is the plant's: the hover force the actions are normalized by follows it
    M = info_c["parameters"]["payload.mass"]   # env a's current episode
    assert 1.0 <= M <= 2.0
    assert np.allclose(a.team.Fh[0], (0.75 + M / 3) * 9.81)


def _law_run(rate, action="force", t_final=2.0, dt=None):
    over = {"simulation.t_final": t_final} | ({"simulation.dt": dt} if dt else {})
    env = TransportEnv(BASE, rate=rate, action=action, overrides=over)
    policy = LawPolicy(env)
    obs, _ = env.reset(seed=0)
    every = round(rate * 0.02)
    states, k = [env.team.copies.Y[0].copy()], 0
    while True:
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        k += 1
        assert not terminated
        if k % every == 0:
            states.append(env.team.copies.Y[0].copy())
        if truncated:
            return np.array(states)


def test_thesis_law_as_a_policy_converges_to_the_continuous_loop_at_first_order():
    """4.2.5's consensus law commanding each desired force at 250, 500 and 1000 Hz, held in
    between, against cl.simulate's continuous loop (payload velocity over 2 s, every
    20 ms): at 1 kHz within 1.5e-3 m/s (measured 1.16e-3; 9.3e-3 at 250 Hz), and each
    doubling of the rate divides the error by about 2 or more (measured 4.1, 2.0)."""
    ref = cl.simulate(cl.load_scenario(BASE, {"simulation.t_final": 2.0}))
    want = ref.state("v_c")[::2]
    errors = []
    for rate in (250.0, 500.0, 1000.0):
        got = ref.layout.view(_law_run(rate), "v_c")
        assert got.shape == want.shape
        errors.append(np.abs(got - want).max())
    ratios = np.array(errors[:-1]) / errors[1:]
    assert np.all(ratios > 1.8), (errors, ratios)
    assert errors[-1] < 1.5e-3, errors


@pytest.mark.parametrize("action", ["thrust_attitude", "residual"])
def test_the_law_through_the_other_action_spaces(action):
    """The same law through thrust and attitude (the same command, converted) matches the
    force space; a zero residual is the continuous law itself: cl.simulate at the same step
    to rounding."""
    got = _law_run(1000.0, action, t_final=0.5)
    if action == "thrust_attitude":
        assert np.abs(got - _law_run(1000.0, "force", t_final=0.5)).max() < 1e-9
    else:
        ref = cl.simulate(cl.load_scenario(BASE, {"simulation.t_final": 0.5,
                                                  "simulation.dt": 0.001}))
        assert np.abs(got - ref.states[::2]).max() < 1e-9 * np.abs(ref.states).max()


def test_vectorized_copies_match_single_envs_with_the_same_draws():
    """16 copies on 2 threads, each with its own drawn mass and estimates, step bit for bit
    as a single environment built with that copy's parameters does."""
    K, steps = 16, 25
    vec = TransportVectorEnv(BASE, num_envs=K, overrides=SHORT, randomize=RANDOM, threads=2)
    assert vec.team.copies.threads == 2
    obs, info = vec.reset(seed=11)
    masses = [v["payload.mass"] for v in info["parameters"]]
    assert len(set(masses)) == K
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.05, 0.05, (steps, K, 3, 3))
    got = [vec.team.copies.Y.copy()]
    for a in actions:
        obs, reward, terminated, truncated, _ = vec.step(a)
        assert not (terminated.any() or truncated.any())
        got.append(vec.team.copies.Y.copy())
    for k in (0, 9, 15):
        drawn = info["parameters"][k]
        one = TransportEnv(BASE, overrides=SHORT | {"payload.mass": drawn["payload.mass"],
                                                    "agents[*].mass_estimate":
                                                    drawn["agents[*].mass_estimate"]})
        one.reset(seed=0)
        want = [one.team.copies.Y[0].copy()]
        for a in actions:
            one.step(a[k])
            want.append(one.team.copies.Y[0].copy())
        # the states (the observations are scaled by each base scenario's mass)
        assert np.array_equal(np.array(got)[:, k], np.array(want))


def test_vectorized_copies_with_drawn_wind_and_sensor_noise():
    """The disturbances are stacked per copy too: 16 copies with a drawn mean wind and force
    noise (and each its own noise sequence, from the drawn simulation.seed) step bit for bit
    as single environments of their drawn scenarios, and the wind shows in the payload's
    velocity."""
    K, steps = 16, 20
    base = SHORT | {"wind.mean": [0.0, 0.0, 0.0], "sensing.force_noise": 0.05}
    spec = [{"path": "wind.mean[0]", "distribution": "uniform", "low": -3.0, "high": 3.0},
            {"path": "sensing.force_noise", "distribution": "uniform", "low": 0.0, "high": 0.2}]
    vec = TransportVectorEnv(BASE, num_envs=K, overrides=base, randomize=spec, threads=2)
    _, info = vec.reset(seed=5)
    zero = np.zeros((K, 3, 3))
    got = [vec.team.copies.Y.copy()]
    for _ in range(steps):
        vec.step(zero)
        got.append(vec.team.copies.Y.copy())
    got = np.array(got)
    wind = np.array([v["wind.mean[0]"] for v in info["parameters"]])
    drift = vec.team.copies.layout.view(got[-1], "v_c")[:, 0]   # x_c' after 0.2 s
    assert np.corrcoef(wind, drift)[0, 1] > 0.95
    for k in (0, 15):
        drawn = info["parameters"][k]
        one = TransportEnv(BASE, overrides=base | {
            "wind.mean": [drawn["wind.mean[0]"], 0.0, 0.0],
            "sensing.force_noise": drawn["sensing.force_noise"],
            "simulation.seed": drawn["simulation.seed"]})
        one.reset(seed=0)
        want = [one.team.copies.Y[0].copy()]
        for _ in range(steps):
            one.step(zero[k])
            want.append(one.team.copies.Y[0].copy())
        assert np.array_equal(got[:, k], np.array(want))


def test_vectorized_autoreset_is_next_step():
    vec = TransportVectorEnv(BASE, num_envs=2, overrides={"simulation.t_final": 0.05})
    first, _ = vec.reset(seed=0)
    zero = np.zeros((2, 3, 3))
    for k in range(5):
        obs, reward, terminated, truncated, info = vec.step(zero)
        assert not terminated.any()
        assert truncated.all() == (k == 4)
    obs, reward, terminated, truncated, info = vec.step(zero)   # the reset step
    assert np.array_equal(obs, first) and np.all(reward == 0.0)
    assert np.allclose(info["t"], 0.0)


def test_termination_names_the_limit_and_a_further_step_raises():
    """Hover force alone (zero action) leaves the payload behind v^d = (2, 1, 0) m/s: lost
    when 2 m from its reference; with a tilt limit of 0.05 rad the full tilt action ends
    the episode on the tilt."""
    env = TransportEnv(BASE, overrides={"simulation.t_final": 5.0})
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros((3, 3)))
        if terminated or truncated:
            break
    assert terminated and info["termination"].startswith("lost payload: the payload is 2.0")
    assert 1.5 < info["t"] < 2.0   # about where 2 m lag builds up (measured 1.72 s)
    with pytest.raises(gym.error.ResetNeeded, match="step after the episode ended"):
        env.step(np.zeros((3, 3)))
    tilt = TransportEnv(BASE, action="thrust_attitude", overrides={"simulation.t_final": 2.0},
                        max_tilt=0.05)
    tilt.reset(seed=0)
    a = np.zeros((3, 3))
    a[:, 1] = 1.0   # roll 0.5 rad
    for _ in range(200):
        _, _, terminated, _, info = tilt.step(a)
        if terminated:
            break
    assert terminated and info["termination"].startswith("tilt limit: agent 1's tilt 0.05")
    assert 0.1 < info["t"] < 1.0


@pytest.mark.parametrize("kwargs, message", [
    ({"scenario": "thesis/9.9.9"}, "thesis/9.9.9: no such built-in scenario"),
    ({"randomize": []}, "randomize: names no parameter"),
    ({"randomize": [{"path": "payload.mas", "distribution": "uniform", "low": 1, "high": 2}]},
     r"randomize.0.path: \['payload.mas'\]: "),
    ({"randomize": [{"path": "payload.mass", "distribution": "uniform", "low": 2, "high": 1}]},
     "randomize.0"),
    ({"action": "torque"}, "action: must be one of force, thrust_attitude, residual"),
    ({"reward": {"speed": 1.0}}, "reward: unknown term 'speed'"),
    ({"rate": 0.0}, "rate: must be a positive control rate"),
    ({"overrides": {"attitude.loop": "geometric"}}, "attitude.loop: the environments drive"),
    ({"scenario": "vehicles/4.2.5-sensors"}, "sensors: the environments' controllers read"),
])
def test_bad_arguments_get_one_line_errors(kwargs, message):
    kwargs = {"scenario": BASE} | kwargs
    with pytest.raises(ValueError, match=message) as e:
        TransportEnv(**kwargs)
    assert "\n" not in str(e.value)


def test_bad_actions_get_one_line_errors():
    env = TransportEnv(BASE, overrides=SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: expected shape \(3, 3\) \(agents, 3\), "
                                         r"got \(9,\)"):
        env.step(np.zeros(9))
    a = np.zeros((3, 3))
    a[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"action: must be finite, got nan at index \(1, 2\)"):
        env.step(a)
    assert env.t == 0.0   # nothing stepped
