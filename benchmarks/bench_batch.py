"""Runs per second of B variants of thesis/4.2.5 (20 s, payload masses spread over
[1, 2] kg): B single runs in a loop (cl.simulate) against one batched call
(batch.simulate_batch) with 1 and 2 threads, in one process. Prints a table; run with
`python benchmarks/bench_batch.py [B]`."""

from __future__ import annotations

import sys
import time

import numpy as np

import cooplift as cl
from cooplift.batch import simulate_batch
from cooplift.sweep import DEFAULT_METRICS

METRICS = [m.metric() for m in DEFAULT_METRICS]


def timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def main():
    B = int(sys.argv[1]) if len(sys.argv) > 1 else 32
    base = cl.load_scenario("thesis/4.2.5", {"simulation.t_final": 20.0})
    scs = [cl.variant(base, {"payload.mass": float(m)}) for m in np.linspace(1.0, 2.0, B)]
    simulate_batch(scs[:2], METRICS)   # compile or load the cache
    cl.simulate(scs[0])
    rows = [("single runs in a loop (simulate)", timed(lambda: [cl.simulate(s) for s in scs]))]
    for threads in (1, 2):
        rows.append((f"one batched call, {threads} thread{'s' * (threads > 1)}",
                     timed(lambda: simulate_batch(scs, METRICS, threads=threads))))
    sim = base.simulation
    print(f"thesis/4.2.5, {B} runs of 20 s, {sim.method} at dt = {sim.dt * 1e3:g} ms")
    print("| mode | wall (s) | runs/s | scenario-s per wall-s | speed-up |")
    print("|---|---|---|---|---|")
    for name, wall in rows:
        print(f"| {name} | {wall:.2f} | {B / wall:.1f} | {20 * B / wall:.0f} | "
              f"{rows[0][1] / wall:.1f} |")


if __name__ == "__main__":
    main()
