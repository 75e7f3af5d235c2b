"""Compiling scenarios' kernels ahead of their runs (``cooplift compile``).

A first run compiles its structure's kernel (6-15 s on a 2-core machine, docs/performance.md)
and numba keeps it in the on-disk cache (``_jitcache.py``). Compiling ahead fills that cache
for a set of scenarios at once, several structures side by side: for a container image or a
cluster node prepared once and run often, or before a session of runs. Each scenario is
assembled and its kernel compiled or loaded (:func:`simulate.prepare`), without a run; one
scenario of each structure goes first, so that the processes compile different kernels and
the scenarios that share one find it in the cache.
"""

from __future__ import annotations

import time
from typing import Callable, Optional

from .atomic import worker_pool


def prepare(name: str) -> tuple[str, float]:
    """Compile (or load from the cache) the kernel of the scenario ``name`` (a built-in name
    or a file); its name and the seconds it took."""
    from .assembly import build  # noqa: PLC0415
    from .loading import load_scenario  # noqa: PLC0415
    from .simulate import prepare as compile_kernel  # noqa: PLC0415

    t0 = time.perf_counter()
    sc = load_scenario(name)
    p, y0 = build(sc)
    compile_kernel(p, y0, sc.simulation.method)
    return name, time.perf_counter() - t0


def prepare_all(scenarios: dict, jobs: int = 1,
                on_done: Optional[Callable[[str, float], None]] = None) -> None:
    """:func:`prepare` each of ``scenarios`` (name -> the Scenario it loads), in ``jobs``
    processes (1: in this one): one of each structure first, then, once those are compiled,
    the rest; ``on_done(name, seconds)`` as each is ready."""
    from .assembly import one_of_each_structure  # noqa: PLC0415

    report = on_done or (lambda name, seconds: None)
    batches = one_of_each_structure(scenarios)
    if jobs == 1:
        for name in batches[0] + batches[1]:
            report(*prepare(name))
        return
    pool = worker_pool(jobs)
    try:
        for batch in batches:
            for name, seconds in pool.imap_unordered(prepare, batch):
                report(name, seconds)
        pool.close()
    except BaseException:   # Ctrl-C: numba writes each cache entry whole, so stop at once
        pool.terminate()
        raise
    finally:
        pool.join()
