"""Print the spring-mode tables of docs/thesis-notes.md and draw their figures.

Two findings there are about how the agent-payload spring modes decay: the Omega_d = Omega_d'
= 0 shortcut of the geometric loop (3.2.3) and the length L of the PD law (2.16) (3.2.2).
Both are measured over 60 s on every agent and axis of f_i - f_i^d, and the modes are
identified by the eigenvalues of the closed loop's Jacobian (central differences of the
right-hand side, `integrate.jacobian`) at the end state of the run, where it has converged.

    python tools/spring_modes.py            # tables, then docs/img/spring-modes-*.png

Runs use RK8 at 2 ms: the scenarios' own 10 ms step damps the 41 Hz modes numerically by
0.035 1/s (|R(i omega h)| of RK8 at omega h = 2.58), which is more than some of the modes'
own decay rates; at 2 ms that damping is 2e-8 1/s (RK8 at 1 ms gives the same tables).
"""

from __future__ import annotations

import sys

import numpy as np

import cooplift as cl
from cooplift import integrate
from cooplift.assembly import build, state_layout

T_FINAL = 60.0
STEP = {"simulation.method": "rk8", "simulation.dt": 0.002, "simulation.output_dt": 0.002,
        "simulation.t_final": T_FINAL}
WINDOWS_323 = [(0, 5), (5, 10), (10, 20), (20, 40), (40, 60)]
WINDOWS_322 = [(0, 3), (3, 5), (5, 10), (10, 15), (15, 20), (20, 40), (40, 60)]
LENGTHS = [0.02, 0.05, 0.1, 0.2, 0.5, 1.0]
#: the shortcut's f_z ring is the x ring seen through the slow attitude mode until about 15 s,
#: then the x ring's second harmonic (82 Hz), which the fit leaves out
RING_END = {("shortcut", "z"): 15.0}
FLOOR = 1e-6      # N: below it the fits stop (f_x of a 60 s run has a 1e-7 N rounding floor)
AXES = "xyz"


def run(name, overrides):
    return cl.simulate(cl.variant(cl.load_scenario(name), {**STEP, **overrides}))


def windowed(r, windows, reduce):
    """reduce(f_i,c - f_i,c^d) over each window: array (agent, axis, window)."""
    e = r["f_error"]
    return np.array([[[reduce(e[(r.t >= a) & (r.t < b), i, c]) for a, b in windows]
                      for c in range(3)] for i in range(e.shape[1])])


def ptp(x):
    return float(np.ptp(x))


def maxabs(x):
    return float(np.abs(x).max())


def split(r, i, c, width=0.1):
    """f_i,c - f_i,c^d as (ring, smooth): the smooth part is the centred moving average over
    ``width`` s, which passes 41 Hz and 29 Hz at 2.4 % and 3.4 %; the ring is the rest."""
    e = r["f_error"][:, i, c]
    n = round(width / (r.t[1] - r.t[0]))
    smooth = np.convolve(e, np.ones(n) / n, mode="same")
    return e - smooth, smooth


def envelope(t, x, width=1.0):
    """Mid times and half peak-to-peak of x in windows of ``width`` s."""
    mids, amp = [], []
    for a in np.arange(0.0, t[-1] - width / 2, width):
        m = (t >= a) & (t < a + width)
        mids.append(a + width / 2)
        amp.append(0.5 * np.ptp(x[m]))
    return np.array(mids), np.array(amp)


def decay_fit(t, x, start=5.0, end=None, floor=FLOOR):
    """(decay rate 1/s, fit range, frequency Hz) of x: a least-squares line through log of its
    1-s envelope from ``start`` until ``end`` or until it falls below ``floor``, and the peak
    of its spectrum over the same range. A negative rate grows."""
    mids, amp = envelope(t, x)
    keep = (mids >= start) & (mids < (end if end is not None else np.inf))
    below = np.nonzero(keep & (amp < floor))[0]   # floor: a number or one per window
    end = mids[below[0]] - 0.5 if below.size else mids[keep][-1] + 0.5
    fit = keep & (mids < end)
    if fit.sum() < 3:
        return float("nan"), (start, end), float("nan")
    rate = -np.polyfit(mids[fit], np.log(amp[fit]), 1)[0]
    m = (t >= start) & (t < end)
    spec = np.abs(np.fft.rfft((x[m] - x[m].mean()) * np.hanning(m.sum())))
    freq = np.fft.rfftfreq(m.sum(), t[1] - t[0])
    return float(rate), (start, float(end)), float(freq[np.argmax(spec)])


def fits(r, i, c, ring_end=None):
    """Table cells: the decay fits (:func:`decay_fit`) of the ring and of the smooth part of
    f_i,c - f_i,c^d (:func:`split`). "-" where the part is below FLOOR from 5 s on, or is only
    the other part's leakage through the split: a "ring" whose spectrum peaks below 10 Hz (the
    smooth part's curvature), a "smooth part" below 5 % of the ring (the 41 Hz and 29 Hz rings
    leak 2.4 % and 3.4 %)."""
    ring, smooth = split(r, i, c)
    rate, (a, b), f = decay_fit(r.t, ring, end=ring_end)
    if not np.isnan(f) and f < 10.0:
        rate = np.nan
    leak = 0.05 * envelope(r.t, ring)[1]
    srate, (sa, sb), _ = decay_fit(r.t, smooth, floor=np.maximum(FLOOR, leak))
    cell = lambda k, a, b: "-" if np.isnan(k) else f"{k:.3g} ({a:.0f}-{b:.0f} s)"
    return (cell(rate, a, b) + ("" if np.isnan(rate) else f", {f:.2f} Hz"), cell(srate, sa, sb))


def modes(sc, y, t):
    """The linearization of a two-agent ``sc`` at (t, y): (spring modes, slowest other
    eigenvalues). The spring modes are a dict (axis, pattern) -> lambda over the six
    eigenvalues with Im > 50 rad/s: "team" when the agents move together against the payload
    along the axis (sqrt(k (1/m + N/M_c)), 41 Hz in Ch. 3), "squeeze" when they move against
    each other with the payload still (sqrt(k/m), 29 Hz). Each eigenvector is matched to one
    of the six by the agents' velocities along the axis, v_1 + v_2 for "team" and v_1 - v_2
    for "squeeze" (one assignment over all six, so that a repeated eigenvalue, whose
    eigenvectors mix the axes, still fills each key once). The others: every eigenvalue with
    Im >= 0 that is not a spring mode and not zero (|lambda| > 1e-3: the positions and the six
    directions off SO(3) of each R), the slowest first."""
    from scipy.optimize import linear_sum_assignment

    p, _ = build(sc)
    labels = state_layout(sc).labels()
    lam, V = np.linalg.eig(integrate.jacobian(p, y, t))
    v1, v2 = ([labels.index(f"agent {i} v[{c}]") for c in range(3)] for i in (1, 2))
    spring = np.nonzero(lam.imag > 50.0)[0]
    keys = [(axis, pattern) for pattern in ("team", "squeeze") for axis in AXES]
    W = np.array([[abs(V[v1[AXES.index(axis)], k] + (1 if pattern == "team" else -1)
                       * V[v2[AXES.index(axis)], k]) for axis, pattern in keys]
                  for k in spring])
    rows, cols = linear_sum_assignment(-W)
    found = {keys[j]: complex(lam[spring[k]]) for k, j in zip(rows, cols)}
    other = [complex(x) for x in np.delete(lam, spring) if x.imag >= 0 and abs(x) > 1e-3]
    return found, sorted(other, key=lambda x: -x.real)


def mode_table(title, cases):
    """cases: label -> modes(); one row per spring mode, then the slowest other eigenvalues."""
    print(f"\n{title}\n| mode | " + " | ".join(cases) + " |")
    print("|---|" + "---|" * len(cases))
    first = next(iter(cases.values()))[0]
    for key in sorted(first, key=lambda k: (k[1], k[0])):
        lam = [spring[key] for spring, _ in cases.values()]
        cells = " | ".join(f"{x.real:+.4g} +/- {x.imag:.1f}j" for x in lam)
        print(f"| {key[0]}, {key[1]} ({lam[0].imag / (2 * np.pi):.1f} Hz) | {cells} |")
    cells = " | ".join(", ".join(f"{x.real:+.3g}" + (f" +/- {x.imag:.2f}j" if x.imag else "")
                                 for x in other[:3]) for _, other in cases.values())
    print(f"| slowest others | {cells} |")


def feedforward_323():
    """3.2.3 with the exact Omega_d, Omega_d' against the shortcut Omega_d = Omega_d' = 0."""
    runs = {ff: run("thesis/3.2.3", {"attitude.feedforward": ff}) for ff in ("exact", "zero")}
    coarse = cl.simulate(cl.variant(cl.load_scenario("thesis/3.2.3"),
                                    {"attitude.feedforward": "zero",
                                     "simulation.t_final": T_FINAL}))   # its own RK8 at 10 ms
    print("3.2.3, 60 s, RK8 2 ms: peak-to-peak of f_i - f_i^d (N) per window; decay rates "
          "(1/s; negative grows) of its ring and of its smooth part, fitted from 5 s")
    print("| feed-forward | agent | axis | " + " | ".join(f"{a}-{b} s" for a, b in WINDOWS_323)
          + " | ring: decay (1/s), frequency | smooth part: decay (1/s) |")
    print("|---|---|---|" + "---|" * (len(WINDOWS_323) + 2))
    for label, r in (("exact", runs["exact"]), ("shortcut", runs["zero"]),
                     ("shortcut, RK8 10 ms", coarse)):
        P = windowed(r, WINDOWS_323, ptp)
        for i in range(P.shape[0]):
            for c in range(3):
                if label.endswith("10 ms") and c != 0:
                    continue
                ring, smooth = fits(r, i, c, RING_END.get((label, AXES[c])))
                print(f"| {label} | {i + 1} | {AXES[c]} | "
                      + " | ".join(f"{x:.2g}" for x in P[i, c]) + f" | {ring} | {smooth} |")
    y, t = runs["exact"].states[-1], runs["exact"].t[-1]
    sc = cl.variant(cl.load_scenario("thesis/3.2.3"), STEP)
    found = {ff: modes(cl.variant(sc, {"attitude.feedforward": ff}), y, t)
             for ff in ("exact", "zero")}
    mode_table("3.2.3: eigenvalues (1/s) of the linearization at the converged state (t = 60 s)",
               found)
    return runs, coarse, found


def pd_length_322():
    """3.2.2 with the length L of (2.16) changed."""
    runs = {L: run("thesis/3.2.2", {"attitude.length": L}) for L in LENGTHS}
    print("\n3.2.2, 60 s, RK8 2 ms: max |f_i - f_i^d| (N) per window (agent 1 / agent 2 where "
          "they differ in two digits); decay rates (1/s) from 5 s of the ring and of the smooth "
          "part")
    print("| L (m) | axis | " + " | ".join(f"{a}-{b} s" for a, b in WINDOWS_322)
          + " | ring: decay (1/s), frequency | smooth part: decay (1/s) |")
    print("|---|---|" + "---|" * (len(WINDOWS_322) + 2))
    for L, r in runs.items():
        M = windowed(r, WINDOWS_322, maxabs)
        for c in range(3):
            cells = [f"{a:.2g}" if f"{a:.2g}" == f"{b:.2g}" else f"{a:.2g} / {b:.2g}"
                     for a, b in zip(M[0, c], M[1, c])]
            ring, smooth = fits(r, 0, c)
            print(f"| {L} | {AXES[c]} | " + " | ".join(cells) + f" | {ring} | {smooth} |")
    y, t = runs[0.1].states[-1], runs[0.1].t[-1]
    sc = cl.variant(cl.load_scenario("thesis/3.2.2"), STEP)
    found = {L: modes(cl.variant(sc, {"attitude.length": L}), y, t) for L in LENGTHS}
    mode_table("3.2.2: eigenvalues (1/s) of the linearization at the converged state (t = 60 s "
               "of the L = 0.1 m run)", {f"L = {L}": m for L, m in found.items()})
    return runs, found


def _panel(ax, t, x, style, **kw):
    mids, amp = envelope(t, x)
    ax.semilogy(mids, 2 * amp, style, ms=3, mfc="none", **kw)
    return mids, 2 * amp


def _slope(ax, mids, amp, t0, t1, rate, label=None):
    """exp(rate (t - t0)) through the curve at t0, dashed, from t0 to t1."""
    y0 = amp[np.argmin(abs(mids - t0))]
    t = np.array([t0, t1])
    ax.semilogy(t, 3 * y0 * np.exp(rate * (t - t0)), "k--", lw=0.9, label=label)


def figures(runs_323, coarse, modes_323, runs_322, modes_322, folder="docs/img"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    styles = {"exact": ("C0", "exact Omega_d, Omega_d'"), "zero": ("C3", "Omega_d = Omega_d' = 0")}
    # the eigenvalue that sets each decay (docs/thesis-notes.md): (variant, axis) -> (rate, t0, t1)
    zero_slow = modes_323["zero"][1][0].real      # the shortcut's slow attitude mode, 0.36 Hz
    sets = {("exact", 0): (modes_323["exact"][0]["x", "team"].real, 3, 12),
            ("exact", 2): (modes_323["exact"][0]["z", "team"].real, 3, 12),
            ("zero", 0): (modes_323["zero"][0]["x", "team"].real, 10, 60),
            ("zero", 1): (modes_323["zero"][0]["y", "squeeze"].real, 10, 60),
            ("zero", 2): (zero_slow, 5, 15)}
    for c, ax in enumerate(axes):
        for ff, r in runs_323.items():
            color, label = styles[ff]
            for i, mark in ((0, "-"), (1, "o")):
                mids, amp = _panel(ax, r.t, r["f_error"][:, i, c], mark, color=color,
                                   label=f"{label}, agent {i + 1}" if c == 1 else None)
            if (ff, c) in sets:
                rate, t0, t1 = sets[ff, c]
                _slope(ax, mids, amp, t0, t1, rate,
                       label="Re lambda of the mode (x 3)" if c == 1 and ff == "zero" else None)
        if c == 0:
            _panel(ax, coarse.t, coarse["f_error"][:, 0, 0], ":", color="0.3",
                   label="Omega_d = 0 at the scenario's RK8 10 ms (numerical damping 0.035 1/s)")
            ax.legend(fontsize=7, loc="center right")
        ax.set_ylabel(f"p-p of f_{AXES[c]} - f_{AXES[c]}^d (N)")
        ax.set_ylim(1e-11, 50)
        ax.grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=7, loc="center right")
    _finish(fig, axes, "time (s); peak-to-peak in 1-s windows, RK8 at 2 ms",
            "3.2.3: contact-force ring, exact feed-forward against the shortcut",
            f"{folder}/spring-modes-3.2.3.png")

    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    for c, ax in enumerate(axes):
        for k, (L, r) in enumerate(runs_322.items()):
            for i, mark in ((0, "-"), (1, "o")):
                e = np.abs(r["f_error"][:, i, c])
                mids = np.arange(0.5, r.t[-1], 1.0)
                peak = [e[(r.t >= m - 0.5) & (r.t < m + 0.5)].max() for m in mids]
                ax.semilogy(mids, peak, mark, color=f"C{k}", ms=2.5, mfc="none",
                            label=f"L = {L} m" if (c == 0 and i == 0) else None)
            if c == 0 and L >= 0.2:   # the x team mode sets the x decay
                _slope(ax, mids, np.array(peak), 10, 60 if L > 0.2 else 30,
                       modes_322[L][0]["x", "team"].real,
                       label="Re lambda, x team mode (x 3)" if L == 1.0 else None)
            if c == 1 and L == 1.0:   # the PD loop's slow real pole sets the y decay
                _slope(ax, mids, np.array(peak), 10, 60, modes_322[L][1][0].real,
                       label="slowest real pole of the PD loop (x 3)")
        ax.set_ylabel(f"max |f_{AXES[c]} - f_{AXES[c]}^d| (N)")
        ax.set_ylim(1e-11, 20)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, ncol=3, loc="lower left")
    axes[1].legend(fontsize=7, loc="lower left")
    _finish(fig, axes, "time (s); 1-s windows, agent 1 lines, agent 2 circles, RK8 at 2 ms",
            "3.2.2: contact-force errors against the length L of (2.16)",
            f"{folder}/spring-modes-3.2.2-length.png")


def _finish(fig, axes, xlabel, title, path):
    import matplotlib.pyplot as plt

    axes[-1].set_xlabel(xlabel)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    runs_323, coarse, modes_323 = feedforward_323()
    runs_322, modes_322 = pd_length_322()
    if "--no-figures" not in sys.argv:
        figures(runs_323, coarse, modes_323, runs_322, modes_322)
