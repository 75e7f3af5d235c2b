"""Cost of the aerial-manipulator model (6.1)-(6.45): per call, warm, and compile time, cold;
and the real-time factor of a closed-loop run at the kinematic level (thesis/6.4.2) beside one
on the full dynamics (examples/6.4.2-dynamic).

    python benchmarks/bench_manipulator.py

Warm costs are measured inside a compiled loop (what the closed-loop right-hand side pays) and
from Python (adds numba's dispatch). Cold costs run in a fresh interpreter with an empty numba
cache directory: compiling a function includes compiling every function it calls that is not
compiled yet, in the order of the table; "cached" is the same interpreter start with a filled
cache.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import timeit

import numpy as np
from numba import njit

from cooplift.models import manipulator as am

N_LOOP = 20000
Q = np.array([0.1, -0.35, 0.7, -0.1, 0.05, 0.2, 0.3, -np.pi / 2])
Q_DOT = np.array([0.2, -0.1, 0.05, 0.3, -0.2, 0.1, 1.0, -0.5])
ROTORS = np.full(4, 5.5 * 9.81 / 4)
TORQUES = np.array([0.1, -0.1])
PARAMS = am.ManipulatorParams().to_array()

# The results feed an accumulator so that the compiler cannot drop the calls.


@njit
def _loop_dynamics(n, q, q_dot, rotors, torques, params):
    acc = 0.0
    for _ in range(n):
        acc += am.am_dynamics(q, q_dot, rotors, torques, params)[0]
    return acc


@njit
def _loop_inertia(n, q, params):
    acc = 0.0
    for _ in range(n):
        acc += am.inertia_matrix(q, params)[3, 3]
    return acc


@njit
def _loop_coriolis(n, q, q_dot, params):
    acc = 0.0
    for _ in range(n):
        acc += am.coriolis_matrix(q, q_dot, params)[3, 4]
    return acc


@njit
def _loop_gravity(n, q, params):
    acc = 0.0
    for _ in range(n):
        acc += am.gravity_vector(q, params)[3]
    return acc


@njit
def _loop_ee_jacobian(n, q, params):
    acc = 0.0
    for _ in range(n):
        acc += am.ee_jacobian(q, params)[2, 3]
    return acc


CASES = [  # (name, compiled loop, its extra arguments, the function from Python)
    ("inertia_matrix", _loop_inertia, (Q, PARAMS), lambda: am.inertia_matrix(Q, PARAMS)),
    ("coriolis_matrix", _loop_coriolis, (Q, Q_DOT, PARAMS), lambda: am.coriolis_matrix(Q, Q_DOT, PARAMS)),
    ("gravity_vector", _loop_gravity, (Q, PARAMS), lambda: am.gravity_vector(Q, PARAMS)),
    ("ee_jacobian", _loop_ee_jacobian, (Q, PARAMS), lambda: am.ee_jacobian(Q, PARAMS)),
    ("am_dynamics", _loop_dynamics, (Q, Q_DOT, ROTORS, TORQUES, PARAMS),
     lambda: am.am_dynamics(Q, Q_DOT, ROTORS, TORQUES, PARAMS)),
]

# Run in a child interpreter: first-call time of each function, in table order.
_COLD_SCRIPT = """
import json, time
t0 = time.perf_counter()
import numpy as np
from cooplift.models import manipulator as am
times = {"import": time.perf_counter() - t0}
q = np.array(%r); qd = np.array(%r); p = am.ManipulatorParams().to_array()
calls = [("inertia_matrix", lambda: am.inertia_matrix(q, p)),
         ("coriolis_matrix", lambda: am.coriolis_matrix(q, qd, p)),
         ("gravity_vector", lambda: am.gravity_vector(q, p)),
         ("ee_jacobian", lambda: am.ee_jacobian(q, p)),
         ("am_dynamics", lambda: am.am_dynamics(q, qd, np.full(4, 13.0), np.zeros(2), p))]
for name, f in calls:  # the order of CASES
    t = time.perf_counter(); f(); times[name] = time.perf_counter() - t
times["total"] = time.perf_counter() - t0
print(json.dumps(times))
""" % (Q.tolist(), Q_DOT.tolist())


def cold_and_cached():
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = [json.loads(subprocess.run([sys.executable, "-c", _COLD_SCRIPT], env=env, check=True,
                                          capture_output=True, text=True).stdout) for _ in range(2)]
    return runs


RUNS = [("kinematic", "thesis/6.4.2"), ("dynamic", "examples/6.4.2-dynamic")]


def real_time_factors(repeat=3):
    """Simulated time over wall time of each run in RUNS, best of ``repeat`` (compiled first)."""
    import time  # noqa: PLC0415

    import cooplift as cl  # noqa: PLC0415

    out = []
    for level, name in RUNS:
        sc = cl.load_scenario(name)
        cl.simulate(sc)   # compile, or load from the cache
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            cl.simulate(sc)
            best = min(best, time.perf_counter() - t0)
        out.append((level, name, sc.simulation.t_final, best))
    return out


def main():
    rows = []
    for name, loop, args, from_python in CASES:
        loop(10, *args)  # compile the loop (and load the model from the cache)
        from_python()
        compiled = min(timeit.repeat(lambda: loop(N_LOOP, *args), number=1, repeat=5)) / N_LOOP
        dispatched = min(timeit.repeat(from_python, number=N_LOOP, repeat=5)) / N_LOOP
        rows.append((name, compiled * 1e6, dispatched * 1e6))
    cold, cached = cold_and_cached()

    print(f"aerial manipulator model, warm cost per call (best of 5 x {N_LOOP} calls)")
    print(f"{'function':<18}{'compiled loop [us]':>20}{'from Python [us]':>18}{'cold compile [s]':>18}")
    for name, compiled, dispatched in rows:
        print(f"{name:<18}{compiled:>20.2f}{dispatched:>18.2f}{cold[name]:>18.1f}")
    print(f"\ncold start (empty cache): import {cold['import']:.1f} s, all five compiled {cold['total']:.1f} s")
    print(f"cached start: import {cached['import']:.1f} s, all five loaded {cached['total']:.1f} s")
    print("(cold compile of a row includes the functions it calls that earlier rows did not compile)")
    print("\nclosed loop, two aerial manipulators, RK4 at 2 ms (best of 3, warm)")
    print(f"{'level':<11}{'scenario':<26}{'simulated [s]':>14}{'wall [s]':>10}{'real-time factor':>18}")
    for level, name, t_final, wall in real_time_factors():
        print(f"{level:<11}{name:<26}{t_final:>14.1f}{wall:>10.3f}{t_final / wall:>18.1f}")


if __name__ == "__main__":
    main()
