"""The team's compiled parameters: :class:`Core`, the record every run has.

The optional components of a run (attitude model and loop, estimation law, rigid payload,
payload-attitude law, aerial manipulators, disturbances) have their records in the modules of
their concepts; ``system.Params`` gathers them. Records hold floats, ints, tuples and arrays
only (numba types them as named tuples); small matrices are tuples of rows (``vec3``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .signals import offsets

#: Per-agent parameters, one row of ``Core.agent`` each (one array, so the hot path reads
#: every agent's numbers from one object instead of a dozen).
AGENT_PARAMS = (("m", 1), ("J", 3), ("Gamma", 9), ("r", 3), ("contact_b", 1),
                ("contact_p", 1), ("est_gain", 1), ("psi_des", 1), ("cos_psi", 1),
                ("sin_psi", 1), ("K", 3), ("Kp", 3), ("Kd", 3), ("K_f", 9), ("rho", 3),
                ("lift", 1), ("cons_ratio", 1))
AGENT_PARAM_OFFSET, NP_AGENT = offsets(AGENT_PARAMS)
(P_M, P_J, P_GAMMA, P_R, P_CB, P_CP, P_GAIN, P_PSI, P_CPSI, P_SPSI, P_K, P_KP, P_KD, P_KF,
 P_RHO, P_LIFT, P_CRATIO) = (AGENT_PARAM_OFFSET[k] for k, _ in AGENT_PARAMS)

class Core(NamedTuple):
    """The team: always present."""

    n: int                    # number of agents N
    g: float                  # gravity (m/s^2)
    M_c: float                # payload mass (kg)
    max_speed: float          # any speed above this stops the run (m/s)
    na: int                   # plant states per agent (state.Layout)
    nu: int                   # plant inputs per agent
    nc: int                   # controller states per agent
    payload_at: int           # offset of the payload's states
    control_at: int           # offset of the controller's states
    levant_at: int            # offset of Levant's states in an agent's controller block, or -1
    contact_kind: int         # contact-law kind (models/contact.py)
    agent: np.ndarray         # (N, NP_AGENT) per-agent parameters, columns AGENT_PARAMS:
    #   m (kg), J = Ix, Iy, Iz (kg m^2), Gamma of (3.1) row by row (N s/m), r_i (m),
    #   contact-law b (k for a linear spring) and p, gamma_i of (4.1) or lambda_i of (4.16),
    #   psi_des (rad) with its cosine and sine, PD gains K, Kp, Kd of (2.16), K_i of (5.19),
    #   contact offset rho_i (5.14), the known-mass lift f_z^d / s(t) (N, (3.2)), the ratio
    #   of (4.16)'s consensus gain to lambda_i
    refs: np.ndarray          # every reference term (v^d, setpoint shape s(t) in its x
    #                           component, squeeze setpoints), each row naming its signal block
    #                           (references.evaluate_into)


def agent_param(p, name: str) -> np.ndarray:
    """One per-agent parameter of ``p`` by name, shape (N,) or (N, 3) or (N, 3, 3)."""
    k, size = AGENT_PARAM_OFFSET[name], dict(AGENT_PARAMS)[name]
    block = p.core.agent[:, k:k + size]
    return block[:, 0] if size == 1 else block.reshape(p.n, 3, 3) if size == 9 else block
