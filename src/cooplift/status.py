"""Why a run stopped: the status codes the compiled closed loop sets, and their messages.

The integrators stop at the first failure a model or a law reports (or a non-finite state)
and return how far they got, so that a run reports the time, the signal and the value instead
of returning garbage.
"""

from __future__ import annotations

import numpy as np
from .jit import jit

OK, NONFINITE, BOUND, FZ_NONPOSITIVE, GIMBAL_LOCK, STEP_LIMIT, ATTITUDE_UNDEFINED = range(7)
SINGULAR_JACOBIAN = 7   # the partial Jacobian (6.53) of an aerial manipulator is near singular
JOINT_LIMIT = 8         # a joint of a dynamic-level aerial manipulator left its range

#: code -> (signal, what happened)
MESSAGES = {
    NONFINITE: ("state", "a state became non-finite (NaN or inf)"),
    BOUND: ("v", "an agent's speed exceeded simulation.max_speed"),
    FZ_NONPOSITIVE: ("F_cmd", "the commanded vertical force F_z is not positive, so "
                     "(3.6)-(3.8) have no upright solution"),
    GIMBAL_LOCK: ("euler", "pitch reached gimbal lock (|cos theta| < 1e-3, section 2.3.1)"),
    STEP_LIMIT: ("dt", "the adaptive integrator exceeded its step budget (stiff or "
                 "diverging run)"),
    ATTITUDE_UNDEFINED: ("F_cmd", "the desired attitude is undefined: |F| is near zero "
                         "(value 1) or b1d is parallel to F (value 2), section 2.6.4"),
    SINGULAR_JACOBIAN: ("sigma_min", "the partial Jacobian (6.53) of the aerial manipulator is "
                        "near singular: its smallest singular value fell below "
                        "manipulator.singular_threshold, so (6.54) would ask for unbounded "
                        "rates"),
    JOINT_LIMIT: ("joint_angles", "a joint angle left manipulator.dynamic.joint_limits (the "
                  "servo's travel)"),
}


@jit
def fail(status, code, agent, value):
    """Record the first failure of an evaluation: ``status = [code, agent, value, time]``."""
    if status[0] == OK:
        status[0] = code
        status[1] = agent
        status[2] = value


def report(status: np.ndarray) -> dict:
    """A failure as a dict: code, time, agent (from 1), signal, value, message."""
    code = int(status[0])
    if code == OK:
        return {"ok": True, "code": 0, "message": "completed"}
    signal, what = MESSAGES[code]
    agent = int(status[1]) + 1 if status[1] >= 0 else None
    t, value = float(status[3]), float(status[2])
    who = f"agent {agent}: " if agent else ""
    return {"ok": False, "code": code, "time": t, "agent": agent, "signal": signal,
            "value": value,
            "message": f"run stopped at t = {t:.4f} s: {who}{what} ({signal} = {value:.6g})"}


def signal_failure(T: np.ndarray, S: np.ndarray, n: int):
    """The first logged row at which a signal that the run logs (finite in some row) is not
    finite, as ``(row, report)`` like :func:`report`; None if there is none. A signal that
    does not apply to the structure is NaN throughout and is not checked. The kernel
    checks the state at every step; a signal computed from a finite state can still
    overflow (a spring of 1e-300 N/m stores f^2 / 2k)."""
    from . import signals  # noqa: PLC0415

    finite = np.isfinite(S)
    ids = signals.column_ids(n)   # a signal is logged if any column of it is finite somewhere
    logged = np.bincount(ids, weights=finite.any(axis=0), minlength=ids.max() + 1)[ids] > 0
    broken = logged & ~finite.all(axis=0)
    if not broken.any():
        return None
    row = int(np.flatnonzero(~finite[:, broken].all(axis=1))[0])
    col = int(np.flatnonzero(~finite[row] & broken)[0])
    agent, name = signals.column(col, n)
    status = np.array([NONFINITE, -1 if agent is None else agent, S[row, col], T[row]])
    rep = {**report(status), "signal": name}
    who = f"agent {agent + 1}: " if agent is not None else ""
    rep["message"] = (f"run stopped at t = {T[row]:.4f} s: {who}the logged signal {name} "
                      f"became non-finite ({name} = {S[row, col]:.6g})")
    return row, rep
