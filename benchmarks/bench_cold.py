"""Cold start: the wall time of a first `cooplift run` of each kind of scenario in a fresh
process with an empty compile cache, the same run again with that cache filled, and what each
compiled entry point costs to compile. Prints two tables; run with
`python benchmarks/bench_cold.py` (about 3 minutes on 2 cores; run it on an idle machine)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time

#: One scenario per structure of the compiled core (system.Params): the kernel each compiles
#: differs, so each first run compiles its own.
KINDS = [
    ("thesis/3.2.2", "PD loop, point mass, known mass"),
    ("thesis/4.1.3", "PD loop, adaptive mass estimate (4.1)-(4.3)"),
    ("thesis/4.2.5", "PD loop, lift consensus"),
    ("thesis/3.2.3", "geometric SE(3) loop"),
    ("thesis/5.5.3-a", "rigid payload, attitude law (5.15)-(5.21)"),
    ("thesis/6.4.2", "aerial manipulators, kinematic level"),
    ("robustness/gust", "PD loop, consensus, wind"),
    ("vehicles/4.2.5-rotors", "PD loop, consensus, rotors; Dormand-Prince"),
    ("vehicles/4.2.5-rotors-sensors", "the same at 500 Hz on sensors"),
]

ENTRY = """
import sys, time
import numpy as np
import cooplift as cl
from cooplift import assembly, integrate
from cooplift.batch import Metric, simulate_batch
sc = cl.load_scenario("thesis/3.2.2")
p, y0 = assembly.build(sc)
t0 = time.perf_counter()
if sys.argv[1] == "fixed-step kernel (integrate._steps)":
    integrate.fixed_step(y0, 0.0, 0.01, 1, 1, p, integrate.TABLEAUX["rk8"])
elif sys.argv[1] == "adaptive kernel (integrate._dopri5)":
    integrate.dopri5(y0, np.array([0.0]), 1e-6, 1e-9, 1e-7, 10, p)
else:
    simulate_batch([cl.variant(sc, {"simulation.t_final": 0.02})], [Metric("f", "force_error")])
print(time.perf_counter() - t0)
"""


def run(args, cache: str) -> tuple[float, str]:
    env = dict(os.environ, XDG_CACHE_HOME=cache)
    env.pop("NUMBA_CACHE_DIR", None)
    t0 = time.perf_counter()
    r = subprocess.run(args, env=env, capture_output=True, text=True)
    if r.returncode not in (0, 1):
        raise SystemExit(r.stderr)
    return time.perf_counter() - t0, r.stdout


def main():
    rows = []
    for name, kind in KINDS:
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "cooplift", "run", name, "--out", f"{tmp}/out"]
            cold, text = run(cmd, f"{tmp}/cache")
            compiled = float(re.search(r"compile (\S+) s", text).group(1))
            cached, _ = run(cmd, f"{tmp}/cache")
            rows.append((name, kind, cold, compiled, cached))
    print("`cooplift run`, wall seconds: a fresh process with an empty cache (cold), the part of it "
          "spent compiling, and with the cache filled")
    wn, wk = (max(len(r[c]) for r in rows) for c in (0, 1))
    print(f"{'scenario':{wn}s} {'structure':{wk}s} {'cold':>7s} {'compile':>8s} {'cached':>7s}")
    for name, kind, cold, compiled, cached in rows:
        print(f"{name:{wn}s} {kind:{wk}s} {cold:7.1f} {compiled:8.1f} {cached:7.1f}")
    print()
    print("compile time of each entry point for thesis/3.2.2, in a fresh process with an empty cache")
    for entry in ("fixed-step kernel (integrate._steps)", "adaptive kernel (integrate._dopri5)",
                  "batch kernel (batch._run_group)"):
        with tempfile.TemporaryDirectory() as tmp:
            _, text = run([sys.executable, "-c", ENTRY, entry], tmp)
            print(f"{entry:42s} {float(text.strip().splitlines()[-1]):7.1f} s")


if __name__ == "__main__":
    main()
