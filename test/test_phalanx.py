"""Phalanx dynamics: eq. (7)-(9) Newton-Euler in 3-D equals the planar Lagrangian; the reduced finger."""

from __future__ import annotations

import math

import numpy as np

from prosthesis_sim.models.kinematics import FingerParams
from prosthesis_sim.models.phalanx import (
    ReducedFinger,
    angular_coupling_matrix,
    angular_coupling_rate,
    bias_3d,
    bias_planar,
    inverse_dynamics_3d,
    links_from_params,
    mass_matrix_3d,
    mass_matrix_planar,
    return_spring_torque,
    velocity_coupling_matrix,
)

RNG = np.random.default_rng(11)
PARAMS = FingerParams()
LINKS = links_from_params(PARAMS)


def _rot(axis: int, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_eq8_is_the_rotation_Ry_Rz_Rx() -> None:
    phi, psi, theta = RNG.uniform(-1, 1, 3)
    expected = _rot(1, phi) @ _rot(2, psi) @ _rot(0, theta)
    assert np.allclose(velocity_coupling_matrix(phi, psi, theta), expected, atol=1e-14), "eq. (8) = R_y R_z R_x"


def test_eq9_gives_the_body_angular_velocity_of_eq8() -> None:
    angles = RNG.uniform(-1, 1, 3)  # phi, psi, theta
    rates = RNG.uniform(-2, 2, 3)  # phidot, psidot, thetadot
    h = 1e-6
    r0 = velocity_coupling_matrix(*angles)
    r1 = velocity_coupling_matrix(*(angles + h * rates))
    skew = r0.T @ (r1 - velocity_coupling_matrix(*(angles - h * rates))) / (2 * h)
    omega_fd = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    phi_d, psi_d, theta_d = rates
    omega = angular_coupling_matrix(angles[1], angles[2]) @ np.array([theta_d, phi_d, psi_d])
    assert np.allclose(omega, omega_fd, atol=1e-8), "eq. (9) must be the body rate of the eq. (8) rotation"


def test_eq9_rate_matches_finite_differences() -> None:
    psi, theta, psi_d, theta_d = 0.4, -0.3, 1.3, 0.7
    h = 1e-7
    fd = (angular_coupling_matrix(psi + h * psi_d, theta + h * theta_d)
          - angular_coupling_matrix(psi - h * psi_d, theta - h * theta_d)) / (2 * h)
    assert np.allclose(angular_coupling_rate(psi, theta, psi_d, theta_d), fd, atol=1e-7)


def test_newton_euler_mass_matrix_equals_planar_lagrangian() -> None:
    for _ in range(10):
        q = RNG.uniform(-0.3, 1.7, 3)
        m3 = mass_matrix_3d(LINKS, q)
        mp = mass_matrix_planar(LINKS, q)
        assert np.allclose(m3, mp, rtol=1e-9, atol=1e-9 * np.abs(mp).max()), "eq. 7-9 and Lagrange must agree"
        assert np.allclose(m3, m3.T, atol=1e-18), "a mass matrix is symmetric"
        assert np.all(np.linalg.eigvalsh(mp) > 0), "and positive definite"


def test_newton_euler_bias_equals_planar_lagrangian_with_gravity() -> None:
    g = (0.0, -9.81, 0.0)
    for _ in range(10):
        q = RNG.uniform(-0.3, 1.7, 3)
        qd = RNG.uniform(-20, 20, 3)
        b3 = bias_3d(LINKS, q, qd, g)
        bp = bias_planar(LINKS, q, qd, g)
        assert np.allclose(b3, bp, rtol=1e-9, atol=1e-9 * np.abs(bp).max()), "Coriolis+gravity must agree"


def test_full_inverse_dynamics_is_mass_times_acceleration_plus_bias() -> None:
    q, qd, qdd = RNG.uniform(0, 1, 3), RNG.uniform(-5, 5, 3), RNG.uniform(-50, 50, 3)
    tau = inverse_dynamics_3d(LINKS, q, qd, qdd)
    assert np.allclose(tau, mass_matrix_planar(LINKS, q) @ qdd + bias_planar(LINKS, q, qd), rtol=1e-9)


def test_reduced_mass_is_jc_transpose_m_jc() -> None:
    red = ReducedFinger(PARAMS)
    jc = np.asarray(PARAMS.coupling_ratios)
    for q1 in RNG.uniform(0.35, 1.5, 8):
        q = np.asarray(PARAMS.initial_angles) + jc * (q1 - PARAMS.initial_angles[0])
        expected = jc @ mass_matrix_3d(LINKS, q) @ jc
        assert math.isclose(red.mass(q1), expected, rel_tol=1e-9), "M_red = Jc^T M Jc"
        qd1 = 3.0
        bias = jc @ bias_planar(LINKS, q, jc * qd1)
        assert math.isclose(0.5 * red.mass_derivative(q1) * qd1**2, bias, rel_tol=1e-9, abs_tol=1e-15), (
            "reduced bias Jc^T C(q, Jc qd1) = 0.5 dM_red/dq1 qd1^2 for a constant coupling Jacobian"
        )


def test_reduced_gravity_is_jc_transpose_gravity_torque() -> None:
    p = FingerParams(gravity=(0.0, -9.81, 0.0))
    red = ReducedFinger(p)
    jc = np.asarray(p.coupling_ratios)
    q1 = 0.8
    q = np.asarray(p.initial_angles) + jc * (q1 - p.initial_angles[0])
    gtorque = bias_planar(LINKS, q, np.zeros(3), p.gravity)
    assert math.isclose(red.gravity_force(q1), -(jc @ gtorque), rel_tol=1e-9), "Q_g = -Jc^T G"
    h = 1e-6
    fd = -(red.gravity_potential(q1 + h) - red.gravity_potential(q1 - h)) / (2 * h)
    assert math.isclose(red.gravity_force(q1), fd, rel_tol=1e-6), "gravity force derives from its potential"


def test_return_spring_opens_the_finger_toward_rest() -> None:
    q = np.asarray(PARAMS.initial_angles) + 0.2
    assert np.all(return_spring_torque(PARAMS, q) < 0), "flexed past rest, the return spring pulls open"
