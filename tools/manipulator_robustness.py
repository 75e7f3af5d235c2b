"""Print the numbers of docs/robustness.md, "Aerial manipulators (Ch. 6, kinematic level)":
the force-noise table and the link-drop paragraph (tests/test_manipulator_robustness.py asserts
part of them). About 30 s once compiled.

Force noise: robustness/manipulator-noise (6.4.2 with force noise at 200 Hz, seed 0) at four
noise levels; max over t >= 10 s of |v_c - v^d| and |xi| (largest component, over the agents,
as the test asserts), |sum M_hat - M_c|,
|f_i - f_hat_i^d| (true force, max over agents), and max |M_hat_i(end) - noiseless M_hat_i(end)|.

Link drop: robustness/manipulator-link-drop (three manipulators, triangle graph of weight 0.1,
link 1-2 drops at 1 s) against the intact graph and the adaptive law without consensus: the
spread max_i M_hat_i - min_i M_hat_i at 10 s and 20 s, its decay rate (least-squares slope of
log spread over 5-15 s), the graphs' lambda_2, and the run with links 1-2 and 1-3 dropped.
"""

import warnings

import numpy as np

import cooplift as cl
from cooplift.schema import ScenarioWarning

M_C = 0.5
V_D = np.array([0.2, 0.0, 0.0])


def noise_table():
    base = cl.load_scenario("robustness/manipulator-noise")
    ref = cl.simulate(cl.load_scenario("thesis/6.4.2"))["M_hat"][-1]
    print(f"noiseless 6.4.2 final estimates: {ref[0]:.4f}, {ref[1]:.4f} kg")
    print("| force noise (N) | |v_c - v_d| (m/s, component) | |xi| (m/s, component) | |sum M_hat - 0.5| (kg) |"
          " final M_hat vs noiseless (kg) | |f - f_hat^d| (N) |\n|---|---|---|---|---|---|")
    for sigma in (0.01, 0.05, 0.2, 0.5):
        r = cl.simulate(cl.variant(base, {"sensing.force_noise": sigma}))
        assert r.ok, r.meta["status"]["message"]
        late = r.t >= 10.0
        vc = np.abs(r["v_c"][late] - V_D).max()
        xi = np.abs(r["xi"][late]).max()
        est = np.abs(r["M_hat"][late].sum(axis=1) - M_C).max()
        fin = np.abs(r["M_hat"][-1] - ref).max()
        fe = np.linalg.norm((r["f"] - r["f_d"])[late], axis=-1).max()
        print(f"| {sigma:g} | {vc:.4f} | {xi:.4f} | {est:.4f} | {fin:.4f} | {fe:.3f} |")


def _spread(r):
    return np.ptp(r["M_hat"], axis=1)


def _rate(r, t0=5.0, t1=15.0):
    k = (r.t >= t0) & (r.t <= t1)
    return -np.polyfit(r.t[k], np.log(_spread(r)[k]), 1)[0]


def link_drop():
    sc = cl.load_scenario("robustness/manipulator-link-drop")
    print(f"\nlink drop 1-2 at 1 s: warnings {cl.schema.warnings_of(sc)}")
    runs = {"drop": cl.simulate(sc), "intact": cl.simulate(cl.variant(sc, {"faults": []})),
            "no consensus": cl.simulate(cl.variant(sc, {"faults": [],
                                                        "control.law": "adaptive"}))}
    for name, r in runs.items():
        k10 = np.searchsorted(r.t, 10.0)
        M = r["M_hat"][-1]
        line = (f"   {name}: spread at 10 s {_spread(r)[k10]:.2g} kg, at {r.t[-1]:g} s"
                f" {_spread(r)[-1]:.2g} kg, max |M_hat_i - M_c/3| at the end"
                f" {np.abs(M - M_C / 3).max():.3g} kg, final [{', '.join(f'{m:.3f}' for m in M)}]")
        if name != "no consensus":
            line += f", decay of the spread 5-15 s {_rate(r):.2f} 1/s"
        print(line)
    w = 0.1   # lambda_2 of the triangle (3 w) and of the path 1-3-2 (w)
    print(f"   lambda_2: triangle {3 * w:.2f}, path {w:.2f} (ratio 3); decay ratio"
          f" {_rate(runs['intact']) / _rate(runs['drop']):.2f}")
    two = cl.variant(sc, {"faults": [{"kind": "link_drop", "time": 1.0, "link": [1, 2]},
                                     {"kind": "link_drop", "time": 1.0, "link": [1, 3]}]})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        r = cl.simulate(two)
    M = r["M_hat"][-1]
    print(f"links 1-2 and 1-3 drop: warned {[str(c.message) for c in caught]};"
          f" final M_hat [{', '.join(f'{m:.4f}' for m in M)}] kg, sum {M.sum():.6f} kg")


if __name__ == "__main__":
    import sys

    if "--links" not in sys.argv:
        noise_table()
    if "--noise" not in sys.argv:
        link_drop()
