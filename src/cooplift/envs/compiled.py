"""The environments' per-step arithmetic, compiled: actions into force commands before the
plant's kernel, and observations, reward terms and the end of an episode after it, for a
range of copies in one call (numpy on a single copy costs a microsecond an operation, and a
step has some fifty of them). The meaning of each number is in envs/team.py.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# the environments reach jit.entry through here: a module importing jit counts as compiling
# code, and its imports as what compiled code sees, for the cache key (_jitcache.py)
from ..jit import entry  # noqa: F401

FORCE, THRUST_ATTITUDE, RESIDUAL = 0, 1, 2
#: FLAGS[k, 0]: why copy k's episode ended.
RUNNING, FAILED, THRUST, TILT, LOST, TRUNCATED = range(6)


@njit(cache=True, nogil=True, error_model="numpy")
def command(lo, hi, action, a, Fh, psi, rate, max_angle, residual_scale, F, F1, F_prev):
    """Force commands F (K, N, 3) and their rates F1 of normalized actions ``a``; see
    team.ACTIONS. The rate of a held command, which the PD loop's desired-angle rates need
    ((3.9)-(3.10): without it the loop is another one), is the difference of the last two
    commands over the period (zero at an episode's first step, F_prev NaN)."""
    for k in range(lo, hi):
        for i in range(a.shape[1]):
            h = Fh[k, i]
            if action == THRUST_ATTITUDE:
                T = h * (1.0 + a[k, i, 0])
                phi, theta, p = a[k, i, 1] * max_angle, a[k, i, 2] * max_angle, psi[k, i]
                sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
                sp, cp = np.sin(p), np.cos(p)
                # T R(Phi) e3, the third column of (2.11)
                f = (T * (sf * sp + cf * cp * st), T * (cf * sp * st - cp * sf), T * cf * ct)
            elif action == FORCE:
                f = (h * a[k, i, 0], h * a[k, i, 1], h * (1.0 + a[k, i, 2]))
            else:
                s = residual_scale * h
                f = (s * a[k, i, 0], s * a[k, i, 1], s * a[k, i, 2])
            for j in range(3):
                F1[k, i, j] = (0.0 if np.isnan(F_prev[k, i, j])
                               else (f[j] - F_prev[k, i, j]) * rate)
                F[k, i, j] = f[j]
                F_prev[k, i, j] = f[j]


@njit(cache=True, nogil=True, error_model="numpy")
def readings(lo, hi, Y, Y0, S, T, D, VD, period, status, obs_kind, obs_col, obs_sub, obs_inv,
             OBS, i_xc, i_vc, i_qc, q_d, col_vd, col_f, col_sq, col_shape, col_T, col_b3z,
             M_c, g, Fh, max_T, max_tilt, max_dev, t_final, TERMS, FLAGS):
    """After a step of copies lo..hi-1: the reference displacement D += int v^d dt
    (trapezoidal, from the last v^d in VD), the observations OBS, the reward terms TERMS
    (velocity, position, attitude, squeeze, effort) and FLAGS = [reason, agent, value,
    limit] (reason RUNNING when the episode goes on)."""
    n = col_f.shape[0]
    for k in range(lo, hi):
        for j in range(3):
            vd = S[k, col_vd[j]]
            D[k, j] += 0.5 * (VD[k, j] + vd) * period
            VD[k, j] = vd
        for c in range(obs_col.size):   # kinds: 0 state, 1 signal, 2 state - state[sub],
            kind, col = obs_kind[c], obs_col[c]   # 3 state - its initial value - D[sub]
            if kind == 0:
                x = Y[k, col]
            elif kind == 1:
                x = S[k, col]
            elif kind == 2:
                x = Y[k, col] - Y[k, obs_sub[c]]
            else:
                x = Y[k, col] - Y0[k, col] - D[k, obs_sub[c]]
            OBS[k, c] = x * obs_inv[c]
        ev, ex = 0.0, 0.0
        for j in range(3):
            ev += (Y[k, i_vc[j]] - S[k, col_vd[j]]) ** 2
            ex += (Y[k, i_xc[j]] - Y0[k, i_xc[j]] - D[k, j]) ** 2
        att = 0.0
        if i_qc.size:   # vector part of (q^d)^* q (5.16)
            w, v = q_d[0], q_d[1:]
            q0, q = Y[k, i_qc[0]], Y[k, i_qc[1:]]
            cx = (v[1] * q[2] - v[2] * q[1], v[2] * q[0] - v[0] * q[2], v[0] * q[1] - v[1] * q[0])
            for j in range(3):
                att += (w * q[j] - q0 * v[j] - cx[j]) ** 2
        share = M_c[k] * g / n
        sq, eff = 0.0, 0.0
        FLAGS[k, 0] = RUNNING
        for i in range(n):
            for j in range(3):
                f_d = S[k, col_sq[i, j]] + (S[k, col_shape] * share if j == 2 else 0.0)
                sq += ((S[k, col_f[i, j]] - f_d) / share) ** 2
            thrust = S[k, col_T[i]]
            eff += ((thrust - Fh[k, i]) / Fh[k, i]) ** 2
            tilt = np.arccos(min(1.0, max(-1.0, S[k, col_b3z[i]])))
            limit = max_T if max_T > 0 else 3.0 * Fh[k, i]
            if FLAGS[k, 0] == RUNNING and not thrust <= limit:
                FLAGS[k, 0], FLAGS[k, 1], FLAGS[k, 2], FLAGS[k, 3] = THRUST, i, thrust, limit
            if FLAGS[k, 0] == RUNNING and not tilt <= max_tilt:
                FLAGS[k, 0], FLAGS[k, 1], FLAGS[k, 2], FLAGS[k, 3] = TILT, i, tilt, max_tilt
        TERMS[k, 0], TERMS[k, 1], TERMS[k, 2] = -ev, -ex, -att
        TERMS[k, 3], TERMS[k, 4] = -sq / n, -eff / n
        if status[k, 0] != 0:
            FLAGS[k, 0], FLAGS[k, 1], FLAGS[k, 2] = FAILED, status[k, 1], status[k, 2]
        elif FLAGS[k, 0] == RUNNING and not np.sqrt(ex) <= max_dev:
            FLAGS[k, 0], FLAGS[k, 1], FLAGS[k, 2], FLAGS[k, 3] = LOST, -1, np.sqrt(ex), max_dev
        elif FLAGS[k, 0] == RUNNING and T[k] >= t_final - 1e-9:
            FLAGS[k, 0] = TRUNCATED
