"""Finger kinematics and transmission (paper section 4, Fig. 1 and Fig. 4; eq. 1 last row).

The finger is a planar chain of 2-4 phalanges on a palm link: palm frame x-y plane, joint axes +z, all
angles zero = straight along +x, positive angle = flexion toward +y (docs/architecture.md). The MCP joint sits
at the palm-frame origin.

Drive train, from the motor to the finger::

    theta (rotor) --gear_ratio--> pulley (pulley_radius) --> drive rod motor end x_drive = r_p * theta / G
    drive rod (compliant: rod_stiffness, rod_damping) --> proximal phalanx (transmission: crank pin or pulley)
    proximal phalanx --coupling rods (coupling_law: four-bar linkages or a linear law)--> pip, dip

Transmission on the proximal phalanx (``transmission``):

- ``slider_crank`` (default): the rod pulls a crank pin at ``crank_radius``. Its finger end travels
  ``s(q1) = r_c (cos q1_0 - cos q1)`` (zero at the rest pose) with the lever ``ds/dq1 = r_c sin q1``, which
  vanishes at the straight finger. **This departs from the paper**, whose drive is ``dl = r1 dphi`` (the pin
  moves by the pulley radius times the angle, a constant lever). The crank's dead centre at 0 deg is what
  makes a straight finger a dead zone and what decides the 15-25 deg verdict of ``prosthesis design angles``.
- ``pulley``: the paper's constant lever, ``s = r_c (q1 - q1_0)``, ``ds/dq1 = r_c``: no dead centre.

Coupling rods (``coupling_law``):

- ``four_bar`` (default): the rod that turns joint k (pip, dip) is a closed four-bar. Its ground link is the
  phalanx between joints k-1 and k; its anchor pivot is fixed on the link before (the palm for the pip rod) at
  ``four_bar_anchor_radius`` / ``four_bar_anchor_angle`` about joint k-1; its lever pivot is fixed on the
  phalanx joint k turns, at ``four_bar_lever_radius`` / ``four_bar_lever_angle`` about joint k. The rod length
  closes the loop at the rest pose (``initial_angles``). :class:`FourBar` solves the loop in closed form: the
  coupling ratio ``dq_k/dq_(k-1)`` changes with the angle, and so do the fingertip path and the contact point.
- ``linear``: the earlier rigid law ``q_i = q_i0 + c_i (q1 - q1_0)`` (``coupling_ratios``, ``c_1 = 1``): the
  four-bar's small-motion limit (its first-order expansion about the rest pose, tested).

:meth:`FingerKinematics.pose` is the one implementation of the coupled chain (joint angles, coupling Jacobian
and its rate, link angles, fingertip and its rate, drive-rod travel and lever) in plain floats: the finger
integrator's hot path calls it, and every method here is built on it. The numpy forms below
(:func:`forward_kinematics`, :func:`tip_jacobian`, section 4's radius vectors) are the checked references.

Point positions follow the paper's radius-vector form ``r_oik = r_oji + psi x r_jik`` (section 4): exact for
an infinitesimal rotation ``psi``; for finite rotations the cross product becomes the rotation matrix of the
rotation vector (Rodrigues), ``r_oik = r_oji + R(psi) r_jik``. Both forms are implemented in 3-D and checked
against the planar closed form.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from prosthesis_base.params import param, positive, require, validate

FloatArray = NDArray[np.float64]
VectorLike = Sequence[float] | NDArray[Any]

DEG = math.pi / 180.0
COUPLING_LAWS = ("four_bar", "linear")
TRANSMISSIONS = ("slider_crank", "pulley")
#: MCP margin [rad] beyond the working range within which the four-bars must still close: the integrator's
#: intermediate RK4 stages may step a little past the stops before the clamp acts
RANGE_MARGIN = 0.05

#: what :meth:`FingerKinematics.pose` returns: joint angles q, coupling Jacobian dq/dq1 and its rate
#: d2q/dq1^2, the link directions exp(i phi) (phi: link angle in the palm frame), dphi/dq1 and d2phi/dq1^2 (lists,
#: one per joint), then the fingertip x + iy and its rate d(x + iy)/dq1, the drive rod's finger-end travel s and
#: its lever ds/dq1, the reduced mass M_red and dM_red/dq1 (phalanx.ReducedFinger). Planar vectors are complex
#: numbers ``x + 1j y`` throughout the hot path.
Pose = tuple[list[float], list[float], list[float], list[complex], list[float], list[float], complex, complex,
             float, float, float, float]


@dataclass(frozen=True)
class FingerParams:
    """Parameters of the finger side (node ``phalanx_dynamics``): geometry, transmission, springs, friction.

    Field names are the ROS parameter names. ``gear_ratio`` and ``pulley_radius`` are shared with the stepper
    driver and come from the YAML ``/**`` section. Per-joint tuples have one entry per joint name; the
    ``four_bar_*`` tuples one per coupled joint (every joint but the first).
    Gravity defaults to zero: the palm frame's orientation in the world is not modelled, and a 24 g finger's
    weight (0.24 N) is small against grip forces of 10-150 N; set it to study hand orientation.
    """

    joint_names: tuple[str, ...] = param(("mcp", "pip", "dip"), "finger joint names, proximal first")
    link_lengths: tuple[float, ...] = param(
        (0.045, 0.025, 0.020), "phalanx lengths joint-to-joint (distal: joint-to-tip)", "m", 0.0, 0.2, low_open=True
    )
    link_masses: tuple[float, ...] = param(
        (0.012, 0.007, 0.005), "phalanx masses (uniform slender links)", "kg", 0.0, 1.0, low_open=True
    )
    initial_angles: tuple[float, ...] = param(
        (20 * DEG, 20 * DEG, 20 * DEG),
        "rest pose: angle between phalanges where the return spring holds the finger on its extension stop",
        "rad",
        0.0,
        math.pi / 2,
    )
    joint_lower: tuple[float, ...] = param(
        (0.0, 0.0, 0.0),
        "anatomical hyperextension limits; initial_angles must lie above them, and the rest pose itself is the "
        "working lower stop (the rods and the return spring hold the finger on it)",
        "rad",
        -math.pi / 2,
        math.pi,
    )
    joint_upper: tuple[float, ...] = param(
        (90 * DEG, 105 * DEG, 85 * DEG), "upper joint limits (full flexion)", "rad", 0.0, math.pi
    )
    coupling_law: str = param(
        "four_bar",
        "coupling rods: four_bar (closed four-bar linkages, ratio changing with the angle) or linear "
        "(q_i = q_i0 + c_i (q1 - q1_0) with coupling_ratios)",
        choices=COUPLING_LAWS,
    )
    coupling_ratios: tuple[float, ...] = param(
        (1.0, 1.0, 0.75), "linear coupling law dq_i/dq1 (first entry must be 1)", "", 0.0, 3.0, low_open=True
    )
    four_bar_anchor_radius: tuple[float, ...] = param(
        (0.0064, 0.0040),
        "four-bar: distance of each coupling rod's anchor pivot from the joint before the joint it turns "
        "(fixed on the link before that joint: the palm for the pip rod); one per coupled joint",
        "m", 0.0, 0.05, low_open=True,
    )
    four_bar_anchor_angle: tuple[float, ...] = param(
        (141 * DEG, 141 * DEG),
        "four-bar: direction of the anchor pivot in the frame of the link it is fixed on (0 = along that link, "
        "positive toward flexion)",
        "rad", -math.pi, math.pi,
    )
    four_bar_lever_radius: tuple[float, ...] = param(
        (0.0060, 0.0053),
        "four-bar: distance of each rod's lever pivot from the axis of the joint it turns (fixed on the "
        "phalanx that joint turns)",
        "m", 0.0, 0.05, low_open=True,
    )
    four_bar_lever_angle: tuple[float, ...] = param(
        (-164 * DEG, -164 * DEG),
        "four-bar: direction of the lever pivot in the frame of the phalanx it is fixed on",
        "rad", -math.pi, math.pi,
    )
    transmission: str = param(
        "slider_crank",
        "drive rod on the proximal phalanx: slider_crank (crank pin at crank_radius, lever r_c sin q1, dead centre "
        "at a straight finger; this model's departure from the paper) or pulley (the paper's dl = r1 dphi, "
        "constant lever crank_radius)",
        choices=TRANSMISSIONS,
    )
    crank_radius: float = positive(
        0.010, "crank-pin radius (slider_crank) or finger-pulley radius (pulley) of the drive rod", "m", 0.05
    )
    pulley_radius: float = positive(0.006, "pulley radius winding the drive rod (shared with the motor)", "m", 0.1)
    gear_ratio: float = positive(80.0, "motor-to-pulley reduction (shared with the motor)", "", 10000.0)
    rod_stiffness: float = positive(1.0e6, "axial stiffness of the drive rod (the compliant element)", "N/m")
    rod_damping: float = param(20.0, "axial damping of the drive rod", "N*s/m", 0.0)
    return_spring_stiffness: tuple[float, ...] = param(
        (0.02, 0.01, 0.005), "torsion return spring per joint", "N*m/rad", 0.0
    )
    return_spring_preload: tuple[float, ...] = param(
        (0.02, 0.01, 0.005), "return spring torque at the rest pose, pressing the finger on its stop", "N*m", 0.0
    )
    joint_damping: tuple[float, ...] = param((2e-4, 1e-4, 1e-4), "viscous joint friction", "N*m*s/rad", 0.0)
    joint_friction: tuple[float, ...] = param((2e-3, 1e-3, 1e-3), "Coulomb joint friction torque", "N*m", 0.0)
    friction_velocity: float = positive(
        0.05, "velocity scale of the regularised Coulomb friction tanh(qdot/v)", "rad/s"
    )
    gravity: tuple[float, ...] = param((0.0, 0.0, 0.0), "gravity in the palm frame (default off)", "m/s^2")
    pad_radius: float = positive(0.008, "radius of the fingertip pad sphere centred at the distal tip", "m", 0.05)
    object: str = param("rigid_padded", "grasped object preset name (config/objects.yaml)")
    object_position: tuple[float, ...] = param(
        (), "object centre in the palm frame; empty = the preset's position", "m"
    )
    substep: float = positive(1.0e-4, "shortest RK4 sub-step of the finger integrator (longer where the rod and "
                              "object stiffness allow: finger.py)", "s", 1.0e-3)

    def __post_init__(self) -> None:
        validate(self)
        n = len(self.joint_names)
        require(2 <= n <= 4, "joint_names", list(self.joint_names), "2 to 4 joints (Fig. 4 has up to 4 phalanges)")
        require(len(set(self.joint_names)) == n, "joint_names", list(self.joint_names), "names must be unique")
        per_joint = ["link_lengths", "link_masses", "initial_angles", "joint_lower", "joint_upper",
                     "return_spring_stiffness", "return_spring_preload", "joint_damping", "joint_friction"]
        if self.coupling_law == "linear":
            per_joint.append("coupling_ratios")
        for name in per_joint:
            value = getattr(self, name)
            require(len(value) == n, name, list(value), f"one entry per joint ({n}: {', '.join(self.joint_names)})")
        if self.coupling_law == "linear":
            require(self.coupling_ratios[0] == 1.0, "coupling_ratios", list(self.coupling_ratios),
                    "first entry (mcp on itself) must be 1")
        else:
            coupled = ", ".join(self.joint_names[1:])
            for name in FOUR_BAR_FIELDS:
                value = getattr(self, name)
                require(len(value) == n - 1, name, list(value), f"one entry per coupled joint ({n - 1}: {coupled})")
        for i, name in enumerate(self.joint_names):
            lo, q0, hi = self.joint_lower[i], self.initial_angles[i], self.joint_upper[i]
            require(
                lo <= q0 <= hi,
                "initial_angles",
                list(self.initial_angles),
                f"{name}: must lie within [joint_lower, joint_upper] = [{lo:g}, {hi:g}] rad",
                "rad",
            )
        require(len(self.gravity) == 3, "gravity", list(self.gravity), "a 3-vector [m/s^2]")
        require(
            len(self.object_position) in (0, 2, 3),
            "object_position",
            list(self.object_position),
            "empty (preset position) or [x, y] / [x, y, z] in the palm frame",
            "m",
        )
        if self.coupling_law == "four_bar":
            check_four_bars(self)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)


FOUR_BAR_FIELDS = ("four_bar_anchor_radius", "four_bar_anchor_angle", "four_bar_lever_radius", "four_bar_lever_angle")


def rod_drive(finger: FingerParams, theta: float, omega: float) -> tuple[float, float]:
    """Drive-rod motor-end position [m] and speed [m/s] for rotor angle/speed: dl = r_d dθ / G (eq. 1).

    The one place the motor angle becomes the drive-rod position.
    """
    scale = finger.pulley_radius / finger.gear_ratio
    return scale * theta, scale * omega


# --- the coupling rods as four-bar linkages --------------------------------------------------------


@dataclass(frozen=True)
class FourBar:
    """One coupling rod as a closed planar four-bar, in the frame of the phalanx it runs along (the ground link).

    Ground: joint k-1 at the origin, joint k at ``(ground, 0)``. Input: the anchor pivot
    ``P_a = a e(theta_a)``, ``theta_a = anchor_angle - q_in`` (the link before turns by ``-q_in`` relative to the
    ground). Output: the lever pivot ``P_c = (ground, 0) + c e(theta_c)``, ``theta_c = lever_angle + q_out``.
    Loop closure ``|P_c - P_a| = rod_length``. With ``u = (ground, 0) - P_a`` (length ``r``) it reads
    ``u . e(theta_c) = K = (b^2 - c^2 - r^2) / (2 c)``, so ``theta_c = atan2(u_y, u_x) + branch acos(K / r)``:
    the standard closed-form four-bar angle; ``branch`` (+1 or -1) is the assembly mode of the rest pose.
    """

    ground: float  #: d [m], joint-to-joint length of the phalanx the rod runs along
    anchor_radius: float  #: a [m]
    anchor_angle: float  #: alpha [rad]
    lever_radius: float  #: c [m]
    lever_angle: float  #: gamma [rad]
    rod_length: float  #: b [m]
    branch: float  #: +1 or -1
    _constants: tuple[float, float, float, complex, complex, float, float] = field(
        init=False, repr=False, compare=False)

    @classmethod
    def through(cls, ground: float, anchor_radius: float, anchor_angle: float, lever_radius: float,
                lever_angle: float, q_in: float, q_out: float) -> FourBar:
        """The four-bar whose rod closes the loop at joint angles ``(q_in, q_out)`` (the rest pose)."""
        theta_a = anchor_angle - q_in
        theta_c = lever_angle + q_out
        ax, ay = anchor_radius * math.cos(theta_a), anchor_radius * math.sin(theta_a)
        cx, cy = ground + lever_radius * math.cos(theta_c), lever_radius * math.sin(theta_c)
        rod = math.hypot(cx - ax, cy - ay)
        side = math.remainder(theta_c - math.atan2(-ay, ground - ax), 2 * math.pi)
        return cls(ground, anchor_radius, anchor_angle, lever_radius, lever_angle, rod, 1.0 if side >= 0 else -1.0)

    def __post_init__(self) -> None:
        c = self.lever_radius
        constants = (self.ground, self.anchor_radius, c, cmath.exp(-1j * self.anchor_angle),
                     cmath.exp(-1j * self.lever_angle), (self.rod_length**2 - c * c) / (2 * c), self.branch)
        object.__setattr__(self, "_constants", constants)

    def closes(self, e_in: complex) -> float:
        """``K / r`` at ``e_in = exp(i q_in)``: the loop closes while it lies strictly inside (-1, 1)."""
        d, a, c, alpha_conj, _, k0, _ = self._constants
        r = abs(d - a / (alpha_conj * e_in))
        return (k0 - 0.5 * r * r / c) / r

    def solve(self, e_in: complex) -> tuple[float, complex, float, float]:
        """``(q_out, exp(i q_out), dq_out/dq_in, d2q_out/dq_in^2)`` from ``e_in = exp(i q_in)``.

        Plain complex arithmetic (a planar vector ``x + iy`` as ``x + 1j y``; ``x . y = Re(x conj(y))``), no
        trigonometry but the angle itself. The ratio follows from differentiating the closure
        ``f = |w|^2 - b^2 = 0`` (``w = P_c - P_a``, the rod): ``G = dtheta_c/dtheta_a = a (w . e'(theta_a)) /
        (c (w . e'(theta_c)))`` with ``e'(t) = i e(t)``, and ``dG/dtheta_a = -(f_aa + 2 f_ac G + f_cc G^2) / f_c``;
        since ``dtheta_a = -dq_in``, ``dq_out/dq_in = -G`` and ``d2q_out/dq_in^2 = dG/dtheta_a``.
        """
        d, a, c, alpha_conj, gamma_conj, k0, branch = self._constants
        ea_conj = alpha_conj * e_in  # exp(-i theta_a), theta_a = alpha - q_in
        ea = 1.0 / ea_conj
        u = d - a * ea
        r = abs(u)
        cos_beta = (k0 - 0.5 * r * r / c) / r
        ec = u / r * complex(cos_beta, branch * math.sqrt(1.0 - cos_beta * cos_beta))  # exp(i theta_c)
        e_out = ec * gamma_conj  # q_out = theta_c - gamma
        w = d + c * ec - a * ea
        wa = w * ea_conj  # (w . e_a) + i (w . e'_a)
        wc = w / ec
        ratio = a * wa.imag / (c * wc.imag)
        f_aa = a * (a + wa.real)
        f_cc = c * (c - wc.real)
        f_ac = -a * c * (ec * ea_conj).real
        rate = -(f_aa + (2.0 * f_ac + f_cc * ratio) * ratio) / (c * wc.imag)
        return cmath.phase(e_out), e_out, -ratio, rate


def four_bars(params: FingerParams) -> tuple[FourBar, ...]:
    """The coupling rods of ``params`` (``coupling_law = four_bar``), each closing the loop at the rest pose."""
    q0 = params.initial_angles
    return tuple(
        FourBar.through(params.link_lengths[k - 1], params.four_bar_anchor_radius[k - 1],
                        params.four_bar_anchor_angle[k - 1], params.four_bar_lever_radius[k - 1],
                        params.four_bar_lever_angle[k - 1], q0[k - 1], q0[k])
        for k in range(1, params.n_joints)
    )


def check_four_bars(params: FingerParams) -> None:
    """Refuse four-bar geometry that does not close, toggles or turns a joint backwards within the MCP range.

    Marches the MCP angle from the rest pose (less :data:`RANGE_MARGIN`) until the first joint reaches its
    upper limit (plus the margin), 0.5 deg at a time.
    """
    rods = four_bars(params)
    q1 = params.initial_angles[0] - RANGE_MARGIN
    top: float | None = None
    while top is None or q1 <= top + RANGE_MARGIN:
        q, e = q1, cmath.exp(1j * q1)
        for k, rod in enumerate(rods, start=1):
            where = f"{params.joint_names[k]} rod at mcp = {math.degrees(q1):.1f} deg"
            closure = rod.closes(e)
            require(abs(closure) < 1.0 - 1e-6, "four_bar_lever_angle", list(params.four_bar_lever_angle),
                    f"{where}: the loop does not close (toggle position); move the rod's pivots")
            q, e, ratio, _ = rod.solve(e)
            require(ratio > 0.0, "four_bar_lever_angle", list(params.four_bar_lever_angle),
                    f"{where}: the joint turns backwards (coupling ratio {ratio:.3f} <= 0); move the rod's pivots")
            if top is None and q >= params.joint_upper[k]:
                top = q1
        if top is None and q1 >= params.joint_upper[0]:
            top = q1
        require(q1 < 2 * math.pi, "four_bar_lever_angle", list(params.four_bar_lever_angle),
                "the coupled joints never reach their upper limits")
        q1 += 0.5 * DEG


# --- the paper's radius-vector form --------------------------------------------------------------


def skew(v: VectorLike) -> FloatArray:
    """Cross-product matrix: ``skew(a) @ b == a x b``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_matrix(psi: VectorLike) -> FloatArray:
    """Rotation matrix of the rotation vector ``psi`` (axis * angle), Rodrigues' formula."""
    p = np.asarray(psi, dtype=float)
    angle = float(np.linalg.norm(p))
    if angle < 1e-12:
        return np.eye(3) + skew(p)
    k = skew(p / angle)
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def radius_vector_small(r_oji: VectorLike, psi: VectorLike, r_jik: VectorLike) -> FloatArray:
    """Section 4: ``r_oik = r_oji + psi x r_jik`` read as a displacement formula.

    The paper's expression is the first-order (small-rotation) form: it gives the displacement
    ``psi x r_jik`` of point k when its link turns by the small rotation vector ``psi`` about joint j.
    """
    out: FloatArray = np.asarray(r_oji, dtype=float) + np.cross(np.asarray(psi, dtype=float),
                                                               np.asarray(r_jik, dtype=float))
    return out


def radius_vector(r_oji: VectorLike, rotation: FloatArray, r_jik: VectorLike) -> FloatArray:
    """Finite-rotation form of section 4: ``r_oik = r_oji + R r_jik`` (R = rotation of link i's frame)."""
    out: FloatArray = np.asarray(r_oji, dtype=float) + rotation @ np.asarray(r_jik, dtype=float)
    return out


def chain_points_3d(lengths: VectorLike, q: VectorLike) -> FloatArray:
    """Joint centres and fingertip in the palm frame by chaining section 4's radius vectors in 3-D.

    Each joint turns its link about +z by ``q_i`` relative to the previous link; the local vector from joint j
    to the next joint k is ``r_jik = (L_i, 0, 0)`` in link i's frame. Returns an ``(n+1, 3)`` array: joint
    origins (mcp first) and the distal tip.
    """
    points = np.zeros((len(lengths) + 1, 3))
    rot = np.eye(3)
    for i, (length, angle) in enumerate(zip(lengths, q, strict=True)):
        rot = rot @ rotation_matrix((0.0, 0.0, float(angle)))
        points[i + 1] = radius_vector(points[i], rot, (float(length), 0.0, 0.0))
    return points


# --- planar closed form --------------------------------------------------------------------------


def absolute_angles(q: VectorLike) -> FloatArray:
    """Link angles in the palm frame: ``phi_i = q_1 + ... + q_i``."""
    return np.cumsum(np.asarray(q, dtype=float))


def forward_kinematics(lengths: VectorLike, q: VectorLike) -> FloatArray:
    """Planar closed form: joint centres and tip as an ``(n+1, 2)`` array in the palm x-y plane."""
    phi = absolute_angles(q)
    seg = np.stack([np.asarray(lengths) * np.cos(phi), np.asarray(lengths) * np.sin(phi)], axis=1)
    return np.vstack([np.zeros((1, 2)), np.cumsum(seg, axis=0)])


def tip_jacobian(lengths: VectorLike, q: VectorLike) -> FloatArray:
    """Planar fingertip Jacobian ``d(x, y)_tip / dq`` (2 x n)."""
    phi = absolute_angles(q)
    lx = np.asarray(lengths) * np.cos(phi)
    ly = np.asarray(lengths) * np.sin(phi)
    # column j: sum over links a >= j
    jx = -np.cumsum(ly[::-1])[::-1]
    jy = np.cumsum(lx[::-1])[::-1]
    return np.vstack([jx, jy])


# --- phalanx mass properties -------------------------------------------------------------------


#: [m] only for the (unexcited) axial inertia of the 3-D tensor of a phalanx (phalanx.py)
LINK_DIAMETER = 0.016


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


# --- passive joint torques ------------------------------------------------------------------------


def return_spring_torque(params: FingerParams, q: VectorLike) -> FloatArray:
    """Torsion return springs: ``-(k (q - q0) + preload)`` per joint, opening the finger toward the rest pose."""
    return np.array([-(k * (float(qi) - q0) + pre) for qi, q0, k, pre in zip(
        q, params.initial_angles, params.return_spring_stiffness, params.return_spring_preload, strict=True)])


def joint_friction_torque(params: FingerParams, qd: VectorLike) -> FloatArray:
    """Viscous + regularised Coulomb friction ``-(b qd + mu tanh(qd / v))`` per joint (smooth: no chatter)."""
    v = params.friction_velocity
    return np.array([-(b * float(w) + mu * math.tanh(float(w) / v)) for w, b, mu in zip(
        qd, params.joint_damping, params.joint_friction, strict=True)])


class FingerKinematics:
    """Coupled finger kinematics and the transmission from the motor shaft to the fingertip."""

    def __init__(self, params: FingerParams) -> None:
        self.params = params
        self.lengths = np.asarray(params.link_lengths, dtype=float)
        self.q0 = np.asarray(params.initial_angles, dtype=float)
        self.rods = four_bars(params) if params.coupling_law == "four_bar" else ()
        self.links = links_from_params(params)
        self.pose: Callable[[float], Pose] = _pose_function(params, self.rods, self.links)
        self.q1_min, self.q1_max = self._q1_range()
        self.drive_per_motor = params.pulley_radius / params.gear_ratio  # dx_drive/dtheta [m/rad]

    def _q1_range(self) -> tuple[float, float]:
        """The rest pose (the return spring holds the finger on its extension stop there: it cannot open past
        it) to the first MCP angle at which a joint reaches its upper limit."""
        p = self.params
        q10 = p.initial_angles[0]
        if p.coupling_law == "linear":
            hi = min(q10 + (p.joint_upper[i] - p.initial_angles[i]) / c for i, c in enumerate(p.coupling_ratios))
            return q10, hi

        def beyond_limits(q1: float) -> bool:
            return any(q > hi for q, hi in zip(self.pose(q1)[0], p.joint_upper, strict=True))

        lo, hi = q10, q10 + 0.5 * DEG
        while not beyond_limits(hi):
            lo, hi = hi, hi + 0.5 * DEG
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if beyond_limits(mid) else (mid, hi)
        return q10, lo

    # coupling
    def joint_angles(self, q1: float) -> FloatArray:
        """All joint angles from the MCP angle through the coupling rods."""
        return np.asarray(self.pose(q1)[0], dtype=float)

    # drive rod
    def rod_displacement(self, q1: float) -> float:
        """Finger-end rod travel from the rest pose ``s(q1)`` [m] (see ``transmission``)."""
        return self.pose(q1)[8]

    def rod_lever(self, q1: float) -> float:
        """``ds/dq1`` [m/rad]: ``r_c sin q1`` for the slider-crank (zero at the dead centre), ``r_c`` for the pulley."""
        return self.pose(q1)[9]

    def drive_position(self, theta_motor: float) -> float:
        """Eq. (1) last row: drive-rod motor-end travel ``x_drive = pulley_radius * theta / gear_ratio``."""
        return self.drive_per_motor * theta_motor

    def motor_angle(self, x_drive: float) -> float:
        """Inverse of :meth:`drive_position`."""
        return x_drive / self.drive_per_motor

    # fingertip
    def fingertip(self, q: float | VectorLike) -> FloatArray:
        """Distal tip (pad centre) in the palm frame, 3-vector (z = 0). ``q``: q1 or all joint angles."""
        if isinstance(q, (int, float)):
            tip = self.pose(float(q))[6]
            return np.array([tip.real, tip.imag, 0.0])
        xy = forward_kinematics(self.lengths, np.asarray(q, dtype=float))[-1]
        return np.array([xy[0], xy[1], 0.0])

    def fingertip_velocity_per_q1(self, q1: float) -> FloatArray:
        """``d tip / dq1 = J_tip(q(q1)) dq/dq1`` (3-vector)."""
        rate = self.pose(q1)[7]
        return np.array([rate.real, rate.imag, 0.0])

    def motor_per_tip(self, q1: float, direction: VectorLike | None = None) -> float:
        """``d theta_motor / dx_tip`` along ``direction`` (default: the tip's own motion), rigid rod [rad/m]."""
        dp = self.fingertip_velocity_per_q1(q1)
        u = dp / np.linalg.norm(dp) if direction is None else np.asarray(direction, dtype=float)
        along = float(u @ dp)
        return self.rod_lever(q1) / self.drive_per_motor / along

    def spring_torque_reduced(self, q1: float) -> float:
        """Return-spring torque on q1 (opening, so negative for q1 > q1_0): ``-J^T (k (q - q0) + preload)``."""
        q, jac = self.pose(q1)[:2]
        return float(np.dot(jac, return_spring_torque(self.params, q)))

    def fingertip_force_from_shaft_torque(
        self,
        shaft_torque: float,
        q: float | VectorLike,
        normal: VectorLike | None = None,
        *,
        include_return_spring: bool = True,
    ) -> float:
        """Fingertip force [N] a closing shaft torque [N*m] produces statically, by virtual work.

        ``F_tip = tau_shaft * (d theta_motor / dx_tip)`` along the push direction ``-normal`` (``normal``: unit
        contact normal pointing from the object to the pad; default: the tip's own closing motion). With
        ``include_return_spring`` the part of the torque the return springs take at this pose is removed first.
        The rod is treated as rigid (its stretch does not change the statics of a held pose).
        """
        q1 = float(q) if isinstance(q, (int, float)) else float(np.asarray(q)[0])
        dp = self.fingertip_velocity_per_q1(q1)
        push = dp / np.linalg.norm(dp) if normal is None else -np.asarray(normal, dtype=float)
        lever_tip = float(push @ dp)  # dx_tip,push / dq1 [m/rad]
        q1_torque = shaft_torque / self.drive_per_motor * self.rod_lever(q1)
        if include_return_spring:
            q1_torque += self.spring_torque_reduced(q1)
        return q1_torque / lever_tip

    def shaft_torque_from_fingertip_force(
        self,
        force: float,
        q: float | VectorLike,
        normal: VectorLike | None = None,
        *,
        include_return_spring: bool = True,
    ) -> float:
        """Inverse of :meth:`fingertip_force_from_shaft_torque`: shaft torque [N*m] holding ``force`` [N]."""
        q1 = float(q) if isinstance(q, (int, float)) else float(np.asarray(q)[0])
        dp = self.fingertip_velocity_per_q1(q1)
        push = dp / np.linalg.norm(dp) if normal is None else -np.asarray(normal, dtype=float)
        q1_torque = force * float(push @ dp)
        if include_return_spring:
            q1_torque -= self.spring_torque_reduced(q1)
        return q1_torque * self.drive_per_motor / self.rod_lever(q1)


def _pose_function(params: FingerParams, rods: tuple[FourBar, ...], links: Sequence[LinkInertia]
                   ) -> Callable[[float], Pose]:
    """The plain-float pose of the coupled finger at MCP angle q1 (layout: :data:`Pose`).

    Along the chain, per link a: ``z_a = exp(i phi_a)``; the centre-of-mass velocity per unit MCP rate
    ``dr_a/dq1 = p'_a + com_a Omega_a i z_a`` and its derivative ``p''_a + com_a (Omega'_a i - Omega_a^2) z_a``
    (``p'``, ``p''``: the same for the joint), which give ``M_red = sum m |dr/dq1|^2 + I Omega^2`` and
    ``dM_red/dq1 = 2 sum m Re(dr/dq1 conj(d2r/dq1^2)) + I Omega Omega'``.
    """
    chain = tuple((link.length, link.com, link.mass, link.izz) for link in links)
    q10 = params.initial_angles[0]
    rc = params.crank_radius
    cos_q10 = math.cos(q10)
    pulley = params.transmission == "pulley"
    solvers = tuple(rod.solve for rod in rods)
    linear = tuple(zip(params.initial_angles, params.coupling_ratios, strict=False)) if not rods else ()
    cos, sin = math.cos, math.sin

    def pose(q1: float) -> Pose:
        e1 = complex(cos(q1), sin(q1))
        if solvers:
            q, unit, jac, rate = [q1], [e1], [1.0], [0.0]
            j, jr, e = 1.0, 0.0, e1
            for solve in solvers:
                qk, e, g, g_rate = solve(e)
                jr = g_rate * j * j + g * jr  # d2q_k/dq1^2 by the chain rule
                j *= g
                q.append(qk)
                unit.append(e)
                jac.append(j)
                rate.append(jr)
        else:
            q = [q0 + ratio * (q1 - q10) for q0, ratio in linear]
            unit = [complex(cos(x), sin(x)) for x in q]
            jac = [ratio for _, ratio in linear]
            rate = [0.0] * len(q)
        directions, omega, omega_rate = [], [], []
        z, om, om_rate = 1.0 + 0.0j, 0.0, 0.0
        tip = joint_rate = joint_accel = 0.0j  # joint position, its d/dq1 and d2/dq1^2
        mass = dmass = 0.0
        for (length, com, m, izz), ek, jk, rk in zip(chain, unit, jac, rate, strict=True):
            z *= ek  # phi_a = phi_(a-1) + q_a
            om += jk
            om_rate += rk
            directions.append(z)
            omega.append(om)
            omega_rate.append(om_rate)
            turn = 1j * om * z
            bend = complex(-om * om, om_rate) * z
            com_rate = joint_rate + com * turn
            com_accel = joint_accel + com * bend
            mass += m * (com_rate.real * com_rate.real + com_rate.imag * com_rate.imag) + izz * om * om
            dmass += 2.0 * (m * (com_rate.real * com_accel.real + com_rate.imag * com_accel.imag) + izz * om * om_rate)
            tip += length * z
            joint_rate += length * turn
            joint_accel += length * bend
        if pulley:
            travel, lever = rc * (q1 - q10), rc
        else:
            travel, lever = rc * (cos_q10 - e1.real), rc * e1.imag
        return q, jac, rate, directions, omega, omega_rate, tip, joint_rate, travel, lever, mass, dmass

    return pose
