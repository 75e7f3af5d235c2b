"""Print the measurements of docs/geometric.md, with the functions of tests/test_geometric.py
(the synthetic force, its desired attitude, the closed-loop agent, the rigid body): the finite-
difference checks of Rd', Rd'', Omega_d, Omega_d' at the 61 points, the printed first columns
of (2.46)/(2.50) against them, the extremes of the synthetic case, the F', F'' check along the
closed loop, and the rigid-body tracking table. About 20 s.

    python tools/geometric_numbers.py
"""

import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import test_geometric as T  # noqa: E402

G, rel = T.G, T.rel


def finite_differences():
    err = {k: [] for k in ("Rd'", "Rd''", "Omega_d", "Omega_d'", "printed (2.46)", "printed (2.50)")}
    for t in T.TS:
        F, F1, F2 = T.synthetic_force(t)
        b1 = G.heading(t, T.OMEGA_B1)
        b3 = G.unit_vector_derivatives(F, F1, F2)
        _, beta1, beta2 = G.beta_derivatives(*b3, *b1)
        Rd, Rd1, Rd2, _ = T.attitude(t)
        fd1 = (T.attitude(t + T.H1)[0] - T.attitude(t - T.H1)[0]) / (2 * T.H1)
        fd2 = (T.attitude(t + T.H2)[0] - 2 * Rd + T.attitude(t - T.H2)[0]) / T.H2**2
        Om, Om1 = G.desired_rates(Rd, Rd1, Rd2)
        fd_Om1 = (G.desired_rates(*T.attitude(t + T.H1)[:3])[0]
                  - G.desired_rates(*T.attitude(t - T.H1)[:3])[0]) / (2 * T.H1)
        for k, v in (("Rd'", rel(Rd1, fd1)), ("Rd''", rel(Rd2, fd2)),
                     ("Omega_d", rel(Om, T.vee(Rd.T @ fd1))), ("Omega_d'", rel(Om1, fd_Om1)),
                     ("printed (2.46)", rel(beta1, fd1[:, 0])),
                     ("printed (2.50)", rel(beta2, fd2[:, 0]))):
            err[k].append(v)
    print("max relative error over the 61 points:")
    for k in ("Rd'", "Rd''", "Omega_d", "Omega_d'"):
        print(f"  {k}: {max(err[k]):.2g}")
    printed = np.array(err["printed (2.46)"] + err["printed (2.50)"])
    print(f"  printed first columns: {printed.min():.2g} to {printed.max():.2g}, median "
          f"{np.median(printed):.3g}")


def extremes():
    """Tilt, |Omega_d|, |Omega_d'| and the smallest |beta| on a 1 ms grid of [0, 6] s."""
    tilt, om, om1, beta = [], [], [], []
    for t in np.linspace(0.0, 6.0, 6001):
        F, F1, F2 = T.synthetic_force(t)
        beta.append(np.linalg.norm(G.beta_derivatives(*G.unit_vector_derivatives(F, F1, F2),
                                                      *G.heading(t, T.OMEGA_B1))[0]))
        Rd, Rd1, Rd2, _ = T.attitude(t)
        Om, Om1 = G.desired_rates(Rd, Rd1, Rd2)
        tilt.append(np.degrees(np.arccos(Rd[2, 2])))
        om.append(np.linalg.norm(Om))
        om1.append(np.linalg.norm(Om1))
    print(f"1 ms grid: tilt up to {max(tilt):.0f} deg, |beta| down to {min(beta):.3f} "
          f"({np.degrees(np.arcsin(min(beta))):.1f} deg), |Omega_d| up to {max(om):.0f} rad/s, "
          f"|Omega_d'| up to {max(om1):.0f} rad/s^2")


def closed_loop():
    for mode in (0, 1):
        def rhs(t, y, mode=mode):
            c = T.agent_chain(t, y, mode)
            R, Omega = y[6:15].reshape(3, 3), y[15:18]
            Omega_dot = np.linalg.solve(T.J, c["M"] - np.cross(Omega, T.J @ Omega))
            return np.concatenate((y[3:6], c["x_ddot"], (R @ T.hat(Omega)).ravel(), Omega_dot))

        R0 = Rotation.from_rotvec([0.4, -0.3, 0.2]).as_matrix()
        y0 = np.concatenate((T.anchor(0.0)[0] + [0.0, 0.01, 0.03], [1.0, 0.0, 0.0], R0.ravel(),
                             [0.5, -0.2, 0.1]))
        sol = solve_ivp(rhs, (0.0, 2.0), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                        dense_output=True)
        h, e1, e2 = 1e-4, 0.0, 0.0
        for t in np.linspace(0.1, 1.9, 10):
            c, cp, cm = (T.agent_chain(s, sol.sol(s), mode) for s in (t, t + h, t - h))
            e1 = max(e1, rel(c["F_dot"], (cp["F"] - cm["F"]) / (2 * h)))
            e2 = max(e2, rel(c["F_ddot"], (cp["F_dot"] - cm["F_dot"]) / (2 * h)))
        print(f"closed loop, thrust mode {mode}: F' {e1:.2g}, F'' {e2:.2g}")


def rigid_body():
    Jinv = np.linalg.inv(T.J)

    def rhs(t, y):
        R, Omega = y[:9].reshape(3, 3), y[9:]
        Rd, Rd1, Rd2, _ = T.attitude(t)
        M = G.geometric_moment(R, Omega, Rd, *G.desired_rates(Rd, Rd1, Rd2), T.J, T.K_R,
                               T.K_OMEGA, T.EPS)
        return np.concatenate(((R @ T.hat(Omega)).ravel(), Jinv @ (M - np.cross(Omega, T.J @ Omega))))

    axis = np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)
    ts = np.arange(0.0, 12.0 + 1e-9, 0.001)
    print("| initial error | Psi(0) | Psi < 1e-2 from | Psi < 1e-6 from | Psi(12 s) |")
    for deg in (90, 170, 179):
        R0 = T.attitude(0.0)[0] @ Rotation.from_rotvec(np.radians(deg) * axis).as_matrix()
        sol = solve_ivp(rhs, (0.0, 12.0), np.concatenate((R0.ravel(), np.zeros(3))),
                        method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True)
        psi = np.array([T.psi_thesis(sol.sol(t)[:9].reshape(3, 3), T.attitude(t)[0]) for t in ts])
        def last(band, psi=psi):   # the last time above
            return ts[np.nonzero(psi > band)[0][-1]]
        print(f"| {deg} deg | {psi[0]:.2f} | {last(1e-2):.2f} s | {last(1e-6):.2f} s "
              f"| {psi[-1]:.0e} |")


if __name__ == "__main__":
    finite_differences()
    extremes()
    closed_loop()
    rigid_body()
