"""Rotor layouts, the allocation matrix and the mixer of a multirotor, built once in numpy
(the rotor model, models/rotors.py, is compiled; the scenario schema checks a vehicle set with
these without importing it). Body frame: z along the rotor axes, rotor i at arm r_i from the
centre of mass, drag-torque direction s_i = +1 or -1 about +z."""

from __future__ import annotations

import numpy as np


def x_layout(arm):
    """Arms (4, 3) and directions (4,) of an X quad with arm length ``arm`` (m): rotors at
    +-45 deg from the body x axis, numbered front-left, front-right... as RotorPy's Crazyflie
    (r1 = d (1, 1, 0)/sqrt 2, then clockwise seen from above), directions +1, -1, +1, -1."""
    c = arm / np.sqrt(2.0)
    arms = np.array([[c, c, 0.0], [c, -c, 0.0], [-c, -c, 0.0], [-c, c, 0.0]])
    return arms, np.array([1.0, -1.0, 1.0, -1.0])


def plus_layout(arm):
    """Arms (4, 3) and directions (4,) of a + quad: rotors on +x, -y, -x, +y (clockwise from
    the front, as :func:`x_layout`), directions +1, -1, +1, -1."""
    arms = arm * np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return arms, np.array([1.0, -1.0, 1.0, -1.0])


def allocation(arms, directions, k_eta, k_m):
    """The allocation matrix A (4, n): rotor thrusts -> collective thrust and body moments.

    Column i is (1, r_y,i, -r_x,i, s_i k_m / k_eta): the moment of a thrust T_i e3 at r_i is
    r_i x T_i e3 = T_i (r_y, -r_x, 0), and its drag torque s_i k_m omega_i^2 = s_i (k_m/k_eta) T_i.
    """
    arms = np.asarray(arms, dtype=float)
    return np.vstack([np.ones(len(arms)), arms[:, 1], -arms[:, 0],
                      np.asarray(directions, dtype=float) * (k_m / k_eta)])


def mixer_matrix(A):
    """The mixer M (n, 4) = A^+ (the inverse for a quad): A M = I when rank A = 4, so the
    mixer inverts the allocation exactly while no rotor saturates."""
    return np.linalg.pinv(A)
