"""Print the table "Checks" of docs/payload-attitude.md, section "Exact f^d'": the exact f^d'
against central differences of f^d (5.21) along the tumbling synthetic trajectory of
tests/test_payload_attitude.py (times 0, 0.37, 1.1, 2.5 s; q^d = 2 rad about [1, -2, 3],
k_Omega = 1, k_q = 2), at h = 1e-5 and 1e-4, and the relative error of the printed (5.45).
Errors relative to the largest entry, worst over the times; (5.45): the range over the times.
The trajectory, configurations and the reading of (5.45) are the test module's own
(test_setpoint_rate_matches_finite_differences, test_printed_5_45_is_not_the_derivative_...).
"""

import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
import test_payload_attitude as tp


def errors(r, s, h):
    q_d = tp.axis_angle([1, -2, 3], 2.0)
    gains = (tp.M_C, tp.G, 1.0, 2.0)
    fd_err, printed = [], []
    for t in tp.TIMES:
        q, Om, Om1, _, _ = tp.trajectory(t)
        qp, Op, _, _, _ = tp.trajectory(t + h)
        qm, Omm, _, _, _ = tp.trajectory(t - h)
        fd = (tp.force_setpoints(qp, q_d, Op, r, s, *gains)
              - tp.force_setpoints(qm, q_d, Omm, r, s, *gains)) / (2 * h)
        exact = tp.force_setpoint_rates(q, q_d, Om, Om1, r, s, *gains)
        fd_err.append(np.abs(exact - fd).max() / np.abs(fd).max())
        printed.append(np.abs(tp.printed_5_45(q, q_d, Om, Om1, r, s, *gains) - exact).max()
                       / np.abs(exact).max())
    return max(fd_err), min(printed), max(printed)


if __name__ == "__main__":
    print("| configuration | central FD, h = 1e-5 | h = 1e-4 | printed (5.45), relative error |")
    print("|---|---|---|---|")
    for label, r, s in (("5.5.1 (N = 3, squeeze in null space)", tp.R3, tp.S3),
                        ("generic N = 5, non-null squeeze input", tp.R5, tp.S5)):
        e5, lo, hi = errors(r, s, 1e-5)
        e4 = errors(r, s, 1e-4)[0]
        print(f"| {label} | {e5:.1e} | {e4:.1e} | {100 * lo:.0f} % - {100 * hi:.0f} % |")
