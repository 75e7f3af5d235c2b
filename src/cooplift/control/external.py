"""A force command from outside the compiled loop: the seam of the learning environments.

With the record :class:`External` in ``system.Params.external``, agent i's force command
F_i, the input of the force-to-attitude map (3.4)-(3.8), is replaced by ``F[i]``
(``EXT_REPLACE``) or has ``F[i]`` added to it (``EXT_ADD``, a residual on the scenario's
law); the attitude loop still runs at every stage and tracks it, with ``F1[i]`` as the
command's rate where the loop needs one (the PD loop's desired-angle rates, (3.9)-(3.10)).
``EXT_OFF`` leaves the law's command as it is (what the law would command now). Absent
(``None``), as in every scenario run, the branch is pruned from the kernels.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..jit import inline

EXT_OFF, EXT_REPLACE, EXT_ADD = 0, 1, 2


class External(NamedTuple):
    """A force command for each agent, held by the integrator between writes from outside."""

    mode: int            # EXT_OFF | EXT_REPLACE | EXT_ADD
    F: np.ndarray        # (N, 3) force command or residual (N)
    F1: np.ndarray       # (N, 3) its rate (N/s)


@inline
def force(i, F, external):
    """Agent i's command: the law's ``F`` replaced by, or plus, the external one."""
    return _combined(i, F, external.F, external.mode)


@inline
def rate(i, F1, external):
    """The rate of agent i's command, as :func:`force` makes it."""
    return _combined(i, F1, external.F1, external.mode)


@inline
def _combined(i, own, given, mode):
    if mode == EXT_REPLACE:
        return (given[i, 0], given[i, 1], given[i, 2])
    if mode == EXT_ADD:
        return (own[0] + given[i, 0], own[1] + given[i, 1], own[2] + given[i, 2])
    return own
