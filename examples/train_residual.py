"""Train a residual policy on top of the thesis law with stable-baselines3 PPO, on
domain-randomized payload mass and wind, and compare it with the law alone (docs/learning.md).

    pip install "cooplift[rl]"
    python examples/train_residual.py --timesteps 2500000 --seed 0 --out runs/residual

(the run of docs/learning.md: 11-15 min on 2 shared cores; the default 300000 steps is a
quick look, about 2 min: at 300000 steps that run's policy was still below the law)

The environment is ``TransportEnv(action="residual")``: each agent's force command is the
scenario's law plus ``0.2 F_h,i a_i``, so a zero action is the thesis law itself. Each reset
draws the payload mass (nominal +- ``--mass-spread``), a horizontal mean wind (each axis
uniform in +- ``--wind`` m/s) and a horizontal 1-cos gust (each axis +- ``--gust`` m/s, 1 s
long, starting uniformly in the middle of the episode), in the sweep-spec form the
environment takes. SB3 steps ``--envs`` copies through its own ``DummyVecEnv`` (a
``TransportVectorEnv`` has Gymnasium's next-step autoreset, SB3's VecEnv resets in the same
step: the copies here are cheap next to PPO's own work, so the simpler route is taken).

Written to ``--out``: ``model.zip`` (the PPO policy at the end), ``best_model.zip`` (the
checkpoint with the best learning-curve evaluation, on seeds 20000 + i, not the final
evaluation's), ``vecnormalize.pkl`` (SB3's
observation normalization the policy was trained behind), ``learning_curve.csv`` (timesteps, mean
training episode reward), ``learning_curve.png``, ``evaluation.csv`` (one row per policy and
evaluation episode), ``summary.json`` (arguments, seed, wall times, the comparison) and
``comparison.md`` (the comparison table). The evaluation runs the three policies on the same
fixed, seeded randomized episodes (seeds ``--eval-seed`` + 0, 1, ...), the learned one with
their deterministic (mean) action.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

TERMS = ("velocity", "position", "attitude", "squeeze", "effort")


class ArgumentError(Exception):
    pass


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description="PPO on a residual to the thesis law, under randomized payload mass and "
                    "wind; compared with the law alone on fixed seeded episodes.")
    p.add_argument("--scenario", default="thesis/4.2.5",
                   help="built-in scenario name or TOML path (default: thesis/4.2.5)")
    p.add_argument("--timesteps", type=int, default=300_000,
                   help="PPO environment steps in total, over all copies (default: 300000)")
    p.add_argument("--seed", type=int, default=0, help="seed of PPO and of the training "
                   "episodes (default: 0)")
    p.add_argument("--out", type=Path, default=Path("runs/residual"),
                   help="output directory (default: runs/residual)")
    p.add_argument("--envs", type=int, default=8, help="environment copies (default: 8)")
    p.add_argument("--episode", type=float, default=10.0,
                   help="episode length in s, simulation.t_final (default: 10)")
    p.add_argument("--rate", type=float, default=100.0, help="control rate, Hz (default: 100)")
    p.add_argument("--mass-spread", type=float, default=0.3,
                   help="payload mass drawn uniformly in nominal * (1 +- this) (default: 0.3)")
    p.add_argument("--wind", type=float, default=3.0,
                   help="mean wind, each horizontal axis uniform in +- this, m/s (default: 3)")
    p.add_argument("--gust", type=float, default=4.0,
                   help="1-cos gust amplitude, each horizontal axis uniform in +- this, m/s "
                        "(default: 4)")
    p.add_argument("--eval-episodes", type=int, default=32,
                   help="evaluation episodes per policy (default: 32)")
    p.add_argument("--eval-seed", type=int, default=10_000,
                   help="first seed of the evaluation episodes (default: 10000)")
    p.add_argument("--curve-every", type=int, default=100_000,
                   help="steps between the learning curve's deterministic evaluations "
                        "(default: 100000)")
    p.add_argument("--curve-episodes", type=int, default=8,
                   help="seeded episodes of each learning-curve evaluation, seeds 20000 + i "
                        "(default: 8)")
    p.add_argument("--n-steps", type=int, default=512,
                   help="PPO rollout length per copy (default: 512)")
    p.add_argument("--log-std", type=float, default=-3.0,
                   help="initial log standard deviation of the policy (default: -3)")
    p.add_argument("--torch-threads", type=int, default=1,
                   help="torch CPU threads (default: 1)")
    p.add_argument("--figure", type=Path, default=None,
                   help="also write the learning-curve PNG here (e.g. docs/img/learning.png)")
    a = p.parse_args(argv)
    try:
        check_args(a)
    except ArgumentError as e:
        p.exit(2, f"{p.prog}: error: {e}\n")
    return a


def check_args(a):
    def positive(name, v):
        if not (v > 0 and math.isfinite(v)):
            raise ArgumentError(f"--{name}: must be positive, got {v}")

    for name in ("timesteps", "envs", "episode", "rate", "eval-episodes", "n-steps",
                 "torch-threads", "curve-every", "curve-episodes"):
        positive(name, getattr(a, name.replace("-", "_")))
    for name in ("wind", "gust"):
        v = getattr(a, name)
        if not (v >= 0 and math.isfinite(v)):
            raise ArgumentError(f"--{name}: must be >= 0, got {v}")
    if not 0 <= a.mass_spread < 1:
        raise ArgumentError(f"--mass-spread: must be in [0, 1), got {a.mass_spread}")
    if not math.isfinite(a.log_std):
        raise ArgumentError(f"--log-std: must be finite, got {a.log_std}")
    if a.seed < 0 or a.eval_seed < 0:
        raise ArgumentError("--seed, --eval-seed: must be >= 0")
    if a.timesteps < a.envs * a.n_steps:
        raise ArgumentError(f"--timesteps: at least one rollout, --envs * --n-steps = "
                            f"{a.envs * a.n_steps}, got {a.timesteps}")
    if a.out.exists() and not a.out.is_dir():
        raise ArgumentError(f"--out: {a.out} exists and is not a directory")


def imports():
    """The optional dependencies, with a one-line error naming the extra."""
    try:
        import gymnasium  # noqa: F401
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        sys.exit(f"train_residual.py: error: {e.name} is not installed: "
                 f'pip install "cooplift[rl]"')


def environment_spec(a) -> tuple[dict, list]:
    """The overrides (episode length, a wind block to randomize) and the randomization spec."""
    import cooplift as cl

    try:
        base = cl.load_scenario(str(a.scenario))
    except (cl.ScenarioError, OSError, ValueError) as e:   # one line naming the scenario
        raise ArgumentError(f"--scenario: {e}") from None
    if base.payload is None or not getattr(base.payload, "mass", None):
        raise ArgumentError(f"--scenario: {a.scenario} has no payload mass to randomize")
    mass = float(base.payload.mass)
    T = a.episode
    overrides = {"simulation.t_final": T, "wind.mean": [0.0, 0.0, 0.0],
                 "wind.gust": {"start": 0.5 * T, "duration": 1.0,
                               "amplitude": [0.0, 0.0, 0.0]}}
    spec = []
    if a.mass_spread > 0:
        spec.append({"path": "payload.mass", "distribution": "uniform",
                     "low": mass * (1 - a.mass_spread), "high": mass * (1 + a.mass_spread)})
    for axis in (0, 1):
        if a.wind > 0:
            spec.append({"path": f"wind.mean[{axis}]", "distribution": "uniform",
                         "low": -a.wind, "high": a.wind})
        if a.gust > 0:
            spec.append({"path": f"wind.gust.amplitude[{axis}]", "distribution": "uniform",
                         "low": -a.gust, "high": a.gust})
    if a.gust > 0:
        spec.append({"path": "wind.gust.start", "distribution": "uniform",
                     "low": 0.2 * T, "high": max(0.2 * T + 1e-3, 0.8 * T - 1.0)})
    if not spec:   # a draw of the simulation seed only: the wind's block is kept at zero
        spec = [{"path": "wind.drag", "grid": [0.03]}]
    return overrides, spec


def make_env(a, overrides, spec):
    from cooplift.envs import TransportEnv

    return TransportEnv(a.scenario, rate=a.rate, action="residual", overrides=overrides,
                        randomize=spec)


def run_episode(env, seed, policy, t_late):
    """One seeded episode; per-episode sums of the reward terms and tracking errors."""
    obs, info = env.reset(seed=seed)
    params = info["parameters"]
    sums = dict.fromkeys(TERMS, 0.0)
    reward, steps, vmax, late_v2, late_n = 0.0, 0, 0.0, 0.0, 0
    done, info = False, {}
    while not done:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
        reward += r
        steps += 1
        terms = info["reward_terms"]
        for k in TERMS:
            sums[k] += terms[k]
        v = math.sqrt(max(0.0, -terms["velocity"]))
        vmax = max(vmax, v)
        if info["t"] >= t_late:
            late_v2 += -terms["velocity"]
            late_n += 1
    p_final = math.sqrt(max(0.0, -info["reward_terms"]["position"]))
    return {"seed": seed, "reward": reward, "steps": steps,
            "termination": info.get("termination", ""),
            **{f"term_{k}": sums[k] for k in TERMS},
            "v_err_rms": math.sqrt(-sums["velocity"] / steps),
            "v_err_max": vmax,
            "v_err_rms_late": math.sqrt(late_v2 / max(late_n, 1)),
            "p_err_rms": math.sqrt(-sums["position"] / steps),
            "p_err_final": p_final,
            "squeeze_rms": math.sqrt(-sums["squeeze"] / steps),
            **{f"param_{k}": v for k, v in params.items()}}


def evaluate(env, policies: dict, seeds, t_late) -> list[dict]:
    rows = []
    for name, policy in policies.items():
        t0 = time.perf_counter()
        for s in seeds:
            rows.append({"policy": name, **run_episode(env, s, policy, t_late)})
        print(f"  evaluated {name}: {len(seeds)} episodes in {time.perf_counter() - t0:.1f} s",
              flush=True)
    return rows


METRICS = [("reward", "episode reward (sum of weighted terms)"),
           ("term_velocity", "sum of velocity term -|v_c - v_d|^2"),
           ("term_position", "sum of position term -|x_c - x_ref|^2 (weight 0)"),
           ("term_squeeze", "sum of squeeze term"),
           ("term_effort", "sum of effort term"),
           ("v_err_rms", "velocity error RMS (m/s)"),
           ("v_err_rms_late", "velocity error RMS after 30 % of the episode (m/s)"),
           ("v_err_max", "velocity error max (m/s)"),
           ("p_err_rms", "position error RMS (m)"),
           ("p_err_final", "position error at the end (m)"),
           ("squeeze_rms", "contact-force error RMS / (M_c g / N)")]


def summarize(rows, names) -> dict:
    out = {}
    by = {n: [r for r in rows if r["policy"] == n] for n in names}
    for key, _ in METRICS:
        entry = {}
        for n in names:
            x = np.array([r[key] for r in by[n]], dtype=float)
            entry[n] = {"mean": float(x.mean()), "std": float(x.std(ddof=1)) if len(x) > 1
                        else 0.0}
        for n in names[1:]:   # paired with the law (names[0]) on the same episodes
            d = (np.array([r[key] for r in by[n]])
                 - np.array([r[key] for r in by[names[0]]]))
            entry[f"{n} - law"] = {"mean": float(d.mean()),
                                   "std": float(d.std(ddof=1)) if len(d) > 1 else 0.0}
        out[key] = entry
    for n in names:
        out.setdefault("terminated", {})[n] = sum(bool(r["termination"]) for r in by[n])
    for n in names[1:]:
        out.setdefault("better_reward_episodes", {})[n] = sum(
            b["reward"] > a["reward"] for a, b in zip(by[names[0]], by[n]))
    return out


def table(summary, names, seeds) -> str:
    def f(m):
        s = max(abs(m["mean"]), m["std"])
        digits = 3 if s >= 1 else 4
        return f"{m['mean']:.{digits}g} ± {m['std']:.{digits - 1}g}"

    head = ("| metric (mean ± std over episodes) | " + " | ".join(names) + " | "
            + " | ".join(f"{n.rsplit(' ', 1)[-1]} − law (paired)" for n in names[1:])
            + " |\n|---|"
            + "---|" * (2 * len(names) - 1) + "\n")
    lines = []
    for key, label in METRICS:
        e = summary[key]
        cells = [f(e[n]) for n in names] + [f(e[f"{n} - law"]) for n in names[1:]]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("| episodes terminated early | " + " | ".join(
        str(summary["terminated"][n]) for n in names) + " |" + " |" * (len(names) - 1))
    lines.append("| episodes with a higher reward than the law | | " + " | ".join(
        f"{summary['better_reward_episodes'][n]} of {len(seeds)}" for n in names[1:])
        + " |" + " |" * (len(names) - 1))
    return head + "\n".join(lines) + "\n"


def plot(curve, law_curve, paths, a):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    x = [c["timesteps"] for c in curve]
    ax.plot(x, [c["mean_episode_reward"] for c in curve], color="C0", alpha=0.45, lw=1,
            label="training episodes (stochastic policy, last 2 x copies)")
    ev = [(c["timesteps"], c["eval_reward"]) for c in curve if c["eval_reward"] is not None]
    if ev:
        ax.plot(*zip(*ev), "-o", color="C1", ms=3,
                label=f"law + residual, deterministic ({a.curve_episodes} fixed episodes)")
    ax.axhline(law_curve, color="k", ls="--",
               label=f"thesis law alone (same {a.curve_episodes} episodes)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean episode reward")
    ax.set_title(f"{a.scenario}: residual PPO, mass ±{a.mass_spread:.0%}, wind ±{a.wind:g} "
                 f"m/s, gust ±{a.gust:g} m/s, seed {a.seed}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    for p in paths:
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p)
    plt.close(fig)


def main(argv=None) -> int:
    a = parse_args(argv)
    imports()
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(a.torch_threads)
    try:
        overrides, spec = environment_spec(a)
        t0 = time.perf_counter()
        probe = make_env(a, overrides, spec)   # compiles (or loads) the kernels, checks spec
    except (ArgumentError, ValueError) as e:
        print(f"train_residual.py: error: {e}", file=sys.stderr)
        return 2
    print(f"environment {a.scenario}: observation {probe.observation_space.shape}, action "
          f"{probe.action_space.shape} (residual), built in {time.perf_counter() - t0:.1f} s",
          flush=True)
    a.out.mkdir(parents=True, exist_ok=True)

    vec = DummyVecEnv([lambda: Monitor(make_env(a, overrides, spec)) for _ in range(a.envs)])
    # running mean / std of the observations and a scale for the returns: the per-step
    # rewards are ~1e-2 and the observations span 1e-3 (angles) to 2 (velocities)
    vec = VecNormalize(vec, norm_obs=True, norm_reward=True, gamma=0.995, clip_obs=10.0)

    curve: list[dict] = []
    curve_episodes: list[float] = []
    start = time.perf_counter()

    zero = np.zeros(probe.action_space.shape, np.float32)
    curve_seeds = [20_000 + i for i in range(a.curve_episodes)]
    learned = lambda obs: model.predict(vec.normalize_obs(obs), deterministic=True)[0]
    best = {"reward": -np.inf, "timesteps": None, "obs_rms": None}
    law_curve = float(np.mean([run_episode(probe, s, lambda obs: zero, 0.0)["reward"]
                               for s in curve_seeds]))

    class Progress(BaseCallback):
        """After each rollout: the training episodes' mean reward; every ``--curve-every``
        steps, the deterministic policy on the fixed curve episodes beside the law's."""
        next_eval = 0

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                if "episode" in info:
                    curve_episodes.append(info["episode"]["r"])
            return True

        def _on_rollout_end(self) -> None:
            n = self.num_timesteps
            recent = curve_episodes[-2 * a.envs:]
            ev = None
            if n >= self.next_eval or n + a.envs * a.n_steps > a.timesteps:
                ev = float(np.mean([run_episode(probe, s, learned, 0.0)["reward"]
                                    for s in curve_seeds]))
                self.next_eval = n + a.curve_every
                if ev > best["reward"]:   # the best checkpoint on the curve episodes
                    self.model.save(a.out / "best_model.zip")
                    best.update(reward=ev, timesteps=n, obs_rms=copy.deepcopy(vec.obs_rms))
            elapsed = time.perf_counter() - start
            row = {"timesteps": n, "episodes": len(curve_episodes),
                   "mean_episode_reward": float(np.mean(recent)) if recent else float("nan"),
                   "eval_reward": ev, "elapsed_s": elapsed}
            curve.append(row)
            std = float(torch.exp(self.model.policy.log_std.detach()).mean())
            line = (f"  {n:>8d} steps  {elapsed:7.1f} s  {n / elapsed:6.0f} steps/s  "
                    f"training episodes {row['mean_episode_reward']:8.3f}  action std {std:.3f}")
            if ev is not None:
                line += f"  | deterministic {ev:8.3f} vs law {law_curve:8.3f}"
            print(line, flush=True)

    model = PPO("MlpPolicy", vec, seed=a.seed, n_steps=a.n_steps, batch_size=256,
                n_epochs=5, learning_rate=3e-4, gamma=0.995, gae_lambda=0.95, clip_range=0.2,
                ent_coef=0.0, max_grad_norm=0.5, device="cpu", verbose=0,
                policy_kwargs={"net_arch": [64, 64], "log_std_init": a.log_std})
    print(f"training PPO for {a.timesteps} steps ({a.envs} copies x {a.n_steps} per rollout), "
          f"seed {a.seed}", flush=True)
    model.learn(total_timesteps=a.timesteps, callback=Progress())
    train_s = time.perf_counter() - start
    model.save(a.out / "model.zip")
    vec.save(str(a.out / "vecnormalize.pkl"))   # the observation statistics the policy needs
    vec.training = False
    print(f"trained in {train_s:.1f} s; model saved to {a.out / 'model.zip'}", flush=True)

    # evaluation: the same seeded randomized episodes for both policies
    seeds = [a.eval_seed + i for i in range(a.eval_episodes)]
    best_model = PPO.load(a.out / "best_model.zip", device="cpu")
    rms, eps = best["obs_rms"], vec.epsilon

    def best_policy(obs):
        z = np.clip((obs - rms.mean) / np.sqrt(rms.var + eps), -vec.clip_obs, vec.clip_obs)
        return best_model.predict(z.astype(np.float32), deterministic=True)[0]

    names = ["law alone", "law + residual, final", "law + residual, best checkpoint"]
    print(f"best checkpoint: {best['timesteps']} steps (curve reward {best['reward']:.3f})")
    t1 = time.perf_counter()
    rows = evaluate(probe, {names[0]: lambda obs: zero, names[1]: learned,
                            names[2]: best_policy}, seeds, 0.3 * a.episode)
    eval_s = time.perf_counter() - t1
    summary = summarize(rows, names)

    with open(a.out / "learning_curve.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["timesteps", "mean_episode_reward", "eval_reward", "law_eval_reward",
                    "episodes_so_far", "elapsed_s"])
        for c in curve:
            ev = "" if c["eval_reward"] is None else f"{c['eval_reward']:.6g}"
            w.writerow([c["timesteps"], f"{c['mean_episode_reward']:.6g}", ev,
                        f"{law_curve:.6g}", c["episodes"], f"{c['elapsed_s']:.2f}"])
    keys = list(rows[0])
    with open(a.out / "evaluation.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    figs = [a.out / "learning_curve.png"] + ([a.figure] if a.figure else [])
    plot(curve, law_curve, figs, a)
    md = table(summary, names, seeds)
    (a.out / "comparison.md").write_text(md)
    import gymnasium
    import stable_baselines3
    (a.out / "summary.json").write_text(json.dumps({
        "command": " ".join(["python", "examples/train_residual.py", *(argv or sys.argv[1:])]),
        "args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(a).items()},
        "overrides": overrides, "randomize": spec, "eval_seeds": seeds,
        "train_seconds": train_s, "eval_seconds": eval_s,
        "training_episodes": len(curve_episodes),
        "best_checkpoint": {"timesteps": best["timesteps"], "curve_reward": best["reward"]},
        "versions": {"python": platform.python_version(), "torch": torch.__version__,
                     "stable_baselines3": stable_baselines3.__version__,
                     "gymnasium": gymnasium.__version__, "numpy": np.__version__},
        "summary": summary}, indent=1))
    print(f"\nevaluation on {len(seeds)} seeded randomized episodes (seeds {seeds[0]}.."
          f"{seeds[-1]}), {eval_s:.1f} s:\n")
    print(md)
    print(f"outputs in {a.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
