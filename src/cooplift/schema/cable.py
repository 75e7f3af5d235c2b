"""``[cable]``: cables in place of the contact law (models/cable.py)."""

from __future__ import annotations

from .base import NonNeg, Pos, _Model


class Cable(_Model):
    """Cables from the agents to the payload (models/cable.py) in place of the contact law:
    T_i = max(0, k_c (|d_i| - L_i) + c_c |d_i|'). The defaults are stiff and resolved at the
    2 ms RK4 step: the axial mode of a 0.75 kg agent on a 0.5 kg payload is
    sqrt(k_c / m_red) = 130 rad/s (omega dt = 0.26), damped to 0.13 of critical (docs/cables.md)."""

    length: Pos = 1.0               # rest length L_i of every cable (m), agents[].cable_length
    stiffness: Pos = 5000.0         # k_c (N/m)
    damping: NonNeg = 10.0          # c_c (N s/m), acting while the cable is stretched
    # a floor at z = 0 under the payload (its lowest point payload.radius below its centre),
    # a penalty contact: k_f p - c_f p' and viscous friction mu_f on the sliding velocity
    floor: bool = False
    floor_stiffness: Pos = 1.0e4    # k_f (N/m)
    floor_damping: NonNeg = 100.0   # c_f (N s/m)
    floor_friction: NonNeg = 5.0    # mu_f (N s/m)
