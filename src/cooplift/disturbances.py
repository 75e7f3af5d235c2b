"""Beyond the thesis (Ch. 8 future work): wind, actuator limits and faults (docs/architecture.md).

Wind is the sum of a constant w_0, a discrete 1-cos gust and Dryden turbulence, the same at
every point of the team (the team is small against the turbulence scales). It acts as quadratic
aerodynamic drag ``c |w - v| (w - v)`` on each agent and on the payload, with ``c = rho C_D A / 2``
(N s^2/m^2) from the scenario.

Dryden turbulence (MIL-F-8785C, MIL-HDBK-1797) is sampled once per run in
:func:`dryden_samples` from seeded white noise through the exact discretization of the
spectra's shaping filters, at a fixed sample rate, and read in the right-hand side by linear
interpolation, so every RK4 stage sees one well-defined function of time and a seed gives
bit-identical runs.

Everything the right-hand side needs travels in ONE float array, ``Params.hooks`` (layout
below, built by :func:`pack`; ``None`` for a run without wind, sensing, limits or faults, whose
kernel then has none of this code). The compiled helpers read it and return tuples; with the
neutral values :func:`pack` writes by default they are exact no-ops. Link drops, the one fault
of the communication graph, belong to the estimation law (control/force.Adaptive).
"""

from __future__ import annotations

import numpy as np

from . import vec3 as v3
from .jit import jit
from .signals import offsets

# Saturation flags (logged as the per-agent signal "saturated")
SAT_THRUST, SAT_TILT = 1, 2
# Layout of Params.hooks: a header of scalars, then one row per agent and one for the payload
# [drag c, thrust-loss time, lost fraction, detach time], then the Dryden samples (K_w, 3) and
# the sensor noise (K_s, N, 6: velocity, contact force), each block flattened.
#: The header's fields (name, size), in order; the offsets D_* are derived from it.
HEADER_FIELDS = (("wind_mean", 3), ("gust", 5), ("turb_dt", 1), ("limits", 2),
                 ("noise_dt", 1), ("levant_L", 1), ("sense_on", 1), ("f_rate_mode", 1),
                 ("n_turb", 1), ("n_noise", 1))
_HEAD, HEADER = offsets(HEADER_FIELDS)
D_WIND, D_GUST, D_TURB_DT, D_LIMITS, D_NOISE_DT, D_LEVANT, D_SENSE, D_FRATE, D_NTURB, D_NNOISE = (
    _HEAD[k] for k, _ in HEADER_FIELDS)
#: The columns of an agent's (and the payload's) row, and their neutral values.
ROW_FIELDS = (("drag", 0.0), ("loss_time", np.inf), ("loss", 0.0), ("detach", np.inf))
A_DRAG, A_LOSS_TIME, A_LOSS, A_DETACH = range(len(ROW_FIELDS))
A_COLS = len(ROW_FIELDS)
NO_FAULT = tuple(v for _, v in ROW_FIELDS)


def pack(n, wind_mean=(0.0, 0.0, 0.0), gust=(0.0, 1.0, 0.0, 0.0, 0.0), turb_dt=1.0,
         limits=(np.inf, np.inf), noise_dt=1.0, levant_L=1.0, sense_on=0, f_rate_mode=0,
         rows=None, turb=None, noise=None):
    """Params.hooks from its parts (defaults: neutral). ``gust`` = [start, duration, A (3)];
    ``limits`` = [max thrust, tangent of max tilt]; ``rows`` (N + 1, A_COLS); ``turb`` (K, 3);
    ``noise`` (K, N, 6)."""
    rows = np.tile(NO_FAULT, (n + 1, 1)) if rows is None else rows
    turb = np.zeros((1, 3)) if turb is None else turb
    noise = np.zeros((1, n, 6)) if noise is None else noise
    head = dict(wind_mean=wind_mean, gust=gust, turb_dt=turb_dt, limits=limits,
                noise_dt=noise_dt, levant_L=levant_L, sense_on=sense_on,
                f_rate_mode=f_rate_mode, n_turb=turb.shape[0], n_noise=noise.shape[0])
    return np.concatenate([np.ravel(np.asarray(head[k], dtype=float))
                           for k, _ in HEADER_FIELDS] + [np.ravel(rows), np.ravel(turb),
                                                         np.ravel(noise)])


@jit
def agent_row(d, i, col):
    """Column ``col`` of agent i's row (i = N: the payload's)."""
    return d[HEADER + A_COLS * i + col]


@jit
def _turb_at(d, n):
    return HEADER + A_COLS * (n + 1)


@jit
def noise_at(d, n):
    """Offset of the sensor-noise block."""
    return _turb_at(d, n) + 3 * int(d[D_NTURB])


# ------------------------------------------------------------------------------------ wind

@jit
def wind(t, d, n):
    """Wind velocity w(t) (m/s): constant + 1-cos gust + Dryden turbulence (linear interp.).

    The gust is [start, duration, A_x, A_y, A_z]: w_g = A (1 - cos(2 pi (t - start) /
    duration)) / 2 inside its window, zero outside (MIL-F-8785C discrete gust).
    """
    g = D_GUST
    s = 0.0
    tau = t - d[g]
    if 0.0 <= tau <= d[g + 1]:
        s = 0.5 * (1.0 - np.cos(2.0 * np.pi * tau / d[g + 1]))
    K = int(d[D_NTURB])
    x = t / d[D_TURB_DT]
    k = min(max(int(np.floor(x)), 0), K - 2) if K > 1 else 0
    a = min(max(x - k, 0.0), 1.0) if K > 1 else 0.0
    b0 = _turb_at(d, n) + 3 * k
    b1 = _turb_at(d, n) + 3 * min(k + 1, K - 1)
    return (d[D_WIND] + s * d[g + 2] + (1.0 - a) * d[b0] + a * d[b1],
            d[D_WIND + 1] + s * d[g + 3] + (1.0 - a) * d[b0 + 1] + a * d[b1 + 1],
            d[D_WIND + 2] + s * d[g + 4] + (1.0 - a) * d[b0 + 2] + a * d[b1 + 2])


@jit
def drag(c, w, v):
    """Quadratic aerodynamic drag c |w - v| (w - v) (N) on a body of velocity v in wind w."""
    if c == 0.0:   # no [wind] block: skip the square root on the thesis runs
        return (0.0, 0.0, 0.0)
    r = v3.sub(w, v)
    return v3.scale(c * v3.norm(r), r)


def dryden_filters(sigma, scale, airspeed):
    """State-space shaping filters (A, B, C) of the Dryden spectra, one per axis.

    Longitudinal  H_u = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u/V) s);
    lateral and vertical  H = sigma sqrt(L / (pi V)) (1 + sqrt(3) (L/V) s) / (1 + (L/V) s)^2,
    driven by white noise of unit one-sided spectral density in omega, so the output variance
    is sigma^2 (MIL-F-8785C, MIL-HDBK-1797 continuous turbulence).
    """
    V = airspeed
    out = []
    for axis, (s, L) in enumerate(zip(sigma, scale)):
        tau = L / V
        if axis == 0:
            A = np.array([[-1.0 / tau]])
            B = np.array([[1.0 / tau]])
            C = np.array([[s * np.sqrt(2.0 * L / (np.pi * V))]])
        else:   # controllable form of k (1 + sqrt3 tau s) / (tau s + 1)^2
            k = s * np.sqrt(L / (np.pi * V))
            A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
            B = np.array([[0.0], [1.0 / tau**2]])
            C = np.array([[k, k * np.sqrt(3.0) * tau]])
        out.append((A, B, C))
    return out


def dryden_samples(sigma, scale, airspeed, dt, n, rng):
    """n samples (n, 3) of Dryden turbulence at interval dt (m/s), started stationary.

    Exact discretization of each shaping filter driven by white noise of one-sided density 1
    (two-sided pi): x_{k+1} = e^{A dt} x_k + w_k with w_k ~ N(0, Q_d) (Van Loan), and x_0 drawn
    from the stationary covariance P of A P + P A^T + pi B B^T = 0.
    """
    # scipy.linalg is imported here, not with the module: a run without wind loads faster
    from scipy.linalg import expm, solve_continuous_lyapunov  # noqa: PLC0415

    out = np.zeros((n, 3))
    for axis, (A, B, C) in enumerate(dryden_filters(sigma, scale, airspeed)):
        m = A.shape[0]
        Q = np.pi * B @ B.T
        P = solve_continuous_lyapunov(A, -Q)
        Ad = expm(A * dt)
        Qd = P - Ad @ P @ Ad.T   # exact for a stationary process
        x = _sqrt_psd(P) @ rng.standard_normal(m)
        Lq = _sqrt_psd(Qd)
        noise = rng.standard_normal((n, m))
        for k in range(n):
            out[k, axis] = (C @ x)[0]
            x = Ad @ x + Lq @ noise[k]
    return out


def _sqrt_psd(S):
    """A square root of a symmetric positive semi-definite matrix (eigenvalues clipped at 0:
    Q_d of a fast sample is near singular, where a Cholesky factorization fails)."""
    lam, U = np.linalg.eigh(0.5 * (S + S.T))
    return U * np.sqrt(np.clip(lam, 0.0, None))


def dryden_variance(sigma, scale, airspeed):
    """Stationary output variance of each shaping filter (= sigma^2 by construction)."""
    from scipy.linalg import solve_continuous_lyapunov  # noqa: PLC0415

    return np.array([(C @ solve_continuous_lyapunov(A, -np.pi * B @ B.T) @ C.T)[0, 0]
                     for A, B, C in dryden_filters(sigma, scale, airspeed)])


# ---------------------------------------------------------------------------- actuator limits

@jit
def _tilt_limit(F, F1, tan_max):
    """Scale the horizontal part of F so that its tilt from e3 is at most atan(tan_max),
    keeping F_z, and the time derivative of that map along F1."""
    h2 = F[0] * F[0] + F[1] * F[1]
    if not h2 > (tan_max * F[2]) ** 2:   # squares: no root unless the limit is active
        return F, F1, False
    h = np.sqrt(h2)
    c = tan_max * F[2] / h
    u = (F[0] / h, F[1] / h)
    hd = u[0] * F1[0] + u[1] * F1[1]
    cd = tan_max * (F1[2] * h - F[2] * hd) / (h * h)
    return ((c * F[0], c * F[1], F[2]),
            (cd * F[0] + c * F1[0], cd * F[1] + c * F1[1], F1[2]), True)


@jit
def _norm_limit(F, F1, T_max):
    """Scale F to norm at most T_max, and the time derivative of that map along F1."""
    n2 = v3.dot(F, F)
    if not n2 > T_max * T_max:
        return F, F1, False
    n = np.sqrt(n2)
    u = v3.scale(1.0 / n, F)
    return (v3.scale(T_max, u),
            v3.scale(T_max / n, v3.sub(F1, v3.scale(v3.dot(u, F1), u))), True)


@jit
def saturate(F, F1, d):
    """Commanded force within the actuator limits: tilt at most ``max_tilt``, then thrust at
    most ``max_thrust`` (direction kept); with the exact rate of the saturated command, so the
    desired-angle rates (3.6)-(3.7) stay exact. Returns (F, F', flags SAT_THRUST | SAT_TILT).

    A command with F_z <= 0 is left to the FZ_NONPOSITIVE check (no upright solution).
    """
    flags = 0
    if F[2] > 0.0:
        F, F1, tilted = _tilt_limit(F, F1, d[D_LIMITS + 1])
        if tilted:
            flags += SAT_TILT
    F, F1, capped = _norm_limit(F, F1, d[D_LIMITS])
    if capped:
        flags += SAT_THRUST
    return F, F1, flags


# ------------------------------------------------------------------------------------ faults

@jit
def thrust_factor(t, d, i):
    """Fraction of its commanded thrust agent i still produces (1 - loss after the fault)."""
    return 1.0 - agent_row(d, i, A_LOSS) if t >= agent_row(d, i, A_LOSS_TIME) else 1.0


@jit
def attached(t, d, i):
    """1.0 while agent i's contact transmits force, 0.0 after a contact-detach fault."""
    return 1.0 if t < agent_row(d, i, A_DETACH) else 0.0
