"""Models and maps checked against finite differences and their own inverses."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cooplift import geometry as geo
from cooplift.control.allocation import attitude_rates, force_to_attitude
from cooplift.models import contact

rng = np.random.default_rng(0)


def test_euler_rotation_roundtrip_and_orthonormality():
    for _ in range(50):
        Phi = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        R = geo.euler_to_R(Phi)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-14) and np.isclose(np.linalg.det(R), 1)
        assert np.allclose(geo.R_to_euler(R), Phi, atol=1e-12)
        # (2.11) is Rz(psi) Ry(theta) Rx(phi)
        c, s = np.cos, np.sin
        Rx = np.array([[1, 0, 0], [0, c(Phi[0]), -s(Phi[0])], [0, s(Phi[0]), c(Phi[0])]])
        Ry = np.array([[c(Phi[1]), 0, s(Phi[1])], [0, 1, 0], [-s(Phi[1]), 0, c(Phi[1])]])
        Rz = np.array([[c(Phi[2]), -s(Phi[2]), 0], [s(Phi[2]), c(Phi[2]), 0], [0, 0, 1]])
        assert np.allclose(R, Rz @ Ry @ Rx, atol=1e-14)


def _wxyz(rot):
    """scipy's quaternion (scalar last, x y z w) scalar first, as ours (w x y z)."""
    return np.roll(rot.as_quat(), 1)


def test_rotations_and_quaternions_agree_with_scipy():
    rots, others = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    for rot, other in zip(rots, others):
        R, q, p = rot.as_matrix(), _wxyz(rot), _wxyz(other)
        assert np.allclose(geo.quat_to_R(q), R, atol=1e-14)
        Phi = rot.as_euler("ZYX")[::-1]   # intrinsic Z-Y-X: Rz(psi) Ry(theta) Rx(phi) (2.11)
        assert np.allclose(geo.euler_to_R(Phi), R, atol=1e-14)
        assert np.allclose(geo.R_to_euler(R), Phi, atol=1e-12)
        assert np.allclose(geo.qmul(p, q), _wxyz(other * rot), atol=1e-15)   # sign too
        # (5.3)-(5.4): an inertial angular velocity rotates on the left, q(t) = exp(t omega) q
        omega, h = rng.normal(size=3), 1e-6
        dq = (_wxyz(Rotation.from_rotvec(h * omega) * rot)
              - _wxyz(Rotation.from_rotvec(-h * omega) * rot)) / (2 * h)
        assert np.allclose(geo.quat_rate(q, omega), dq, atol=1e-9)


def test_hat_vee_and_attitude_error():
    w, v = rng.normal(size=3), rng.normal(size=3)
    assert np.allclose(geo.hat(w) @ v, np.cross(w, v)) and np.allclose(geo.vee(geo.hat(w)), w)
    R, Rd = geo.euler_to_R(rng.normal(size=3)), geo.euler_to_R(rng.normal(size=3))
    assert np.isclose(geo.psi_thesis(R, Rd), 0.5 * np.linalg.norm(R - Rd) ** 2)
    assert np.isclose(geo.psi_thesis(R, Rd), 2 * geo.psi_lee(R, Rd))


@pytest.mark.parametrize("p", [1.0, 3.0, 2.5])
def test_contact_force_is_the_gradient_and_stiffness_the_hessian(p):
    b, h = 1234.0, 1e-6
    for _ in range(20):
        z = rng.normal(scale=0.01, size=3)
        f = np.array(contact.force(0, b, p, z))
        K = np.array(contact.stiffness(0, b, p, z))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h * np.linalg.norm(z)
            dP = (contact.potential(0, b, p, z + e) - contact.potential(0, b, p, z - e)) / (2 * e[j])
            assert dP == pytest.approx(f[j], rel=1e-6, abs=1e-9 * b)
            fp = np.array(contact.force(0, b, p, z + e))
            fm = np.array(contact.force(0, b, p, z - e))
            assert np.allclose((fp - fm) / (2 * e[j]), K[:, j], rtol=1e-6, atol=1e-6 * b)
        zd = np.array(contact.deformation(0, b, p, f))
        assert np.allclose(zd, z, rtol=1e-10, atol=1e-15)


def test_force_to_attitude_realizes_the_force_and_its_rates_match_finite_differences():
    for _ in range(50):
        F = rng.normal(size=3) * [3, 3, 1] + [0, 0, 15]
        F_dot = rng.normal(size=3) * 10
        psi = rng.uniform(-np.pi, np.pi)
        cs = (np.cos(psi), np.sin(psi))
        T, phi, theta, ok = force_to_attitude(F, *cs)
        assert ok
        R = geo.euler_to_R(np.array([phi, theta, psi]))
        assert np.allclose(T * R[:, 2], F, atol=1e-12)           # (3.5)
        h = 1e-6
        _, pp, tp, _ = force_to_attitude(F + h * F_dot, *cs)
        _, pm, tm, _ = force_to_attitude(F - h * F_dot, *cs)
        dphi, dtheta = attitude_rates(F, F_dot, *cs)
        assert dphi == pytest.approx((pp - pm) / (2 * h), rel=1e-6, abs=1e-8)
        assert dtheta == pytest.approx((tp - tm) / (2 * h), rel=1e-6, abs=1e-8)


def test_non_positive_vertical_force_is_flagged_not_flipped():
    assert not force_to_attitude(np.array([1.0, 0.0, -2.0]), 1.0, 0.0)[3]
    assert not force_to_attitude(np.array([1.0, 0.0, 0.0]), 1.0, 0.0)[3]


# ----------------------------------------------------------------- (2.14), its third row

def _eulers_equations(w, tau, J):
    """Body angular acceleration from the rigid-body Euler equations J w' + w x J w = tau."""
    Jm = np.diag(J)
    return np.linalg.solve(Jm, tau - np.cross(w, Jm @ w))


def _printed_row_3(Phi_dot, tau, J):
    """The third row of (2.14) as the thesis prints it: theta' psi' and 1/Ix."""
    return (J[0] - J[1]) / J[2] * Phi_dot[1] * Phi_dot[2] + tau[2] / J[0]


def _samples(n=200):
    """Rates up to a few rad/s, torques, and a quadcopter's inertias (~1e-2 kg m^2), distinct
    (Iy at least 1.2 Ix, so that (Ix - Iy) phi' theta' is not lost) and Iz < Ix + Iy."""
    for _ in range(n):
        Ix = rng.uniform(0.004, 0.02)
        Iy = Ix * rng.uniform(1.2, 2.0)
        yield (rng.uniform(-4, 4, 3), rng.uniform(-0.2, 0.2, 3),
               np.array([Ix, Iy, (Ix + Iy) * rng.uniform(0.6, 0.95)]))


def test_euler_attitude_row_3_is_eulers_equation_not_the_printed_form():
    """(2.14) is the near-hover model of its reference [30]: the Euler equations of the body
    rates, with the Euler-angle rates standing for them (w = Phi'). Each row equals them to
    rounding; the printed third row (theta' psi', 1/Ix) is off by 1e4 times the tolerance on
    every sample, and typically by tens of percent."""
    from cooplift.models.quadrotor import euler_attitude_acceleration

    off = []
    for Phi_dot, tau, J in _samples():
        got = np.array(euler_attitude_acceleration(Phi_dot, tau, J))
        want = _eulers_equations(Phi_dot, tau, J)
        scale = np.abs(tau / J) + np.abs(Phi_dot) ** 2   # the size of the terms summed
        assert np.all(np.abs(got - want) <= 1e-10 * scale), (got, want)
        off.append(abs(_printed_row_3(Phi_dot, tau, J) - got[2]) / scale[2])
    assert min(off) > 1e-6 and np.median(off) > 0.1


def _W(Phi):
    """Body rates of ZYX Euler-angle rates, w = W(Phi) Phi' (R = Rz Ry Rx, (2.11))."""
    sf, cf, st, ct = np.sin(Phi[0]), np.cos(Phi[0]), np.sin(Phi[1]), np.cos(Phi[1])
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def _W_dot(Phi, Phi_dot):
    """d/dt W(Phi(t)), differentiated by hand from _W."""
    sf, cf, st, ct = np.sin(Phi[0]), np.cos(Phi[0]), np.sin(Phi[1]), np.cos(Phi[1])
    f1, t1 = Phi_dot[0], Phi_dot[1]
    return np.array([[0.0, 0.0, -ct * t1],
                     [0.0, -sf * f1, cf * ct * f1 - sf * st * t1],
                     [0.0, -cf * f1, -sf * ct * f1 - cf * st * t1]])


def _zyx_acceleration(Phi, Phi_dot, tau, J):
    """The exact ZYX Euler-angle accelerations of a rigid body: w = W Phi', so
    Phi'' = W^-1 (w' - W' Phi') with w' from the Euler equations."""
    w = _W(Phi) @ Phi_dot
    return np.linalg.solve(_W(Phi), _eulers_equations(w, tau, J) - _W_dot(Phi, Phi_dot) @ Phi_dot)


def test_the_exact_zyx_dynamics_at_hover_agree_with_the_corrected_row_3():
    """An independent check through the kinematics: W(Phi) against finite differences of the
    rotation (2.11) and W' against finite differences of W; then, at hover (Phi = 0, where W
    is the identity), the exact dynamics respond to torque as (2.14) does (tau_psi / Iz), and
    their third row depends on the rates through phi' theta' alone: it is the corrected row
    plus the kinematic term phi' theta' of W'. The printed row (theta' psi', 1/Ix) is not."""
    from cooplift.models.quadrotor import euler_attitude_acceleration

    h = 1e-6
    for Phi_dot, tau, J in _samples(50):
        Phi = rng.uniform([-3, -1.4, -3], [3, 1.4, 3])
        R = geo.euler_to_R(Phi)
        R_dot = (geo.euler_to_R(Phi + h * Phi_dot) - geo.euler_to_R(Phi - h * Phi_dot)) / (2 * h)
        assert np.allclose(geo.vee(R.T @ R_dot), _W(Phi) @ Phi_dot, atol=1e-8)
        W_dot = (_W(Phi + h * Phi_dot) - _W(Phi - h * Phi_dot)) / (2 * h)
        assert np.allclose(W_dot, _W_dot(Phi, Phi_dot), atol=1e-8)

        zero = np.zeros(3)
        torque_only = _zyx_acceleration(zero, zero, tau, J)
        assert np.allclose(torque_only, euler_attitude_acceleration(zero, tau, J),
                           rtol=1e-12, atol=0)
        assert abs(_printed_row_3(zero, tau, J) - torque_only[2]) > 1e-3 * abs(torque_only[2])

        exact = _zyx_acceleration(zero, Phi_dot, tau, J)
        model = np.array(euler_attitude_acceleration(Phi_dot, tau, J))
        kinematic = np.array([Phi_dot[1] * Phi_dot[2], -Phi_dot[0] * Phi_dot[2],
                              Phi_dot[0] * Phi_dot[1]])   # -W'(0, Phi') Phi'
        scale = np.abs(tau / J) + np.abs(Phi_dot) ** 2
        assert np.all(np.abs(exact - (model + kinematic)) <= 1e-10 * scale)
        no_roll_rate = np.array([0.0, Phi_dot[1], Phi_dot[2]])   # phi' = 0: no phi' theta'
        assert _zyx_acceleration(zero, no_roll_rate, zero, J)[2] == pytest.approx(0, abs=1e-14)
        assert euler_attitude_acceleration(no_roll_rate, zero, J)[2] == 0
        assert abs(_printed_row_3(no_roll_rate, zero, J)) > 0.05 * abs(Phi_dot[1] * Phi_dot[2])


def test_the_pd_law_subtracts_the_gyroscopic_terms_of_the_model():
    """(2.16) subtracts, inside I_j / L (...), the gyroscopic terms of (2.14) row by row, the
    third (phi' theta' over Iz) included, so that under it
    Phi'' = (-K w + Kp e + Kd e') / L + (1 - 1/L) g, g the gyroscopic terms of the Euler
    equations: each axis decoupled at L = 1. A model and a law that disagreed on row 3 would
    break this identity."""
    from cooplift.control.attitude import PD_CORRECTED, pd_torque
    from cooplift.models.quadrotor import euler_attitude_acceleration

    for k, (Phi_dot, _, J) in enumerate(_samples(50)):
        Phi, Phi_des = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
        Phi_des_dot = rng.uniform(-1, 1, 3)
        K, Kp, Kd = rng.uniform(1, 5, 3), rng.uniform(5, 50, 3), rng.uniform(1, 10, 3)
        L = 1.0 if k % 2 else rng.uniform(0.1, 1.0)
        tau = pd_torque(PD_CORRECTED, Phi, Phi_dot, Phi_des, Phi_des_dot, J, K, Kp, Kd, L)
        got = np.array(euler_attitude_acceleration(Phi_dot, np.array(tau), J))
        gyro = _eulers_equations(Phi_dot, np.zeros(3), J)
        terms = np.array([-K * (Phi_dot - Phi_des_dot), Kp * (Phi_des - Phi),
                          Kd * (Phi_des_dot - Phi_dot)]) / L
        want = terms.sum(axis=0) + (1 - 1 / L) * gyro
        scale = np.abs(terms).sum(axis=0) + np.abs(gyro) / L
        assert np.all(np.abs(got - want) <= 1e-10 * scale), (L, got, want)
