"""Print the measured column of the table "Checks (tests/test_thesis_ch6.py)" of
docs/manipulator.md, section 9: the tests assert tolerances, this prints what they measure,
with the test module's own numpy reference rhs (no code shared with the hot path). The
scipy DOP853 runs over 6 s take about a minute.
"""

import pathlib
import sys

import numpy as np
from scipy.integrate import solve_ivp

import cooplift as cl
from cooplift import integrate
from cooplift.assembly import build

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
import test_thesis_ch6 as t6

runs = {n: cl.simulate(cl.load_scenario(f"thesis/{n}")) for n in ("6.4.2", "6.4.3")}
for name, r in runs.items():
    sc = cl.load_scenario(f"thesis/{name}")
    p, y0 = build(sc)
    ref = t6._reference_rhs(sc)
    rng = np.random.default_rng(6)   # the states of test_compiled_rhs_matches_...
    rel = 0.0
    for _ in range(20):
        y = y0 + rng.normal(scale=0.05, size=y0.size)
        t = rng.uniform(0.0, 6.0)
        got, want = integrate.rhs(t, y, p), ref(t, y)
        rel = max(rel, np.abs(got - want).max() / np.abs(want).max())
    k = r.t <= 6.0 + 1e-9
    sol = solve_ivp(ref, (0.0, 6.0), r.states[0], method="DOP853", t_eval=r.t[k],
                    rtol=1e-11, atol=1e-13)
    coarse = cl.simulate(cl.variant(sc, {"simulation.dt": 0.005}))
    dev2 = np.abs(r.states[k] - sol.y.T).max()
    dev5 = np.abs(coarse.states[k] - sol.y.T).max()
    v_d = np.array({"6.4.2": [0.2, 0.0, 0.0], "6.4.3": [0.0, 2.0, 0.0]}[name])
    f = r["f"][-1]
    print(f"{name}: compiled vs numpy rhs {rel:.1e} (rel. to the largest entry); RK4 against"
          f" DOP853 over 0-6 s: 2 ms {dev2:.1e}, 5 ms {dev5:.1e}; at the end"
          f" |sum M_hat - 0.5| {abs(r['M_hat'][-1].sum() - 0.5):.1e} kg,"
          f" |sum f_z - 4.905| {abs(f[:, 2].sum() - 0.5 * t6.G):.1e} N,"
          f" max |f_x| {np.abs(f[:, 0]).max():.1e} N, ||f_y| - 2| {np.abs(np.abs(f[:, 1]) - 2).max():.1e} N,"
          f" velocities against v^d {max(np.abs(r['v'][-1] - v_d).max(), np.abs(r['v_c'][-1] - v_d).max()):.1e} m/s")
W = runs["6.4.2"]["V"] + runs["6.4.2"]["V2"]
print(f"6.4.2: largest increase of W between samples {np.diff(W).max() / W[0]:.1e} W(0)")
