"""Compiled integrators of the closed loop: fixed-step explicit Runge-Kutta (RK4, RK8) and
adaptive Dormand-Prince 5(4), with the signals logged while stepping.

Each kernel stores the state on a uniform output grid and, at each output row, the signal row
of the closed loop there: the first stage of the step that leaves a row evaluates the closed
loop at that row's state, and with ``log`` set it also writes the row. The last row is
evaluated for its log alone. So a run compiles one kernel per structure (system.py), and the
logged signals are exactly those the dynamics used.

The fixed-step kernel runs the controllers at every stage (``hold = 0``, the continuous
loop), once every ``hold`` steps with the input held in between (a sampled controller,
zero-order hold), or never (``hold < 0``: the input ``u`` comes from outside and is held for
the whole call). Every kernel stops at the first failure that the closed loop reports (or a
non-finite state) and returns how far it got.
"""

from __future__ import annotations

import numpy as np

from . import plant, signals
from .control.external import EXT_OFF, External
from .jit import entry, inline, jit, kernel, kernel_nrt
from .params import Core
from .status import NONFINITE, OK, STEP_LIMIT
from .system import closed_loop


def _tableau(A, B):
    """Butcher tableau (A, B, C) of an explicit Runge-Kutta method, C the row sums of A."""
    A = np.array(A, dtype=float)
    return A, np.array(B, dtype=float), A.sum(axis=1)


def _lower(stages: int, entries: dict) -> list:
    """A strictly lower-triangular A from its non-zero entries {(i, j): a_ij}."""
    return [[entries.get((i, j), 0.0) for j in range(stages)] for i in range(stages)]


#: The weights of the eighth-order solution of Dormand and Prince's 8(5,3) pair, as scipy's
#: DOP853 holds them (its first 12 stages; tests/test_core.py checks them against scipy's, bit
#: for bit). Written out so that a run does not import scipy.integrate (0.45 s of every
#: `cooplift run`).
_DOP853_A = {
    (1, 0): 0.05260015195876773, (2, 0): 0.0197250569845379, (2, 1): 0.0591751709536137,
    (3, 0): 0.02958758547680685, (3, 2): 0.08876275643042054, (4, 0): 0.2413651341592667,
    (4, 2): -0.8845494793282861, (4, 3): 0.924834003261792, (5, 0): 0.037037037037037035,
    (5, 3): 0.17082860872947386, (5, 4): 0.12546768756682242, (6, 0): 0.037109375,
    (6, 3): 0.17025221101954405, (6, 4): 0.06021653898045596, (6, 5): -0.017578125,
    (7, 0): 0.03709200011850479, (7, 3): 0.17038392571223998, (7, 4): 0.10726203044637328,
    (7, 5): -0.015319437748624402, (7, 6): 0.008273789163814023, (8, 0): 0.6241109587160757,
    (8, 3): -3.3608926294469414, (8, 4): -0.868219346841726, (8, 5): 27.59209969944671,
    (8, 6): 20.154067550477894, (8, 7): -43.48988418106996, (9, 0): 0.47766253643826434,
    (9, 3): -2.4881146199716677, (9, 4): -0.590290826836843, (9, 5): 21.230051448181193,
    (9, 6): 15.279233632882423, (9, 7): -33.28821096898486, (9, 8): -0.020331201708508627,
    (10, 0): -0.9371424300859873, (10, 3): 5.186372428844064, (10, 4): 1.0914373489967295,
    (10, 5): -8.149787010746927, (10, 6): -18.52006565999696, (10, 7): 22.739487099350505,
    (10, 8): 2.4936055526796523, (10, 9): -3.0467644718982196, (11, 0): 2.273310147516538,
    (11, 3): -10.53449546673725, (11, 4): -2.0008720582248625, (11, 5): -17.9589318631188,
    (11, 6): 27.94888452941996, (11, 7): -2.8589982771350235, (11, 8): -8.87285693353063,
    (11, 9): 12.360567175794303, (11, 10): 0.6433927460157636,
}
_DOP853_B = [
    0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003,
    -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034,
    0.04471061572777259,
]

#: Fixed-step explicit Runge-Kutta methods by name: the classical fourth-order method, and the
#: eighth-order solution of the Dormand-Prince 8(5,3) pair without its error control. At the
#: same error RK8 takes far fewer evaluations where the step is set by accuracy, not
#: stability: 4.2.5 has lightly damped 290 rad/s spring modes (-1 +/- 290j 1/s), which RK4
#: resolves at 2 ms (4 evaluations per step) and RK8 more accurately at 10 ms (12 evaluations
#: per step), 0.6 times the work.
TABLEAUX = {
    "rk4": _tableau([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
                    [1 / 6, 1 / 3, 1 / 3, 1 / 6]),
    "rk8": _tableau(_lower(12, _DOP853_A), _DOP853_B),
}
EULER = _tableau([[0.0]], [1.0])


@jit
def _check(y, status):
    if status[0] == OK:
        for j in range(y.size):
            if not np.isfinite(y[j]):
                status[0] = NONFINITE
                status[1] = -1
                status[2] = j
                break
    return status[0] == OK


def input_size(p) -> int:
    """Length of the controller output ``u``: the plant inputs, then the controller rates."""
    return p.n * (p.core.nu + p.core.nc)


class Workspace:
    """The buffers of one fixed-step run of ``p`` with a tableau of ``stages`` stages.

    They are views of one allocation, each starting 5 cache lines past the end of the one
    before, so that no two hot buffers meet at the same offset modulo 4 KiB (where loads
    wait on stores to the other). Runs of 4.2.5 differ by up to 1.6x between processes on
    the project's VM, but later scans of fixed buffer addresses showed no layout effect: that
    variance follows the host (docs/performance.md), and this layout is a precaution."""

    def __init__(self, p, stages: int):
        m = p.core.control_at + p.n * p.core.nc
        sizes = {"y": m, "ys": m, "y_new": m, "K": stages * m, "sig": signals.width(p.n),
                 "u": input_size(p), "status": 4, "status_last": 4}
        starts, k = {}, 0
        for name, size in sizes.items():
            starts[name] = k
            k = -(-(k + size) // 8) * 8 + 40   # 64-byte lines of 8 doubles, 5 lines apart
        buf = np.zeros(k)
        for name, size in sizes.items():
            setattr(self, name, buf[starts[name]:starts[name] + size])
        self.K = self.K.reshape(stages, m)
        self.sig[:] = np.nan


def signal_width(p) -> int:
    """Length of one signal row of a run of ``p``."""
    return signals.width(p.n)


def fixed_step(y0, t0, dt, n_out, stride, p, tableau, log=True, hold=0, u=None, log_last=True,
               out=None):
    """Explicit Runge-Kutta with step ``dt`` and Butcher ``tableau`` = (A, B, C) (one of
    :data:`TABLEAUX`), storing every ``stride`` steps, ``n_out`` rows in all.

    Returns ``(t, Y, S, n_rows, status)``: rows ``[:n_rows]`` are valid (``S``, the signal
    rows, has none unless ``log``; its last row is left NaN without ``log_last``); on failure
    the last valid row is the state just before the failing step and ``status`` = [code,
    agent, value, time]. ``hold``: see the module; with ``hold < 0`` the input ``u`` is given
    (state.INPUT_BLOCKS per agent). ``out`` = (t, Y, S) to fill instead of new arrays.
    """
    A, B, C = tableau
    w = Workspace(p, B.size)
    if u is not None:
        w.u[:] = u
    if out is None:
        out = (np.empty(n_out), np.empty((n_out, y0.size)),
               np.full((n_out if log else 0, w.sig.size), np.nan))
    T, Y, S = out
    T[0], Y[0] = t0, y0
    w.y[:] = y0
    rows = _for(p, _steps)(w.y, t0, dt, stride, hold, log_last, A, B, C, T, Y, S, w.status,
                           w.status_last, w.u, w.sig, w.K, w.ys, w.y_new, *p)
    return T, Y, S, rows, w.status.copy()


@inline
def _advance(y, y_new, K, B, dt, core, rotation, rigid):
    """The explicit Runge-Kutta step y_new = y + dt sum_s B_s K_s, projected back onto the
    model's manifolds (plant.project); whether every state is finite. One finiteness flag
    per step: an and-reduction vectorizes; the sum of the states this used to test did not
    (a floating-point reduction keeps its order), and it cost 7 % of the step."""
    m = y.size
    for c in range(m):
        y_new[c] = 0.0
    for s in range(B.size):
        if B[s] != 0.0:
            for c in range(m):
                y_new[c] += B[s] * K[s, c]
    finite = True
    for c in range(m):
        y_new[c] = y[c] + dt * y_new[c]
        finite &= abs(y_new[c]) < np.inf
    plant.project(y_new, core, rotation, rigid)
    return finite


# The stepping loop runs without reference counting (_nrt=False, everything preallocated by
# the caller): the closed loop inlined here is too large for numba's reference-count pruning,
# and the increments and decrements of its array arguments took a fifth of the time.
# No fastmath: "contract" fuses multiply-adds differently when this code is compiled fresh or
# linked from numba's cache (3e-9 apart over a run), and the other flags bought nothing.
@kernel
def _steps(y, t0, dt, stride, hold, log_last, A, B, C, T, Y, S, status, status_last, u, sig, K,
           ys, y_new, core, euler, rotation, pd, geometric, adaptive, rigid, law, arms, hooks,
           cable, carry, external, dynamic, rotors, sensed):
    """Fill rows 1.. of ``T``, ``Y`` and rows 0.. of ``S`` (see :func:`fixed_step`); returns
    the number of valid rows. The closed loop is called from one place and inlined there:
    passing the parameter records to a separate function costs more than the right-hand side
    itself."""
    m = y.size
    n_out = Y.shape[0]
    logging = S.shape[0] > 0
    t = t0
    steps = 0
    k = 0
    while True:
        last = k == n_out - 1
        if last and not (logging and log_last):
            break
        for j in range(1 if last else stride):
            for st in range(B.size):
                for c in range(m):
                    ys[c] = y[c]
                for s in range(st):
                    if A[st, s] != 0.0:    # most of RK8's A is zero
                        h = A[st, s] * dt
                        for c in range(m):
                            ys[c] += h * K[s, c]
                control = hold == 0 or (hold > 0 and st == 0 and steps % hold == 0)
                # A row is logged at its time T[k]; where the step's accumulated time differs
                # from it in the last bit, the log is an evaluation of its own (one call site).
                log_now = logging and j == 0 and st == 0
                passes = 2 if log_now and not last and T[k] != t else 1
                for e in range(passes):
                    log = log_now and e == 0
                    closed_loop(T[k] if log else t + C[st] * dt, ys, u, K[st], sig,
                                status_last if last or (log and passes == 2) else status, log,
                                control, core, euler, rotation, pd, geometric, adaptive, rigid,
                                law, arms, hooks, cable, carry, external, dynamic, rotors,
                                sensed)
                    if log:
                        for c in range(sig.size):
                            S[k, c] = sig[c]
                if last:
                    break
            if last:
                break
            finite = _advance(y, y_new, K, B, dt, core, rotation, rigid)
            if not (finite and status[0] == OK) and not _check(y_new, status):
                status[3] = t
                return k + 1
            for c in range(m):
                y[c] = y_new[c]
            t += dt
            steps += 1
        if last:
            break
        k += 1
        for c in range(m):
            Y[k, c] = y[c]
        T[k] = t0 + k * stride * dt
    return n_out


class _Evaluator:
    """The closed loop of ``p`` at one point, as the first stage of a zero step of the
    fixed-step kernel or, with ``dopri5``, as the last-row evaluation of a one-row run of the
    Dormand-Prince kernel (a run's only compiled entry point: a scenario on either compiles
    one kernel, not both), with its buffers and arguments made once and the compiled code
    called without numba's dispatch: 1.3 us a call instead of 17 (a scipy reference makes
    millions). The Dormand-Prince kernel's evaluation logs the signals, asked for or not. Not
    for several threads at once."""

    def __init__(self, p, log: bool, dopri5: bool = False):
        self.p, self.w, self.log = p, Workspace(p, 1), log
        w, m = self.w, self.w.y.size
        if dopri5:
            self.T = np.zeros(1)   # t_out: the one output time, the evaluation's
            self.S = np.full((1, w.sig.size), np.nan)
            self.args = (w.y, self.T, 1e-6, 1e-9, 1e-7, 0, True, np.empty((1, m)), self.S,
                         w.status, w.status_last, w.u, w.sig, w.K, w.ys, w.y_new,
                         np.empty(m), np.zeros(2, dtype=np.int64), *p)
            kernel = _for(p, _dopri5)
        else:
            A, B, C = EULER
            self.T = np.zeros(2)
            self.S = np.full((2 if log else 0, w.sig.size), np.nan)
            self.args = (w.y, 0.0, 0.0, 1, 0, False, A, B, C, self.T, np.empty((2, m)),
                         self.S, w.status, w.status_last, w.u, w.sig, w.K, w.ys, w.y_new, *p)
            kernel = _for(p, _steps)
        self.call = entry(kernel, self.args)
        self.dopri5 = dopri5

    def __call__(self, t, y):
        w = self.w
        w.y[:] = y
        w.status[:] = 0.0   # the workspace keeps its signals: each evaluation rewrites its own
        w.status_last[:] = 0.0
        self.T[:] = t
        if self.dopri5:
            self.call(*self.args)
        else:
            self.call(w.y, t, *self.args[2:])
        return w.K[0].copy(), (self.S[0].copy() if self.log else None)


_last = {}


def _evaluator(p, log: bool, dopri5: bool) -> _Evaluator:
    ev = _last.get((log, dopri5))
    if ev is None or ev.p is not p:
        ev = _last[log, dopri5] = _Evaluator(p, log, dopri5)
    return ev


def evaluate(t, y, p, log=True, dopri5=False):
    """The state derivative of the closed loop at (t, y) and, with ``log``, its signal row
    there; by the Dormand-Prince kernel with ``dopri5`` (for a scenario that runs on it,
    so that it compiles no second kernel)."""
    return _evaluator(p, log, dopri5)(t, y)


def rhs(t, y, p, dopri5=False):
    """dy/dt of the closed loop at (t, y) (for references such as scipy's integrators)."""
    return evaluate(t, y, p, log=False, dopri5=dopri5)[0]


def signals_at(times, Y, p) -> np.ndarray:
    """The signal rows of the closed loop at states ``Y`` (K, m) and ``times`` (K,), e.g. of a
    reference solution."""
    return np.array([evaluate(t, y, p)[1] for t, y in zip(times, Y)])


def step(y, t, u, n, dt, p, tableau):
    """Advance the plant from (t, y) by ``n`` steps of ``dt`` with the input ``u`` held (the
    plant inputs, state.INPUT_BLOCKS per agent; the controllers do not run and their states'
    rates are held at zero). Returns the new state and the status (status.py)."""
    held = np.zeros(input_size(p))
    held[:np.size(u)] = np.ravel(u)
    _, Y, _, rows, status = fixed_step(y, t, dt, 2, n, p, tableau, log=False, hold=-1, u=held)
    return Y[rows - 1], status


@kernel
def _copies(lo, hi, n_steps, dt, A, B, C, Y, T, U, S, L, STATUS, KS, YS, YN, M_c, agents, refs,
            hooks, mode, F, F1, own, core, euler, rotation, pd, geometric, adaptive, rigid, law,
            arms, cable, carry, dynamic, rotors):
    """Advance copies ``lo``..``hi - 1`` of one structure (``core`` and the component
    records) by ``n_steps`` steps of ``dt`` each, from (``T[k]``, ``Y[k]``), with the
    controllers running at every stage and agent i's force command set from outside by
    ``F[k, i]`` with rate ``F1[k, i]`` (control/external.py, ``mode``): the plant and its
    attitude loops under a command held over the control period, as a learning environment
    steps them.

    Each copy has its own payload mass ``M_c[k]``, per-agent table ``agents[k]``, reference
    table ``refs[k]`` and disturbances ``hooks[k]`` (None for a structure without); its
    ``Core`` is made here from them. After the steps, ``L[k]`` is the signal row at the new
    state with the law's own command (what the scenario's controllers would command now) and
    ``S[k]`` the one under the external command (``L`` only with ``own[0]`` set: an evaluation of
    the fourteen of an RK8 step that only a policy of the law needs). ``STATUS[k, :4]`` is the steps' status
    (status.py; on a failure ``Y[k]`` is the last valid state and ``T[k]`` its time),
    ``STATUS[k, 4:]`` that of the two evaluations. One compiled call without the GIL, so
    threads step disjoint ranges side by side (envs/copies.py)."""
    for k in range(lo, hi):
        c = Core(core.n, core.g, M_c[k], core.max_speed, core.na, core.nu, core.nc,
                 core.payload_at, core.control_at, core.levant_at, core.contact_kind, agents[k],
                 refs[k])
        if hooks is None:
            _held(k, n_steps, dt, (A, B, C), Y, T, U, S, L, STATUS, (KS, YS, YN), mode, F[k],
                  F1[k], own, c, euler, rotation, pd, geometric, adaptive, rigid, law, arms, None,
                  cable, carry, dynamic, rotors)
        else:
            _held(k, n_steps, dt, (A, B, C), Y, T, U, S, L, STATUS, (KS, YS, YN), mode, F[k],
                  F1[k], own, c, euler, rotation, pd, geometric, adaptive, rigid, law, arms,
                  hooks[k], cable, carry, dynamic, rotors)


@inline
def _held(k, n_steps, dt, tableau, Y, T, U, S, L, STATUS, work, mode, F, F1, own, core,
          euler, rotation, pd, geometric, adaptive, rigid, law, arms, hooks, cable, carry, dynamic,
          rotors):
    """Copy k of :func:`copies`: ``n_steps`` explicit Runge-Kutta steps, then the two
    evaluations, all through one call site of the closed loop (inlined once, as in _steps)."""
    # (A, B, C) and the work arrays in one argument each: a call of more than 30 arguments
    # compiles to a *args call, which numba's inliner cannot take
    A, B, C = tableau
    KS, YS, YN = work
    y, ys, y_new, K, u, status = Y[k], YS[k], YN[k], KS[k], U[k], STATUS[k]
    m = y.size
    t = T[k]
    for c in range(8):
        status[c] = 0.0
    held = External(mode, F, F1)
    off = External(EXT_OFF, F, F1)   # the law's own command
    stages = n_steps * B.size
    e = 0
    while e < stages + 2:
        if e == stages and own[0] == 0:
            e += 1
        st = e % B.size if e < stages else 0
        for c in range(m):
            ys[c] = y[c]
        if e < stages:
            for s in range(st):
                if A[st, s] != 0.0:
                    h = A[st, s] * dt
                    for c in range(m):
                        ys[c] += h * K[s, c]
        evaluation = e >= stages
        # the learning environments' controllers read the state: no sensors (sensed None)
        closed_loop(t + C[st] * dt if not evaluation else t, ys, u, K[st],
                    L[k] if e == stages else S[k], status[4:] if evaluation else status[:4],
                    evaluation, True, core, euler, rotation, pd, geometric, adaptive, rigid, law,
                    arms, hooks, cable, carry, off if e == stages else held, dynamic, rotors,
                    None)
        e += 1
        if e <= stages and st == B.size - 1:   # the step's last stage: advance
            finite = _advance(y, y_new, K, B, dt, core, rotation, rigid)
            if not (finite and status[0] == OK) and not _check(y_new, status[:4]):
                status[3] = t
                e = stages   # keep the last valid state; evaluate there
                continue
            for c in range(m):
                y[c] = y_new[c]
            t += dt
    T[k] = t


def amplification(tableau, z):
    """Stability function of an explicit Runge-Kutta method, R(z) = 1 + z b^T (I - z A)^-1 1:
    one step of dt multiplies a mode exp(lambda t) by R(lambda dt)."""
    A, B, _ = tableau
    z = np.asarray(z, dtype=complex)
    g = []   # stage values of one step of y' = lambda y from y = 1 (z = lambda dt)
    for i in range(B.size):
        g.append(1 + z * sum((A[i, j] * g[j] for j in range(i)), np.zeros_like(z)))
    return 1 + z * sum(B[i] * g[i] for i in range(B.size))


def jacobian(p, y, t, rel=1e-6):
    """d(dy/dt)/dy of the closed loop at (t, y) by central differences of :func:`rhs`, state j
    moved by ``rel * max(1, |y_j|)`` (2m evaluations). Non-finite rates give non-finite
    entries, for the caller to judge."""
    m = y.size
    J = np.empty((m, m))
    for j in range(m):
        e = rel * max(1.0, abs(y[j]))
        up, down = y.copy(), y.copy()
        up[j] += e
        down[j] -= e
        with np.errstate(invalid="ignore", over="ignore"):
            J[:, j] = (rhs(t, up, p) - rhs(t, down, p)) / (2 * e)
    return J


def unstable_step(p, y, t, dt, tableau):
    """The worst mode of the linearization at (t, y) that a step ``dt`` of ``tableau``
    amplifies beyond both 1 and its exact growth exp(lambda dt), as (lambda, |R(lambda dt)|,
    the largest step that keeps every mode within those bounds); None if there is none.

    The Jacobian is from central differences of the right-hand side (:func:`jacobian`); a
    mode that decays in the model but grows under the step makes the run diverge, however it
    starts."""
    J = jacobian(p, y, t)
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
    lo, hi = np.log(dt) - 700.0, np.log(dt)   # bisect log(h): modes may be 1e100 1/s
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(np.exp(mid)).max() <= 1 + tol else (lo, mid)
    with np.errstate(over="ignore", invalid="ignore"):
        amp = float(np.abs(amplification(tableau, lam[k] * dt)))
    return lam[k], amp, float(np.exp(lo))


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


def dopri5(y0, t_out, rtol, atol, h0, max_steps, p, log=True, log_last=True):
    """Adaptive Dormand-Prince 5(4) with the usual error norm; steps land on ``t_out``.

    Returns ``(t_out, Y, S, n_rows, status, n_steps)`` like :func:`fixed_step`.
    """
    w = Workspace(p, 7)
    Y = np.empty((t_out.size, y0.size))
    S = np.full((t_out.size if log else 0, w.sig.size), np.nan)
    Y[0] = y0
    w.y[:] = y0
    counts = np.zeros(2, dtype=np.int64)
    _for(p, _dopri5)(w.y, t_out, rtol, atol, h0, max_steps, log_last, Y, S, w.status,
                     w.status_last, w.u, w.sig, w.K, w.ys, w.y_new, np.empty(y0.size), counts, *p)
    return t_out, Y, S, int(counts[0]), w.status.copy(), int(counts[1])


@kernel
def _dopri5(y, t_out, rtol, atol, h0, max_steps, log_last, Y, S, status, status_last, u, sig,
            K, ys, y_new, err, counts, core, euler, rotation, pd, geometric, adaptive, rigid, law,
            arms, hooks, cable, carry, external, dynamic, rotors, sensed):
    """Fill rows 1.. of ``Y`` and rows 0.. of ``S``; ``counts`` = [valid rows, steps]. The
    last row's evaluation is the first stage of a step that is not taken: the closed loop has
    one call site (see _steps), and compiling a second inlined copy of it took ~40 % longer."""
    m = y.size
    n_out = t_out.size
    logging = S.shape[0] > 0
    t = t_out[0]
    h = h0
    steps = 0
    counts[0] = n_out
    for k in range(n_out):
        last = k == n_out - 1
        if last and not (logging and log_last):
            break
        while last or t < t_out[k + 1]:
            if steps >= max_steps and not last:
                status[0] = STEP_LIMIT
                status[1] = -1
                status[2] = h
                status[3] = t
                counts[0], counts[1] = k + 1, steps
                return
            end = last or t + h >= t_out[k + 1]
            hs = 0.0 if last else t_out[k + 1] - t if end else h
            for s in range(7):
                for c in range(m):
                    ys[c] = y[c]
                for j in range(s):
                    if _A[s, j] != 0.0:
                        for c in range(m):
                            ys[c] += hs * _A[s, j] * K[j, c]
                log = logging and s == 0 and (last or t == t_out[k])   # from row k's state
                closed_loop(t + _C[s] * hs, ys, u, K[s], sig, status_last if last else status,
                            log, True, core, euler, rotation, pd, geometric, adaptive, rigid,
                            law, arms, hooks, cable, carry, external, dynamic, rotors, sensed)
                if log:
                    for c in range(sig.size):
                        S[k, c] = sig[c]
                if last:
                    break
            if last:
                break
            for c in range(m):
                y_new[c] = y[c]
                err[c] = 0.0
            for s in range(7):
                for c in range(m):
                    y_new[c] += hs * _B[s] * K[s, c]
                    err[c] += hs * _E[s] * K[s, c]
            e = 0.0
            for c in range(m):
                scale = atol + rtol * max(abs(y[c]), abs(y_new[c]))
                e += (err[c] / scale) ** 2
            e = np.sqrt(e / m)
            steps += 1
            if e <= 1.0 and np.isfinite(e):
                plant.project(y_new, core, rotation, rigid)
                if not _check(y_new, status):
                    status[3] = t
                    counts[0], counts[1] = k + 1, steps
                    return
                for c in range(m):
                    y[c] = y_new[c]
                t = t_out[k + 1] if end else t + hs
                fac = 5.0 if e == 0.0 else min(5.0, 0.9 * e ** -0.2)
                if not end:
                    h = hs * fac
            else:
                h = hs * max(0.2, 0.9 * e ** -0.2) if np.isfinite(e) else 0.2 * hs
        if last:
            break
        for c in range(m):
            Y[k + 1, c] = y[c]
    counts[1] = steps


# The same kernels with reference counting, for the structures whose models allocate (the
# aerial manipulators on their full dynamics); each structure has its own cache entry.
_NRT = {k: kernel_nrt(getattr(k, "py_func", k)) for k in (_steps, _dopri5)}   # plain: no JIT


def _for(p, k):
    """Kernel ``k``, or its reference-counting twin when ``p`` has the full-dynamics arms."""
    return _NRT[k] if getattr(p, "dynamic", None) is not None else k
