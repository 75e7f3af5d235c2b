"""Linearization of the closed loop: Jacobian, modes, damping, settling times, input matrix.

``linearize(sc, at=...)`` differentiates the compiled closed loop (``integrate.evaluate``, a
zero step of the run's own kernel, no entry point of its own) by central differences and
returns its modes. The method and its accuracy: docs/linear-analysis.md.

Relative equilibria, cyclic and constraint directions: equilibrium.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import integrate, timelaws
from .analysis import settling_time
from .assembly import build, state_layout
from .equilibrium import (NotAnEquilibrium, constraint_normals, equilibrium,
                          relative_residual, translations)
from .schema import Scenario

#: ladder of relative steps tried per state: 1e-2 down by factors of 2 to ~1e-9
LADDER = 1e-2 * 0.5 ** np.arange(0, 24)
EPS = np.finfo(float).eps


# ---------------------------------------------------------------------------------------------
# differentiation

def derivative(f, x, scale=None, ladder=LADDER):
    """df/dx at x by central differences, per column on a ladder of steps h_k = ladder[k] *
    scale_j with Richardson extrapolation between h_k and h_k / 2.

    For column j the pair (h_k, h_{k+1} = h_k / 2) with the smallest difference
    |D(h_k) - D(h_{k+1})| is kept: it is three times the truncation error of D(h_{k+1}) where
    truncation dominates (error c h^2), and the size of the rounding noise where that does.
    Returns (D, E, h): D the Richardson value (4 D(h/2) - D(h)) / 3, E elementwise the
    estimate |D(h) - D(h/2)| / 3 + rounding (an upper bound of D's error where the ladder is in
    the truncation range), h the step used per column."""
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(f(x), dtype=float)
    scale = np.maximum(1.0, np.abs(x)) if scale is None else np.asarray(scale, dtype=float)
    D = np.empty((f0.size, x.size))
    E = np.empty_like(D)
    steps = np.empty(x.size)
    for j in range(x.size):
        cols = []
        for r in ladder:
            h = r * scale[j]
            up, down = x.copy(), x.copy()
            up[j] += h
            down[j] -= h
            with np.errstate(invalid="ignore", over="ignore"):
                cols.append((np.asarray(f(up)) - np.asarray(f(down))) / (2 * h))
        cols = np.array(cols)
        diff = np.abs(cols[:-1] - cols[1:])
        with np.errstate(invalid="ignore"):
            size = np.where(np.isfinite(diff).all(axis=1), diff.max(axis=1), np.inf)
        k = int(np.argmin(size))
        h = ladder[k + 1] * scale[j]
        D[:, j] = (4 * cols[k + 1] - cols[k]) / 3
        E[:, j] = diff[k] / 3 + EPS * (np.abs(f0) + 1e-300) / h
        steps[j] = h
    return D, E, steps


# ---------------------------------------------------------------------------------------------
# the closed loop at a point, with the input held or not

class _Held:
    """f(t, y, u) with the input u held (the controllers do not run): the kernel's zero step
    with ``hold = -1`` (the same compiled entry point as integrate.evaluate)."""

    def __init__(self, p):
        ev = integrate._Evaluator(p, log=False)
        self.ev = ev
        self.closed_args = ev.args
        a = list(ev.args)
        a[4] = -1
        self.held_args = tuple(a)

    def closed(self, t, y):
        """(dy/dt, u) of the closed loop at (t, y)."""
        w = self.ev.w
        w.y[:] = y
        w.status[:] = 0.0
        self.ev.T[:] = t
        self.ev.call(w.y, t, *self.closed_args[2:])
        return w.K[0].copy(), w.u.copy()

    def held(self, t, y, u):
        """dy/dt of the plant at (t, y) with input u (plant inputs and controller rates)."""
        w = self.ev.w
        w.y[:] = y
        w.u[:] = u
        w.status[:] = 0.0
        self.ev.T[:] = t
        self.ev.call(w.y, t, *self.held_args[2:])
        return w.K[0].copy()


# ---------------------------------------------------------------------------------------------
# the quotient of the tangent space by the translations

def _orthonormal_complement(V, m):
    if V.shape[1] == 0:
        return np.eye(m)
    U, s, _ = np.linalg.svd(V, full_matrices=True)
    rank = int((s > 1e-12 * s.max()).sum())
    return U[:, rank:]


# ---------------------------------------------------------------------------------------------
# results

@dataclass
class Mode:
    """One eigenvalue (of a conjugate pair: the one with Im >= 0) of the reduced Jacobian."""

    eigenvalue: complex
    error: float                 # first-order bound of its error from the Jacobian's (1/s)
    states: list                 # [(state label, share of |v|^2)], largest first, >= 5 %
    neutral: bool = False        # |lambda| within its error of zero (a continuum of equilibria)

    @property
    def rate(self) -> float:
        """Decay rate sigma = -Re lambda (1/s); negative: grows."""
        return -self.eigenvalue.real

    @property
    def frequency(self) -> float:
        """Damped frequency Im lambda / 2 pi (Hz)."""
        return abs(self.eigenvalue.imag) / (2 * math.pi)

    @property
    def damping(self) -> float:
        """Damping ratio zeta = -Re lambda / |lambda| (1 for a real decaying mode)."""
        a = abs(self.eigenvalue)
        return self.rate / a if a > 0 else float("nan")

    @property
    def time_constant(self) -> float:
        """1 / sigma (s); inf for a neutral or growing mode."""
        return 1.0 / self.rate if self.rate > 0 else float("inf")

    def settling(self, fraction: float = 0.01) -> float:
        """Time for this mode's envelope to fall to ``fraction`` of its start: ln(1/f)/sigma."""
        return math.log(1.0 / fraction) * self.time_constant

    def describe(self) -> str:
        lam = self.eigenvalue
        who = ", ".join(f"{name} {share:.0%}" for name, share in self.states[:4])
        kind = "neutral" if self.neutral else (
            f"tau {self.time_constant:.4g} s, zeta {self.damping:.3g}" if self.rate > 0
            else "UNSTABLE")
        osc = f" +/- {abs(lam.imag):.5g}j ({self.frequency:.4g} Hz)" if lam.imag else ""
        return f"{lam.real:+.6g}{osc} 1/s: {kind}; {who}"


@dataclass
class Linearization:
    """The closed loop of ``scenario`` linearized at (t, y)."""

    scenario: Scenario
    t: float
    y: np.ndarray
    J: np.ndarray                # full Jacobian d(dy/dt)/dy
    J_error: np.ndarray          # elementwise error estimate of J
    steps: np.ndarray            # the difference step used per state
    labels: list
    Q: np.ndarray                # orthonormal basis of the reduced space (columns)
    removed: dict                # what was taken out: {"translation": axes, "constraints": n}
    modes: list                  # Mode, Im >= 0, slowest first
    residual: float              # max |relative-equilibrium residual| at (t, y)
    B: np.ndarray | None = None  # d(dy/dt)/du, plant inputs held (columns: input_labels)
    K: np.ndarray | None = None  # du/dy: the controllers' gain at (t, y), all of u
    A_open: np.ndarray | None = None   # d(dy/dt)/dy with u held
    input_labels: list = field(default_factory=list)

    @property
    def J_reduced(self) -> np.ndarray:
        return self.Q.T @ self.J @ self.Q

    @property
    def eigenvalues(self) -> np.ndarray:
        """All eigenvalues of the reduced Jacobian (both members of each pair)."""
        return np.linalg.eigvals(self.J_reduced)

    @property
    def decaying(self) -> list:
        return [m for m in self.modes if not m.neutral]

    @property
    def neutral(self) -> list:
        return [m for m in self.modes if m.neutral]

    @property
    def slowest(self) -> Mode | None:
        """The mode with the largest real part that is not neutral."""
        d = self.decaying
        return d[0] if d else None

    @property
    def abscissa(self) -> float:
        """Largest real part over the modes that are not neutral (1/s)."""
        s = self.slowest
        return -s.rate if s is not None else float("-inf")

    @property
    def stable(self) -> bool:
        return self.abscissa < 0

    def settling(self, fraction: float = 0.01) -> float:
        """Predicted settling time of the slowest mode to ``fraction`` (1 %: 4.61 tau)."""
        s = self.slowest
        return s.settling(fraction) if s is not None else float("nan")

    @property
    def settling_1(self) -> float:
        return self.settling(0.01)

    @property
    def settling_2(self) -> float:
        return self.settling(0.02)

    def summary(self, count: int = 8) -> str:
        lines = [f"{self.scenario.name}: linearized at t = {self.t:g} s "
                 f"(equilibrium residual {self.residual:.2g}); {self.Q.shape[1]} of "
                 f"{self.y.size} states after removing translations along "
                 f"{''.join(self.removed['translation']) or 'none'} and "
                 f"{self.removed['constraints']} constraint directions"]
        s = self.slowest
        if s is not None:
            lines.append(f"slowest mode {s.eigenvalue.real:+.6g} 1/s: settling 1 % "
                         f"{self.settling_1:.4g} s, 2 % {self.settling_2:.4g} s")
        lines += [f"  {m.describe()}" for m in self.modes[:count]]
        if self.neutral:
            lines.append(f"  ({len(self.neutral)} neutral modes: a continuum of equilibria)")
        return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# equilibria

# ---------------------------------------------------------------------------------------------
# linearize

def _share(v, labels, threshold=0.05):
    w = np.abs(v) ** 2
    w = w / w.sum() if w.sum() > 0 else w
    order = np.argsort(-w)
    return [(labels[k], float(w[k])) for k in order if w[k] >= threshold][:8]


def linearize(sc: Scenario, at="steady", inputs: bool = True, tol: float = 1e-6) -> Linearization:
    """The closed loop of ``sc`` linearized at ``at``:

    - ``"steady"`` (default): a relative equilibrium, from the end of a run to
      ``simulation.t_final`` polished by a root solve (:func:`equilibrium`); NotAnEquilibrium
      if there is none near it;
    - ``"equilibrium"``: the same root solve started from the initial state (no run);
    - a number t: the state at time t along the run (no equilibrium needed);
    - ``(t, y)``: that point.

    With ``inputs`` also the input matrix B = d(dy/dt)/du of the plant inputs with the input
    held (state.INPUT_BLOCKS; the held-input split of integrate.step), the controllers' gain
    K = du/dy and the open-loop A = d(dy/dt)/dy|u, so that J = A + B_all K.
    """
    p, y0 = build(sc)
    layout = state_layout(sc)
    if isinstance(at, str):
        if at == "steady":
            t, y, _ = equilibrium(sc, p=p, tol=tol)
        elif at == "equilibrium":
            t, y, _ = equilibrium(sc, guess=y0, p=p, tol=tol)
        else:
            raise ValueError(f"at: 'steady', 'equilibrium', a time or (t, y), not '{at}'")
    elif isinstance(at, tuple):
        t, y = float(at[0]), np.asarray(at[1], dtype=float)
    else:
        from .loading import variant
        from .simulate import simulate

        t = float(at)
        traj = simulate(variant(sc, {"simulation.t_final": t}))
        if not traj.ok:
            raise ValueError(f"{sc.name}: the run failed at t = {traj.t[-1]:.4g} s, "
                             f"before {t:g} s")
        t, y = float(traj.t[-1]), traj.states[-1].copy()
    return _linearize_at(sc, p, layout, t, y, inputs)


def _linearize_at(sc, p, layout, t, y, inputs=True) -> Linearization:
    labels = layout.labels()
    dopri5 = sc.simulation.method == "dopri5"   # the kernel the scenario's runs compile
    J, E, steps = derivative(lambda z: integrate.rhs(t, z, p, dopri5), y)
    if not np.all(np.isfinite(J)):
        raise ValueError(f"{sc.name}: the closed loop is not differentiable at t = {t:g} s "
                         "(non-finite rates)")
    m = y.size
    # cyclic translations: removed where J w = 0 to within the differences' accuracy
    W, axes = [], []
    for c, idx in enumerate(translations(layout)):
        w = np.zeros(m)
        w[idx] = 1.0 / math.sqrt(idx.size)
        # row by row: the sum cancels to the differences' relative accuracy (entries of a
        # stiff loop reach 1e5 while they sum to zero)
        if np.all(np.abs(J @ w) <= 1e-6 * (np.abs(J) @ np.abs(w)) + 10 * (E @ np.abs(w))
                  + 1e-12 * np.abs(J).max()):
            W.append(w)
            axes.append("xyz"[c])
    N = constraint_normals(layout, y)
    V = np.column_stack([N] + ([np.array(W).T] if W else []))
    Q = _orthonormal_complement(V, m)
    Jr = Q.T @ J @ Q
    Er = np.linalg.norm(E)        # ||Q^T E Q||_2 <= ||E||_F

    from scipy.linalg import eig

    lam, VL, VR = eig(Jr, left=True, right=True)
    modes = []
    for k in range(lam.size):
        if lam[k].imag < 0:
            continue
        u, v = VL[:, k], VR[:, k]
        cond = np.linalg.norm(u) * np.linalg.norm(v) / max(abs(np.vdot(u, v)), 1e-300)
        err = float(cond * Er)
        modes.append(Mode(complex(lam[k]), err, _share(Q @ v, labels),
                          neutral=abs(lam[k]) <= max(err, 1e-9 * max(1.0, np.abs(lam).max()))))
    modes.sort(key=lambda md: -md.eigenvalue.real)
    # order: decaying modes slowest first, neutral ones at the end
    modes = [md for md in modes if not md.neutral] + [md for md in modes if md.neutral]
    residual = relative_residual(p, layout, t, y)
    lin = Linearization(sc, t, y, J, E, steps, labels, Q,
                        {"translation": axes, "constraints": N.shape[1]}, modes, residual)
    if inputs:
        _inputs(lin, p, layout, t, y)
    return lin


def _inputs(lin, p, layout, t, y):
    """B, K and the open-loop A with the held-input split."""
    f = _Held(p)
    _, u0 = f.closed(t, y)
    nplant = p.n * p.core.nu
    A, _, _ = derivative(lambda z: f.held(t, z, u0), y)
    B_all, _, _ = derivative(lambda w: f.held(t, y, w), u0)
    K, _, _ = derivative(lambda z: f.closed(t, z)[1], y)
    lin.A_open, lin.B, lin.K = A, B_all[:, :nplant], K
    lin._B_all = B_all
    lin.input_labels = [f"agent {i + 1} {b.name}" + (f"[{j}]" if b.size > 1 else "")
                        for i in range(p.n) for b in layout.inputs for j in range(b.size)]


# ---------------------------------------------------------------------------------------------
# settling time measured on a run

def measured_settling(t, x, fraction=0.01, final=None):
    """Last time |x - x_final| exceeds ``fraction`` of its largest value (x: (K,) or (K, ...),
    max over the rest), x_final the last sample unless given; the crossing interpolated."""
    x = np.asarray(x, dtype=float).reshape(len(t), -1)
    final = x[-1] if final is None else np.asarray(final, dtype=float).ravel()
    dev = np.abs(x - final).max(axis=1)
    return settling_time(t, dev, 0.0, fraction * dev.max(), interpolate=True)


def perturbed_run(lin: Linearization, duration: float, amplitude: float = 1e-4,
                  mode: Mode | None = None, direction=None):
    """Run the closed loop from the linearization's point with its state moved along
    ``mode``'s eigenvector (default the slowest; real part, scaled to ``amplitude`` in the
    reduced coordinates), by the scenario's fixed-step kernel. Returns (t, d): d the norm of
    the reduced coordinates Q^T (y - y_eq) of the deviation (translations and constraint
    directions left out), NaN after a failure. Confirms a mode's growth or decay.
    ``direction``: a vector of the reduced coordinates instead of a mode."""
    sc = lin.scenario
    p, _ = build(sc)
    if direction is not None:
        v = np.asarray(direction, dtype=float)
    else:
        mode = mode or lin.slowest
        lam, V = np.linalg.eig(lin.J_reduced)
        k = int(np.argmin(np.abs(lam - mode.eigenvalue)))
        v = np.real(V[:, k]) if np.linalg.norm(np.real(V[:, k])) > 1e-3 else np.imag(V[:, k])
    dq = amplitude * v / np.linalg.norm(v)
    y0 = lin.y + lin.Q @ dq
    method = sc.simulation.method if sc.simulation.method in integrate.TABLEAUX else "rk8"
    dt = sc.simulation.dt
    stride = max(1, int(round(0.05 / dt)))
    n_out = int(duration / (stride * dt)) + 1
    T, Y, _, rows, _ = integrate.fixed_step(y0, lin.t, dt, n_out, stride, p,
                                            integrate.TABLEAUX[method], log=False)
    d = np.full(n_out, np.nan)
    d[:rows] = np.linalg.norm((Y[:rows] - lin.y) @ lin.Q, axis=1)
    return T[:rows] if rows == n_out else np.linspace(lin.t, lin.t + duration, n_out), d


def _mode_clusters(lin: Linearization, spread: float = 0.05):
    """The reduced Jacobian's eigenvalues and eigenvectors, and the decaying eigenvalues'
    indices in clusters of real parts within ``spread`` (relative) of each other, slowest
    first: a conjugate pair, a repeated eigenvalue, or eigenvalues so close that their own
    eigenvectors are ill-conditioned while the cluster's invariant subspace is not."""
    lam, V = np.linalg.eig(lin.J_reduced)
    tol = max([m.error for m in lin.modes] + [1e-9 * np.abs(lam).max()])
    neutral = [m.eigenvalue for m in lin.neutral]
    clusters = []
    for k in np.argsort(-lam.real):
        if any(abs(lam[k].real - z.real) <= tol and abs(abs(lam[k].imag) - z.imag) <= tol
               for z in neutral):
            continue
        last = lam[clusters[-1][-1]].real if clusters else None
        if last is not None and abs(lam[k].real - last) <= spread * abs(last) + tol:
            clusters[-1].append(k)
        else:
            clusters.append([k])
    return lam, V, clusters


def convergence(sc: Scenario, traj, excited: float = 1e-3) -> dict:
    """The slowest mode's predicted convergence beside the run's (``cooplift reproduce``).

    Predicted: the slowest mode at the relative equilibrium near the run's end, its time
    constant and 1 % settling time. Measured: the run's state projected on the modes, c(t) =
    V^-1 Q^T (y(t) - y_eq) (reduced coordinates, unit eigenvectors V), so that the part of
    the run in a mode's eigenspace decays as exp(Re lambda t) once the run is linear; its
    rate is fitted to log |V_S c_S(t)| from the time the distance |Q^T (y - y_eq)| is down
    to 10 % of its peak (the linear regime) until it reaches its rounding floor; S is the
    mode's cluster of eigenvalues with real parts within 5 % (_mode_clusters). A mode whose
    share of the distance at that time is below ``excited`` is not excited: the comparison
    is then made on the slowest mode that is (``compared_mode``), and ``note`` says so.
    Where the two time constants differ by more than 10 %, ``note`` says why."""
    out = {"predicted_tau_s": None, "measured_tau_s": None, "note": ""}
    if not traj.ok:
        out["note"] = "the run failed: no equilibrium to linearize about"
        return out
    try:
        t_eq, y_eq, _ = equilibrium(sc, guess=traj.states[-1], t=float(traj.t[-1]))
        lin = _linearize_at(sc, build(sc)[0], state_layout(sc), t_eq, y_eq, inputs=False)
    except (NotAnEquilibrium, ValueError) as e:
        out["note"] = f"no linearization: {str(e).splitlines()[0]}"
        return out
    s = lin.slowest
    if s is None:
        out["note"] = "every mode is neutral"
        return out
    out.update(mode=s.describe(), eigenvalue=[s.eigenvalue.real, s.eigenvalue.imag],
               predicted_tau_s=s.time_constant, predicted_settling_1_s=s.settling(0.01),
               neutral_modes=len(lin.neutral))
    if s.rate <= 0:
        out["note"] = "the slowest mode grows: nothing converges"
        return out
    Z = (traj.states - y_eq) @ lin.Q
    d = np.linalg.norm(Z, axis=1)
    t = traj.t
    out["measured_settling_1_s"] = measured_settling(t, d, 0.01, final=0.0) - float(t[0])
    peak = int(np.argmax(d))
    lo = np.nonzero(d[peak:] <= 0.1 * d[peak])[0]
    if lo.size == 0:
        out["note"] = "the run does not decay to 10 % of its peak distance to the equilibrium"
        return out
    a = peak + lo[0]
    lam, V, clusters = _mode_clusters(lin)
    C = np.linalg.solve(V, Z.T.astype(complex))     # modal coordinates, (modes, K)
    # the run's part in each cluster's invariant subspace: |V_S c_S(t)|
    parts = [np.linalg.norm(V[:, g] @ C[g], axis=0) for g in clusters]
    shares = [float(e[a] / d[a]) for e in parts]
    first = next((k for k, sh in enumerate(shares) if sh >= excited), None)
    out["slowest_share"] = shares[0]
    if first is None:
        out["note"] = "the run excites no mode above its rounding floor"
        return out
    group, e = clusters[first], parts[first]
    low = a + int(np.argmin(e[a:]))          # the fit ends before the rounding floor
    keep = np.nonzero(e[a:low + 1] > max(30 * e[low], 1e-9 * e[a]))[0]
    b = a + (keep[-1] + 1 if keep.size else 0)
    if b - a < 5:
        out["note"] = "too few samples in the decay to fit a rate"
        return out
    rate = -np.polyfit(t[a:b], np.log(e[a:b]), 1)[0]
    predicted = -1.0 / lam[group[0]].real     # the cluster's slowest
    out["measured_tau_s"] = float(1.0 / rate) if rate > 0 else float("inf")
    out["fit_window_s"] = [float(t[a]), float(t[b - 1])]
    out["ratio"] = float(out["measured_tau_s"] / predicted)
    if first > 0:
        out["compared_mode"] = Mode(lam[group[0]], 0.0, _share(
            lin.Q @ V[:, group[0]], lin.labels)).describe()
        out["compared_tau_s"] = float(predicted)
        out["note"] = (f"the run hardly excites the slowest mode (its share of the distance "
                       f"is {shares[0]:.1e} when the run is linear): measured on the slowest "
                       f"mode it excites, tau {predicted:.4g} s")
    if abs(out["ratio"] - 1) > 0.1:
        forcing = _reference_rate(sc, t[a:b])
        if forcing is not None and abs(forcing * out["measured_tau_s"] - 1) <= 0.25:
            why = (f"the run follows its references, which approach their final values at "
                   f"{forcing:.3g} 1/s over the fit, not the mode (a forced response)")
        elif out["ratio"] < 0.9:
            why = "faster than the mode: its part of the run is not yet linear over the fit"
        else:
            why = ("slower than the mode: the run is not yet in the linear regime over the "
                   "fit (nonlinear, or forced by the references)")
        out["note"] = (out["note"] + "; " if out["note"] else "") + why
    return out


def _reference_rate(sc: Scenario, t: np.ndarray) -> float | None:
    """The slowest rate at which the scenario's references (v^d, s(t), the squeezes) approach
    their final values over times ``t``, fitted to the log of their distance to them; None
    if they are constant there or do not settle."""
    rates = []
    for terms in [sc.control.velocity, sc.control.setpoint_shape] + [a.squeeze for a in
                                                                    sc.agents]:
        rows = [x.row() for x in terms]
        r = np.linalg.norm(timelaws.values(rows, t) - timelaws.final_value(rows), axis=1)
        if np.all(np.isfinite(r)) and np.all(r > 0) and r.size >= 5:
            rates.append(-np.polyfit(t, np.log(r), 1)[0])
    rates = [x for x in rates if x > 0]
    return float(min(rates)) if rates else None
