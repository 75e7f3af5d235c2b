"""Reproduce the thesis: run its experiments (in parallel processes), write every figure, the
animations, ``report.html`` and ``claims.json`` (the main job, ``cooplift reproduce``)."""

from __future__ import annotations

import json
import multiprocessing
import threading
import time
from functools import partial
from multiprocessing import resource_tracker
from pathlib import Path
from typing import Callable, NamedTuple, Optional

from .atomic import atomic_path, remove_partial, sigint_held, worker_pool

PREFIX = "thesis/"


class Outcome(NamedTuple):
    """One finished experiment: its name, summary (summary.json) and wall time (s)."""

    name: str
    summary: dict
    wall_s: float


def experiments() -> list[str]:
    """Every built-in thesis experiment, e.g. ``["3.2.2", "3.2.3", ...]``."""
    from .loading import builtin_names  # noqa: PLC0415

    return [n.removeprefix(PREFIX) for n in builtin_names() if n.startswith(PREFIX)]


def select(only: Optional[str]) -> list[str]:
    """The experiments named by ``--only`` ("4.2.5,5.5.3-b"), or all; ValueError names the
    unknown ones."""
    known = experiments()
    if not only:
        return known
    wanted = [w.strip() for w in only.split(",") if w.strip()]
    unknown = [w for w in wanted if w not in known]
    if unknown or not wanted:
        raise ValueError(f"--only: unknown experiment(s) {', '.join(unknown) or '(none given)'}; "
                         f"known: {', '.join(known)}")
    return wanted


def write_json(path: Path, data) -> None:
    """Write JSON under a temporary name, renamed when complete."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=float))


def run_to_dir(sc, out_dir: Path, formats=("png",), animate: bool = False,
               progress: Optional[Callable[[float], None]] = None,
               on_compile: Optional[Callable[[], None]] = None,
               phase: Optional[Callable[[str], None]] = None, view: bool | str = False,
               linear: bool = False, drawer=None) -> dict:
    """Simulate a scenario; write trajectory.npz, summary.json, its figures (and, with
    ``animate``, a GIF of each 3D snapshot figure; with ``view``, the 3D viewer view.html)
    to ``out_dir``. Returns the summary. ``progress`` and ``on_compile`` as for
    :func:`simulate.simulate`; ``phase`` is told what is done after the simulation
    ("drawing the figures", ...); with ``linear`` the summary also has the slowest mode's
    predicted convergence beside the run's (linear.convergence). With a ``drawer``
    (plot.drawer.Drawer) the figures are drawn in its process while this one writes."""
    from .plot.drawer import draw  # noqa: PLC0415
    from .simulate import simulate  # noqa: PLC0415

    say = phase or (lambda what: None)
    traj = simulate(sc, progress=progress, on_compile=on_compile)
    out_dir.mkdir(parents=True, exist_ok=True)
    if drawer is not None:
        drawer.start(traj, sc.figures, out_dir, formats)
    say("writing the trajectory")
    traj.save(out_dir / "trajectory.npz")
    summary = traj.summary()
    if linear:
        from .linear import convergence  # noqa: PLC0415

        say("linearizing")
        summary["linear"] = convergence(sc, traj)
    write_json(out_dir / "summary.json", summary)
    say("drawing the figures")
    if drawer is not None:
        drawer.wait()
    else:
        draw(traj, sc.figures, out_dir, formats)
    if animate:
        from .plot.animate import ANIMATED, save_animation  # noqa: PLC0415

        numbers = [f for f in sc.figures if f in ANIMATED]
        for k, number in enumerate(numbers):
            say(f"animating {k + 1}/{len(numbers)}")
            save_animation(traj, out_dir / f"anim-{number}.gif")
    if view:   # True: plotly's JavaScript inside; a path: the script the pages share
        from .view import write_view  # noqa: PLC0415

        say("writing the 3D viewer")
        write_view(traj, out_dir / "view.html", include_plotlyjs=view)
    return summary


COMPILING = -1.0   # the progress "fraction" that says: compiling the simulation core
PLOTLY_JS = "plotly.min.js"   # beside the experiments: their viewers share it


def _experiment(name: str, out_dir: Path, formats, animate: bool, report=None,
                view: bool = True) -> Outcome:
    """Run one experiment; ``report(name, fraction)`` follows it (``COMPILING`` while its
    kernel compiles, a text for each step after the simulation), from this process or,
    through a queue's ``put``, from a worker."""
    from .loading import load_scenario  # noqa: PLC0415

    t0 = time.perf_counter()
    tell = (lambda f: report((name, f))) if report else None
    summary = run_to_dir(load_scenario(PREFIX + name), out_dir / name, formats, animate, tell,
                         (lambda: tell(COMPILING)) if tell else None, tell,
                         view and f"../{PLOTLY_JS}", linear=True)
    return Outcome(name, summary, time.perf_counter() - t0)


def run_all(names: list[str], out_dir: Path, jobs: int = 1, formats=("png",),
            animate: bool = False, on_done: Optional[Callable[[Outcome], None]] = None,
            on_progress: Optional[Callable[[str, float], None]] = None,
            view: bool = True) -> list[Outcome]:
    """Run the experiments ``names`` with ``jobs`` worker processes (1: in this process);
    ``on_progress(name, fraction)`` follows each (fraction ``COMPILING`` while its kernel
    compiles) and ``on_done`` is called as each finishes. Returns the outcomes in the order of
    ``names``. With ``view``, each experiment's 3D viewer (view.html) shares the plotly
    script written beside them."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if view:
        from plotly.offline import get_plotlyjs  # noqa: PLC0415

        with atomic_path(out_dir / PLOTLY_JS) as tmp:
            tmp.write_text(get_plotlyjs(), encoding="utf-8")
    done: dict[str, Outcome] = {}
    relay = (lambda item: on_progress(*item)) if on_progress else None
    if jobs == 1:
        for name in names:
            done[name] = _experiment(name, out_dir, formats, animate, relay, view)
            if on_done:
                on_done(done[name])
        return [done[n] for n in names]
    from .assembly import one_of_each_structure  # noqa: PLC0415
    from .loading import load_scenario  # noqa: PLC0415

    manager = pool = listener = None
    try:
        # Ctrl-C stops this process only (the workers ignore it): it stops the workers
        # itself, so that none goes on to the experiments still queued.
        resource_tracker.ensure_running()   # it unblocks SIGINT here when it starts
        with sigint_held(children=True):
            manager = multiprocessing.get_context("spawn").Manager()
        pool = worker_pool(jobs)
        queue = manager.Queue()
        listener = threading.Thread(target=_drain, args=(queue, relay), daemon=True)
        listener.start()
        work = partial(_experiment, out_dir=out_dir, formats=formats, animate=animate,
                       report=queue.put, view=view)
        first, rest = one_of_each_structure({n: load_scenario(PREFIX + n) for n in names})
        for outcome in pool.imap_unordered(work, first + rest):
            done[outcome.name] = outcome
            if on_done:
                on_done(outcome)
        pool.close()
        pool.join()
    except BaseException:   # Ctrl-C, or an experiment that raised
        if pool is not None:
            with sigint_held():   # a second Ctrl-C does not cut the cleanup short
                pool.terminate()          # SIGTERM: a worker may stop in the middle of a file,
                remove_partial(out_dir)   # so the temporaries go once every worker has stopped
        raise
    finally:
        with sigint_held():
            if listener is not None:
                queue.put(None)
                listener.join()
            if manager is not None:
                manager.shutdown()
    return [done[n] for n in names]


def _drain(queue, relay) -> None:
    """Pass the workers' progress reports on until the ``None`` that ends them."""
    for item in iter(queue.get, None):
        if relay:
            relay(item)


def finish(outcomes: list[Outcome], out_dir: Path, formats=("png",)) -> dict:
    """Write the Ch. 2 rotation figures, ``report.html`` and ``claims.json``; return the
    claim counts {"pass", "fail", "erratum"}."""
    from .plot.euler import save_rotation_figures  # noqa: PLC0415
    from .report import write_report  # noqa: PLC0415
    from .loading import load_scenario  # noqa: PLC0415

    rotation = save_rotation_figures(out_dir / "2", formats)
    results = [(load_scenario(PREFIX + o.name), o.summary, o.wall_s) for o in outcomes]
    return write_report(results, out_dir, rotation)
