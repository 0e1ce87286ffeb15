"""The finger side of the plant: drive rod + coupled phalanges + contact, one integrator.

:class:`FingerSide` is what the ``phalanx_dynamics`` node wraps. Its input per macro step is the drive-rod
motor end ``x_drive = pulley_radius * theta / gear_ratio`` moving linearly ``x_drive + v_drive * t``; its
output is the rod force and the load torque it puts on the motor shaft, ``tau_load = -F_rod r_p / G``.
The node boundary sits at the compliant drive rod (docs/reference.md section 5); the stiff contact stays inside.

Equation of motion on the MCP angle q1 (coupling rods, section 4 eq. 7-9 reduced, see phalanx.py)::

    M_red(q1) qdd1 + 0.5 M_red'(q1) qd1^2 = F_rod s'(q1) + J^T tau_springs,friction + Q_gravity + Q_contact
    F_rod = k_rod (x_drive - s(q1)) + c_rod (v_drive - s'(q1) qd1)

with the coupling Jacobian ``J = dq/dq1`` and the drive-rod travel ``s(q1)`` of :meth:`FingerKinematics.pose`
(four-bar rods and slider-crank by default, see kinematics.py). The state integrated is
``(q1, qd1, bristle z, relaxed indentation r)``: the last is the Maxwell branch of a viscoelastic object
(contact.py), so a node and the in-process reference integrate it identically and a retune keeps it. Every
phalanx touches the object too, as a capsule of radius ``link_radius`` (capsule.py) with the pad's contact law
and a bristle and relaxed indentation of its own (``Q_contact`` sums pad and links); ``FingerState`` reports the
pad's force (what the fingertip sensor sees) apart from the links'.

Integrator: classical RK4 with a sub-step matched to the stiffness of the rod and the object
(:func:`matched_substep`): the longest step with ``omega_max h <= STABLE_OMEGA_H`` (0.8, well inside RK4's
stability region, |omega h| < 2.8), where ``omega_max`` is the fastest undamped mode of the rod and the contact
(linearised at :data:`REFERENCE_FORCE`) over the MCP range, and never shorter than ``substep`` (0.1 ms). The
stiffest preset (``rigid``, 100 N/mm) puts the fastest mode near 1 kHz: 0.118 ms, 9 sub-steps per 1 ms macro step;
the default ``rigid_padded`` (10 N/mm) allows 0.339 ms, 3 sub-steps (13 right-hand sides per step with the
output's). The bound takes the pad's lever alone; the phalanges' capsules act through levers no longer than the
tip's, and with every capsule pressing as hard as the pad the fastest mode rises by less than 1.8 times (omega h
at most 1.44), still inside RK4's stability region (2.8). The matched sub-step changes the default grasp's contact
force by < 1e-4 of the grip and the joint angles by < 1e-3 deg against the configured 0.1 ms (``test_finger.py``);
RK4 at 0.1 ms conserves energy to < 1e-6 relative over a free swing.
After each sub-step the joint stop is applied as an inelastic clamp (position held at the limit, velocity into
the limit set to zero: exact rest at the initial angles, no stiff penalty) and the stiction bristle is cut back
to the friction cone (slip). The hot path is plain floats: the q1-only terms come from :func:`pose_table`, a
cubic-spline table of the closed-form :meth:`FingerKinematics.pose` (tested against it), and the contact from the
contact laws of contact.py that the rest of the code uses (one copy of each formula).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from prosthesis_base.records import record
from prosthesis_sim.models import finger_kernel as kernel
from prosthesis_sim.models.contact import ObjectParams, contact_potential, object_preset
from prosthesis_sim.models.finger_kernel import kernel_constants
from prosthesis_sim.models.kinematics.chain import FingerKinematics, Pose
from prosthesis_sim.models.kinematics.links import return_spring_torque
from prosthesis_sim.models.kinematics.params import RANGE_MARGIN, FingerParams
from prosthesis_sim.models.phalanx import ReducedFinger
from prosthesis_sim.models.spline import not_a_knot_coefficients

__all__ = ["FingerParams", "FingerSide", "FingerState", "LinkContact", "ObjectParams", "object_for"]

#: what the kernel's ``evaluate`` returns: dq1/dt, dqd1/dt, dz/dt, dr/dt, normal force, tangential force (signed,
#: along the tangent), rod force, penetration depth, contact normal (x, y, z), tangent (x, y)
Evaluation = tuple[float, float, float, float, float, float, float, float, float, float, float, float, float]


@record
class LinkContact:
    """The contact of one phalanx's capsule with the object (palm frame, SI units; zeros without contact).

    ``normal_force`` [N] >= 0, ``tangential_force`` [N] the friction magnitude, ``force`` [N] the 3-vector ON the
    object, ``point`` [m] the capsule's axis point nearest the object, ``offset`` [m] its distance from the
    phalanx's proximal joint."""

    normal_force: float
    tangential_force: float
    force: tuple[float, float, float]
    point: tuple[float, float, float]
    offset: float


#: a capsule that does not touch the object
NO_CONTACT = LinkContact(0.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)


@record
class FingerState:
    """Finger-side outputs at the end of a macro step (SI units, palm frame).

    - ``positions`` [rad], ``velocities`` [rad/s]: one per joint name.
    - ``efforts`` [N*m]: torque the rods (drive rod through the crank, coupling rods) apply at each joint;
      ``sum(J_i * efforts_i) = rod_force * ds/dq1`` (virtual work, ``J = dq/dq1``). At the extension stop the
      stop reaction is taken at the MCP, so the coupling rods show the distal springs' preload carried to it.
    - ``rod_force`` [N]: drive-rod tension, > 0 pulls the finger closed.
    - ``motor_load_torque`` [N*m]: torque the rod puts on the motor shaft, ``-rod_force * r_p / G``.
    - ``contact_force`` [N]: force the pad exerts ON the object (3-vector); ``normal_force`` [N] >= 0 its normal
      part; ``tangential_force`` [N] >= 0 the magnitude of its friction part; ``slipping``: the bristle sits on the
      friction cone; ``in_contact``: the pad reaches the object's surface.
    - ``fingertip_position`` [m]: pad centre (distal tip).
    - ``object_relaxation`` [m]: relaxed indentation r of a viscoelastic object (0 for an elastic one).
    - ``link_contacts``: one :class:`LinkContact` per phalanx, proximal first: the capsules' contacts
      (capsule.py), which the fingertip sensor does not see.
    """

    time: float
    joint_names: tuple[str, ...]
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    efforts: tuple[float, ...]
    rod_force: float
    motor_load_torque: float
    contact_force: tuple[float, float, float]
    normal_force: float
    tangential_force: float
    slipping: bool
    in_contact: bool
    fingertip_position: tuple[float, float, float]
    contact_normal: tuple[float, float, float]
    object_relaxation: float
    link_contacts: tuple[LinkContact, ...] = ()

    @property
    def link_normal_forces(self) -> tuple[float, ...]:
        """Normal force of each phalanx's capsule on the object [N], proximal first."""
        return tuple(c.normal_force for c in self.link_contacts)


def object_for(finger: FingerParams, **overrides: Any) -> ObjectParams:
    """The object the finger parameters name: preset ``finger.object``, at ``finger.object_position`` if set."""
    if finger.object_position and "position" not in overrides:
        overrides["position"] = tuple(finger.object_position)
    return object_preset(finger.object, **overrides)


class FingerSide:
    """Finger + drive rod + contact integrated with fixed RK4 sub-steps; see the module docstring."""

    def __init__(self, finger: FingerParams, obj: ObjectParams) -> None:
        self.finger = finger
        self.kinematics = FingerKinematics(finger)
        self.reduced = ReducedFinger(self.kinematics)
        self._table = pose_table(finger, self.kinematics, self.reduced)  # object-independent
        self._q1_min = self.kinematics.q1_min
        self._q1_max = self.kinematics.q1_max
        self._torque_per_force = finger.pulley_radius / finger.gear_ratio
        self._link_out = np.zeros(kernel.MAX_LINKS * kernel.LINK_OUT)  # the kernel's per-link outputs, reused
        self._obj_vel = (0.0, 0.0, 0.0)
        self._set_object(obj)
        self.reset()

    def _set_object(self, obj: ObjectParams) -> None:
        self.obj = obj
        self._center = obj.center
        self._kernel = _Kernel(self.finger, obj, self.kinematics, self._table)
        #: the RK4 sub-step [s] this rod and object allow (module docstring)
        self.substep = matched_substep(self.finger, obj, self._table)

    # --- state ----------------------------------------------------------------------------------

    def reset(self, q1: float | None = None, velocity: float = 0.0, x_drive: float | None = None,
              relaxation: float = 0.0) -> FingerState:
        """Put the finger at MCP angle ``q1`` [rad] (default: rest pose), MCP rate ``velocity`` [rad/s], the
        drive-rod motor end at ``x_drive`` [m] (default: where the rod is unstretched) and the object's relaxed
        indentation at ``relaxation`` [m] (default: a rested object)."""
        self.time = 0.0
        q1 = self.kinematics.q1_min if q1 is None else float(q1)
        #: the integrator state: MCP angle, MCP rate, bristle displacement, relaxed indentation of the object
        self._y = (q1, float(velocity), 0.0, float(relaxation))
        #: the phalanges' capsule states (bristle, relaxed indentation) per link, advanced in place by the kernel
        self._links = np.zeros(2 * kernel.MAX_LINKS)
        self._x_drive = self.kinematics.rod_displacement(q1) if x_drive is None else float(x_drive)
        self._v_drive = 0.0
        self._slipping = False
        self.state = self._output()
        return self.state

    def set_object_position(
        self, position: Sequence[float], velocity: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Place the object centre [m] (palm frame) and let it move at ``velocity`` [m/s] from now on.

        Moving the object tangentially under a held grip provokes slip; moving it away, force drops.
        """
        z = float(position[2]) if len(position) > 2 else self._center[2]
        self._center = (float(position[0]), float(position[1]), z)
        v = tuple(float(x) for x in velocity) + (0.0,) * (3 - len(velocity))
        self._obj_vel = (v[0], v[1], v[2])

    def set_object(self, obj: ObjectParams) -> None:
        """Swap the grasped object (keeps the finger state; the bristle restarts, the new object is rested)."""
        self._set_object(obj)
        q1, w, _, _ = self._y
        self._y = (q1, w, 0.0, 0.0)
        self._links = np.zeros(2 * kernel.MAX_LINKS)

    @property
    def object_position(self) -> tuple[float, float, float]:
        return self._center

    def retune(self, finger: FingerParams, obj: ObjectParams) -> None:
        """Take new parameters between two steps, keeping the motion: MCP angle and rate, bristle, the object's
        relaxed indentation, drive-rod end, slip flag, time, and the object's pose and motion while it is the same
        object (a new one is placed where its parameters say, rested, as :meth:`set_object` does)."""
        same_object = obj == self.obj
        motion = (self.time, self._y, self._links, self._x_drive, self._v_drive, self._slipping)
        pose = (self._center, self._obj_vel)
        FingerSide.__init__(self, finger, obj)
        self.time, self._y, self._links, self._x_drive, self._v_drive, self._slipping = motion
        if same_object:
            self._center, self._obj_vel = pose
        else:
            q1, w, _, _ = self._y
            self._y = (q1, w, 0.0, 0.0)
            self._links = np.zeros(2 * kernel.MAX_LINKS)
        self.state = self._output()

    # --- dynamics -------------------------------------------------------------------------------

    def advance(self, dt: float, x_drive: float, v_drive: float = 0.0) -> FingerState:
        """Integrate exactly ``dt`` [s] with the drive-rod motor end at ``x_drive + v_drive * t`` [m, m/s]."""
        self._integrate(dt, x_drive, v_drive)
        self.state = self._output()
        return self.state

    def advance_load(self, dt: float, x_drive: float, v_drive: float = 0.0) -> float:
        """:meth:`advance` for the rod exchanges within a macro step: the same integration, but only the new
        state's ``motor_load_torque`` [N*m] is computed (the rest of :class:`FingerState`, the joints' efforts
        above all, costs most of a step); ``state`` is left as it was, so the macro step ends with :meth:`advance`."""
        self._integrate(dt, x_drive, v_drive)
        return self._motor_load_torque(self._evaluate()[6])

    def _motor_load_torque(self, rod: float) -> float:
        """The rod force ``rod`` [N] as the load on the motor shaft [N*m]."""
        return -rod * self._torque_per_force

    def _integrate(self, dt: float, x_drive: float, v_drive: float) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt = {dt} s: must be positive")
        n_sub = max(1, math.ceil(dt / self.substep - 1e-9))
        self._y, self._slipping = self._kernel.integrate(
            n_sub, dt / n_sub, self._y, self._slipping, self._links, x_drive, v_drive, self._center, self._obj_vel
        )
        cx, cy, cz = self._center
        ox, oy, oz = self._obj_vel
        self._center = (cx + ox * dt, cy + oy * dt, cz + oz * dt)
        self._x_drive = x_drive + v_drive * dt
        self._v_drive = v_drive
        self.time += dt

    # --- outputs --------------------------------------------------------------------------------

    def _evaluate(self, out: npt.NDArray[np.float64] | None = None) -> Evaluation:
        """The kernel's right-hand side and contact terms at the present state (the links' into ``out``)."""
        links = self._link_out if out is None else out
        return self._kernel.evaluate(0.0, *self._y, self._links, self._x_drive, self._v_drive, self._center,
                                     self._obj_vel, links)

    def _output(self) -> FingerState:
        q1, w, _, relaxed = self._y
        links = self._link_out
        _, wd, _, _, fn, ft, rod, depth, nx, ny, nz, tx, ty = self._evaluate(links)
        at_stop = (q1 <= self._q1_min and wd < 0.0) or (q1 >= self._q1_max and wd > 0.0)
        if at_stop:
            wd = 0.0
        pose = self.kinematics.pose(q1)
        q, jac = pose.angles, pose.ratios
        qd = [j * w for j in jac]
        tip = (pose.tip.real, pose.tip.imag, 0.0)
        pad_force = (fn * nx + ft * tx, fn * ny + ft * ty, fn * nz)
        contacts = _link_contacts(links, self.finger.link_lengths)
        efforts = self._joint_efforts(pose, w, wd, pad_force, at_stop, rod, contacts)
        return FingerState(
            time=self.time,
            joint_names=tuple(self.finger.joint_names),
            positions=tuple(q),
            velocities=tuple(qd),
            efforts=tuple(efforts),
            rod_force=rod,
            motor_load_torque=self._motor_load_torque(rod),
            contact_force=(-pad_force[0], -pad_force[1], -pad_force[2]),
            normal_force=fn,
            tangential_force=abs(ft),
            slipping=self._slipping and fn > 0.0,
            in_contact=fn > 0.0 or depth > self.obj.relaxation_fraction * relaxed,
            fingertip_position=tip,
            contact_normal=(nx, ny, nz),
            object_relaxation=relaxed,
            link_contacts=contacts,
        )

    def _joint_efforts(
        self,
        pose: Pose,
        w: float,
        wd: float,
        pad_force: tuple[float, float, float],
        at_stop: bool,
        rod: float,
        contacts: Sequence[LinkContact] = (),
    ) -> list[float]:
        """Rod torques per joint: planar Newton-Euler balance of each outboard sub-chain (see FingerState).

        Joint accelerations ``qdd = J qdd1 + dJ/dq1 qd1^2``; springs and friction per joint from phalanx.py.
        """
        f = self.finger
        q, jac, links_dir, omega, omega_rate, tip = (pose.angles, pose.ratios, pose.directions, pose.link_rates,
                                                     pose.link_accelerations, pose.tip)
        links = self.reduced.links
        gx, gy = float(f.gravity[0]), float(f.gravity[1])
        jx = jy = 0.0  # joint position
        ax = ay = 0.0  # joint acceleration
        joints = []
        coms = []
        for i, link in enumerate(links):
            joints.append((jx, jy))
            om = omega[i] * w  # link angular velocity
            alpha = omega[i] * wd + omega_rate[i] * w * w
            cp, sp = links_dir[i].real, links_dir[i].imag
            r = link.com
            cx, cy = jx + r * cp, jy + r * sp
            acx = ax - alpha * r * sp - om * om * r * cp
            acy = ay + alpha * r * cp - om * om * r * sp
            m = link.mass
            coms.append((cx, cy, m * (acx - gx), m * (acy - gy), link.izz * alpha))
            length = link.length
            ax += -alpha * length * sp - om * om * length * cp
            ay += alpha * length * cp - om * om * length * sp
            jx += length * cp
            jy += length * sp
        passive = self._passive_torques(q, [j * w for j in jac])
        efforts = []
        for i, (px, py) in enumerate(joints):
            inertial = sum((cx - px) * fy - (cy - py) * fx + nz for cx, cy, fx, fy, nz in coms[i:])
            contact = (tip.real - px) * pad_force[1] - (tip.imag - py) * pad_force[0]
            for c in contacts[i:]:
                if c.normal_force > 0.0:  # a link that does not touch leaves the pad's arithmetic alone
                    (lx, ly, _), (fx, fy, _) = c.point, c.force  # the force ON the object: minus the one on the link
                    contact -= (lx - px) * fy - (ly - py) * fx
            efforts.append(inertial - contact - passive[i])
        if at_stop:
            # the stop on the proximal phalanx carries whatever the rod does not
            rod_q1 = rod * pose.lever
            efforts[0] -= sum(j * e for j, e in zip(jac, efforts, strict=True)) - rod_q1
        return efforts

    def _passive_torques(self, q: Sequence[float], qd: Sequence[float]) -> list[float]:
        """:func:`return_spring_torque` + ``joint_friction_torque`` per joint, in plain floats (hot path;
        the same formulas, tested against them)."""
        f = self.finger
        v, tanh = f.friction_velocity, math.tanh
        return [-(k * (qi - q0) + pre) - (b * wi + mu * tanh(wi / v)) for qi, q0, k, pre, wi, b, mu in zip(
            q, f.initial_angles, f.return_spring_stiffness, f.return_spring_preload, qd, f.joint_damping,
            f.joint_friction, strict=True)]

    def energy(self) -> float:
        """Kinetic + return-spring + rod + contact/bristle elastic + gravity potential energy [J]."""
        q1, w, z, relaxed = self._y
        pose = self.kinematics.pose(q1)
        q, links_dir, travel = pose.angles, pose.directions, pose.travel
        red = self.reduced
        kinetic = 0.5 * pose.mass * w * w
        f = self.finger
        spring = sum(0.5 * k * (qk - q0) ** 2 + pre * (qk - q0) for qk, q0, k, pre in zip(
            q, f.initial_angles, f.return_spring_stiffness, f.return_spring_preload, strict=True))
        stretch = self._x_drive - travel
        rod = 0.5 * f.rod_stiffness * stretch * stretch
        depth = self._evaluate()[7]
        obj = self.obj
        contact = contact_potential(obj.contact_stiffness, obj.contact_exponent, obj.relaxation_fraction, depth,
                                    relaxed) + 0.5 * obj.tangential_stiffness * z * z
        links = np.zeros(kernel.MAX_LINKS * kernel.LINK_OUT)
        self._evaluate(links)
        for a in range(self.finger.n_joints):
            za, ra = float(self._links[2 * a]), float(self._links[2 * a + 1])
            depth_a = float(links[a * kernel.LINK_OUT + kernel.L_DEPTH])
            contact += contact_potential(obj.contact_stiffness, obj.contact_exponent, obj.relaxation_fraction,
                                         max(depth_a, 0.0), ra) + 0.5 * obj.tangential_stiffness * za * za
        return kinetic + spring + rod + contact + red.gravity_potential(links_dir)


#: MCP-angle spacing [rad] of the kernel's table of the pose; its cubic-spline error is ~1e-13 relative (tested)
TABLE_STEP = 2.0e-3
#: the table's columns (functions of q1 only): drive-rod travel and lever, M_red and dM_red/dq1, return-spring
#: torque on q1, viscous friction coefficient sum b_i J_i^2, fingertip x, y and d/dq1, gravity on q1, J_1..J_3,
#: then x, y, dx/dq1, dy/dq1 of joints 2..4 (the capsules' ends; zero for a joint the finger does not have)
TABLE_COLUMNS = 26
MAX_COUPLED = 3


def pose_table(finger: FingerParams, kinematics: FingerKinematics, reduced: ReducedFinger
               ) -> tuple[int, list[tuple[float, ...]]]:
    """The q1-only part of the equation of motion, from :meth:`FingerKinematics.pose` (the closed form), as a
    C2 cubic spline over the MCP range (plus :data:`RANGE_MARGIN`), one tuple of polynomial coefficients per cell.

    Returns ``(rest cell, rows)``: the grid is ``q1_0 + TABLE_STEP * (k - rest cell)``, so the rest pose is a node
    and the finger at rest sees the closed form exactly; each row holds ``c0..c3`` (ascending powers of
    ``q1 - cell start``) of each of the :data:`TABLE_COLUMNS` columns in turn."""
    q10 = kinematics.q1_min
    rest_cell = math.ceil(RANGE_MARGIN / TABLE_STEP)
    cells = rest_cell + math.ceil((kinematics.q1_max + RANGE_MARGIN - q10) / TABLE_STEP)
    grid = q10 + TABLE_STEP * (np.arange(cells + 1) - rest_cell)
    damping = [float(b) for b in finger.joint_damping]
    values = np.zeros((grid.size, TABLE_COLUMNS))
    for i, q1 in enumerate(grid):
        pose = kinematics.pose(float(q1))
        jac = pose.ratios
        spring = sum(j * s for j, s in zip(jac, return_spring_torque(finger, pose.angles).tolist(), strict=True))
        viscous = sum(b * j * j for b, j in zip(damping, jac, strict=True))
        gravity = reduced.gravity_force(pose.directions, pose.link_rates) if reduced.has_gravity else 0.0
        coupled = [*jac[1:], *[0.0] * (MAX_COUPLED + 1 - len(jac))]
        values[i] = (pose.travel, pose.lever, pose.mass, pose.mass_rate, spring, viscous, pose.tip.real, pose.tip.imag,
                     pose.tip_rate.real, pose.tip_rate.imag, gravity, *coupled, *_joint_columns(finger, pose))
    coefficients = not_a_knot_coefficients(values, TABLE_STEP)  # (power 0..3, cell, column): no BLAS, no LAPACK
    rows = [tuple(coefficients[:, i, :].T.ravel().tolist()) for i in range(cells)]
    return rest_cell, rows


def _joint_columns(finger: FingerParams, pose: Pose) -> list[float]:
    """x, y, dx/dq1, dy/dq1 of every joint after the MCP (zeros up to :data:`MAX_COUPLED` joints)."""
    joint = rate = 0.0j
    columns: list[float] = []
    for length, z, om in zip(finger.link_lengths[:-1], pose.directions, pose.link_rates, strict=False):
        joint += length * z
        rate += length * 1j * om * z
        columns += [joint.real, joint.imag, rate.real, rate.imag]
    return columns + [0.0] * (4 * MAX_COUPLED - len(columns))


def _link_contacts(out: npt.NDArray[np.float64], lengths: Sequence[float]) -> tuple[LinkContact, ...]:
    """The phalanges' contacts from the kernel's ``out``, one per link length (:data:`NO_CONTACT` where a capsule
    does not touch)."""
    contacts = []
    for a, length in enumerate(lengths):
        o = a * kernel.LINK_OUT
        fn = float(out[o + kernel.L_FN])
        if fn <= 0.0:
            contacts.append(NO_CONTACT)
            continue
        ft = float(out[o + kernel.L_FT])
        nx, ny = float(out[o + kernel.L_NX]), float(out[o + kernel.L_NY])
        th = math.hypot(nx, ny)
        tx, ty = (-ny / th, nx / th) if th > 0.0 else (1.0, 0.0)
        point = (float(out[o + kernel.L_PX]), float(out[o + kernel.L_PY]), 0.0)
        contacts.append(LinkContact(fn, abs(ft), (-(fn * nx + ft * tx), -(fn * ny + ft * ty), 0.0), point,
                                    float(out[o + kernel.L_S]) * length))
    return tuple(contacts)


#: RK4 sub-step bound on the fastest undamped mode (module docstring)
STABLE_OMEGA_H = 0.8
#: [N] contact force at which a nonlinear contact law (exponent > 1) is linearised for the fastest mode
REFERENCE_FORCE = 100.0


def matched_substep(finger: FingerParams, obj: ObjectParams, table: tuple[int, list[tuple[float, ...]]]) -> float:
    """The longest RK4 sub-step [s] with ``omega_max h <= STABLE_OMEGA_H``, never shorter than ``finger.substep``.

    ``omega_max^2 = max over q1 of (k_rod s'^2 + (k_n + k_t) |dp/dq1|^2) / M_red``: rod, normal contact stiffness
    ``k_n = n F / x`` at ``F = REFERENCE_FORCE`` (the secant of ``k x^n``; ``k`` itself for a linear law) and the
    stiction bristle, all acting through the pad's lever ``dp/dq1``, on the reduced inertia (table nodes)."""
    n = obj.contact_exponent
    depth = (REFERENCE_FORCE / obj.contact_stiffness) ** (1.0 / n)
    k_contact = n * REFERENCE_FORCE / depth + obj.tangential_stiffness
    width = 4 * TABLE_COLUMNS
    omega2 = 0.0
    for row in table[1]:
        lever, mass, tip_dx, tip_dy = row[4], row[8], row[32], row[36]  # c0 of columns 1, 2, 8, 9
        assert len(row) == width
        stiffness = finger.rod_stiffness * lever * lever + k_contact * (tip_dx * tip_dx + tip_dy * tip_dy)
        omega2 = max(omega2, stiffness / mass)
    return max(finger.substep, STABLE_OMEGA_H / math.sqrt(omega2)) if omega2 > 0.0 else finger.substep


class _Kernel:
    """The hot path (:mod:`finger_kernel`, compiled): RK4 sub-steps on (q1, qd1, bristle, relaxed indentation).

    The q1-only terms come from :func:`pose_table` (the closed-form pose, tabulated), the contact from the
    contact laws of contact.py (``NUMBA_DISABLE_JIT=1`` runs the same functions interpreted).
    """

    def __init__(self, finger: FingerParams, obj: ObjectParams, kinematics: FingerKinematics,
                 table: tuple[int, list[tuple[float, ...]]]) -> None:
        rest_cell, rows = table
        mu0, mu1, mu2, mu3 = (*finger.joint_friction, 0.0, 0.0, 0.0)[:MAX_COUPLED + 1]
        k = kernel_constants((
            kinematics.q1_min, 1.0 / TABLE_STEP, TABLE_STEP, finger.rod_stiffness, finger.rod_damping,
            finger.friction_velocity, mu0, mu1, mu2, mu3, obj.radius + finger.pad_radius,
            1.0 if obj.shape == "cylinder" else 0.0, obj.contact_stiffness, obj.contact_exponent,
            obj.contact_damping, obj.relaxation_fraction, obj.relaxation_time, obj.friction_coefficient,
            obj.tangential_stiffness, obj.tangential_damping, kinematics.q1_min, kinematics.q1_max,
            float(finger.n_joints), *_link_reaches(finger, obj)))
        cells = np.ascontiguousarray(np.array(rows, dtype=np.float64))

        def evaluate(tau: float, q1: float, w: float, z: float, relaxed: float, links: npt.NDArray[np.float64],
                     x0: float, vd: float, center: tuple[float, float, float], ovel: tuple[float, float, float],
                     out: npt.NDArray[np.float64]) -> Evaluation:
            result: Evaluation = kernel.evaluate(tau, q1, w, z, relaxed, links, x0, vd, center, ovel, cells,
                                                 rest_cell, k, out)
            return result

        def integrate(n_sub: int, h: float, y: tuple[float, float, float, float], slipping: bool,
                      links: npt.NDArray[np.float64], x0: float, vd: float, center: tuple[float, float, float],
                      ovel: tuple[float, float, float]) -> tuple[tuple[float, float, float, float], bool]:
            state, slip = kernel.integrate(n_sub, h, y, slipping, links, x0, vd, center, ovel, cells, rest_cell, k)
            return state, bool(slip)

        self.evaluate = evaluate
        self.integrate = integrate
        # compiled (or loaded from numba's cache) now, not at the first step: a node constructs its finger before
        # it publishes, so the plant never runs on while this one is stuck compiling (1 s and more)
        integrate(0, 0.0, (0.0, 0.0, 0.0, 0.0), False, np.zeros(2 * kernel.MAX_LINKS), 0.0, 0.0, (0.0, 0.0, 0.0),
                  (0.0, 0.0, 0.0))


def _link_reaches(finger: FingerParams, obj: ObjectParams) -> list[float]:
    """Object radius + capsule radius per link (:data:`kernel.MAX_LINKS` entries; one radius for all or one each)."""
    radii = finger.link_radius if len(finger.link_radius) > 1 else finger.link_radius * finger.n_joints
    return [obj.radius + r for r in radii] + [0.0] * (kernel.MAX_LINKS - finger.n_joints)
