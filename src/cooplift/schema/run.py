"""The run's settings and its claims: ``[simulation]`` and ``[[claims]]``."""

from __future__ import annotations

from typing import Annotated, Literal, Optional, Union

from pydantic import Field, model_validator

from .. import signals
from .base import MAX_ROWS, MAX_STEPS, OrInf, Pos, _Model


class Simulation(_Model):
    t_final: Pos = 20.0
    dt: Pos = 0.002                 # step of rk4 and rk8, first step of dopri5 (s)
    output_dt: Pos = 0.01           # logging interval (s)
    # fixed-step RK4 or RK8 (integrate.TABLEAUX), or adaptive Dormand-Prince 5(4) at rtol, atol
    method: Literal["rk4", "rk8", "dopri5"] = "rk4"
    rtol: Pos = 1e-8
    atol: Pos = 1e-10
    gravity: Pos = 9.81
    max_speed: Annotated[OrInf, Field(gt=0)] = 100.0   # stop a run when an agent is faster
                                                        # (m/s; inf: no bound)
    seed: Annotated[int, Field(ge=0)] = 0   # seed of every random draw of the run

    @model_validator(mode="after")
    def _grid(self):
        ratio = self.output_dt / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError("output_dt must be a whole multiple of dt")
        if self.output_dt > self.t_final:
            raise ValueError("output_dt must not exceed t_final")
        # bounds that keep a run finishable and its log in memory (a 20 s thesis run: 1e4
        # steps, 2e3 rows)
        if self.t_final / self.dt > MAX_STEPS:
            raise ValueError(f"t_final / dt = {self.t_final / self.dt:.3g} steps exceed "
                             f"{MAX_STEPS:.0e}")
        if self.t_final / self.output_dt > MAX_ROWS:
            raise ValueError(f"t_final / output_dt = {self.t_final / self.output_dt:.3g} logged "
                             f"rows exceed {MAX_ROWS:.0e}")
        return self


class Claim(_Model):
    """A thesis claim checked on the run: a signal, a reduction, an expected value."""

    name: str
    signal: str
    agent: Optional[Union[Annotated[int, Field(ge=1)], Literal["sum"]]] = None  # None: each
    component: Optional[Annotated[int, Field(ge=0)]] = None
    norm: bool = False
    kind: Literal["final", "settle", "monotone", "max"] = "final"
    expected: float = 0.0
    tolerance: Annotated[float, Field(ge=0)]
    after: Annotated[float, Field(ge=0)] = 0.0
    erratum: Optional[str] = None     # a thesis claim this project shows not to hold: why

    @model_validator(mode="after")
    def _signal(self):
        """The signal exists (signals.py) and the claim picks a number of it per row."""
        if self.signal not in signals.NAMES:
            raise ValueError(f"signal: no signal '{self.signal}' (see cooplift.signals)")
        size, per_agent = signals.info(self.signal).size, self.signal in signals.AGENT_NAMES
        if per_agent and size == 9:
            raise ValueError(f"signal: '{self.signal}' is a matrix per agent; claim on a "
                             "vector or scalar signal")
        if self.agent is not None and not per_agent:
            raise ValueError(f"agent: '{self.signal}' is a team signal, not one per agent")
        width = 3 if size == 9 else size
        if self.component is not None and not self.component < width:
            raise ValueError(f"component: '{self.signal}' has {width} component(s), got "
                             f"{self.component}")
        return self


