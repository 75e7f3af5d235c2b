"""The closed loop: the one place where the plant and the controllers meet.

:func:`closed_loop` evaluates, at a time t and state y,

1. the plant's outputs (plant.outputs: contact forces, thrust directions, payload
   accelerations), functions of the state alone;
2. with ``control``, the controllers: the team part (control/laws.py: references,
   measurements, estimators, setpoints), then each agent's force law and attitude loop,
   which write the plant input ``u`` and the controller states' rates;
3. the plant's rates under ``u`` (plant.agent_rates, plant.payload_rates), and the
   controller states' rates from ``u``.

Without ``control`` the input ``u`` (and the controller rates in it) is held as it is: a
sampled controller between its samples, or an input set from outside (integrate.py).

A run's structure is its :class:`Params`: the core and one record per component, ``None``
when absent. Every component is an argument of the compiled kernels and, through the inlined
blocks, of this function, so numba removes the branches of absent components before typing:
each structure compiles only its own code, once, into the on-disk cache.

The signal row ``sig`` is the evaluation's workspace (the plant's outputs and the
controllers' intermediates pass through it, so the hot path never allocates) and, with
``log``, the logged row (signals.py).
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from . import plant
from .control import cable as carrying
from .control import laws
from .control import manipulator as am
from .control import external as ext
from .control.attitude import PDLoop, ideal_agent, pd_agent
from .control.cable import CableLaw
from .control.external import External
from .control.force import Adaptive
from .control.geometric import GeometricLoop, geometric_agent
from .control.manipulator import Manipulators
from .control.manipulator_dynamic import InnerLoop
from .control.payload_attitude import AttitudeLaw
from .jit import inline
from .models import contact
from .models.arm_dynamics import ArmDynamics
from .models.cable import Cables
from .models.quadrotor import EulerAttitude, RotationAttitude
from .models.rigid_payload import RigidPayload
from .models.rotors import Rotors
from .sensing import Sensed
from .params import P_CB, P_CP, P_GAIN, P_LIFT, P_M, Core
from .signals import G_SH, G_V1, G_V2, G_VD, NS_AGENT, S_SQ, S_Z
from .state import MHAT, V, VC
from .vec3 import get3


class Dynamic(NamedTuple):
    """Aerial manipulators on their full dynamics (6.41): the plant's actuator limits and the
    inner loop that drives it (control/manipulator_dynamic.py)."""

    plant: ArmDynamics
    loop: InnerLoop


class Params(NamedTuple):
    """A run's parameters: the core and its components (``None`` when absent), in the
    argument order of the compiled kernels."""

    core: Core
    euler: Optional[EulerAttitude] = None        # plant: Euler-angle attitude (2.14)
    rotation: Optional[RotationAttitude] = None  # plant: attitude on SO(3) (2.25)-(2.27)
    pd: Optional[PDLoop] = None                  # PD loop (2.16), on euler
    geometric: Optional[GeometricLoop] = None    # geometric loop (2.19)-(2.50), on rotation
    adaptive: Optional[Adaptive] = None          # mass estimate (4.1) / consensus (4.16)
    rigid: Optional[RigidPayload] = None         # rigid payload (5.1)-(5.9)
    law: Optional[AttitudeLaw] = None            # payload attitude law (5.15)-(5.21)
    arms: Optional[Manipulators] = None          # kinematic aerial manipulators (6.52)-(6.54)
    hooks: Optional[np.ndarray] = None           # wind, sensing, limits, faults (disturbances.py)
    cable: Optional[Cables] = None               # plant: cables and floor (models/cable.py)
    carry: Optional[CableLaw] = None             # cable controller (control/cable.py)
    external: Optional[External] = None          # force command from outside (envs/)
    dynamic: Optional[Dynamic] = None            # aerial manipulators on their dynamics (6.41)
    rotors: Optional[Rotors] = None              # plant: rotors, mixer, motors (models/rotors.py)
    sensed: Optional[Sensed] = None              # what the controllers measure ([sensors])

    @property
    def n(self) -> int:
        return self.core.n


#: Attitude loops by their name in a scenario (``attitude.loop``): the field of ``Params`` that
#: holds the loop's record, the record's type (``.of(attitude settings)`` builds it), and the
#: attitude model of the plant it drives (state.AGENT_BLOCKS).
ATTITUDE_LOOPS = {
    "ideal": (None, None, "ideal"),
    "pd": ("pd", PDLoop, "euler"),
    "geometric": ("geometric", GeometricLoop, "rotation"),
}


@inline
def closed_loop(t, y, u, dydt, sig, status, log, control, core, euler, rotation, pd,
                geometric, adaptive, rigid, law, arms, hooks, cable, carry,
                external, dynamic, rotors, sensed):
    """State derivative ``dydt`` of the closed loop at (t, y) and, with ``log``, the signal
    row ``sig``; with ``control`` the controllers set ``u`` first, without it ``u`` is held.

    Sets ``status = [code, agent, value]`` on the first failure (non-positive commanded
    vertical force, gimbal lock, excessive speed, ...) so that the integrator can stop.
    """
    plant.outputs(t, y, sig, log, core, euler, rotation, rigid, arms, hooks, cable)
    if control:
        laws.team(t, y, u, sig, log, core, adaptive, rigid, law, arms, hooks, sensed)
        if carry is not None:
            carrying.team(t, y, sig, core, rigid, carry)
        if arms is not None:
            am.control(t, y, u, sig, status, log, core, adaptive, arms, hooks, dynamic)
    for i in range(core.n):
        if control and arms is None:
            agent_control(t, i, y, u, sig, status, log, core, pd, geometric, adaptive, rigid,
                          law, hooks, cable, carry, external, rotors, sensed)
        plant.agent_rates(t, i, y, u, dydt, sig, status, log, core, euler, rotation, rigid,
                          arms, hooks, cable, dynamic, rotors)
    plant.payload_rates(y, dydt, sig, core, rigid)
    rates = core.n * core.nu
    for j in range(core.n * core.nc):
        dydt[core.control_at + j] = u[rates + j]
    if log:
        if rigid is None and cable is None:   # (3.13), (4.12): a point mass on springs
            sig[core.n * NS_AGENT + G_V1], sig[core.n * NS_AGENT + G_V2] = lyapunov(
                y, sig, core, adaptive, arms)


@inline
def agent_control(t, i, y, u, sig, status, log, core, pd, geometric, adaptive, rigid, law,
                  hooks, cable, carry, external, rotors, sensed):
    """Agent i's controller: its force law (or a command from outside), then its attitude
    loop, into u_i."""
    if carry is not None:   # the cable controller runs with the ideal attitude (schema)
        F, f_d, f_d1 = carrying.agent_force(i, y, sig, core, rigid, carry, cable)
        F_lim, _, sat = laws.limited(F, F, hooks)
        ideal_agent(t, i, y, u, sig, log, core, law, hooks, F_lim, f_d, f_d1, sat, sensed)
        return
    F, f_d, f_d1 = laws.commanded_force(i, y, sig, core, adaptive, law, hooks)
    if external is not None:   # the learning environments (control/external.py)
        F = ext.force(i, F, external)
    if geometric is not None:   # limits its thrust itself
        lift, lift1 = laws.lift(i, y, sig, core, adaptive)
        geometric_agent(t, i, y, u, sig, status, log, core, geometric, adaptive, law, hooks, F,
                        f_d, f_d1, lift, lift1, rotors, sensed)
        return
    F_lim, _, sat = laws.limited(F, F, hooks)
    if pd is not None:
        pd_agent(t, i, y, u, sig, status, log, core, pd, law, hooks, F_lim, F, f_d, f_d1, sat,
                 external, rotors, sensed)
    else:
        ideal_agent(t, i, y, u, sig, log, core, law, hooks, F_lim, f_d, f_d1, sat, sensed)


@inline
def lyapunov(y, sig, core, adaptive, arms):
    """Lyapunov functions along the run: V of (3.13) (= V_1 of (4.7), (4.27)) and V_2.

    V is taken about the true setpoint f_i^d = squeeze_i + s(t) lift_i e3 (the known-mass
    lift, M_c g / N unless agents[].lift is given); V_2 is (4.12) with Lambda_i = g / gamma_i,
    and (4.34) for the consensus law, about M_c / N (it decreases when every agent's
    consensus gain is the same multiple of its lambda_i, as in (4.16)).
    """
    n, g, A = core.n, core.g, core.agent
    share = core.M_c / n
    tb = n * NS_AGENT
    s = sig[tb + G_SH]
    vd = get3(sig, tb + G_VD)
    V1 = 0.0
    for i in range(n):
        o = i * NS_AGENT
        z = get3(sig, o + S_Z)
        f_true = (sig[o + S_SQ], sig[o + S_SQ + 1], sig[o + S_SQ + 2] + s * A[i, P_LIFT])
        kind, b, q = core.contact_kind, A[i, P_CB], A[i, P_CP]
        z_d = contact.deformation(kind, b, q, f_true)
        V1 += contact.potential(kind, b, q, z) - contact.potential(kind, b, q, z_d)
        for j in range(3):
            V1 -= f_true[j] * (z[j] - z_d[j])
            if arms is None:   # aerial manipulators at the kinematic level: no kinetic energy
                V1 += 0.5 * A[i, P_M] * (y[i * core.na + V + j] - vd[j]) ** 2
    for j in range(3):
        V1 += 0.5 * core.M_c * (y[core.payload_at + VC + j] - vd[j]) ** 2
    V2 = 0.0
    if adaptive is not None:
        for i in range(n):
            V2 += 0.5 * g * (y[core.control_at + i * core.nc + MHAT] - share) ** 2 / A[i, P_GAIN]
    return V1, V2
