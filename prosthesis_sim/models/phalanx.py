"""Phalanx dynamics (paper section 4, eq. 7-9) and the reduced 1-DOF finger.

Three layers, each checked against the next in test/test_phalanx.py:

1. :func:`inverse_dynamics_3d`: the paper's Newton-Euler form for every phalanx, in 3-D with its own body
   frame, eq. (7) ``dK/dt + Omega x K = R``, ``dL/dt + Omega x L + v_o x K = M`` (``K = m v_o`` and
   ``L = I Omega`` about the centre of mass, all in body components; ``v_o x K = 0`` because ``v_o`` is the
   centre-of-mass velocity, kept as written), with the body-to-base rotation of eq. (8) and the Euler-rate to
   body-rate matrix of eq. (9). The recursion over links is the recursive Newton-Euler algorithm; the mass
   matrix and bias terms follow from it column by column. This is the checked reference (slow, numpy).
2. :func:`mass_matrix_planar`, :func:`bias_planar`: the planar Lagrangian multibody equations
   ``M(q) qdd + C(q, qd) + G(q) = tau`` written out independently in closed form.
3. :class:`ReducedFinger`: rigid coupling rods leave one coordinate, q1 (MCP). With the constant coupling
   Jacobian ``Jc`` the reduced mass is ``M_red = Jc^T M Jc = A + sum B_ab cos(phi_b - phi_a)`` and the
   reduced bias ``Jc^T C = 0.5 dM_red/dq1 qd1^2``: a handful of cosines in plain floats, the integrator's hot
   path.

Link inertia: each phalanx is a uniform slender link, centre of mass at mid-length, ``I_zz = m L^2 / 12``
(the 3-D tensor adds a small axial inertia of a 16 mm diameter rod, which a planar motion never excites).

Euler angles: eq. (8) is ``R = R_y(phi) R_z(psi) R_x(theta)``; a phalanx of the planar finger (all joint axes
+z) has ``psi = q_1 + ... + q_i`` and ``phi = theta = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from prosthesis_sim.models.kinematics import FingerParams, VectorLike

FloatArray = NDArray[np.float64]

LINK_DIAMETER = 0.016  # [m] only for the (unexcited) axial inertia of the 3-D tensor


@dataclass(frozen=True)
class LinkInertia:
    """Mass properties of one phalanx in its body frame (x along the link, z = joint axis)."""

    length: float
    mass: float
    com: float  # centre of mass along body x [m]
    inertia: tuple[float, float, float]  # principal moments about the centre of mass [kg*m^2]

    @property
    def izz(self) -> float:
        return self.inertia[2]


def links_from_params(params: FingerParams) -> list[LinkInertia]:
    """Uniform slender phalanges from the finger parameters."""
    out = []
    for length, mass in zip(params.link_lengths, params.link_masses, strict=True):
        r = LINK_DIAMETER / 2
        transverse = mass * (3 * r * r + length * length) / 12.0
        out.append(LinkInertia(length, mass, length / 2, (mass * r * r / 2, transverse, mass * length * length / 12)))
    return out


# --- eq. (8), (9) ---------------------------------------------------------------------------------


def velocity_coupling_matrix(phi: float, psi: float, theta: float) -> FloatArray:
    """Eq. (8): base-frame velocity ``(xdot, ydot, zdot) = A(phi, psi, theta) (V_x, V_y, V_z)`` of body velocity.

    It is the rotation ``R_y(phi) R_z(psi) R_x(theta)`` from body to base axes.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    cp, sp = math.cos(psi), math.sin(psi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array(
        [
            [cf * cp, sf * st - cf * sp * ct, cf * sp * st + sf * ct],
            [sp, cp * ct, -cp * st],
            [-sf * cp, sf * sp * ct + cf * st, cf * ct - sf * sp * st],
        ]
    )


def angular_coupling_matrix(psi: float, theta: float) -> FloatArray:
    """Eq. (9): body angular velocity ``Omega = E(psi, theta) (thetadot, phidot, psidot)``."""
    cp, sp = math.cos(psi), math.sin(psi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[1.0, sp, 0.0], [0.0, ct * cp, st], [0.0, -st * cp, ct]])


def angular_coupling_rate(psi: float, theta: float, psi_dot: float, theta_dot: float) -> FloatArray:
    """Time derivative of the eq. (9) matrix, for the body angular acceleration."""
    cp, sp = math.cos(psi), math.sin(psi)
    ct, st = math.cos(theta), math.sin(theta)
    d_psi = np.array([[0.0, cp, 0.0], [0.0, -ct * sp, 0.0], [0.0, st * sp, 0.0]])
    d_theta = np.array([[0.0, 0.0, 0.0], [0.0, -st * cp, ct], [0.0, -ct * cp, -st]])
    return d_psi * psi_dot + d_theta * theta_dot


def newton_euler_link(
    mass: float,
    inertia: FloatArray,
    v_o: FloatArray,
    omega: FloatArray,
    dv_o: FloatArray,
    domega: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Eq. (7) solved for the resultant force R and moment M on one phalanx (body components).

    ``K = m v_o``, ``L = I Omega``; ``dv_o``, ``domega`` are time derivatives of the body components.
    """
    momentum = mass * v_o
    angular = inertia @ omega
    force = mass * dv_o + np.cross(omega, momentum)
    moment = inertia @ domega + np.cross(omega, angular) + np.cross(v_o, momentum)
    return force, moment


def inverse_dynamics_3d(
    links: Sequence[LinkInertia],
    q: VectorLike,
    qd: VectorLike,
    qdd: VectorLike,
    gravity: VectorLike = (0.0, 0.0, 0.0),
) -> FloatArray:
    """Joint torques for the motion (q, qd, qdd) from eq. (7)-(9) per phalanx, recursive Newton-Euler in 3-D.

    Forward pass: each phalanx's Euler angles (eq. 8 rotation), body angular velocity and acceleration
    (eq. 9 and its derivative), centre-of-mass position by section 4's ``r_oik = r_oji + R r_jik`` and its
    velocity/acceleration; eq. (7) gives the resultant (R, M) the phalanx needs. Backward pass: the torque
    about joint j's axis of everything outboard of j, gravity ``m g`` subtracted.
    """
    g = np.asarray(gravity, dtype=float)
    n = len(links)
    p_joint = np.zeros(3)
    v_joint = np.zeros(3)
    a_joint = np.zeros(3)
    psi = psi_d = psi_dd = 0.0
    joint_pos: list[FloatArray] = []
    joint_axis: list[FloatArray] = []
    com_pos: list[FloatArray] = []
    forces: list[FloatArray] = []
    moments: list[FloatArray] = []
    rot_parent = np.eye(3)
    for i in range(n):
        link = links[i]
        joint_pos.append(p_joint.copy())
        joint_axis.append(rot_parent @ np.array([0.0, 0.0, 1.0]))
        psi += float(q[i])
        psi_d += float(qd[i])
        psi_dd += float(qdd[i])
        phi = theta = 0.0
        rates = np.array([0.0, 0.0, psi_d])  # (thetadot, phidot, psidot)
        accels = np.array([0.0, 0.0, psi_dd])
        rot = velocity_coupling_matrix(phi, psi, theta)  # eq. (8)
        omega_b = angular_coupling_matrix(psi, theta) @ rates  # eq. (9)
        domega_b = angular_coupling_matrix(psi, theta) @ accels + angular_coupling_rate(psi, theta, psi_d, 0.0) @ rates
        omega = rot @ omega_b
        alpha = rot @ domega_b
        r_com = rot @ np.array([link.com, 0.0, 0.0])
        com_pos.append(p_joint + r_com)  # section 4: r_oik = r_oji + R r_jik
        v_com = v_joint + np.cross(omega, r_com)
        a_com = a_joint + np.cross(alpha, r_com) + np.cross(omega, np.cross(omega, r_com))
        v_o = rot.T @ v_com  # invert eq. (8)
        dv_o = rot.T @ a_com - np.cross(omega_b, v_o)  # derivative of the body components
        force_b, moment_b = newton_euler_link(link.mass, np.diag(link.inertia), v_o, omega_b, dv_o, domega_b)
        forces.append(rot @ force_b - link.mass * g)
        moments.append(rot @ moment_b)
        r_next = rot @ np.array([link.length, 0.0, 0.0])
        p_joint = p_joint + r_next
        v_joint = v_joint + np.cross(omega, r_next)
        a_joint = a_joint + np.cross(alpha, r_next) + np.cross(omega, np.cross(omega, r_next))
        rot_parent = rot
    tau = np.zeros(n)
    for j in range(n):
        total = np.zeros(3)
        for k in range(j, n):
            total += np.cross(com_pos[k] - joint_pos[j], forces[k]) + moments[k]
        tau[j] = float(joint_axis[j] @ total)
    return tau


def mass_matrix_3d(links: Sequence[LinkInertia], q: VectorLike) -> FloatArray:
    """Joint-space mass matrix from eq. (7)-(9): column j = torques for a unit ``qdd_j`` at rest, no gravity."""
    n = len(links)
    zero = np.zeros(n)
    return np.column_stack([inverse_dynamics_3d(links, q, zero, np.eye(n)[j]) for j in range(n)])


def bias_3d(
    links: Sequence[LinkInertia], q: VectorLike, qd: VectorLike, gravity: VectorLike = (0.0, 0.0, 0.0)
) -> FloatArray:
    """Coriolis, centrifugal and gravity torques ``C(q, qd) + G(q)`` from eq. (7)-(9)."""
    return inverse_dynamics_3d(links, q, qd, np.zeros(len(links)), gravity)


# --- planar Lagrangian closed form ----------------------------------------------------------------


def _lever(links: Sequence[LinkInertia], a: int, k: int) -> float:
    """Distance along link a that contributes to link k's centre of mass position."""
    return links[a].length if a < k else links[k].com


def mass_matrix_planar(links: Sequence[LinkInertia], q: VectorLike) -> FloatArray:
    """``M_ij = sum_k [m_k sum_{a=i..k} sum_{b=j..k} l_ak l_bk cos(phi_a - phi_b) + I_k]``, k >= max(i, j)."""
    n = len(links)
    phi = np.cumsum(np.asarray(q, dtype=float))
    m = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            for k in range(max(i, j), n):
                s = 0.0
                for a in range(i, k + 1):
                    for b in range(j, k + 1):
                        s += _lever(links, a, k) * _lever(links, b, k) * math.cos(phi[a] - phi[b])
                m[i, j] += links[k].mass * s + links[k].izz
    return m


def _mass_matrix_derivative_planar(links: Sequence[LinkInertia], q: VectorLike, r: int) -> FloatArray:
    n = len(links)
    phi = np.cumsum(np.asarray(q, dtype=float))
    dm = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            for k in range(max(i, j), n):
                s = 0.0
                for a in range(i, k + 1):
                    for b in range(j, k + 1):
                        dphi = (1.0 if r <= a else 0.0) - (1.0 if r <= b else 0.0)
                        if dphi:
                            s -= _lever(links, a, k) * _lever(links, b, k) * math.sin(phi[a] - phi[b]) * dphi
                dm[i, j] += links[k].mass * s
    return dm


def bias_planar(
    links: Sequence[LinkInertia], q: VectorLike, qd: VectorLike, gravity: VectorLike = (0.0, 0.0, 0.0)
) -> FloatArray:
    """``C(q, qd) + G(q)`` of the planar Lagrangian: Christoffel symbols of the closed-form M, and gravity."""
    n = len(links)
    qd_ = np.asarray(qd, dtype=float)
    dms = [_mass_matrix_derivative_planar(links, q, r) for r in range(n)]
    c = np.zeros(n)
    for i in range(n):
        for j in range(n):
            for r in range(n):
                c[i] += (dms[r][i, j] - 0.5 * dms[i][j, r]) * qd_[j] * qd_[r]
    phi = np.cumsum(np.asarray(q, dtype=float))
    gx, gy = float(gravity[0]), float(gravity[1])
    for i in range(n):
        for k in range(i, n):
            for a in range(i, k + 1):
                lv = _lever(links, a, k)
                c[i] -= links[k].mass * (gx * -lv * math.sin(phi[a]) + gy * lv * math.cos(phi[a]))
    return c


# --- passive joint torques ------------------------------------------------------------------------


def return_spring_torque(params: FingerParams, q: VectorLike) -> FloatArray:
    """Torsion return springs: ``-(k (q - q0) + preload)`` per joint, opening the finger toward the rest pose."""
    k = np.asarray(params.return_spring_stiffness)
    q0 = np.asarray(params.initial_angles)
    out: FloatArray = -(k * (np.asarray(q, dtype=float) - q0) + np.asarray(params.return_spring_preload))
    return out


def joint_friction_torque(params: FingerParams, qd: VectorLike) -> FloatArray:
    """Viscous + regularised Coulomb friction ``-(b qd + mu tanh(qd / v))`` per joint (smooth: no chatter)."""
    v = np.asarray(qd, dtype=float)
    out: FloatArray = -(
        np.asarray(params.joint_damping) * v
        + np.asarray(params.joint_friction) * np.tanh(v / params.friction_velocity)
    )
    return out


# --- the reduced 1-DOF finger ---------------------------------------------------------------------


class ReducedFinger:
    """Mass, bias and gravity of the rigidly coupled finger on q1, precomputed for plain-float evaluation.

    ``M_red(q1) = A + sum_{a<b} B_ab cos(alpha_ab + sigma_ab (q1 - q1_0))`` where ``phi_b - phi_a`` is affine in
    q1 because the coupling is linear. Equal to ``Jc^T M Jc`` of either full model (tested).
    """

    def __init__(self, params: FingerParams) -> None:
        links = links_from_params(params)
        self.links = links
        n = len(links)
        c = list(params.coupling_ratios)
        self.q10 = params.initial_angles[0]
        phi0 = np.cumsum(params.initial_angles)
        self.phi0 = [float(x) for x in phi0]
        self.rate = [float(sum(c[: a + 1])) for a in range(n)]  # dphi_a/dq1
        om = self.rate
        a_const = 0.0
        for k in range(n):
            a_const += links[k].izz * om[k] ** 2
            for a in range(k + 1):
                a_const += links[k].mass * (_lever(links, a, k) * om[a]) ** 2
        self.a_const = a_const
        pairs: list[tuple[float, float, float]] = []
        for a in range(n):
            for b in range(a + 1, n):
                coeff = 2.0 * sum(links[k].mass * _lever(links, a, k) * _lever(links, b, k) for k in range(b, n))
                pairs.append((coeff * om[a] * om[b], self.phi0[b] - self.phi0[a], om[b] - om[a]))
        self.pairs = pairs
        # gravity: Q_g = sum_a W_a om_a (-gx sin phi_a + gy cos phi_a)
        self.gravity_weights = [
            sum(links[k].mass * _lever(links, a, k) for k in range(a, n)) * om[a] for a in range(n)
        ]
        self.gx, self.gy = float(params.gravity[0]), float(params.gravity[1])
        self.has_gravity = self.gx != 0.0 or self.gy != 0.0

    def mass(self, q1: float) -> float:
        """``M_red(q1)`` [kg*m^2]."""
        dq = q1 - self.q10
        return self.a_const + sum(b * math.cos(al + s * dq) for b, al, s in self.pairs)

    def mass_derivative(self, q1: float) -> float:
        """``dM_red/dq1`` [kg*m^2/rad]; the reduced bias is ``0.5 * dM_red/dq1 * qd1^2``."""
        dq = q1 - self.q10
        return -sum(b * s * math.sin(al + s * dq) for b, al, s in self.pairs)

    def gravity_force(self, q1: float) -> float:
        """Generalised gravity force on q1 [N*m]."""
        if not self.has_gravity:
            return 0.0
        dq = q1 - self.q10
        total = 0.0
        for w, phi0, om in zip(self.gravity_weights, self.phi0, self.rate, strict=True):
            ang = phi0 + om * dq
            total += w * (-self.gx * math.sin(ang) + self.gy * math.cos(ang))
        return total

    def gravity_potential(self, q1: float) -> float:
        """``V_g = -sum m g . r_com`` [J] (zero without gravity)."""
        if not self.has_gravity:
            return 0.0
        dq = q1 - self.q10
        total = 0.0
        for w, phi0, om in zip(self.gravity_weights, self.phi0, self.rate, strict=True):
            ang = phi0 + om * dq
            total -= w / om * (self.gx * math.cos(ang) + self.gy * math.sin(ang))
        return total
