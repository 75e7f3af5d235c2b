"""PD Euler-angle attitude law (2.16)-(2.17)."""

from __future__ import annotations

from numba import njit

#: ``form`` values of :func:`pd_torque`.
PD_CORRECTED, PD_PRINTED = 0, 1


@njit(cache=True, error_model="numpy")
def _axis(form, j, gyro, Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L):
    e = Phi_des[j] - Phi[j]
    e_dot = Phi_des_dot[j] - Phi_dot[j]
    w = Phi_dot[j] - Phi_des_dot[j] if form == PD_CORRECTED else Phi_dot[j]
    return J[j] / L * (-K[j] * w - gyro + Kp[j] * e + Kd[j] * e_dot)


@njit(cache=True, error_model="numpy")
def pd_torque(form, Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L):
    """Attitude torques (tau_phi, tau_theta, tau_psi) of the PD law (2.16), errors (2.17).

    Row j: ``I_j / L (-K_j w_j - gyro_j + Kp_j e_j + Kd_j e_j')`` with e = Phi_des - Phi.
    As printed (``PD_PRINTED``) the K term damps the rate itself, w = Phi'; the thesis's
    behaviour needs it on the rate error, w = Phi' - Phi_des' (``PD_CORRECTED``, DESIGN.md
    section 6). The gyroscopic terms are those of (2.14), third row over Iz. Returns a tuple.
    """
    Ix, Iy, Iz = J[0], J[1], J[2]
    gyro = ((Iy - Iz) / Ix * Phi_dot[1] * Phi_dot[2], (Iz - Ix) / Iy * Phi_dot[0] * Phi_dot[2],
            (Ix - Iy) / Iz * Phi_dot[0] * Phi_dot[1])
    return (_axis(form, 0, gyro[0], Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L),
            _axis(form, 1, gyro[1], Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L),
            _axis(form, 2, gyro[2], Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L))
