"""`cooplift compile`: scenarios' kernels compiled into numba's cache ahead of their runs, so
that a later first run loads its kernel instead of compiling it; bad input refused."""

import os
import subprocess
import sys

from _support import cooplift

# a short run of thesis/3.2.2 in a fresh process; prints its kernel's cache hits and misses
RUN = ("import cooplift as cl; from cooplift import integrate; "
       "cl.simulate(cl.variant(cl.load_scenario('thesis/3.2.2'), {'simulation.t_final': 0.1})); "
       "s = integrate._steps.stats; print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))")


def test_a_first_run_after_compile_loads_its_kernel(tmp_path):
    cache = tmp_path / "numba"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    r = cooplift("compile", "thesis/3.2.2", "--quiet", env=env)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    line = r.stdout.strip()
    assert line.startswith("1 scenario ready in ") and line.endswith(f" -> {cache}"), line
    run = subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True, text=True,
                         timeout=600, check=True)
    assert run.stdout.split() == ["1", "0"], run.stdout   # loaded from the cache, not compiled


def test_bad_input_is_one_line_and_compiles_nothing(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    for args, message in ((["thesis/3.2.2", "no/such"], "no/such: no such built-in scenario"),
                          (["thesis/3.2.2", "--jobs", "0"], "--jobs: must be at least 1")):
        r = cooplift("compile", *args, env=env)
        assert r.returncode == 2 and r.stdout == "", (args, r.stdout)
        assert r.stderr.strip() == r.stderr.strip().splitlines()[0] and message in r.stderr
    assert not (tmp_path / "numba").exists()
