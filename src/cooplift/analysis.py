"""Metrics of a run: claim checks, convergence times, Lyapunov monotonicity."""

from __future__ import annotations

import numpy as np

from .schema import Claim
from .signals import AGENT_NAMES


def claim_series(traj, claim: Claim) -> np.ndarray:
    """The time series a claim is about: shape (K, A) with one column per agent checked
    (one column for team signals or ``agent = "sum"``)."""
    x = np.asarray(traj[claim.signal], dtype=float)
    per_agent = claim.signal in AGENT_NAMES
    if x.ndim == 3 and not per_agent:  # team signal with its derivatives: the value row
        x = x[:, 0]
    if per_agent:
        if claim.agent == "sum":
            x = x.sum(axis=1)[:, None]
        elif isinstance(claim.agent, int):
            x = x[:, claim.agent - 1][:, None]
    else:
        x = x[:, None]
    if claim.norm:
        x = np.linalg.norm(x, axis=-1) if x.ndim == 3 else np.abs(x)
    elif x.ndim == 3:
        x = x[:, :, claim.component or 0]
    return x


def check_claim(traj, claim: Claim) -> dict:
    """Measure one claim on a trajectory; ``status`` is pass, fail or erratum."""
    x = claim_series(traj, claim)
    t = traj.t
    if claim.kind == "final":
        vals = x[-1]
        worst = vals[np.argmax(np.abs(vals - claim.expected))]
        passed = abs(worst - claim.expected) <= claim.tolerance
    elif claim.kind == "settle":
        w = x[t >= claim.after]
        dev = np.abs(w - claim.expected) if w.size else np.array([np.inf])
        worst = float(w.flat[np.argmax(dev)]) if w.size else float("nan")
        passed = bool(w.size) and dev.max() <= claim.tolerance
    elif claim.kind == "max":
        w = x[t >= claim.after]
        worst = float(w.max()) if w.size else float("nan")
        passed = bool(w.size) and worst <= claim.expected + claim.tolerance
    else:  # monotone: the largest increase between successive samples after `after`
        w = x[t >= claim.after]
        worst = float(np.diff(w, axis=0).max()) if w.shape[0] > 1 else 0.0
        passed = worst <= claim.tolerance
    ran = traj.ok and traj.t[-1] >= traj.meta["scenario"]["simulation"]["t_final"] - 1e-9
    passed = bool(passed and (ran or claim.kind == "monotone"))
    status = "pass" if passed else ("erratum" if claim.erratum else "fail")
    if claim.erratum and passed:
        status = "fail"  # the thesis claim was expected not to hold: it held, so look again
    return {"name": claim.name, "expected": claim.expected, "measured": float(worst),
            "tolerance": claim.tolerance, "kind": claim.kind, "passed": passed,
            "status": status, "erratum": claim.erratum}


def check_claims(traj) -> list[dict]:
    """Every claim of the trajectory's scenario, measured."""
    claims = [Claim.model_validate(c) for c in traj.meta.get("scenario", {}).get("claims", [])]
    return [check_claim(traj, c) for c in claims]


def settling_time(t: np.ndarray, x: np.ndarray, target, band: float,
                  interpolate: bool = False) -> float:
    """First time after which ``|x - target| <= band`` holds for good (inf if never): the
    first sample inside, or with ``interpolate`` the crossing between the last sample
    outside and the next, interpolated in log (the deviation decays exponentially there)."""
    dev = np.abs(np.asarray(x) - target)
    dev = dev.reshape(dev.shape[0], -1).max(axis=1)
    outside = np.nonzero(dev > band)[0]
    if outside.size == 0:
        return float(t[0])
    k = outside[-1]
    if k == len(t) - 1:
        return float("inf")
    a, b = dev[k], dev[k + 1]
    if interpolate and 0 < b < a:
        return float(t[k] + np.log(a / band) / np.log(a / b) * (t[k + 1] - t[k]))
    return float(t[k + 1])


def max_increase(x: np.ndarray) -> float:
    """Largest increase between successive samples (<= 0 for a non-increasing series)."""
    return float(np.diff(np.asarray(x)).max())


def robustness_metrics(traj, window: float = 1.0, hold_band: float = 0.2,
                       sink_band: float = 0.02) -> dict:
    """What a run with wind, noise, limits or faults reports (beyond the thesis).

    ``steady_state_bias``: each agent's mean velocity error x_i' - v^d over the last
    ``window`` seconds (m/s), and its norm; ``saturation``: output samples and time with an
    actuator limit active, per agent; ``holds_payload``: the run completed and the payload's
    velocity error stayed within ``hold_band`` and its vertical velocity error within
    ``sink_band`` (m/s) over the last ``window`` seconds (it neither drifts away nor sinks).
    """
    t = traj.t
    last = t >= t[-1] - window
    bias = np.asarray(traj["xi"])[last].mean(axis=0)
    sat = np.asarray(traj["saturated"])
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    e_c = np.asarray(traj["v_c"]) - np.asarray(traj["v_d"])[:, 0]
    ev_c = np.linalg.norm(e_c, axis=-1)
    ran = traj.ok and t[-1] >= traj.meta["scenario"]["simulation"]["t_final"] - 1e-9
    return {"steady_state_bias": bias.tolist(),
            "steady_state_bias_norm": np.linalg.norm(bias, axis=-1).tolist(),
            "saturation": {"samples": (sat > 0).sum(axis=0).tolist(),
                           "time_s": ((sat > 0).sum(axis=0) * dt).tolist(),
                           "thrust_samples": (sat % 2 == 1).sum(axis=0).tolist(),
                           "tilt_samples": (sat >= 2).sum(axis=0).tolist()},
            "payload_velocity_error_final": float(ev_c[last].max()),
            "holds_payload": bool(ran and ev_c[last].max() <= hold_band
                                  and np.abs(e_c[last, 2]).max() <= sink_band)}


def cable_transitions(traj) -> list[list[tuple[float, str]]]:
    """Per agent, its cable's slack-to-taut and taut-to-slack transitions as (time, "taut" or
    "slack"): the first logged row at which the taut flag has changed. Resolved to the output
    interval (``simulation.output_dt``; set it to ``dt`` for every integrator step); the
    state at t = 0 is not a transition."""
    flags, t = traj["taut"], traj.t
    out = []
    for i in range(flags.shape[1]):
        f = flags[:, i]
        k = np.nonzero(np.diff(f) != 0)[0] + 1
        out.append([(float(t[j]), "taut" if f[j] > 0 else "slack") for j in k])
    return out
