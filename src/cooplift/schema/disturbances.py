"""``[wind]``, ``[sensing]``, ``[limits]`` and ``[[faults]]``: what acts on a run beyond the
thesis (disturbances.py, sensing.py)."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from .base import NonNeg, Pos, Vec3, _Model

MAX_SAMPLES = 2e7   # values of precomputed turbulence or sensor noise (160 MB)
Vec3Pos = Annotated[list[Pos], Field(min_length=3, max_length=3)]


class Gust(_Model):
    """Discrete 1-cos gust w = A (1 - cos(2 pi (t - start) / duration)) / 2 (MIL-F-8785C)."""

    start: NonNeg = 0.0             # (s)
    duration: Pos = 1.0             # (s)
    amplitude: Vec3                 # A, peak gust velocity (m/s)


class Turbulence(_Model):
    """Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797), axes u, v, w along inertial x, y, z.
    Defaults: the low-altitude model at h = 10 m with a light 7.7 m/s wind at 20 ft."""

    intensity: Vec3Pos = [1.45, 1.45, 0.77]   # sigma_u, sigma_v, sigma_w (m/s)
    scale: Vec3Pos = [67.0, 33.5, 5.0]        # L_u, L_v, L_w (m)
    airspeed: Pos = 5.0             # V of the spectra, the team's speed through the air (m/s)
    rate: Pos = 100.0               # sample rate of the seeded white noise (Hz)

    @model_validator(mode="after")
    def _time_constants(self):
        # The filters hold 1/tau and 1/tau^2 with tau = L/V: keep them representable.
        for axis, L in zip("uvw", self.scale):
            tau = L / self.airspeed
            if not 1e-6 <= tau <= 1e6:
                raise ValueError(f"filter time constant scale/airspeed = {tau:.3g} s ({axis} "
                                 "axis) is outside [1e-6, 1e6] s")
        return self


class Wind(_Model):
    mean: Vec3 = [0.0, 0.0, 0.0]    # constant wind (m/s)
    gust: Optional[Gust] = None
    turbulence: Optional[Turbulence] = None
    drag: NonNeg = 0.03             # c = rho C_D A / 2 of each agent (N s^2/m^2)
    payload_drag: NonNeg = 0.02     # of the payload (N s^2/m^2)


class Differentiator(_Model):
    """Levant's robust exact differentiator of the measured contact forces (sensing.py)."""

    lipschitz: Pos = 2000.0         # L, bound on |f_i''| (N/s^2)
    use: Literal["exact", "levant"] = "exact"   # the f_i' the geometric jerk or (5.19) uses


class Sensing(_Model):
    rate: Pos = 200.0               # sensor sample rate (Hz)
    velocity_noise: NonNeg = 0.0    # standard deviation per component (m/s)
    force_noise: NonNeg = 0.0       # standard deviation per component (N)
    differentiator: Optional[Differentiator] = None


class Limits(_Model):
    max_thrust: Optional[Pos] = None                    # per quadcopter (N)
    max_tilt: Optional[Annotated[float, Field(gt=0, lt=np.pi / 2)]] = None   # from e3 (rad)

    @model_validator(mode="after")
    def _some(self):
        if self.max_thrust is None and self.max_tilt is None:
            raise ValueError("give max_thrust and/or max_tilt")
        return self


class Fault(_Model):
    """A fault at ``time``: agent ``agent`` loses ``fraction`` of its thrust (thrust_loss), the
    consensus link ``link`` = [i, j] drops (link_drop), or a contact detaches (detach)."""

    kind: Literal["thrust_loss", "link_drop", "detach"]
    time: NonNeg
    agent: Optional[Annotated[int, Field(ge=1)]] = None
    fraction: Optional[Annotated[float, Field(gt=0, le=1)]] = None
    link: Optional[Annotated[list[Annotated[int, Field(ge=1)]],
                             Field(min_length=2, max_length=2)]] = None

    @model_validator(mode="after")
    def _fields(self):
        need = {"thrust_loss": ("agent", "fraction"), "link_drop": ("link",),
                "detach": ("agent",)}[self.kind]
        for k in ("agent", "fraction", "link"):
            if k in need and getattr(self, k) is None:
                raise ValueError(f"{k} is required for kind = '{self.kind}'")
            if k not in need and getattr(self, k) is not None:
                raise ValueError(f"{k} does not apply to kind = '{self.kind}'")
        return self
