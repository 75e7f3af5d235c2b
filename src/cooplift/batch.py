"""Batched simulation: many variants of a scenario on every core, each reduced to a few
metrics (docs/sweeps.md).

Each variant is integrated by :func:`simulate._integrate`, the compiled kernel of a single run
in the same chunks, so its states are bitwise those of :func:`simulate.simulate`; the kernel
releases the GIL, so threads run variants side by side, and a batch compiles nothing beyond
the kernels of its variants' structures. Each run's logged signals are reduced to metrics
(final value, maximum, settling time); coarse state trajectories are kept on request.
Variants may differ in anything, the number of agents and the attitude loop included.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .assembly import build
from .integrate import TABLEAUX
from .schema import Scenario
from .simulate import _integrate, control_hold, suite_of
from .status import report as status_report
from .trajectory import split_signals


def _norm(a):
    return np.linalg.norm(a, axis=-1)


#: Quantities a metric reduces, each a scalar per output time of the signals ``s`` of a run
#: with payload mass ``M``: name -> (unit, definition, function of (s, M) giving (K,)).
QUANTITIES = {
    "velocity_error": ("m/s", "max over agents of |x_i' - v^d|",
                       lambda s, M: _norm(s["xi"]).max(axis=1)),
    "payload_velocity_error": ("m/s", "|x_c' - v^d|",
                               lambda s, M: _norm(s["v_c"] - s["v_d"][:, 0])),
    "force_error": ("N", "max over agents of |f_i - f_i^d|",
                    lambda s, M: _norm(s["f_error"]).max(axis=1)),
    "estimate_error": ("kg", "max over agents of |M_hat_i - M_c/N|",
                       lambda s, M: np.abs(s["M_hat"] - M / s["M_hat"].shape[1]).max(axis=1)),
    "estimate_sum_error": ("kg", "|sum of M_hat_i - M_c|",
                           lambda s, M: np.abs(s["M_hat"].sum(axis=1) - M)),
    "thrust": ("N", "max over agents of the thrust T_i", lambda s, M: s["thrust"].max(axis=1)),
    "tilt": ("rad", "max over agents of the tilt angle arccos(R_i[2, 2])",
             lambda s, M: np.arccos(np.clip(s["R"][:, :, 2, 2], -1.0, 1.0)).max(axis=1)),
}
#: Reductions over the output times of a run.
REDUCTIONS = ("final", "max", "settle")


@dataclass(frozen=True)
class Metric:
    """A column of a sweep: ``reduce`` of ``quantity`` over the run. ``settle`` is the first
    output time after which the quantity stays within ``band`` (inf if it never does)."""

    name: str
    quantity: str
    reduce: str = "final"
    band: float = 0.0

    def of(self, t: np.ndarray, signals: dict, M_c: float) -> float:
        """The metric of one run's signals."""
        x = QUANTITIES[self.quantity][2](signals, M_c)
        if self.reduce == "final":
            return float(x[-1])
        if self.reduce == "max":
            return float(x.max())
        outside = np.nonzero(~(x <= self.band))[0]   # outside the band, or NaN
        if outside.size == 0:
            return float(t[0])
        return np.inf if outside[-1] == t.size - 1 else float(t[outside[-1] + 1])


@dataclass
class BatchResult:
    """Per-variant results, in the order of the scenarios given.

    ``metrics`` (B, M), NaN for a failed run; ``status`` (B, 4) as the integrators report it
    (``report(b)`` explains it); ``final`` the last valid state of each run; ``t``, ``states``
    the coarse trajectories when requested (NaN rows after a failure).
    """

    metrics: np.ndarray
    status: np.ndarray
    final: list
    n_agents: list
    t: Optional[list] = None
    states: Optional[list] = None

    def report(self, b: int) -> dict:
        return status_report(self.status[b])


def simulate_batch(scenarios: list[Scenario], metrics: list[Metric], every: int = 0,
                   threads: Optional[int] = None) -> BatchResult:
    """Simulate every scenario (as :func:`simulate.simulate` does) on ``threads`` threads
    (default: one per core), and reduce each run to ``metrics``. ``every`` > 0 also keeps
    every ``every``-th output row of the states."""
    for sc in scenarios:
        if sc.simulation.method not in TABLEAUX:
            raise ValueError(f"{sc.name}: simulation.method: the batch engine integrates with a "
                             f"fixed step ({', '.join(TABLEAUX)}), not {sc.simulation.method}")
    B = len(scenarios)
    out = BatchResult(metrics=np.full((B, len(metrics)), np.nan), status=np.zeros((B, 4)),
                      final=[None] * B, n_agents=[sc.n for sc in scenarios])
    if every > 0:
        out.t, out.states = [None] * B, [None] * B

    def run(b):
        sc = scenarios[b]
        p, y0 = build(sc)
        T, Y, S, status, _ = _integrate(p, y0, sc.simulation, control_hold(sc), None,
                                        suite_of(sc, p, y0))
        out.status[b], out.final[b] = status, Y[-1]
        if every > 0:
            n = -(-(int(round(sc.simulation.t_final / sc.simulation.output_dt)) + 1) // every)
            out.t[b], out.states[b] = np.full(n, np.nan), np.full((n, y0.size), np.nan)
            out.t[b][:-(-T.size // every)], out.states[b][:-(-T.size // every)] = (
                T[::every], Y[::every])
        if status[0] == 0:   # a failed run has no metrics, only its status
            s = split_signals(S, p.n)
            out.metrics[b] = [m.of(T, s, sc.payload.mass) for m in metrics]

    with ThreadPoolExecutor(threads or os.cpu_count() or 1) as pool:
        list(pool.map(run, range(B)))
    return out
