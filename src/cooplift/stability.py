"""Stability regions: the spectral abscissa of the linearized closed loop over one or two
parameters, with the boundaries found by bisection (docs/linear-analysis.md).

A parameter is a path of the override syntax (loading.apply_overrides, ``cl.variant``) that
names a number of the scenario, or a list of numbers (every entry is set to the value: a
diagonal gain such as ``control.Gamma`` scans Gamma I). Each point is linearized at a relative
equilibrium found by a root solve, continued from the previous point's (equilibrium.equilibrium).
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from . import equilibrium, linear
from .loading import _STEP, variant
from .schema import Scenario, ScenarioError


class StabilityError(ValueError):
    """Bad input to a stability scan (one line)."""


def parameter_value(sc: Scenario, path: str):
    """The current value at ``path`` of the validated scenario (defaults included): a number,
    or a list of numbers, or a 3x3 diagonal matrix (its diagonal); StabilityError if the path
    does not exist or is not numeric."""
    node = sc.model_dump()
    for step in path.split("."):
        m = _STEP.match(step)
        if not m:
            raise StabilityError(f"{path}: malformed path step '{step}'")
        key, index = m.groups()
        if not isinstance(node, dict) or key not in node:
            raise StabilityError(f"{path}: no parameter '{key}' in {sc.name}")
        node = node[key]
        if index is not None:
            if not isinstance(node, list):
                raise StabilityError(f"{path}: '{key}' is not a list")
            if index == "*":
                vals = [parameter_value_of(x, path) for x in node]
                if not vals:
                    raise StabilityError(f"{path}: '{key}' is empty")
                node = vals[0]
                continue
            if int(index) >= len(node):
                raise StabilityError(f"{path}: index {index} out of range")
            node = node[int(index)]
    return parameter_value_of(node, path)


def parameter_value_of(node, path):
    if isinstance(node, bool) or node is None:
        raise StabilityError(f"{path} is not numeric ({node!r})")
    if isinstance(node, (int, float)):
        return float(node)
    if isinstance(node, list) and node and all(isinstance(x, (int, float))
                                               and not isinstance(x, bool) for x in node):
        return [float(x) for x in node]
    if (isinstance(node, list) and len(node) == 3 and all(isinstance(r, list) and len(r) == 3
                                                          for r in node)):
        M = np.array(node, dtype=float)
        if np.all(M == np.diag(np.diag(M))):
            return list(np.diag(M))
        raise StabilityError(f"{path} is a full matrix; scan one of its entries instead")
    raise StabilityError(f"{path} is not numeric ({type(node).__name__})")


def _setting(current, value):
    """The override for ``value`` at a path whose value is ``current``."""
    return [value] * len(current) if isinstance(current, list) else value


def _marked(current):
    """The scenario's own value to mark: the number, or the common value of a vector."""
    if isinstance(current, list):
        return current[0] if all(x == current[0] for x in current) else None
    return current


def parse_range(text: str, what: str = "--range"):
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise StabilityError(f"{what} {text!r}: expected LO:HI, two numbers") from None
    check_range(lo, hi, what)
    return lo, hi


def check_range(lo, hi, what="range"):
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise StabilityError(f"{what} {lo:g}:{hi:g}: not finite")
    if lo == hi:
        raise StabilityError(f"{what} {lo:g}:{hi:g} is empty")
    if lo > hi:
        raise StabilityError(f"{what} {lo:g}:{hi:g} is reversed (LO > HI)")


@dataclass
class Region:
    """A stability scan: see :func:`stability_region`."""

    scenario: str
    params: list                       # paths
    ranges: list                       # [(lo, hi)]
    marked: list                       # the scenario's own values (None: not one number)
    grid: list                         # [values of param 1] (, [values of param 2])
    abscissa: np.ndarray               # (n1,) or (n2, n1): largest Re lambda (1/s)
    boundaries: list                   # 1 parameter: values; 2: [(p1, p2)]
    intervals: list = field(default_factory=list)   # 1 parameter: stable [lo, hi]
    slowest: list = field(default_factory=list)     # mode at each boundary (description)

    def to_json(self) -> dict:
        return {"scenario": self.scenario, "params": self.params,
                "ranges": [list(r) for r in self.ranges], "marked": self.marked,
                "grid": [list(map(float, g)) for g in self.grid],
                "abscissa": np.asarray(self.abscissa).tolist(),
                "boundaries": [list(b) if isinstance(b, tuple) else b for b in self.boundaries],
                "stable_intervals": self.intervals, "critical_modes": self.slowest}

    def write(self, out_dir, plot: bool = True):
        from pathlib import Path

        from .atomic import atomic_path

        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(out_dir / "stability.json") as tmp:
            tmp.write_text(json.dumps(self.to_json(), indent=2))
        if plot:
            with atomic_path(out_dir / "stability.png") as tmp:
                self.plot(tmp)

    def plot(self, path):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        if len(self.params) == 1:
            x, a = np.asarray(self.grid[0]), np.asarray(self.abscissa)
            ax.plot(x, a, ".-", color="C0", label="largest Re(lambda)")
            ax.axhline(0.0, color="k", lw=0.8)
            for b in self.boundaries:
                ax.axvline(b, color="C3", ls="--", lw=1)
                ax.annotate(f"{b:.5g}", (b, 0), textcoords="offset points", xytext=(4, 6),
                            color="C3")
            if self.marked[0] is not None:
                ax.axvline(self.marked[0], color="C2", lw=1.5, label="scenario's value")
            ax.set_xlabel(self.params[0])
            ax.set_ylabel("spectral abscissa (1/s)")
            ax.set_yscale("symlog", linthresh=0.1)
        else:
            x, y = np.asarray(self.grid[0]), np.asarray(self.grid[1])
            a = np.asarray(self.abscissa)
            lim = np.nanmax(np.abs(a[np.isfinite(a)])) if np.isfinite(a).any() else 1.0
            mesh = ax.pcolormesh(x, y, np.sign(a) * np.log10(1 + np.abs(a) / 0.01),
                                 cmap="RdBu_r", shading="nearest",
                                 vmin=-np.log10(1 + lim / 0.01), vmax=np.log10(1 + lim / 0.01))
            fig.colorbar(mesh, ax=ax, label="sign(a) log10(1 + |a| / 0.01), a = abscissa")
            if self.boundaries:
                bx, by = zip(*self.boundaries)
                ax.plot(bx, by, "k.", ms=4, label="boundary (bisection)")
            if None not in self.marked:
                ax.plot(*self.marked, "g*", ms=14, label="scenario's values")
            ax.set_xlabel(self.params[0])
            ax.set_ylabel(self.params[1])
        ax.set_title(f"{self.scenario}: stability (red unstable)" if len(self.params) == 2
                     else f"{self.scenario}: spectral abscissa")
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)


class _Point:
    """Abscissa at parameter values, each point at its own equilibrium, continued."""

    def __init__(self, sc, paths, currents, ranges, tol=1e-6):
        self.sc, self.paths, self.currents, self.tol = sc, paths, currents, tol
        self.ranges = ranges
        self.guess = None
        self.cache = {}

    def scenario(self, values):
        try:
            return variant(self.sc, {p: _setting(c, v) for p, c, v
                                     in zip(self.paths, self.currents, values)})
        except ScenarioError as e:
            raise StabilityError(str(e).splitlines()[0]) from None

    def __call__(self, values, guess=None):
        """(abscissa, equilibrium, critical mode) at ``values``, the root solve started from
        ``guess`` (default: the last equilibrium found), else from the end of a run."""
        values = tuple(float(v) for v in values)
        if values in self.cache:
            return self.cache[values]
        sc = self.scenario(values)
        guess = guess if guess is not None else self.guess
        try:
            if guess is None:
                raise equilibrium.NotAnEquilibrium("no guess")
            t, y, _ = equilibrium.equilibrium(sc, guess=guess, tol=self.tol)
        except equilibrium.NotAnEquilibrium:
            try:
                t, y, _ = equilibrium.equilibrium(sc, guess=None, tol=self.tol)   # from a run
            except equilibrium.NotAnEquilibrium as e:
                where = ", ".join(f"{p} = {v:g}" for p, v in zip(self.paths, values))
                raise StabilityError(f"{where}: {e}") from None
        self.guess = y
        lin = linear.linearize(sc, at=(t, y), inputs=False)
        out = (lin.abscissa, y, lin.slowest.describe() if lin.slowest else "")
        self.cache[values] = out
        return out

    def seed(self, candidates):
        """The first equilibrium found by a run to steady state among ``candidates`` (values
        tuples), to continue the others from: an unstable point has no run to converge."""
        for values in candidates:
            try:
                sc = self.scenario(values)
                t, y, _ = equilibrium.equilibrium(sc, guess=None, tol=self.tol)
            except (equilibrium.NotAnEquilibrium, StabilityError):
                continue
            self.guess = y
            return values
        where = " and ".join(f"{p} in [{a:g}, {b:g}]" for p, (a, b) in
                             zip(self.paths, self.ranges))
        raise StabilityError(f"{self.sc.name}: no equilibrium found by a run for {where} "
                             "(every run tried failed or did not settle)")


def _bisect(f, a, b, fa, fb, rtol):
    """Boundary of sign(abscissa) between a and b (f(a) and f(b) of opposite signs)."""
    ya = fa[1]
    while abs(b - a) > rtol * max(abs(a), abs(b), 1e-300):
        c = 0.5 * (a + b)
        fc = f(c, ya)
        if (fc[0] < 0) == (fa[0] < 0):
            a, fa, ya = c, fc, fc[1]
        else:
            b, fb = c, fc
    return 0.5 * (a + b), fa, fb


def stability_region(sc: Scenario, param: str, lo: float, hi: float,
                     param2: str | None = None, lo2: float | None = None,
                     hi2: float | None = None, points: int = 21, log: bool | None = None,
                     rtol: float = 1e-4, jobs: int = 1) -> Region:
    """Largest real part of the eigenvalues of the linearized closed loop (linear.linearize,
    neutral modes left out) over ``param`` in [lo, hi] (and ``param2`` in [lo2, hi2]) on a
    grid of ``points`` per parameter (geometric where ``log``: default when 0 < lo, hi / lo
    >= 10), and the boundaries where it changes sign, by bisection to ``rtol`` (relative).
    One parameter: the stable intervals too; two: boundary points along param's rows, the
    rows scanned on ``jobs`` processes (None: every core; `cooplift stability` uses every core).
    StabilityError for a path that does not exist or is not numeric, an empty or reversed
    range, a value the schema refuses, or no equilibrium."""
    check_range(lo, hi, f"{param} range")
    current = parameter_value(sc, param)
    paths, currents, ranges = [param], [current], [(lo, hi)]
    if param2 is not None:
        if lo2 is None or hi2 is None:
            raise StabilityError(f"{param2}: give its range")
        check_range(lo2, hi2, f"{param2} range")
        paths.append(param2)
        currents.append(parameter_value(sc, param2))
        ranges.append((lo2, hi2))
    grids = []
    for a, b in ranges:
        geometric = (a > 0 and b / a >= 10) if log is None else log
        grids.append(np.geomspace(a, b, points) if geometric else np.linspace(a, b, points))
    marked = [_marked(c) for c in currents]
    point = _Point(sc, paths, currents, ranges)
    point.scenario([r[0] for r in ranges])   # both ends valid before the scan
    point.scenario([r[1] for r in ranges])

    if param2 is None:
        a, found, crit = _scan_row(point, grids[0], marked[0], rtol)
        edges = [float(grids[0][0])] + found + [float(grids[0][-1])]
        intervals = []
        for k in range(len(edges) - 1):
            mid = 0.5 * (edges[k] + edges[k + 1])
            if point((mid,), None)[0] < 0:
                intervals.append([edges[k], edges[k + 1]])
        return Region(sc.name, paths, ranges, marked, [grids[0]], a, found, intervals, crit)
    # the first row seeds the equilibria; the others start from its seed, in batches of rows
    # on ``jobs`` forked processes (which inherit the compiled kernel; forking, unlike a
    # spawn, does not re-run the caller's script)
    first = _scan_row(point, grids[0], marked[0], rtol, grids[1][0])
    tasks = [(sc, paths, currents, ranges, point.guess, grids[0], marked[0], rtol, v2)
             for v2 in grids[1][1:]]
    jobs = min(jobs or os.cpu_count() or 1, len(tasks))
    if jobs > 1 and "fork" in multiprocessing.get_all_start_methods():
        with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork")) as pool:
            rest = list(pool.map(_row_task, tasks, chunksize=-(-len(tasks) // jobs)))
    else:
        rest = [_row_task(task) for task in tasks]
    rows, bounds, crits = [], [], []
    for v2, (a, found, crit) in zip(grids[1], [first] + rest):
        rows.append(a)
        bounds += [(b, float(v2)) for b in found]
        crits += crit
    return Region(sc.name, paths, ranges, marked, grids, np.array(rows), bounds, [], crits)


def _scan_row(point, grid, own, rtol, fixed=None):
    """Abscissa along ``grid`` (the first parameter; the second at ``fixed``), continued
    outward from the scenario's own value (or the middle), and the boundaries bisected in
    each sign change with their critical modes."""
    at = (lambda x: (x,)) if fixed is None else (lambda x: (x, fixed))
    n = len(grid)
    order = sorted(range(n), key=lambda k: abs(k - n // 2))
    if own is not None and grid[0] <= own <= grid[-1]:
        order.sort(key=lambda k: abs(grid[k] - own))
    start = order[0]
    if point.guess is None:
        seeded = point.seed([at(grid[j]) for j in order])
        start = next(k for k in order if at(grid[k]) == seeded)
    vals = [None] * n
    seed_y = point.guess
    for ks in (range(start, n), range(start - 1, -1, -1)):
        guess = seed_y
        for k in ks:
            vals[k] = point(at(grid[k]), guess)
            guess = vals[k][1]
    found, crit = [], []
    for k in range(n - 1):
        if (vals[k][0] < 0) != (vals[k + 1][0] < 0):
            b, fa, fb = _bisect(lambda c, g: point(at(c), g), grid[k], grid[k + 1], vals[k],
                                vals[k + 1], rtol)
            found.append(float(b))
            crit.append(fb[2] if fb[0] >= 0 else fa[2])
    point.guess = vals[start][1]
    return np.array([v[0] for v in vals]), found, crit


def _row_task(task):
    """One row of a map, in a worker process: :func:`_scan_row` from the seed ``guess``."""
    sc, paths, currents, ranges, guess, grid, own, rtol, fixed = task
    point = _Point(sc, paths, currents, ranges)
    point.guess = guess
    return _scan_row(point, grid, own, rtol, fixed)
