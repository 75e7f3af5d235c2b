"""Point-mass payload (2.1)-(2.3), (2.7)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def point_mass_acceleration(f_sum, M_c, g, out):
    """Payload acceleration from M_c x_c'' = sum_i f_i - M_c g e3 (2.7)."""
    for j in range(3):
        out[j] = f_sum[j] / M_c
    out[2] -= g


@njit(cache=True, error_model="numpy")
def deformation(x_i, x_c, r_i, out):
    """Deformation z_i = x_i - a_i with the attachment point a_i = x_c + r_i (2.1), (2.3)."""
    for j in range(3):
        out[j] = x_i[j] - x_c[j] - r_i[j]
