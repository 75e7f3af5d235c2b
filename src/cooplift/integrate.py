"""Compiled integrators of the closed loop: fixed-step explicit Runge-Kutta (RK4, RK8) and
adaptive Dormand-Prince 5(4).

All store the state on a uniform output grid, stop at the first failure that the right-hand
side reports (or a non-finite state) and return how far they got, so the caller can report the
time, the signal and the value instead of returning garbage.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.integrate import DOP853

from .system import NONFINITE, OK, STEP_LIMIT, evaluate, project, signal_size


def rhs(t, y, p):
    """The state derivative at (t, y), callable from Python (e.g. for scipy references)."""
    dydt = np.empty_like(y)
    _rhs(t, y, p, dydt)
    return dydt


@njit(cache=True, error_model="numpy")
def _rhs(t, y, p, dydt):
    evaluate(t, y, p, dydt, np.full(signal_size(p), np.nan), np.zeros(4), False)


@njit(cache=True, error_model="numpy")
def _check(y, status):
    if status[0] == OK:
        for j in range(y.size):
            if not np.isfinite(y[j]):
                status[0] = NONFINITE
                status[1] = -1
                status[2] = j
                break
    return status[0] == OK


def _tableau(A, B):
    """Butcher tableau (A, B, C) of an explicit Runge-Kutta method, C the row sums of A."""
    A = np.array(A, dtype=float)
    return A, np.array(B, dtype=float), A.sum(axis=1)


#: Fixed-step explicit Runge-Kutta methods by name: the classical fourth-order method, and the
#: eighth-order solution of Dormand and Prince's 8(5,3) pair (the tableau of scipy's DOP853)
#: without its error control. At the same error RK8 takes far fewer evaluations where the
#: step is set by accuracy, not stability: 4.2.5 has lightly damped 290 rad/s spring modes
#: (-1 +/- 290j 1/s), which RK4 resolves at 2 ms (4 evaluations per step) and RK8 more
#: accurately at 10 ms (12 evaluations per step), 0.6 times the work.
TABLEAUX = {
    "rk4": _tableau([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
                    [1 / 6, 1 / 3, 1 / 3, 1 / 6]),
    "rk8": _tableau(DOP853.A[:DOP853.n_stages, :DOP853.n_stages], DOP853.B),
}


def amplification(tableau, z):
    """Stability function of an explicit Runge-Kutta method, R(z) = 1 + z b^T (I - z A)^-1 1:
    one step of dt multiplies a mode exp(lambda t) by R(lambda dt)."""
    A, B, _ = tableau
    z = np.asarray(z, dtype=complex)
    g = []   # stage values of one step of y' = lambda y from y = 1 (z = lambda dt)
    for i in range(B.size):
        g.append(1 + z * sum((A[i, j] * g[j] for j in range(i)), np.zeros_like(z)))
    return 1 + z * sum(B[i] * g[i] for i in range(B.size))


def unstable_step(p, y, t, dt, tableau):
    """The worst mode of the linearization at (t, y) that a step ``dt`` of ``tableau``
    amplifies beyond both 1 and its exact growth exp(lambda dt), as (lambda, |R(lambda dt)|,
    the largest step that keeps every mode within those bounds); None if there is none.

    The Jacobian is from central differences of the right-hand side; a mode that decays in
    the model but grows under the step makes the run diverge, however it starts."""
    m = y.size
    J = np.empty((m, m))
    for j in range(m):
        e = 1e-6 * max(1.0, abs(y[j]))
        up, down = y.copy(), y.copy()
        up[j] += e
        down[j] -= e
        J[:, j] = (_derivative(t, up, p) - _derivative(t, down, p)) / (2 * e)
    if not np.all(np.isfinite(J)):
        return None   # no linearization to judge (the run reports what goes wrong)
    lam = np.linalg.eigvals(J)

    tol = 1e-6       # relative growth per step below finite-difference noise

    def excess(h):   # growth per step beyond max(1, exact), per mode
        with np.errstate(over="ignore", invalid="ignore"):   # |R| = inf counts as growth
            return (np.abs(amplification(tableau, lam * h))
                    / np.maximum(1.0, np.exp(np.minimum(lam.real * h, 700.0))))

    worst = excess(dt)
    k = int(np.argmax(worst))
    if not worst[k] > 1 + tol:
        return None
    lo, hi = 0.0, dt
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid).max() <= 1 + tol else (lo, mid)
    return lam[k], float(np.abs(amplification(tableau, lam[k] * dt))), lo


_EULER = _tableau([[0.0]], [1.0])


def _derivative(t, y, p):
    """dy/dt at (t, y) from the first stage of a zero step of the fixed-step kernel, which
    every run has compiled: :func:`rhs` is faster per call, but a compiled entry point of its
    own costs a run half a minute of compiling."""
    m = y.size
    K = np.empty((1, m))
    A, B, C = _EULER
    _steps(y.copy(), t, 0.0, 1, p, A, B, C, np.empty((2, m)), np.empty(2), np.zeros(4),
           np.full(signal_size(p), np.nan), K, np.empty(m), np.empty(m))
    return K[0]


@njit(cache=True, error_model="numpy")
def fixed_step(y0, t0, dt, n_out, stride, p, tableau):
    """Explicit Runge-Kutta with step ``dt`` and Butcher ``tableau`` = (A, B, C) (one of
    :data:`TABLEAUX`), storing every ``stride`` steps, ``n_out`` rows in all.

    Returns ``(t, Y, n_rows, status)``: rows ``[:n_rows]`` are valid; on failure the last valid
    row is the state just before the failing step and ``status`` = [code, agent, value, time].
    """
    m = y0.size
    Y = np.empty((n_out, m))
    T = np.empty(n_out)
    status = np.zeros(4)
    Y[0] = y0
    T[0] = t0
    A, B, C = tableau
    rows = _steps(y0.copy(), t0, dt, stride, p, A, B, C, Y, T, status,
                  np.full(signal_size(p), np.nan), np.empty((B.size, m)), np.empty(m),
                  np.empty(m))
    return T, Y, rows, status


# The stepping loop runs without reference counting (_nrt=False, everything preallocated by
# fixed_step above): the closed loop inlined here is too large for numba's reference-count
# pruning, and the increments and decrements of its array arguments took a fifth of the time.
# No fastmath: "contract" fuses multiply-adds differently when this code is compiled fresh or
# linked from numba's cache (3e-9 apart over a run), and the other flags bought nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _steps(y, t0, dt, stride, p, A, B, C, Y, T, status, sig, K, ys, y_new):
    """Fill rows 1.. of ``Y`` and ``T`` (see :func:`fixed_step`); returns the number of valid
    rows. The closed loop is called from one place and inlined there: passing the parameter
    record to a separate function costs more than the right-hand side itself."""
    m = y.size
    t = t0
    for k in range(1, Y.shape[0]):
        for _ in range(stride):
            for st in range(B.size):
                for j in range(m):
                    ys[j] = y[j]
                for s in range(st):
                    if A[st, s] != 0.0:    # most of RK8's A is zero
                        h = A[st, s] * dt
                        for j in range(m):
                            ys[j] += h * K[s, j]
                evaluate(t + C[st] * dt, ys, p, K[st], sig, status, False)
            for j in range(m):
                y_new[j] = 0.0
            for s in range(B.size):
                if B[s] != 0.0:
                    for j in range(m):
                        y_new[j] += B[s] * K[s, j]
            # One finiteness flag per step. An and-reduction vectorizes; the sum of the states
            # this used to test did not (a floating-point reduction keeps its order), and it
            # cost 7 % of the step.
            finite = True
            for j in range(m):
                y_new[j] = y[j] + dt * y_new[j]
                finite &= abs(y_new[j]) < np.inf
            project(y_new, p)
            if not (finite and status[0] == OK) and not _check(y_new, status):
                status[3] = t
                return k
            for j in range(m):
                y[j] = y_new[j]
            t += dt
        for j in range(m):
            Y[k, j] = y[j]
        T[k] = t0 + k * stride * dt
    return Y.shape[0]


# Dormand-Prince 5(4) tableau
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_E = _B - np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


@njit(cache=True, error_model="numpy")
def dopri5(y0, t_out, rtol, atol, h0, max_steps, p):
    """Adaptive Dormand-Prince 5(4) with the usual error norm; steps land on ``t_out``.

    Returns ``(t_out, Y, n_rows, status, n_steps)`` like :func:`fixed_step`.
    """
    m = y0.size
    n_out = t_out.size
    Y = np.empty((n_out, m))
    Y[0] = y0
    status = np.zeros(4)
    y = y0.copy()
    t = t_out[0]
    h = h0
    K = np.empty((7, m))
    sig = np.full(signal_size(p), np.nan)
    steps = 0
    for k in range(1, n_out):
        while t < t_out[k]:
            if steps >= max_steps:
                status[0] = STEP_LIMIT
                status[1] = -1
                status[2] = h
                status[3] = t
                return t_out, Y, k, status, steps
            last = t + h >= t_out[k]
            hs = t_out[k] - t if last else h
            for s in range(7):   # one call site, inlined (see fixed_step)
                ys = y.copy()
                for j in range(s):
                    if _A[s, j] != 0.0:
                        ys += hs * _A[s, j] * K[j]
                evaluate(t + _C[s] * hs, ys, p, K[s], sig, status, False)
            y_new = y.copy()
            err = np.zeros(m)
            for s in range(7):
                y_new += hs * _B[s] * K[s]
                err += hs * _E[s] * K[s]
            scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
            e = np.sqrt(np.mean((err / scale) ** 2))
            steps += 1
            if e <= 1.0 and np.isfinite(e):
                project(y_new, p)
                if not _check(y_new, status):
                    status[3] = t
                    return t_out, Y, k, status, steps
                y = y_new
                t = t_out[k] if last else t + hs
                fac = 5.0 if e == 0.0 else min(5.0, 0.9 * e ** -0.2)
                if not last:
                    h = hs * fac
            else:
                h = hs * max(0.2, 0.9 * e ** -0.2) if np.isfinite(e) else 0.2 * hs
        Y[k] = y
    return t_out, Y, n_out, status, steps


@njit(cache=True, error_model="numpy")
def signals(T, Y, n_rows, n_sig, p):
    """Logged signals at the stored states, by the same :func:`evaluate` the dynamics use."""
    S = np.full((n_rows, n_sig), np.nan)   # NaN time: no row reuses another's references
    dydt = np.empty(Y.shape[1])
    status = np.zeros(4)
    for k in range(n_rows):
        evaluate(T[k], Y[k], p, dydt, S[k], status, True)
    return S
