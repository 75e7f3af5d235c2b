"""K copies of one scenario structure, stepped together by one compiled call per thread.

Design of the per-copy parameters: the compiled kernel (integrate.copies) is specialised to
one structure (system.Params with its components present or absent), so all copies share
the component records, and what a randomized reset may change per copy is stacked in
arrays: the payload mass (``Core.M_c``), the per-agent table (``Core.agent``: masses,
inertias, gains, attachments, ...), the reference table (``Core.refs``: velocity and squeeze
references), the disturbances (``hooks``: wind, sensing noise, limits, faults) and the initial
state (initial estimates included). The kernel makes each copy's ``Core`` from its rows. A
draw that changes anything else (a graph, a rigid payload's inertia, the number of agents)
is refused with the parameter named.

The kernel releases the GIL; with K large enough the copies are split in contiguous ranges
over the cores, each range one call, run side by side (the batch engine's parallelism).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Optional

import numpy as np

from .. import integrate
from ..assembly import build, state_layout
from ..control.external import External
from ..schema import Scenario
from . import compiled

#: Fewest copies per thread worth a thread's hand-off (about 20 us).
MIN_PER_THREAD = 8


def check_structure(sc: Scenario) -> None:
    """The structures the environments drive: a fixed-step integrator, quadcopters with an
    ideal or PD attitude loop (the external force command enters their force-to-attitude
    map)."""
    if sc.manipulator is not None:
        raise ValueError(f"{sc.name}: manipulator: the environments drive quadcopters, not "
                         "aerial manipulators")
    if sc.attitude.loop not in ("ideal", "pd"):
        raise ValueError(f"{sc.name}: attitude.loop: the environments drive the ideal and pd "
                         f"loops, not {sc.attitude.loop}")
    if sc.control.law == "cable":
        raise ValueError(f"{sc.name}: control.law: the environments drive the thesis's force "
                         "laws, not the cable controller")
    if sc.sensors is not None:
        raise ValueError(f"{sc.name}: sensors: the environments' controllers read the state; "
                         "the sensors run only in cl.simulate (sensor_loop.py)")
    if sc.simulation.method not in integrate.TABLEAUX:
        raise ValueError(f"{sc.name}: simulation.method: the environments step with a fixed "
                         f"step ({', '.join(integrate.TABLEAUX)}), not {sc.simulation.method}")


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and np.array_equal(a, b)
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, z) for x, z in zip(a, b))
    return a == b


#: The records of system.Params the copies share, in integrate._copies's argument order (the
#: disturbances are stacked per copy, the external command is the kernel's own).
SHARED = ("core", "euler", "rotation", "pd", "geometric", "adaptive", "rigid", "law", "arms",
          "cable", "carry", "dynamic", "rotors")

#: Fields of Core stacked per copy.
STACKED = ("M_c", "agent", "refs")


class Copies:
    """K copies of the structure of ``sc`` at a control period of ``n_steps`` steps of
    ``dt``; agent i of copy k has the force command ``F[k, i]`` (control/external.py,
    ``mode``) with rate ``F1[k, i]``. ``threads``: default one per core."""

    def __init__(self, sc: Scenario, K: int, n_steps: int, dt: float, mode: int,
                 threads: Optional[int] = None):
        check_structure(sc)
        self.K, self.n_steps, self.dt = K, n_steps, dt
        self.p, y0 = build(sc)
        self.layout = state_layout(sc)
        n, m = self.p.n, y0.size
        tableau = integrate.TABLEAUX[sc.simulation.method]
        width = integrate.signal_width(self.p)
        self.Y, self.T = np.tile(y0, (K, 1)), np.zeros(K)
        self.Y0 = self.Y.copy()
        self.S, self.L = np.full((K, width), np.nan), np.full((K, width), np.nan)
        self.status = np.zeros((K, 8))
        self.F, self.F1 = np.zeros((K, n, 3)), np.zeros((K, n, 3))
        self.M_c = np.full(K, self.p.core.M_c)
        self.agent = np.tile(self.p.core.agent, (K, 1, 1))
        self.refs = np.tile(self.p.core.refs, (K,) + (1,) * self.p.core.refs.ndim)
        self.hooks = None if self.p.hooks is None else np.tile(self.p.hooks, (K, 1))
        U = np.zeros((K, integrate.input_size(self.p)))
        KS = np.zeros((K, tableau[1].size, m))
        A, B, C = tableau
        self.own = np.zeros(1, dtype=np.int64)   # [1]: also the law's own rows L (law_rows)
        self._args = (n_steps, dt, A, B, C, self.Y, self.T, U, self.S, self.L, self.status, KS,
                      np.zeros((K, m)), np.zeros((K, m)), self.M_c, self.agent, self.refs,
                      self.hooks, mode, self.F, self.F1, self.own,
                      *(getattr(self.p, f) for f in SHARED))
        self._call = self.call = compiled.entry(integrate._copies, (0, 0) + self._args)
        self.threads = max(1, min(threads or os.cpu_count() or 1, K // MIN_PER_THREAD))
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        bounds = np.linspace(0, K, self.threads + 1).astype(int)
        self._ranges = list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))
        self.external = External(mode, self.F, self.F1)

    def set(self, k: int, sc: Scenario) -> None:
        """Copy k becomes scenario ``sc`` (the structure's, with other parameters) at t = 0."""
        p, y0 = build(sc)
        for field in p._fields:
            if field in ("core", "hooks", "external"):
                continue
            if not _same(getattr(p, field), getattr(self.p, field)):
                raise ValueError(f"randomize: changes the {field} record, which the copies of "
                                 f"the compiled structure share (they may differ in payload "
                                 f"mass, per-agent parameters, references, disturbances and "
                                 f"initial state)")
        for field in p.core._fields:
            a, b = getattr(p.core, field), getattr(self.p.core, field)
            if field in STACKED:
                if np.shape(a) != np.shape(b):
                    raise ValueError(f"randomize: changes the shape of Core.{field}, which the "
                                     "copies stack")
            elif not _same(a, b):
                raise ValueError(f"randomize: changes Core.{field}, which the copies share")
        if (p.hooks is None) != (self.hooks is None) or (
                p.hooks is not None and p.hooks.shape != self.hooks.shape[1:]):
            raise ValueError("randomize: adds, removes or resizes the disturbances (wind, "
                             "sensing, limits, faults): give the base scenario the blocks the "
                             "draws change")
        self.M_c[k], self.agent[k], self.refs[k] = p.core.M_c, p.core.agent, p.core.refs
        if p.hooks is not None:
            self.hooks[k] = p.hooks
        self.Y0[k] = y0
        self.restart(k)

    def restart(self, k: int) -> None:
        """Copy k back to its initial state at t = 0."""
        self.Y[k], self.T[k] = self.Y0[k], 0.0
        self.status[k] = 0.0

    def law_rows(self) -> None:
        """From now on also the signal rows ``L`` under the scenario's law (for a policy of
        the law), and now at every copy's state."""
        if not self.own[0]:
            self.own[0] = 1
            for k in range(self.K):
                self.evaluate(k)

    def evaluate(self, k: int) -> None:
        """The signal rows ``S[k]``, ``L[k]`` at copy k's state (a call of zero steps)."""
        self._call(k, k + 1, 0, *self._args[1:])

    def run(self, body) -> None:
        """``body(lo, hi)`` over the copies, the ranges side by side on the threads; a body
        that calls :attr:`call` on its range steps it (a control period under ``F``, ``F1``)."""
        if self._pool is None:
            body(0, self.K)
            return
        rest = [self._pool.submit(body, lo, hi) for lo, hi in self._ranges[1:]]
        body(*self._ranges[0])
        for f in rest:
            f.result()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
