"""Wall time of the main job, `cooplift reproduce` (every thesis experiment, figures, report),
from a cold numba cache and warm, with 1 and 2 worker processes. Prints a table; run with
`python benchmarks/bench_reproduce.py` (about 5 minutes on 2 cores)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def reproduce(out: Path, cache: str, jobs: int) -> tuple[float, dict]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "cooplift", "reproduce", "--out", str(out),
                        "--jobs", str(jobs)], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        raise SystemExit(r.stderr)
    return wall, json.loads((out / "claims.json").read_text())["counts"]


def main():
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for jobs in (2, 1):
            cache = tempfile.mkdtemp(dir=tmp)
            for state in ("cold", "warm"):
                wall, counts = reproduce(Path(tmp) / f"out-{jobs}-{state}", cache, jobs)
                rows.append((state, jobs, wall, counts))
    print(f"{'cache':6s} {'jobs':>4s} {'wall (s)':>9s}  claims pass/erratum/fail")
    for state, jobs, wall, c in rows:
        print(f"{state:6s} {jobs:4d} {wall:9.1f}  {c['pass']}/{c['erratum']}/{c['fail']}")


if __name__ == "__main__":
    main()
