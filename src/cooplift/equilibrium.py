"""Relative equilibria of the closed loop, the states that carry no dynamics, and the search.

**Relative equilibrium.** A team that carries its payload at a constant v^d has no
equilibrium: its positions grow. The right-hand side does not depend on the common position
(only on differences, through the contacts), so a common translation along each axis is a
direction ``w`` with ``J w = 0`` (a *cyclic* direction), and the states that are not positions
can be at rest. An equilibrium here is such a relative one: every rate zero except the
positions', which all equal the payload's. Two more kinds of direction carry no dynamics:
those off the constraint manifolds (the six of each R_i off SO(3), the norm of q_c). The
modes are those of J on the tangent space of the manifolds modulo the translations: with Q
an orthonormal basis of that quotient, ``J_r = Q^T J Q`` (exact when the tangent space is
invariant under J and J w = 0, both of which hold and are checked). A translation is removed
only where the check finds J w = 0 (a position reference would keep it).
"""

from __future__ import annotations

import numpy as np

from . import integrate
from .assembly import build, state_layout
from .schema import Scenario


class NotAnEquilibrium(ValueError):
    """The point asked for is not a (relative) equilibrium."""


def translations(layout):
    """Per axis c, the indices of the position-like states (agents' x[c] or q[c], x_c[c])."""
    out = []
    sl = layout.slices()
    for c in range(3):
        idx = [layout.index("x_c")[c]]
        name = "x" if "x" in sl else "q"
        idx += [layout.index(name, i)[c] for i in range(layout.n)]
        out.append(np.array(sorted(idx)))
    return out


def constraint_normals(layout, y):
    """Directions off the constraint manifolds at y: R_i S (S symmetric), q_c."""
    sl = layout.slices()
    cols = []
    if "R" in sl:
        for i in range(layout.n):
            idx = layout.index("R", i)
            R = y[idx].reshape(3, 3)
            for a in range(3):
                for b in range(a, 3):
                    S = np.zeros((3, 3))
                    S[a, b] = S[b, a] = 1.0
                    v = np.zeros(y.size)
                    v[idx] = (R @ S).ravel()
                    cols.append(v)
    if "q_c" in sl:
        idx = layout.index("q_c")
        v = np.zeros(y.size)
        v[idx] = y[idx]
        cols.append(v)
    return np.array(cols).T if cols else np.zeros((y.size, 0))


def residual_fn(p, layout, t, y_ref, positions):
    """Relative-equilibrium residual: rates of the non-position states, position rates minus
    the payload's, the constraints (R^T R = I, |q_c| = 1), and a gauge (x_c fixed)."""
    xc = layout.index("x_c")
    pos = np.concatenate(positions)
    others = np.setdiff1d(np.arange(layout.size), pos)
    sl = layout.slices()
    R_idx = [layout.index("R", i) for i in range(layout.n)] if "R" in sl else []
    q_idx = layout.index("q_c") if "q_c" in sl else None

    def residual(y):
        f = integrate.rhs(t, y, p)
        parts = [f[others]]
        for c, idx in enumerate(positions):
            parts.append(f[idx] - f[xc[c]])
        for idx in R_idx:
            R = y[idx].reshape(3, 3)
            parts.append((R.T @ R - np.eye(3))[np.triu_indices(3)])
        if q_idx is not None:
            parts.append([y[q_idx] @ y[q_idx] - 1.0])
        parts.append(y[xc] - y_ref[xc])
        return np.concatenate([np.ravel(x) for x in parts])

    return residual


def relative_residual(p, layout, t, y) -> float:
    """max |rate| over the non-position states and |position rate - payload rate|."""
    r = residual_fn(p, layout, t, y, translations(layout))(y)
    return float(np.abs(r).max())


def equilibrium(sc: Scenario, guess=None, t=None, tol=1e-6, p=None):
    """A relative equilibrium of ``sc`` (module docstring) near ``guess`` (default: the state
    at the end of a run to ``simulation.t_final``), at time ``t`` (default t_final, where the
    references' ramps are over), by a Levenberg-Marquardt root solve of the residual
    (:func:`relative_residual`). Returns (t, y, residual); raises NotAnEquilibrium when the
    residual stays above ``tol`` (scaled by the size of the rates)."""
    from scipy.optimize import least_squares

    layout = state_layout(sc)
    if p is None:
        p, y0 = build(sc)
    t = sc.simulation.t_final if t is None else float(t)
    if guess is None:
        from .simulate import simulate

        traj = simulate(sc)
        guess = traj.states[-1]
        if not traj.ok:
            raise NotAnEquilibrium(f"{sc.name}: the run to steady state failed: "
                                   f"{traj.meta['status']['message']}")
    guess = np.asarray(guess, dtype=float)
    res = residual_fn(p, layout, t, guess, translations(layout))
    r0 = res(guess)
    if not np.all(np.isfinite(r0)):
        raise NotAnEquilibrium(f"{sc.name}: the closed loop is not finite at the guess")
    f0 = integrate.rhs(t, guess, p)   # before the root solve, which costs seconds; two
    later = max(np.abs(integrate.rhs(t + dt, guess, p) - f0).max()   # probes, so that no
                for dt in (0.37, 1.13))             # period of a reference hides the change
    if not later <= tol * max(1.0, np.abs(f0).max()):
        raise NotAnEquilibrium(f"{sc.name}: the closed loop depends on time at t = {t:g} s "
                               "(a reference still changes): no equilibrium")
    sol = least_squares(res, guess, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        x_scale=np.maximum(1.0, np.abs(guess)), max_nfev=200 * guess.size)
    y = sol.x
    r = float(np.abs(res(y)).max())
    for _ in range(8):   # Gauss-Newton on central differences: LM's forward ones stall early
        if r <= 1e-3 * tol:
            break
        h = 1e-7 * np.maximum(1.0, np.abs(y))
        Jres = np.column_stack([(res(y + h[j] * e) - res(y - h[j] * e)) / (2 * h[j])
                                for j, e in enumerate(np.eye(y.size))])
        y_new = y - np.linalg.lstsq(Jres, res(y), rcond=1e-12)[0]
        r_new = float(np.abs(res(y_new)).max())
        if not r_new < r:
            break
        y, r = y_new, r_new
    scale = max(1.0, float(np.abs(integrate.rhs(t, y, p)).max()))
    if not r <= tol * scale:
        raise NotAnEquilibrium(f"{sc.name}: no relative equilibrium near the guess "
                               f"(residual {r:.3g} after the root solve)")
    return t, y, r
