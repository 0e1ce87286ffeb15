"""The finger side of the plant: drive rod + rigidly coupled phalanges + contact, one integrator.

:class:`FingerSide` is what the ``phalanx_dynamics`` node wraps. Its input per macro step is the drive-rod
motor end ``x_drive = pulley_radius * theta / gear_ratio`` moving linearly ``x_drive + v_drive * t``; its
output is the rod force and the load torque it puts on the motor shaft, ``tau_load = -F_rod r_p / G``.
The node boundary sits at the compliant drive rod (REFERENCE.md section 5); the stiff contact stays inside.

Equation of motion on the MCP angle q1 (rigid coupling rods, section 4 eq. 7-9 reduced, see phalanx.py)::

    M_red(q1) qdd1 + 0.5 M_red'(q1) qd1^2 = F_rod r_c sin(q1) + Q_spring + Q_friction + Q_gravity + Q_contact
    F_rod = k_rod (x_drive - s(q1)) + c_rod (v_drive - r_c sin(q1) qd1),   s = r_c (cos q1_0 - cos q1)

Integrator: classical RK4 with a fixed sub-step (``substep``, 0.1 ms default: 10 per 1 ms macro step). The
stiffest preset (``rigid``, 100 N/mm) puts the fastest mode near 1 kHz; RK4 at 0.1 ms stays well inside
its stability region (omega h ~ 0.6 < 2.8) and conserves energy to < 1e-6 relative over a free swing.
After each sub-step the joint stop is applied as an inelastic clamp (position held at the limit, velocity into
the limit set to zero: exact rest at the initial angles, no stiff penalty) and the stiction bristle is cut back
to the friction cone (slip). The hot path is plain floats: no numpy, no allocation beyond float tuples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from prosthesis_sim.models.contact import ObjectParams, hunt_crossley_potential, object_preset
from prosthesis_sim.models.kinematics import FingerKinematics, FingerParams
from prosthesis_sim.models.phalanx import ReducedFinger

__all__ = ["FingerParams", "FingerSide", "FingerState", "ObjectParams", "object_for"]


@dataclass(frozen=True)
class FingerState:
    """Finger-side outputs at the end of a macro step (SI units, palm frame).

    - ``positions`` [rad], ``velocities`` [rad/s]: one per joint name.
    - ``efforts`` [N*m]: torque the rods (drive rod through the crank, coupling rods) apply at each joint;
      ``sum(c_i * efforts_i) = rod_force * r_c sin(q1)``. At the extension stop the stop reaction is taken at
      the MCP, so the coupling rods show the distal springs' preload carried to it.
    - ``rod_force`` [N]: drive-rod tension, > 0 pulls the finger closed.
    - ``motor_load_torque`` [N*m]: torque the rod puts on the motor shaft, ``-rod_force * r_p / G``.
    - ``contact_force`` [N]: force the pad exerts ON the object (3-vector); ``normal_force`` [N] >= 0 its normal
      part; ``tangential_force`` [N] >= 0 the magnitude of its friction part; ``slipping``: the bristle sits on the
      friction cone; ``in_contact``: pad and object overlap.
    - ``fingertip_position`` [m]: pad centre (distal tip).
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


def object_for(finger: FingerParams, **overrides: Any) -> ObjectParams:
    """The object the finger parameters name: preset ``finger.object``, at ``finger.object_position`` if set."""
    if finger.object_position and "position" not in overrides:
        overrides["position"] = tuple(finger.object_position)
    return object_preset(finger.object, **overrides)


class FingerSide:
    """Finger + drive rod + contact integrated with fixed RK4 sub-steps; see the module docstring."""

    def __init__(self, finger: FingerParams, obj: ObjectParams) -> None:
        self.finger = finger
        self.obj = obj
        self.kinematics = FingerKinematics(finger)
        self.reduced = ReducedFinger(finger)
        red = self.reduced
        n = finger.n_joints
        c = finger.coupling_ratios
        self._n = n
        self._q10 = finger.initial_angles[0]
        self._cos_q10 = math.cos(self._q10)
        self._q1_min = self.kinematics.q1_min
        self._q1_max = self.kinematics.q1_max
        self._phi0 = tuple(red.phi0)
        self._rate = tuple(red.rate)
        self._lengths = tuple(float(x) for x in finger.link_lengths)
        self._tip_terms = tuple(zip(self._lengths, self._phi0, self._rate, strict=True))
        self._mass_a = red.a_const
        pairs = []
        idx = 0
        for a in range(n):
            for b in range(a + 1, n):
                coeff, _alpha, sigma = red.pairs[idx]
                pairs.append((a, b, coeff, coeff * sigma))
                idx += 1
        self._pairs = tuple(pairs)
        self._k_spring = sum(ci * ci * k for ci, k in zip(c, finger.return_spring_stiffness, strict=True))
        self._preload = sum(ci * p for ci, p in zip(c, finger.return_spring_preload, strict=True))
        self._damp = sum(ci * ci * b for ci, b in zip(c, finger.joint_damping, strict=True))
        self._v_fric = finger.friction_velocity
        # joint i turns c_i times as fast as the MCP: its Coulomb torque mu_i tanh(c_i w / v), reduced by c_i
        self._coulomb_terms = tuple((ci * mu, ci / self._v_fric)
                                    for ci, mu in zip(c, finger.joint_friction, strict=True) if mu)
        self._rc = finger.crank_radius
        self._k_rod = finger.rod_stiffness
        self._c_rod = finger.rod_damping
        self._torque_per_force = finger.pulley_radius / finger.gear_ratio
        self._pad = finger.pad_radius
        self._set_object(obj)
        self._obj_vel = (0.0, 0.0, 0.0)
        self.reset()

    @property
    def _kernel(self) -> _Kernel:
        return self.__kernel

    def _set_object(self, obj: ObjectParams) -> None:
        self.obj = obj
        self._center = obj.center
        self._reach = obj.radius + self._pad
        self._cylinder = obj.shape == "cylinder"
        self._k_c = obj.contact_stiffness
        self._n_c = obj.contact_exponent
        self._d_c = obj.contact_damping
        self._mu = obj.friction_coefficient
        self._k_t = obj.tangential_stiffness
        self._c_t = obj.tangential_damping
        self.__kernel = _Kernel(self)

    # --- state ----------------------------------------------------------------------------------

    def reset(self, q1: float | None = None, velocity: float = 0.0, x_drive: float | None = None) -> FingerState:
        """Put the finger at MCP angle ``q1`` [rad] (default: rest pose), MCP rate ``velocity`` [rad/s] and the
        drive-rod motor end at ``x_drive`` [m] (default: where the rod is unstretched)."""
        self.time = 0.0
        self._q1 = self._q10 if q1 is None else float(q1)
        self._w = float(velocity)
        self._z = 0.0
        self._x_drive = self.kinematics.rod_displacement(self._q1) if x_drive is None else float(x_drive)
        self._v_drive = 0.0
        self._slipping = False
        self.state = self._output(self._x_drive, 0.0)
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
        """Swap the grasped object (keeps the finger state; the bristle restarts)."""
        self._set_object(obj)
        self._z = 0.0

    @property
    def object_position(self) -> tuple[float, float, float]:
        return self._center

    # --- dynamics -------------------------------------------------------------------------------

    def _rhs(
        self, tau: float, q1: float, w: float, z: float, x0: float, vd: float
    ) -> tuple[float, float, float, float, float]:
        """(dq1, dw, dz, normal force, rod force) at local time ``tau`` in the macro step."""
        return self._kernel.rhs(tau, q1, w, z, x0, vd, self._center, self._obj_vel)

    def advance(self, dt: float, x_drive: float, v_drive: float = 0.0) -> FingerState:
        """Integrate exactly ``dt`` [s] with the drive-rod motor end at ``x_drive + v_drive * t`` [m, m/s]."""
        if not dt > 0.0:
            raise ValueError(f"dt = {dt} s: must be positive")
        n_sub = max(1, math.ceil(dt / self.finger.substep - 1e-9))
        q1, w, z, slipping = self._kernel.integrate(
            n_sub, dt / n_sub, self._q1, self._w, self._z, self._slipping, x_drive, v_drive, self._center, self._obj_vel
        )
        cx, cy, cz = self._center
        ox, oy, oz = self._obj_vel
        self._center = (cx + ox * dt, cy + oy * dt, cz + oz * dt)
        self._q1, self._w, self._z = q1, w, z
        self._slipping = slipping
        self._x_drive = x_drive + v_drive * dt
        self._v_drive = v_drive
        self.time += dt
        self.state = self._output(self._x_drive, v_drive)
        return self.state

    # --- outputs --------------------------------------------------------------------------------

    def _output(self, x_drive: float, v_drive: float) -> FingerState:
        q1, w, z = self._q1, self._w, self._z
        _, wd, _, fn, rod = self._rhs(0.0, q1, w, z, x_drive, v_drive)
        at_stop = (q1 <= self._q1_min and wd < 0.0) or (q1 >= self._q1_max and wd > 0.0)
        if at_stop:
            wd = 0.0
        f = self.finger
        dq = q1 - self._q10
        c = f.coupling_ratios
        q = [q0 + ci * dq for q0, ci in zip(f.initial_angles, c, strict=True)]
        qd = [ci * w for ci in c]
        tip, pad_force, normal, ft_mag = self._contact_forces(q1, w, z, fn)
        efforts = self._joint_efforts(q, qd, wd, tip, pad_force, at_stop)
        return FingerState(
            time=self.time,
            joint_names=tuple(f.joint_names),
            positions=tuple(q),
            velocities=tuple(qd),
            efforts=tuple(efforts),
            rod_force=rod,
            motor_load_torque=-rod * self._torque_per_force,
            contact_force=(-pad_force[0], -pad_force[1], -pad_force[2]),
            normal_force=fn,
            tangential_force=ft_mag,
            slipping=self._slipping and fn > 0.0,
            in_contact=fn > 0.0 or self._depth(tip) > 0.0,
            fingertip_position=tip,
            contact_normal=normal,
        )

    def _depth(self, tip: tuple[float, float, float]) -> float:
        cx, cy, cz = self._center
        dz = 0.0 if self._cylinder else tip[2] - cz
        return self._reach - math.sqrt((tip[0] - cx) ** 2 + (tip[1] - cy) ** 2 + dz * dz)

    def _contact_forces(
        self, q1: float, w: float, z: float, fn: float
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float], float]:
        """Tip position, force on the pad, contact normal and friction magnitude at the current state."""
        px, py, jx, jy = self._tip_and_rate(q1)
        tip = (px, py, 0.0)
        cx, cy, cz = self._center
        dx, dy = tip[0] - cx, tip[1] - cy
        dz = 0.0 if self._cylinder else -cz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if dist < 1e-12:
            return tip, (0.0, 0.0, 0.0), (0.0, -1.0, 0.0), 0.0
        nx, ny, nz = dx / dist, dy / dist, dz / dist
        if fn <= 0.0:
            return tip, (0.0, 0.0, 0.0), (nx, ny, nz), 0.0
        ox, oy, _ = self._obj_vel
        th = math.hypot(nx, ny)
        tx, ty = -ny / th, nx / th
        vt = tx * (jx * w - ox) + ty * (jy * w - oy)
        limit = self._mu * fn
        ft = min(max(-(self._k_t * z + self._c_t * vt), -limit), limit)
        return tip, (fn * nx + ft * tx, fn * ny + ft * ty, fn * nz), (nx, ny, nz), abs(ft)

    def _tip_and_rate(self, q1: float) -> tuple[float, float, float, float]:
        """Fingertip (x, y) and d(x, y)/dq1 in plain floats."""
        dq = q1 - self._q10
        px = py = jx = jy = 0.0
        for length, phi0, rate in self._tip_terms:
            ca, sa = math.cos(phi0 + rate * dq), math.sin(phi0 + rate * dq)
            px += length * ca
            py += length * sa
            jx -= length * rate * sa
            jy += length * rate * ca
        return px, py, jx, jy

    def _joint_efforts(
        self,
        q: list[float],
        qd: list[float],
        wd: float,
        tip: tuple[float, float, float],
        pad_force: tuple[float, float, float],
        at_stop: bool,
    ) -> list[float]:
        """Rod torques per joint: planar Newton-Euler balance of each outboard sub-chain (see FingerState)."""
        f = self.finger
        links = self.reduced.links
        n = self._n
        gx, gy = float(f.gravity[0]), float(f.gravity[1])
        phi = 0.0
        omega = 0.0
        alpha = 0.0
        jx = jy = 0.0  # joint position
        ax = ay = 0.0  # joint acceleration
        joints = []
        coms = []
        for i in range(n):
            joints.append((jx, jy))
            phi += q[i]
            omega += qd[i]
            alpha += f.coupling_ratios[i] * wd
            cp, sp = math.cos(phi), math.sin(phi)
            r = links[i].com
            cx, cy = jx + r * cp, jy + r * sp
            acx = ax - alpha * r * sp - omega * omega * r * cp
            acy = ay + alpha * r * cp - omega * omega * r * sp
            m = links[i].mass
            coms.append((cx, cy, m * (acx - gx), m * (acy - gy), links[i].izz * alpha))
            length = links[i].length
            ax += -alpha * length * sp - omega * omega * length * cp
            ay += alpha * length * cp - omega * omega * length * sp
            jx += length * cp
            jy += length * sp
        efforts = []
        for i in range(n):
            px, py = joints[i]
            inertial = 0.0
            for k in range(i, n):
                cx, cy, fx, fy, nz = coms[k]
                inertial += (cx - px) * fy - (cy - py) * fx + nz
            contact = (tip[0] - px) * pad_force[1] - (tip[1] - py) * pad_force[0]
            spring = -(f.return_spring_stiffness[i] * (q[i] - f.initial_angles[i]) + f.return_spring_preload[i])
            friction = -(f.joint_damping[i] * qd[i] + f.joint_friction[i] * math.tanh(qd[i] / self._v_fric))
            efforts.append(inertial - contact - spring - friction)
        if at_stop:
            # the stop on the proximal phalanx carries whatever the rod does not
            rod_q1 = self.state_rod_torque(q[0])
            efforts[0] -= sum(ci * e for ci, e in zip(f.coupling_ratios, efforts, strict=True)) - rod_q1
        return efforts

    def state_rod_torque(self, q1: float) -> float:
        """Drive-rod torque on q1 at the current rod stretch [N*m]."""
        s = self._rc * (self._cos_q10 - math.cos(q1))
        rod = self._k_rod * (self._x_drive - s) + self._c_rod * (self._v_drive - self._rc * math.sin(q1) * self._w)
        return rod * self._rc * math.sin(q1)

    def energy(self) -> float:
        """Kinetic + return-spring + rod + contact/bristle elastic + gravity potential energy [J]."""
        q1, w = self._q1, self._w
        dq = q1 - self._q10
        kinetic = 0.5 * self.reduced.mass(q1) * w * w
        spring = 0.5 * self._k_spring * dq * dq + self._preload * dq
        stretch = self._x_drive - self._rc * (self._cos_q10 - math.cos(q1))
        rod = 0.5 * self._k_rod * stretch * stretch
        px, py, _, _ = self._tip_and_rate(q1)
        depth = self._depth((px, py, 0.0))
        contact = hunt_crossley_potential(self._k_c, self._n_c, depth) + 0.5 * self._k_t * self._z**2
        return kinetic + spring + rod + contact + self.reduced.gravity_potential(q1)


class _Kernel:
    """The hot path: RK4 sub-steps on (q1, qd1, bristle) in plain floats, constants bound as locals."""

    def __init__(self, side: FingerSide) -> None:
        tip_terms = side._tip_terms
        pairs = side._pairs
        mass_a = side._mass_a
        q10 = side._q10
        cos_q10 = side._cos_q10
        rc = side._rc
        k_rod = side._k_rod
        c_rod = side._c_rod
        k_spring = side._k_spring
        preload = side._preload
        damp = side._damp
        coulomb_terms = side._coulomb_terms
        reduced = side.reduced
        has_gravity = reduced.has_gravity
        reach = side._reach
        cylinder = side._cylinder
        k_c, n_c, d_c = side._k_c, side._n_c, side._d_c
        mu, k_t, c_t = side._mu, side._k_t, side._c_t
        q_min, q_max = side._q1_min, side._q1_max
        cos, sin, sqrt, tanh = math.cos, math.sin, math.sqrt, math.tanh
        n = len(tip_terms)
        cosines = [0.0] * n
        sines = [0.0] * n
        linear_contact = n_c == 1.0

        def rhs(
            tau: float,
            q1: float,
            w: float,
            z: float,
            x0: float,
            vd: float,
            center: tuple[float, float, float],
            ovel: tuple[float, float, float],
        ) -> tuple[float, float, float, float, float]:
            dq = q1 - q10
            px = py = jx = jy = 0.0
            for i, (length, phi0, rate) in enumerate(tip_terms):
                ang = phi0 + rate * dq
                ca = cos(ang)
                sa = sin(ang)
                cosines[i] = ca
                sines[i] = sa
                px += length * ca
                py += length * sa
                jx -= length * rate * sa
                jy += length * rate * ca
            mass = mass_a
            dmass = 0.0
            for a, b, coeff, coeff_sigma in pairs:
                ca, sa, cb, sb = cosines[a], sines[a], cosines[b], sines[b]
                mass += coeff * (cb * ca + sb * sa)
                dmass -= coeff_sigma * (sb * ca - cb * sa)
            lever = rc * sines[0]
            rod = k_rod * (x0 + vd * tau - rc * (cos_q10 - cosines[0])) + c_rod * (vd - lever * w)
            force = rod * lever - k_spring * dq - preload - damp * w
            for reduced_mu, rate_over_v in coulomb_terms:
                force -= reduced_mu * tanh(rate_over_v * w)
            if has_gravity:
                force += reduced.gravity_force(q1)
            ox, oy, oz = ovel
            dx = px - center[0] - ox * tau
            dy = py - center[1] - oy * tau
            if cylinder:
                dist = sqrt(dx * dx + dy * dy)
                dz = 0.0
            else:
                dz = -center[2] - oz * tau
                dist = sqrt(dx * dx + dy * dy + dz * dz)
            depth = reach - dist
            fn = 0.0
            zdot = 0.0
            if depth > 0.0 and dist > 1e-12:
                inv = 1.0 / dist
                nx, ny, nz = dx * inv, dy * inv, dz * inv
                vx = jx * w - ox
                vy = jy * w - oy
                rate_in = -(nx * vx + ny * vy - nz * oz)
                elastic = k_c * depth if linear_contact else k_c * depth**n_c
                fn = elastic * (1.0 + d_c * rate_in)
                if fn < 0.0:
                    fn = 0.0
                th = sqrt(nx * nx + ny * ny)
                tx, ty = -ny / th, nx / th
                vt = tx * vx + ty * vy
                limit = mu * fn
                ft = -(k_t * z + c_t * vt)
                if ft > limit:
                    ft = limit
                elif ft < -limit:
                    ft = -limit
                force += (fn * nx + ft * tx) * jx + (fn * ny + ft * ty) * jy
                zdot = vt
            return w, (force - 0.5 * dmass * w * w) / mass, zdot, fn, rod

        def integrate(
            n_sub: int,
            h: float,
            q1: float,
            w: float,
            z: float,
            slipping: bool,
            x0: float,
            vd: float,
            center: tuple[float, float, float],
            ovel: tuple[float, float, float],
        ) -> tuple[float, float, float, bool]:
            half = 0.5 * h
            sixth = h / 6.0
            for k in range(n_sub):
                t0 = k * h
                a1, b1, c1, _, _ = rhs(t0, q1, w, z, x0, vd, center, ovel)
                a2, b2, c2, _, _ = rhs(t0 + half, q1 + half * a1, w + half * b1, z + half * c1, x0, vd, center, ovel)
                a3, b3, c3, _, _ = rhs(t0 + half, q1 + half * a2, w + half * b2, z + half * c2, x0, vd, center, ovel)
                a4, b4, c4, fn, _ = rhs(t0 + h, q1 + h * a3, w + h * b3, z + h * c3, x0, vd, center, ovel)
                q1 += sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                w += sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                z += sixth * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
                if q1 < q_min:
                    q1 = q_min
                    if w < 0.0:
                        w = 0.0
                elif q1 > q_max:
                    q1 = q_max
                    if w > 0.0:
                        w = 0.0
                if fn > 0.0:
                    # cut the stiction bristle back to the friction cone (contact.bristle_update)
                    bound = mu * fn / k_t
                    if z > bound:
                        z, slipping = bound, True
                    elif z < -bound:
                        z, slipping = -bound, True
                    else:
                        slipping = False
                else:
                    z = 0.0
                    slipping = False
            return q1, w, z, slipping

        self.rhs = rhs
        self.integrate = integrate
