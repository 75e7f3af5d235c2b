"""Steps per second of the learning environments at 100 Hz control, beside RotorPy's
Gymnasium quadrotor environment in the same run (docs/envs.md).

    PYTHONPATH=src python benchmarks/bench_envs.py [--seconds 3] [--scenario thesis/4.2.5]

Each row steps its environment for about ``--seconds`` of wall time (after a warm-up that
compiles or loads the kernels), with a constant action: a zero residual on the scenario's law
(the thesis's consensus law flying 4.2.5, three agents, RK8 at 10 ms), resetting episodes as
they end. An agent-step is one quadcopter advanced one control period. RotorPy (the
``bench`` extra) is stepped with the hover motor speeds at its default 100 Hz; without it the
row says so. Targets on the project's 2-core VM: single >= 20,000 steps/s, vectorized
>= 500,000 agent-steps/s.

The VM's speed moves by up to 1.5x between moments (docs/performance.md): every row is
measured ``--rounds`` times, the rounds of all rows interleaved, and the table gives the
median with the lowest and highest round.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _rate(step, seconds):
    step()   # warm-up
    n, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds:
        for _ in range(50):
            step()
        n += 50
    return n / elapsed


def single(scenario, seconds):
    from cooplift.envs import TransportEnv

    env = TransportEnv(scenario, action="residual")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)

    def step():
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()

    return _rate(step, seconds), env.team.n


def vector(scenario, K, seconds):
    from cooplift.envs import TransportVectorEnv

    env = TransportVectorEnv(scenario, num_envs=K, action="residual")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    rate = _rate(lambda: env.step(a), seconds)
    env.close()
    return rate * K, env.team.n


def rotorpy(seconds):
    try:
        from rotorpy.learning.quadrotor_environments import QuadrotorEnv
        from rotorpy.vehicles.crazyflie_params import quad_params
    except ImportError as e:
        return None, f"skipped: rotorpy is not installed ({e}); pip install '.[bench]'"
    env = QuadrotorEnv(quad_params=quad_params, control_mode="cmd_motor_speeds",
                       max_time=1e9)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)   # hover motor speeds (normalized)

    def step():
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()

    return _rate(step, seconds), f"QuadrotorEnv, 1 quadrotor, {1 / env.t_step:.0f} Hz"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="wall time of one round of a row")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--scenario", default="thesis/4.2.5")
    args = ap.parse_args()
    rows = [("TransportEnv", 1, lambda: single(args.scenario, args.seconds))]
    rows += [(f"TransportVectorEnv K={K}", K,
              lambda K=K: vector(args.scenario, K, args.seconds)) for K in (1, 64, 1024)]
    rates = {name: [] for name, _, _ in rows}
    agents = {}
    rotor = []
    for _ in range(args.rounds):   # interleaved: a slow moment of the VM slows one round of each
        for name, K, measure in rows:
            r, agents[name] = measure()
            rates[name].append(r)
        rp, note = rotorpy(args.seconds)
        if rp is not None:
            rotor.append(rp)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{args.scenario} at 100 Hz control, {os.cpu_count()} cores, load average {load}, "
          f"median (lowest-highest) of {args.rounds} rounds of {args.seconds:g} s\n")
    print(f"{'environment':<28} {'copies':>6} {'agents':>6} {'env-steps/s':>26} "
          f"{'agent-steps/s':>28}")

    def cell(values, scale=1):
        v = np.array(values) * scale
        return f"{np.median(v):,.0f} ({v.min():,.0f}-{v.max():,.0f})"

    for name, K, _ in rows:
        n = agents[name]
        print(f"{name:<28} {K:>6} {n:>6} {cell(rates[name]):>26} {cell(rates[name], n):>28}")
    if not rotor:
        print(f"{'RotorPy':<28} {note}")
    else:
        print(f"{'RotorPy ' + note:<28}\n{'':<28} {1:>6} {1:>6} {cell(rotor):>26} "
              f"{cell(rotor):>28}")


if __name__ == "__main__":
    main()
