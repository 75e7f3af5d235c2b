"""Aerial manipulator model (6.1)-(6.45): Jacobians by finite differences, energy balance,
Newton's law for the centre of mass, and the inertia matrix and dynamics against Pinocchio.

Pinocchio (PyPI ``pin``) is a required test dependency: an independent rigid-body library is the
reference for M(q).
"""

import dataclasses
import re

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from cooplift.geometry import euler_to_R, vee
from cooplift.models import manipulator as am
from cooplift.models._manipulator_generated import inertia_matrix_partials_generated

FD_STEP = 1e-3
# Fourth-order central differences with h = 1e-3: truncation ~h^4/30 ~ 3e-14, rounding ~eps/h ~ 2e-13
# per unit of the differenced quantity.
JACOBIAN_TOL = 1e-10


def random_unit(rng):
    v = rng.normal(size=3)
    return tuple(v / np.linalg.norm(v))


def generic_params(seed=0):
    """Asymmetric parameters (skewed axes, offset joint, unequal links) so no term hides behind a symmetry."""
    rng = np.random.default_rng(seed)
    return am.ManipulatorParams(
        m_b=4.2, I_b=(0.07, 0.09, 0.13), m_links=(0.6, 0.35), l_links=(0.25, 0.18),
        I_links=((3e-3, 4e-3, 2e-3), (1e-3, 1.5e-3, 0.8e-3)),
        joint_axes=(random_unit(rng), random_unit(rng)), p_c1=(0.02, -0.01, -0.05), g=9.81,
    )


PARAM_SETS = {
    "thesis-both-x": am.ManipulatorParams(),
    "thesis-x-then-y": am.ManipulatorParams(joint_axes=am.AXES_X_THEN_Y),
    "generic": generic_params(),
}


def random_q(rng):
    """A configuration away from gimbal lock (|theta| <= 1.2 rad)."""
    return np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1.2, 1.2, 3), rng.uniform(-np.pi, np.pi, 2)])


def directional_derivative(f, q, dq, h=FD_STEP):
    """d/ds f(q + s dq) at s = 0, fourth-order central differences."""
    return (8 * (f(q + h * dq) - f(q - h * dq)) - (f(q + 2 * h * dq) - f(q - 2 * h * dq))) / (12 * h)


def angular_velocity_fd(rotation_of, q, dq, h=FD_STEP):
    """omega with hat(omega) = R' R^T, R' by central differences along dq."""
    R_dot = directional_derivative(rotation_of, q, dq, h)
    return vee(R_dot @ rotation_of(q).T)


@pytest.fixture(params=list(PARAM_SETS), scope="module")
def params(request):
    return PARAM_SETS[request.param].to_array()


# ----------------------------------------------------------------------------- kinematics


def test_euler_rate_maps_match_rotation_rate(params):
    """(6.3)-(6.4): T Phi' is the inertial angular velocity, Q = R^T T the body one."""
    rng = np.random.default_rng(1)
    for _ in range(10):
        Phi, Phi_dot = rng.uniform(-1.2, 1.2, 3), rng.normal(size=3)
        omega = angular_velocity_fd(euler_to_R, Phi, Phi_dot)
        np.testing.assert_allclose(am.euler_rate_matrix(Phi) @ Phi_dot, omega, atol=JACOBIAN_TOL)
        np.testing.assert_allclose(am.body_rate_matrix(Phi), euler_to_R(Phi).T @ am.euler_rate_matrix(Phi),
                                   atol=1e-14)


def test_arm_geometry(params):
    """Links of the stated lengths; at eta = 0 the arm hangs straight down from P_c1 (6.12)."""
    rng = np.random.default_rng(2)
    P_c1 = params[am.IDX_P_C1:am.IDX_P_C1 + 3]
    l_1, l_2 = params[am.IDX_L_1], params[am.IDX_L_2]
    for _ in range(5):
        eta = rng.uniform(-np.pi, np.pi, 2)
        o_2, p_1, p_2, x_b = am.arm_points_body(eta, params)
        np.testing.assert_allclose([np.linalg.norm(o_2 - P_c1), np.linalg.norm(x_b - o_2)], [l_1, l_2], rtol=1e-14)
        np.testing.assert_allclose([p_1, p_2], [(P_c1 + o_2) / 2, (o_2 + x_b) / 2], atol=1e-15)
    q = np.concatenate([[0.3, -0.2, 1.0], [0.2, -0.3, 0.5], [0.0, 0.0]])
    x_ee = am.forward_kinematics(q, params)[0]
    expected = q[:3] + euler_to_R(q[3:6]) @ (P_c1 - (l_1 + l_2) * np.array([0, 0, 1.0]))
    np.testing.assert_allclose(x_ee, expected, atol=1e-15)


def test_ee_jacobian_matches_finite_differences(params):
    """Analytic Jacobian (6.19), (6.24) against central differences of x^I(q) (6.13), column by column."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = random_q(rng)
        fd = np.column_stack([directional_derivative(lambda x: am.forward_kinematics(x, params)[0], q, e)
                              for e in np.eye(8)])
        np.testing.assert_allclose(am.ee_jacobian(q, params), fd, atol=JACOBIAN_TOL)


def test_geometric_jacobian_matches_finite_differences(params):
    """Geometric Jacobian (6.22): each of its four 3-row blocks against differences of the frames."""
    rng = np.random.default_rng(4)
    # Blocks of nu (6.21) by the frame they differentiate: quadrotor and end-effector (= link 2) frames.
    position = {0: lambda x: am.forward_kinematics(x, params)[1][0],
                2: lambda x: am.forward_kinematics(x, params)[0]}
    rotation = {1: lambda x: am.forward_kinematics(x, params)[2][0],
                3: lambda x: am.forward_kinematics(x, params)[2][2]}
    for _ in range(10):
        q = random_q(rng)
        J = am.geometric_jacobian(q, params)
        for k, e in enumerate(np.eye(8)):
            for block, f in position.items():
                np.testing.assert_allclose(J[3 * block:3 * block + 3, k], directional_derivative(f, q, e),
                                           atol=JACOBIAN_TOL)
            for block, f in rotation.items():
                np.testing.assert_allclose(J[3 * block:3 * block + 3, k], angular_velocity_fd(f, q, e),
                                           atol=JACOBIAN_TOL)


# ----------------------------------------------------------------------------- dynamics


def test_inertia_matrix_symmetric_positive_definite(params):
    rng = np.random.default_rng(5)
    for _ in range(50):
        M = am.inertia_matrix(random_q(rng), params)
        np.testing.assert_allclose(M, M.T, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 1e-5


def test_inertia_partials_match_finite_differences(params):
    """The generated dM/dq_k of the Christoffel symbols (6.43) against differences of M(q)."""
    rng = np.random.default_rng(6)
    for _ in range(10):
        q = random_q(rng)
        dM = inertia_matrix_partials_generated(q, params)
        for k, e in enumerate(np.eye(8)):
            fd = directional_derivative(lambda x: am.inertia_matrix(x, params), q, e)
            np.testing.assert_allclose(dM[k], fd, atol=1e-11)


def test_coriolis_christoffel_properties(params):
    """M' - 2C is skew-symmetric (M' by differences along q'), and C q' = M' q' - 0.5 d(q'^T M q')/dq (6.42)-(6.43)."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, q_dot = random_q(rng), rng.normal(size=8)
        M_dot = directional_derivative(lambda x: am.inertia_matrix(x, params), q, q_dot)
        N = M_dot - 2 * am.coriolis_matrix(q, q_dot, params)
        scale = np.abs(M_dot).max()
        assert np.abs(N + N.T).max() <= 1e-10 * scale
        grad_K = np.array([directional_derivative(lambda x: q_dot @ am.inertia_matrix(x, params) @ q_dot, q, e)
                           for e in np.eye(8)])
        np.testing.assert_allclose(am.coriolis_matrix(q, q_dot, params) @ q_dot, M_dot @ q_dot - 0.5 * grad_K,
                                   atol=1e-10 * scale)


def test_gravity_is_gradient_of_potential(params):
    """G = dU/dq (6.44) against differences of U (6.40)."""
    rng = np.random.default_rng(8)
    for _ in range(20):
        q = random_q(rng)
        fd = np.array([directional_derivative(lambda x: am.potential_energy(x, params), q, e) for e in np.eye(8)])
        np.testing.assert_allclose(am.gravity_vector(q, params), fd, atol=1e-10)


def test_input_matrix_does_the_work_of_thrust_and_moments(params):
    """Xi f . q' (6.45) equals F . p' + tau_b . omega_b + tau_joint . eta' with [F_b; tau_b] = Omega f_q."""
    rng = np.random.default_rng(9)
    for _ in range(10):
        q, q_dot, f = random_q(rng), rng.normal(size=8), rng.uniform(0, 20, 6)
        wrench = am.rotor_matrix(params) @ f[:4]
        power = (euler_to_R(q[3:6]) @ wrench[:3]) @ q_dot[:3] \
            + wrench[3:] @ (am.body_rate_matrix(q[3:6]) @ q_dot[3:6]) + f[4:] @ q_dot[6:]
        assert am.input_matrix(q, params) @ f @ q_dot == pytest.approx(power, rel=1e-12, abs=1e-12)


def test_hover_is_an_equilibrium():
    """Level, arm hanging below the centre of mass, each rotor carrying a quarter of the weight: q'' = 0."""
    P = am.ManipulatorParams()
    params = P.to_array()
    weight = (P.m_b + sum(P.m_links)) * P.g
    q = np.array([0.5, -0.2, 1.0, 0, 0, 0.7, 0, 0])
    q_ddot = am.am_dynamics(q, np.zeros(8), np.full(4, weight / 4), np.zeros(2), params)
    np.testing.assert_allclose(q_ddot, 0.0, atol=1e-12)


def test_centre_of_mass_obeys_newton(params):
    """m_tot c'' = thrust + end-effector force - m_tot g e3: the whole of (6.41) at once.

    c'' = J_c q'' + d^2/ds^2 c(q + s q') (the velocity-product term), by second differences.
    """
    rng = np.random.default_rng(10)
    masses = params[[am.IDX_M_B, am.IDX_M_1, am.IDX_M_2]]
    m_tot, g = masses.sum(), params[am.IDX_G]

    def centre_of_mass(x):
        return masses @ am.forward_kinematics(x, params)[1] / m_tot

    for _ in range(10):
        q, q_dot = random_q(rng), rng.normal(size=8)
        f_rotor, tau_joint, f_ee = rng.uniform(5, 20, 4), rng.normal(size=2), rng.normal(size=3) * 5
        q_ddot = am.am_dynamics_ext(q, q_dot, f_rotor, tau_joint, am.generalized_ee_force(q, f_ee, params), params)
        J_c = np.column_stack([directional_derivative(centre_of_mass, q, e) for e in np.eye(8)])
        h = 1e-4
        curvature = (centre_of_mass(q + h * q_dot) - 2 * centre_of_mass(q) + centre_of_mass(q - h * q_dot)) / h**2
        thrust = euler_to_R(q[3:6]) @ np.array([0, 0, f_rotor.sum()])
        np.testing.assert_allclose(m_tot * (J_c @ q_ddot + curvature), thrust + f_ee - m_tot * g * np.array([0, 0, 1]),
                                   atol=1e-5 * m_tot * g)


def _total_energy(q, q_dot, params):
    return am.kinetic_energy(q, q_dot, params) + am.potential_energy(q, params)


def test_free_motion_conserves_energy():
    """No gravity, no input: 0.5 q'^T M q' stays constant over 10 s of tumbling (DOP853, rtol 1e-11)."""
    params = dataclasses.replace(generic_params(seed=11), g=0.0).to_array()
    zero4, zero2 = np.zeros(4), np.zeros(2)

    def rhs(t, y):
        return np.concatenate([y[8:], am.am_dynamics(y[:8], y[8:], zero4, zero2, params)])

    y0 = np.concatenate([[0, 0, 1, 0.2, -0.1, 0.3, 0.5, -0.8], [0.3, -0.2, 0.1, 0.3, -0.2, 0.2, 2.0, -2.5]])
    sol = solve_ivp(rhs, (0, 10), y0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=False,
                    t_eval=np.linspace(0, 10, 201))
    assert sol.success
    assert np.abs(sol.y[4]).max() < 1.3  # the run stayed clear of gimbal lock
    K = np.array([am.kinetic_energy(y[:8], y[8:], params) for y in sol.y.T.copy()])
    drift = np.abs(K / K[0] - 1).max()
    print(f"free motion: relative kinetic-energy drift over 10 s {drift:.2e}")
    assert drift < 1e-6


def test_energy_changes_by_the_work_of_the_inputs():
    """With gravity, rotor forces and joint torques: E(t) - E(0) = integral of (Xi f) . q' dt (6.41), (6.45)."""
    P = generic_params(seed=12)
    params = P.to_array()
    hover = (P.m_b + sum(P.m_links)) * P.g / 4

    def inputs(t):
        rotor = hover * (1 + 0.1 * np.sin(np.array([1.0, 1.3, 1.7, 2.1]) * t + np.array([0, 1, 2, 3])))
        return rotor, np.array([0.2 * np.sin(3 * t), -0.15 * np.cos(2 * t)])

    def rhs(t, y):
        q, q_dot = y[:8], y[8:16]
        rotor, torque = inputs(t)
        input_power = am.input_matrix(q, params) @ np.concatenate([rotor, torque]) @ q_dot
        # The work of the inputs is integrated as the last state.
        return np.concatenate([q_dot, am.am_dynamics(q, q_dot, rotor, torque, params), [input_power]])

    y0 = np.concatenate([[0, 0, 1, 0.1, -0.1, 0.3, 0.5, -0.8], [0.1, -0.2, 0.1, 0.2, -0.1, 0.2, 1.0, -1.0], [0.0]])
    sol = solve_ivp(rhs, (0, 5), y0, method="DOP853", rtol=1e-11, atol=1e-12, t_eval=np.linspace(0, 5, 101))
    assert sol.success
    E = np.array([_total_energy(y[:8], y[8:16], params) for y in sol.y.T.copy()])
    work = sol.y[16]
    scale = np.abs(work).max() + np.abs(E - E[0]).max()
    imbalance = np.abs(E - E[0] - work).max() / scale
    print(f"energy balance: max |dE - W| / max|W| = {imbalance:.2e} (W up to {np.abs(work).max():.1f} J)")
    assert np.abs(work).max() > 10.0  # the inputs did real work
    assert imbalance < 1e-8


# ----------------------------------------------------------------------------- Pinocchio


def pinocchio_model(P):
    """The same quadrotor and arm as a Pinocchio tree: free flyer + two unaligned revolute joints."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0, 0, -P.g]), np.zeros(3))
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(base, pin.Inertia(P.m_b, np.zeros(3), np.diag(P.I_b)), pin.SE3.Identity())
    parent, placement = base, pin.SE3(np.eye(3), np.array(P.p_c1))
    for j in range(2):
        axis = pin.JointModelRevoluteUnaligned(np.array(P.joint_axes[j]))
        joint = model.addJoint(parent, axis, placement, f"eta{j + 1}")
        link = pin.Inertia(P.m_links[j], np.array([0, 0, -P.l_links[j] / 2]), np.diag(P.I_links[j]))
        model.appendBodyToJoint(joint, link, pin.SE3.Identity())
        parent, placement = joint, pin.SE3(np.eye(3), np.array([0, 0, -P.l_links[j]]))
    return model


def velocity_map(q):
    """Jmap of v_pin = Jmap q': free-flyer [R^T p', omega_b = Q Phi'] and the joint rates."""
    Jmap = np.zeros((8, 8))
    Jmap[0:3, 0:3] = euler_to_R(q[3:6]).T
    Jmap[3:6, 3:6] = am.body_rate_matrix(q[3:6])
    Jmap[6:, 6:] = np.eye(2)
    return Jmap


def pinocchio_configuration(q):
    return np.concatenate([q[:3], pin.Quaternion(euler_to_R(q[3:6])).coeffs(), q[6:]])


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_against_pinocchio(name):
    """M_euler = Jmap^T M_pin Jmap, G = Jmap^T G_pin, the end effector, and the forward dynamics."""
    P = PARAM_SETS[name]
    params = P.to_array()
    model = pinocchio_model(P)
    data = model.createData()
    rng = np.random.default_rng(13)
    worst_M = worst_G = worst_acc = 0.0
    for _ in range(30):
        q, q_dot = random_q(rng), rng.normal(size=8)
        q_pin, Jmap = pinocchio_configuration(q), velocity_map(q)
        M_pin = pin.crba(model, data, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        M = am.inertia_matrix(q, params)
        worst_M = max(worst_M, np.abs(M - Jmap.T @ M_pin @ Jmap).max() / np.abs(M).max())
        G_pin = pin.computeGeneralizedGravity(model, data, q_pin)
        worst_G = max(worst_G, np.abs(am.gravity_vector(q, params) - Jmap.T @ G_pin).max() / (P.g * P.m_b))

        pin.forwardKinematics(model, data, q_pin)
        tip = data.oMi[model.njoints - 1].act(np.array([0, 0, -P.l_links[1]]))
        np.testing.assert_allclose(am.forward_kinematics(q, params)[0], tip, atol=1e-14)

        # Same generalized force in both coordinates (equal power), then compare v_pin' = Jmap q'' + Jmap' q'.
        tau_pin = rng.normal(size=8) * 3
        q_ddot = am.am_dynamics_ext(q, q_dot, np.zeros(4), np.zeros(2), Jmap.T @ tau_pin, params)
        Jmap_dot = directional_derivative(velocity_map, q, q_dot)
        a_pin = pin.aba(model, data, q_pin, Jmap @ q_dot, tau_pin)
        worst_acc = max(worst_acc, np.abs(Jmap @ q_ddot + Jmap_dot @ q_dot - a_pin).max() / np.abs(a_pin).max())
    print(f"Pinocchio ({name}): max rel. deviation M {worst_M:.1e}, G {worst_G:.1e}, acceleration {worst_acc:.1e}")
    assert worst_M < 1e-12
    assert worst_G < 1e-12
    assert worst_acc < 1e-8


# ----------------------------------------------------------------------------- singularity and parameters

# 6.4.2's printed initial configurations, in the thesis's order [p, psi, theta, phi, eta].
Q0_6_4_2 = ([0.1, -0.35, 0.7, 0, 0, -0.1, 0, -np.pi / 2], [0, 0.35, 0.68, 0, 0, 0.1, 0, np.pi / 2])


def _partial_jacobian_fd(q, P, h=1e-6):
    """Columns x_c, y_c, phi of dk/dq (6.19) by central differences of the forward kinematics."""
    cols = []
    for k in (0, 1, 3):
        e = np.zeros(8)
        e[k] = h
        cols.append((am.forward_kinematics(q + e, P)[0] - am.forward_kinematics(q - e, P)[0]) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("q_thesis", Q0_6_4_2)
def test_partial_jacobian_at_6_4_2_initial_configuration(q_thesis):
    """(6.53) at 6.4.2's q(0): regular with both axes about x, nearly singular with x then y.
    The smallest singular values are those of the finite-difference Jacobian of the forward
    kinematics (numpy's SVD), not of the code under test; the pinned values, 0.2154 and
    0.01958, are the ones docs/manipulator.md reports."""
    q = am.q_from_thesis_order(q_thesis)
    assert q[3] == q_thesis[5]  # phi
    both_x = am.ManipulatorParams()
    sigma = am.check_partial_jacobian(q, both_x)
    fd = np.linalg.svd(_partial_jacobian_fd(q, both_x.to_array()), compute_uv=False)[-1]
    assert sigma == pytest.approx(fd, rel=1e-8) and sigma == pytest.approx(0.2154, abs=1e-4)
    x_then_y = am.ManipulatorParams(joint_axes=am.AXES_X_THEN_Y)
    with pytest.raises(am.SingularConfiguration) as err:
        am.check_partial_jacobian(q, x_then_y)
    fd = np.linalg.svd(_partial_jacobian_fd(q, x_then_y.to_array()), compute_uv=False)[-1]
    assert err.value.sigma_min == pytest.approx(fd, rel=1e-7)
    assert err.value.sigma_min == pytest.approx(0.01958, abs=1e-5)
    np.testing.assert_array_equal(err.value.q, q)
    assert err.value.columns == (0, 1, 3)
    # About -x the forearm turns towards the payload (radius 0.15 m, between the agents) and
    # (6.53) stays regular; about +x it points away from it.
    minus_x = am.ManipulatorParams(joint_axes=am.AXES_BOTH_MINUS_X)
    assert am.check_partial_jacobian(q, minus_x) == pytest.approx(0.1748, abs=1e-4)
    y_ee = {P: am.forward_kinematics(q, P.to_array())[0][1] for P in (both_x, minus_x)}
    assert abs(y_ee[minus_x]) == pytest.approx(0.171, abs=1e-3) and abs(y_ee[both_x]) == pytest.approx(0.569, abs=1e-3)
    # At roll zero the x-then-y arm (no sideways reach) is exactly singular.
    q_level = q.copy()
    q_level[3] = 0.0
    assert am.partial_jacobian_conditioning(q_level, x_then_y.to_array(), am.ROLL_XY_COLUMNS)[0] < 1e-15


def test_params_layout_and_defaults():
    P = am.ManipulatorParams()
    arr = P.to_array()
    assert arr.dtype == np.float64 and arr.shape == (am.N_PARAMS,)
    named = dict(zip(am.PARAM_NAMES, arr))
    assert (named["m_b"], named["m_1"], named["m_2"], named["l_1"], named["l_2"]) == (5.0, 0.5, 0.5, 0.2, 0.2)
    assert named["I_1x"] == pytest.approx(0.5 * 0.2**2 / 12) and named["I_1z"] == 0.0
    np.testing.assert_array_equal(arr[am.IDX_A_2:am.IDX_A_2 + 3], [1, 0, 0])
    assert (named["g"], named["d"], named["c"]) == (9.81, 0.315, 8.004e-3)
    assert P == am.ManipulatorParams(joint_axes=np.array(am.AXES_BOTH_X))  # stored by value


@pytest.mark.parametrize("change, field", [
    ({"m_b": 0.0}, "m_b"),
    ({"m_links": (0.5, -0.1)}, "m_links"),
    ({"l_links": (0.2,)}, "l_links"),
    ({"joint_axes": ((1, 0, 0), (0, 1, 0.1))}, "joint_axes[1]"),
    ({"joint_axes": ((0, 0, 1), (1, 0, 0))}, "joint_axes[0]"),
    ({"I_links": ((1e-3, 1e-3, 5e-3), (1e-3, 1e-3, 0))}, "I_links[0]"),
    ({"I_b": (0.1, np.nan, 0.1)}, "I_b"),
    ({"g": -9.81}, "g"),
])
def test_params_validation_names_the_field(change, field):
    with pytest.raises(ValueError, match="^" + re.escape(field) + ":"):
        am.ManipulatorParams(**change)
