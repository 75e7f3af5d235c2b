"""A 10,000-run Monte Carlo of thesis/4.2.5 (sweeps/monte-carlo.toml: 20 s each, masses,
gains and initial estimates drawn at random) through the sweep engine on this machine.

Prints the throughput in simulated scenario-seconds per wall second, the ratio against the
same runs one by one through the single-run API (cl.simulate, on a sample of them), and the
accuracy: the worst final-state error (max over state components, SI units) of a sample of
runs, the extremes of every drawn parameter included, against scipy DOP853 at rtol 1e-10,
also for other RK4 steps (--compare-dt). Run: python benchmarks/bench_sweep.py [--runs N]
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import cooplift as cl
from cooplift import integrate
from cooplift.batch import simulate_batch
from cooplift.assembly import build
from cooplift.loading import apply_overrides
from cooplift.sweep import Plan, load_spec, run_sweep

SPEC = Path(__file__).resolve().parent.parent / "sweeps" / "monte-carlo.toml"


def plan_with(plan: Plan, runs: int, overrides: dict) -> Plan:
    spec = plan.spec.model_copy(update={"samples": runs})
    return Plan(spec, apply_overrides(plan.base_doc, overrides), plan.batch_size)


def reference(args):
    """Final state of run r by scipy DOP853 (rtol 1e-10, atol 1e-12) on the compiled RHS."""
    payload, r = args
    plan = Plan.from_payload(payload)
    sc = plan.scenario(*plan.draws(r))
    p, y0 = build(sc)
    T = sc.simulation.t_final
    sol = solve_ivp(lambda t, y: integrate.rhs(t, y, p), (0.0, T), y0, method="DOP853",
                    rtol=1e-10, atol=1e-12)
    return sol.y[:, -1]


def sample_runs(table, plan: Plan, size: int, rng) -> list[int]:
    """The runs with the smallest and largest value of every drawn parameter, then random
    runs up to ``size``."""
    runs = set()
    for p in plan.spec.parameters:
        x = table.column(p.column).to_numpy()
        runs |= {int(np.argmin(x)), int(np.argmax(x))}
    rest = [r for r in rng.permutation(plan.n_runs) if r not in runs]
    return sorted(runs | set(int(r) for r in rest[:max(0, size - len(runs))]))


def cpu_seconds() -> float:
    """User + system CPU time of this process, all its threads."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--single", type=int, default=100, help="runs timed one by one")
    ap.add_argument("--sample", type=int, default=24, help="runs checked against DOP853")
    ap.add_argument("--compare-dt", default="0.0025,0.004", help="other RK4 steps to check")
    ap.add_argument("--t-final", type=float, default=None)
    ap.add_argument("--dt", type=float, default=None, help="RK4 step (default: the spec's)")
    args = ap.parse_args()
    load = os.getloadavg()[0]   # other jobs on the machine

    base = load_spec(SPEC)
    ov = {} if args.t_final is None else {"simulation.t_final": args.t_final}
    if args.dt is not None:
        ov["simulation.dt"] = args.dt
    plan = plan_with(base, args.runs, ov)
    sim = plan.scenario(*plan.draws(0)).simulation
    run_sweep(plan_with(base, 2, ov), Path(tempfile.mkdtemp()))   # compile or load the cache
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), cpu_seconds()
        table = run_sweep(plan, Path(tmp))
        wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
    ok = int(np.sum(table.column("ok").to_numpy(zero_copy_only=False)))
    rate = args.runs * sim.t_final / wall
    print(f"Monte Carlo of thesis/4.2.5: {args.runs} runs of {sim.t_final:g} s, RK4 dt = "
          f"{sim.dt * 1e3:g} ms, metrics every {sim.output_dt * 1e3:g} ms, batch "
          f"{plan.batch_size}, {os.cpu_count()} Python threads over the run's kernel (GIL released)")
    print(f"{ok}/{args.runs} completed in {wall:.1f} s wall, {cpu:.1f} s CPU: {rate:.0f} "
          f"scenario-s per wall-s, {args.runs * sim.t_final / cpu:.0f} per CPU-s "
          f"(load average before: {load:.2f})", flush=True)

    t0 = time.perf_counter()
    for r in range(args.single):
        cl.simulate(plan.scenario(*plan.draws(r)))
    single = args.single * sim.t_final / (time.perf_counter() - t0)
    print("| runs completed | wall (s) | scenario-s per wall-s | single-run API (scenario-s/s) "
          "| ratio |")
    print("|---|---|---|---|---|")
    print(f"| {ok}/{args.runs} | {wall:.1f} | {rate:.0f} | {single:.0f} | {rate / single:.1f} |",
          flush=True)
    if args.sample == 0:
        return

    runs = sample_runs(table, plan, args.sample, np.random.default_rng(0))
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        refs = list(pool.map(reference, [(plan.payload(), r) for r in runs]))
    steps = [sim.dt] + [float(s) for s in args.compare_dt.split(",") if s]
    worst = {}
    for dt in steps:
        # the output interval must be a whole number of steps; metrics are not compared here
        step_plan = plan if dt == sim.dt else plan_with(
            base, args.runs, {**ov, "simulation.dt": dt, "simulation.output_dt": sim.t_final / 100})
        res = simulate_batch([step_plan.scenario(*step_plan.draws(r)) for r in runs], [])
        errs = [np.abs(y - ref).max() for y, ref in zip(res.final, refs)]
        worst[dt] = (max(errs), runs[int(np.argmax(errs))], float(np.median(errs)))

    print(f"\nAccuracy, {len(runs)} runs (extremes of each drawn parameter + random) against "
          f"scipy DOP853 rtol 1e-10, final state, max abs over components:")
    print("| RK4 dt (ms) | worst error | worst run | median error |")
    print("|---|---|---|---|")
    for dt, (w, r, med) in worst.items():
        print(f"| {dt * 1e3:g} | {w:.2e} | {r} | {med:.2e} |")


if __name__ == "__main__":
    main()
