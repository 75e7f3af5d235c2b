"""Thesis 3.2.2: known payload, PD attitude loop. Claims asserted with their own tolerances (the
scenario's own claims: test_claims.py)."""

import numpy as np
import pytest

import cooplift as cl
from cooplift import integrate
from cooplift.assembly import build


G = 9.81


def test_thrust_converges_to_its_vertical_part_and_magnitude(thesis_322):
    F = thesis_322["F"][-1]
    assert np.allclose(F[:, 2], (0.75 + 1.5 / 2) * G, atol=1e-3)        # 14.715 N (Fig. 3.3)
    assert np.allclose(thesis_322["thrust"][-1], np.hypot(2.0, 14.715), atol=1e-3)  # 14.85 N


def test_velocities_and_contact_forces_converge(thesis_322):
    assert np.allclose(thesis_322["v"][-1], [5.0, 0.0, 0.0], atol=1e-4)
    assert np.allclose(thesis_322["v_c"][-1], [5.0, 0.0, 0.0], atol=1e-4)
    f = thesis_322["f"][-1]
    assert np.allclose(f[0], [0.0, 2.0, 1.5 * G / 2], atol=1e-3)
    assert np.allclose(f[1], [0.0, -2.0, 1.5 * G / 2], atol=1e-3)


def test_roll_and_pitch_track_their_desired_values_within_6_s(thesis_322):
    t = thesis_322.t
    err = np.abs(thesis_322["euler_error"][t >= 6.0][:, :, :2])
    assert err.max() < 6e-5  # rad; measured 4.6e-5 (docs/thesis-notes.md, PD attitude law)
    # and the roll settles at the tilt the squeeze force asks for, atan(2 / 14.715)
    assert np.allclose(np.abs(thesis_322["euler"][-1, :, 0]), np.arctan(2 / 14.715), atol=1e-3)


def test_printed_pd_law_fails_and_corrected_one_converges(thesis_322):
    sc = cl.load_scenario("thesis/3.2.2")
    printed = cl.simulate(cl.variant(sc, {"attitude.form": "printed"}))
    assert not printed.ok
    assert printed.meta["status"]["code"] == cl.status.FZ_NONPOSITIVE
    assert printed.meta["status"]["agent"] == 1
    assert printed.meta["status"]["time"] == pytest.approx(0.74, abs=0.015)   # measured 0.740 s
    assert thesis_322.ok and thesis_322.t[-1] == pytest.approx(20.0)


def _max_error(r, a, b):
    """max |f_i - f_i^d| over [a, b) s: array (agent, axis)."""
    return np.abs(r["f_error"][(r.t >= a) & (r.t < b)]).max(axis=0)


def test_pd_length_sets_the_decay_of_the_horizontal_spring_modes():
    """docs/thesis-notes.md, "The length L of (2.16)": 60 s at RK8 2 ms (the scenario's 10 ms
    damps the 41 Hz modes numerically by 0.035 1/s), every agent and axis of f_i - f_i^d
    (tools/spring_modes.py prints the table), and the eigenvalues of the closed loop's
    Jacobian at the converged end state."""
    sc = cl.variant(cl.load_scenario("thesis/3.2.2"),
                    {"simulation.t_final": 60.0, "simulation.dt": 0.002,
                     "simulation.output_dt": 0.002})
    short, long = (cl.simulate(cl.variant(sc, {"attitude.length": L})) for L in (0.1, 1.0))
    assert short.ok and long.ok
    # L = 0.1 m: every component below 1e-3 N from 10 s, 1e-5 N from 40 s
    # (measured 3.6e-4 N (z) in 10-15 s, 5.5e-7 N (y) in 40-60 s)
    assert np.all(_max_error(short, 10, 60) < 1e-3)
    assert np.all(_max_error(short, 40, 60) < 1e-5)
    # L = 1.0 m, x (both agents): 0.74 N in 10-15 s, 0.66 N in 15-20 s, 0.36 N in 40-60 s
    x = np.array([_max_error(long, a, b)[:, 0] for a, b in ((10, 15), (15, 20), (40, 60))])
    assert np.all((x[0] > 0.65) & (x[0] < 0.85) & (x[1] > 0.58) & (x[1] < 0.75))
    assert np.all((x[2] > 0.3) & (x[2] < 0.42))
    assert np.all(x[1] > 1e5 * _max_error(short, 15, 20)[:, 0])     # 2.7e-6 N at 0.1 m
    # y: the PD loop's slow pole at both lengths (1.1e-4 and 1.1e-3 N in 15-20 s); z: small
    assert np.all((_max_error(long, 15, 20)[:, 1] > 5e-4) & (_max_error(long, 15, 20)[:, 1] < 2e-3))
    assert np.all(_max_error(long, 15, 60)[:, 2] < 1e-4)
    # the start-up ring of f_z hardly depends on L (7.7 and 7.8 N in 0-3 s), that of f_x does not
    # stay: at 1.0 m f_x still has 1.1 N in 3-5 s against 0.23 N
    assert np.allclose(_max_error(long, 0, 3)[:, 2], _max_error(short, 0, 3)[:, 2], rtol=0.03)
    assert np.all(_max_error(long, 3, 5)[:, 0] > 4 * _max_error(short, 3, 5)[:, 0])
    # the x ring decays at the eigenvalue of the team mode along x (-0.0241 1/s at 1.0 m)
    y, t = short.states[-1], short.t[-1]
    rate = {}
    for L in (0.1, 1.0):
        p, _ = build(cl.variant(sc, {"attitude.length": L}))
        lam = np.linalg.eigvals(integrate.jacobian(p, y, t))
        spring = lam[lam.imag > 50.0]
        assert spring.size == 6 and np.all(lam.real < 1e-6)
        rate[L] = spring.real.max()
    assert rate[0.1] == pytest.approx(-1.444, rel=0.02)
    assert rate[1.0] == pytest.approx(-0.0241, rel=0.03)
    for i in range(2):
        e = long["f_error"][:, i, 0]
        mids = np.arange(10.5, 60.0, 1.0)
        amp = [np.ptp(e[(long.t >= m - 0.5) & (long.t < m + 0.5)]) for m in mids]
        assert -np.polyfit(mids, np.log(amp), 1)[0] == pytest.approx(-rate[1.0], rel=0.1)
