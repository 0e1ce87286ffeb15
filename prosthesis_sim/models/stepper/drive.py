"""The stepper motor and its driver stepped in time: :class:`StepperDrive` (paper eq. 1).

Each macro step ``dt`` is split into ``n = ceil(dt/substep)`` equal sub-steps integrated with the classical RK4
(:mod:`~prosthesis_sim.models.stepper.kernels`); the step generator runs at the sub-step rate and the micro-step
current references are held within each sub-step. One sub-step loop (:meth:`StepperDrive._integrate`) serves the
per-mode integrators (averaged loop, PWM periods, freewheeling bridge); the averaged loop's hot path runs the same
loop compiled as one call (:func:`~prosthesis_sim.models.stepper.kernels.averaged_substeps`), and a rotor held at
rest with the bridge open skips the sub-steps in which nothing changes (:meth:`StepperDrive._hold_open`).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from prosthesis_sim.models.driver import DriverParams, StepGenerator, current_references, microstep_angle
from prosthesis_sim.models.stepper import chopper
from prosthesis_sim.models.stepper.kernels import (
    Increment,
    Substep,
    averaged_constants,
    averaged_substeps,
    holds,
    rk4_averaged,
    rk4_energy,
)
from prosthesis_sim.models.stepper.params import EnergyLedger, MotorState, Segment, StepperParams
from prosthesis_sim.models.stepper.rates import (
    Anchor,
    Coefficients,
    Rates,
    Shaft,
    back_emf,
    electromagnetic_torque,
    general_rates,
    loop_voltages,
    shaft_torque,
)

TWO_PI = 2.0 * math.pi


class StepperDrive:
    """Stepper motor + driver: ``command`` / ``set_enabled`` / ``advance(dt, ...)`` (eq. 1).

    The coils start energised with their currents settled at the references of the micro-step nearest to
    ``theta0`` (the rotor held where it is). ``record=True`` keeps the constant-input segments of every
    sub-step in ``segments`` for :func:`reference_trajectory` (averaged chopper, no brake, no Coulomb).
    """

    def __init__(self, motor: StepperParams, driver: DriverParams, theta0: float = 0.0,
                 record: bool = False) -> None:
        self.motor = motor
        self.driver = driver
        self._coef_of = (motor, driver)
        self._coef = Coefficients.of(motor, driver)
        self._theta_micro = microstep_angle(motor.rotor_teeth, driver.microsteps)
        self._gen = StepGenerator(driver.max_speed, driver.max_acceleration, theta0)
        self._k = round(theta0 / self._theta_micro)
        self._set_table(driver)
        self._ira, self._irb = self._table[self._k % len(self._table)]
        self._t = 0.0
        self._ia, self._ib = self._ira, self._irb
        self._th, self._om = float(theta0), 0.0
        self._enabled = True
        self._open_a = self._open_b = False
        self._sign_a = self._sign_b = 1.0
        self._stuck = False
        self._friction = 0.0
        self._va = self._vb = 0.0
        self._bridge: np.ndarray | None = None  # the fixed-off-time chopper's bridge states (built on first use)
        self._e_in = self._e_cu = self._e_visc = self._e_coul = self._e_brake = self._e_gear = self._e_load = 0.0
        self._kin0 = 0.0
        self._mag0 = self._magnetic()
        self._det0 = self._detent_energy()
        self.record = record
        self.segments: list[Segment] = []
        #: largest a-priori error bound (Nr d theta)^2/2 of a recurrent sin/cos evaluation seen (solver=recurrent)
        self.recurrent_error_bound = 0.0
        self.state = self._make_state()

    def retune(self, motor: StepperParams, driver: DriverParams) -> None:
        """Take new parameters between two steps, keeping the dynamic state: rotor angle and speed, phase
        currents, step generator (position, speed, target), enable and bridge state, lost steps, energy ledger.

        The micro-step index follows the step generator's position at the new resolution. A parameter that
        changes the stored energy at fixed state (inductance, inertia, detent) moves the ledger's reference
        values by the same amount: no power flowed, so the residual stays what it was.
        """
        stored_before = self.energy
        self.motor, self.driver = motor, driver
        self._coef_of, self._coef = (motor, driver), Coefficients.of(motor, driver)
        self._theta_micro = microstep_angle(motor.rotor_teeth, driver.microsteps)
        gen = self._gen
        gen.max_speed, gen.max_acceleration = driver.max_speed, driver.max_acceleration
        gen.speed_limit = min(gen.speed_limit, driver.max_speed)
        self._set_table(driver)
        self._bridge = None  # the chopper (if any) starts a new on-time
        self._k = round(gen.position / self._theta_micro)
        self._ira, self._irb = self._table[self._k % len(self._table)]
        stored_after = self.energy
        self._kin0 += stored_after.kinetic - stored_before.kinetic
        self._mag0 += stored_after.magnetic - stored_before.magnetic
        self._det0 += stored_after.detent - stored_before.detent
        self.state = self._make_state()

    def _set_table(self, driver: DriverParams) -> None:
        """The micro-step current references: float pairs for the Python loops, an array for the compiled one."""
        self._table = _reference_table(driver)
        self._table_array = np.array(self._table, dtype=np.float64)

    # ----------------------------------------------------------------------------------------------- commands
    def command(self, target_angle: float, speed_limit: float | None = None) -> bool:
        """Target rotor angle [rad] and optional speed limit [rad/s] (clamped to ``max_speed``).

        Non-finite values are ignored; returns whether the command was accepted.
        """
        return self._gen.command(target_angle, speed_limit)

    def set_enabled(self, on: bool) -> None:
        """Energise (True) or de-energise (False) the coils; disabled coils carry no current."""
        on = bool(on)
        if on and not self._enabled:
            self._open_a = self._open_b = False
            self._bridge = None  # the chopper starts a new on-time
        elif not on and self._enabled:
            # the bridge opens: a phase at zero current stays open, the others freewheel against the supply
            self._open_a, self._open_b = self._ia == 0.0, self._ib == 0.0
            self._sign_a = 1.0 if self._ia > 0.0 else -1.0
            self._sign_b = 1.0 if self._ib > 0.0 else -1.0
        self._enabled = on

    @property
    def enabled(self) -> bool:
        return self._enabled

    @property
    def energy(self) -> EnergyLedger:
        return EnergyLedger(self._e_in, self._e_cu, self._e_visc, self._e_coul, self._e_brake, self._e_gear,
                            self._e_load, 0.5 * self.motor.total_inertia * self._om * self._om, self._magnetic(),
                            self._detent_energy(), self._kin0, self._mag0, self._det0)

    def _magnetic(self) -> float:
        m = self.motor
        return 0.5 * m.phase_inductance * (self._ia ** 2 + self._ib ** 2) + m.mutual_inductance * self._ia * self._ib

    def _detent_energy(self) -> float:
        m = self.motor
        return -m.detent_torque / (4.0 * m.rotor_teeth) * math.cos(4.0 * m.rotor_teeth * self._th)

    # ------------------------------------------------------------------------------------------------ advance
    def advance(self, dt: float, load_torque: float, brake_torque: float = 0.0,
                load_stiffness: float = 0.0) -> MotorState:
        """Integrate exactly ``dt`` [s] in equal sub-steps and return the new :class:`MotorState`.

        ``load_torque`` [N*m] acts on the shaft in the sense of theta (as an ideal gear reflects it; the gear's
        mesh friction is added here), ``brake_torque`` >= 0 [N*m] is the brake's holding capacity (stick-slip
        friction), ``load_stiffness`` [N*m/rad] makes the load ``load_torque - load_stiffness*(theta -
        theta_at_step_start)`` within the step.
        """
        self._step(dt, load_torque, brake_torque, load_stiffness)
        self.state = self._make_state()
        return self.state

    def advance_motion(self, dt: float, load_torque: float, brake_torque: float = 0.0) -> tuple[float, float]:
        """:meth:`advance` for the rod exchanges within a macro step: the same integration, but only the rotor's new
        angle [rad] and speed [rad/s] are returned (the exchange needs nothing else); ``state`` is left as it was,
        so the macro step ends with :meth:`advance`."""
        self._step(dt, load_torque, brake_torque, 0.0)
        return self._th, self._om

    def _step(self, dt: float, load_torque: float, brake_torque: float, load_stiffness: float) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt} s: must be a finite positive time step")
        if not (math.isfinite(load_torque) and math.isfinite(load_stiffness)):
            raise ValueError(f"load_torque = {load_torque} N*m, load_stiffness = {load_stiffness} N*m/rad: "
                             "must be finite")
        if not (math.isfinite(brake_torque) and brake_torque >= 0.0):
            raise ValueError(f"brake_torque = {brake_torque} N*m: the brake's holding capacity must be >= 0")
        drv = self.driver
        if drv.chopper == "pwm" and self._enabled:
            n = max(1, math.ceil(dt * drv.pwm_frequency - 1e-9))
        else:
            n = max(1, math.ceil(dt / drv.substep - 1e-9))
        h = dt / n
        if self._coef_of[0] is not self.motor or self._coef_of[1] is not drv:  # parameters replaced in place
            self._coef_of, self._coef = (self.motor, drv), Coefficients.of(self.motor, drv)
        shaft = Shaft(self.motor, h, load_torque, load_stiffness, self._th, brake_torque)

        def shaft_of(step: float) -> Shaft:
            return Shaft(self.motor, step, load_torque, load_stiffness, self._th, brake_torque)

        anchor = Anchor() if drv.solver == "recurrent" else None
        if not self._enabled and self._held_open(shaft):
            self._hold_open(n, h, shaft)
            self._va, self._vb = self._back_emf()  # both phases open: the back-EMF (zero at rest)
        elif not self._enabled:
            self._integrate(n, h, shaft, anchor, *self._freewheel(shaft, anchor))
            ea, eb = self._back_emf()
            self._va = ea if self._open_a else -self._coef.vs * self._sign_a
            self._vb = eb if self._open_b else -self._coef.vs * self._sign_b
        elif drv.chopper == "fixed_off_time":
            self._integrate_chopper(dt, shaft_of)
        elif drv.chopper == "pwm":
            self._integrate(n, h, shaft, anchor, *self._pwm(shaft, anchor))
        elif anchor is None and not self.record:
            self._integrate_averaged(n, h, shaft)
            self._va, self._vb = self._regulated_voltages(self._ira, self._irb, self._ia, self._ib, self._th, self._om)
        else:
            self._integrate(n, h, shaft, anchor, *self._averaged(shaft, anchor))
            self._va, self._vb = self._regulated_voltages(self._ira, self._irb, self._ia, self._ib, self._th, self._om)

    def _integrate(self, n: int, h: float, shaft: Shaft, anchor: Anchor | None, rates: Any,
                   substep: Substep) -> None:
        """``n`` sub-steps of ``h``: the step generator and micro-step table set the current references, ``substep``
        integrates ``rates`` over the sub-step, then the friction clamp may stop the rotor exactly."""
        coef = self._coef
        ia, ib, th, om = self._ia, self._ib, self._th, self._om
        e_in = e_fr = e_load = e_cu = e_visc = 0.0
        stuck = self._stuck
        t = self._t
        band, has_friction, record = shaft.band, shaft.has_friction, self.record
        gen = self._gen
        k_cur, ira, irb = self._k, self._ira, self._irb
        resistance, viscous, nr, inertia = coef.R, coef.D, coef.nr, coef.J
        for _ in range(n):
            if gen.velocity != 0.0 or gen.position != gen.target:
                k_cur, ira, irb = self._micro_step(h, k_cur, ira, irb)
            if record:
                self.segments.append(Segment(t, t + h, ira, irb, shaft.load, shaft.stiffness, shaft.theta_start))
            om_start = om
            if anchor is not None:
                anchor.at(nr * th)
            ia, ib, th, om, p, q, w, c, v = substep(rates, ia, ib, th, om, ira, irb, h, resistance, viscous)
            e_in, e_fr, e_load, e_cu, e_visc = e_in + p, e_fr + q, e_load + w, e_cu + c, e_visc + v
            # impulse clamp: a rotor whose speed crossed zero or ended inside the Karnopp band stops exactly if
            # friction holds it; the kinetic energy removed is friction loss
            stuck = has_friction and (om == 0.0 or om * om_start < 0.0 or -band <= om <= band) and holds(
                coef, shaft, ia, ib, th)
            if stuck:
                e_fr += 0.5 * inertia * om * om
                om = 0.0
            t += h
        self._t = t
        self._k, self._ira, self._irb = k_cur, ira, irb
        self._ia, self._ib, self._th, self._om = ia, ib, th, om
        self._stuck = stuck
        self._book_energies(shaft, e_in, e_cu, e_visc, e_load, e_fr)
        if anchor is not None:
            self.recurrent_error_bound = max(self.recurrent_error_bound, anchor.bound)

    def _held_open(self, shaft: Shaft) -> bool:
        """The bridge is open, no phase carries current and friction holds the rotor at rest: every sub-step of
        the freewheel kernel would leave the state as it is (nothing in it changes from one to the next)."""
        return (self._open_a and self._open_b and self._om == 0.0 and shaft.has_friction and not self.record
                and holds(self._coef, shaft, self._ia, self._ib, self._th))

    def _hold_open(self, n: int, h: float, shaft: Shaft) -> None:
        """:meth:`_integrate` of the freewheel kernel when :meth:`_held_open`: only the step generator (and the
        micro-step it commands) and the time move, sub-step by sub-step as there; no energy flows."""
        gen = self._gen
        k_cur, ira, irb, t = self._k, self._ira, self._irb, self._t
        for _ in range(n):
            if gen.velocity != 0.0 or gen.position != gen.target:
                k_cur, ira, irb = self._micro_step(h, k_cur, ira, irb)
            t += h
        self._t, self._k, self._ira, self._irb = t, k_cur, ira, irb
        self._om, self._stuck = 0.0, True
        self._book_energies(shaft, 0.0, 0.0, 0.0, 0.0, 0.0)  # the sub-steps' zeros (-0.0 + 0.0 is +0.0 there too)

    def _micro_step(self, h: float, k_cur: int, ira: float, irb: float) -> tuple[int, float, float]:
        """One sub-step of the moving step generator: the micro-step it commands and its current references."""
        k = round(self._gen.update(h) / self._theta_micro)
        if k == k_cur:
            return k_cur, ira, irb
        ira, irb = self._table[k % len(self._table)]
        return k, ira, irb

    def _book_energies(self, shaft: Shaft, e_in: float, e_cu: float, e_visc: float, e_load: float,
                       e_fr: float) -> None:
        """Add a step's energies to the ledger (friction split by :meth:`_book_friction`)."""
        self._e_in += e_in
        self._e_cu += e_cu
        self._e_visc += e_visc
        self._e_load += e_load
        self._book_friction(shaft, e_fr)

    def _integrate_averaged(self, n: int, h: float, shaft: Shaft) -> None:
        """:meth:`_integrate` of the averaged current loop's hot path (direct sin/cos, nothing recorded) in one
        compiled call (:func:`averaged_substeps`)."""
        coef, gen = self._coef, self._gen
        (self._ia, self._ib, self._th, self._om, self._t, gen.position, gen.velocity, self._k, self._ira, self._irb,
         e_in, e_fr, e_load, e_cu, e_visc, self._stuck) = averaged_substeps(
            averaged_constants(coef, shaft), n, h, self._ia, self._ib, self._th, self._om, self._t, gen.position,
            gen.velocity, gen.target, gen.speed_limit, gen.max_acceleration, self._k, self._ira, self._irb,
            self._table_array, self._theta_micro, coef.R, coef.D, coef.J, coef.km, coef.td, coef.nr,
            shaft.has_friction, shaft.band, shaft.load, shaft.stiffness, shaft.theta_start, shaft.cap_down,
            shaft.cap_up)
        self._book_energies(shaft, e_in, e_cu, e_visc, e_load, e_fr)

    def _integrate_chopper(self, dt: float, shaft_of: Any) -> None:
        """The fixed-off-time chopper's steps of ``chopper_step`` over ``dt`` in one compiled call
        (:func:`~prosthesis_sim.models.stepper.chopper.chopper_substeps`); the bridge state carries over."""
        drv, coef, gen = self.driver, self._coef, self._gen
        n = max(1, math.ceil(dt / drv.chopper_step - 1e-9))
        h = dt / n
        shaft = shaft_of(h)
        if self._bridge is None:
            self._bridge = chopper.initial_state(self._ira, self._irb)
        fraction, auto = chopper.decay_fraction(drv)
        (self._ia, self._ib, self._th, self._om, self._t, gen.position, gen.velocity, self._k, self._ira, self._irb,
         e_in, e_fr, e_load, e_cu, e_visc, e_diode, self._stuck, self._va, self._vb) = chopper.chopper_substeps(
            chopper.bridge_constants(coef, shaft), self._bridge, n, h, self._ia, self._ib, self._th, self._om,
            self._t, gen.position, gen.velocity, gen.target, gen.speed_limit, gen.max_acceleration, self._k,
            self._ira, self._irb, self._table_array, self._theta_micro, coef.vs, drv.off_time, drv.blanking_time,
            fraction, auto)
        self._book_energies(shaft, e_in, e_cu + e_diode, e_visc, e_load, e_fr)

    def _averaged(self, shaft: Shaft, anchor: Anchor | None) -> tuple[Any, Substep]:
        """Averaged current loop: the hot path's rates (direct sin/cos) or the general ones (recurrent)."""
        if anchor is not None:
            return general_rates(self._coef, shaft, anchor, "loop"), rk4_energy
        return averaged_constants(self._coef, shaft), rk4_averaged

    def _pwm(self, shaft: Shaft, anchor: Anchor | None) -> tuple[Rates, Substep]:
        """PWM-resolved chopper: each period in up to three pieces of constant bridge voltages (RK4 steps of at
        most ``substep``), the duty cycles from the regulator's averaged voltages at the period's start."""
        coef, drv = self._coef, self.driver

        def period(rates: Rates, ia: float, ib: float, th: float, om: float, ira: float, irb: float, h: float,
                   r: float, d: float) -> Increment:
            va, vb = self._regulated_voltages(ira, irb, ia, ib, th, om)
            self._va, self._vb = va, vb
            e_in = e_fr = e_load = e_cu = e_visc = 0.0
            for va_on, vb_on, length in _pwm_pieces(va, vb, coef.vs, h):
                pieces = max(1, math.ceil(length / drv.substep - 1e-9))
                for _piece in range(pieces):
                    if anchor is not None:
                        anchor.at(coef.nr * th)
                    ia, ib, th, om, p, q, w, c, v = rk4_energy(rates, ia, ib, th, om, va_on, vb_on,
                                                                length / pieces, r, d)
                    e_in, e_fr, e_load, e_cu, e_visc = e_in + p, e_fr + q, e_load + w, e_cu + c, e_visc + v
            return ia, ib, th, om, e_in, e_fr, e_load, e_cu, e_visc

        return general_rates(coef, shaft, anchor, "fixed"), period

    def _freewheel(self, shaft: Shaft, anchor: Anchor | None) -> tuple[Rates, Substep]:
        """Bridge open: currents freewheel through the diodes against the supply until they reach zero; a phase
        that reached zero stays open (its residual magnetic energy is the diode's loss)."""
        coef = self._coef
        live = [self._freewheel_rates(shaft, anchor)]
        sign_a, sign_b = self._sign_a, self._sign_b
        watch = [not self._open_a, not self._open_b]  # phases still conducting

        def substep(rates: Rates, ia: float, ib: float, th: float, om: float, ira: float, irb: float, h: float,
                    r: float, d: float) -> Increment:
            del rates, ira, irb
            if om == 0.0 and not (watch[0] or watch[1]) and holds(coef, shaft, ia, ib, th):
                return ia, ib, th, om, 0.0, 0.0, 0.0, 0.0, 0.0  # no current, held at rest: nothing changes
            ia, ib, th, om, p, q, w, c, v = rk4_energy(live[0], ia, ib, th, om, 0.0, 0.0, h, r, d)
            if (watch[0] and ia * sign_a <= 0.0) or (watch[1] and ib * sign_b <= 0.0):
                ia, ib, diode = self._diodes_block(ia, ib)
                watch[:] = [not self._open_a, not self._open_b]
                live[0] = self._freewheel_rates(shaft, anchor)
                c += diode
            return ia, ib, th, om, p, q, w, c, v

        return live[0], substep

    def _freewheel_rates(self, shaft: Shaft, anchor: Anchor | None) -> Rates:
        return general_rates(self._coef, shaft, anchor, "freewheel", self._open_a, self._open_b, self._sign_a,
                              self._sign_b)

    def _diodes_block(self, ia: float, ib: float) -> tuple[float, float, float]:
        """Open the phases whose freewheeling current reached zero; returns the currents and the energy lost."""
        coef = self._coef
        lost = 0.0
        if not self._open_a and ia * self._sign_a <= 0.0:
            lost += 0.5 * coef.L * ia * ia + coef.M * ia * ib
            ia, self._open_a = 0.0, True
        if not self._open_b and ib * self._sign_b <= 0.0:
            lost += 0.5 * coef.L * ib * ib + coef.M * ia * ib
            ib, self._open_b = 0.0, True
        return ia, ib, lost

    def _book_friction(self, shaft: Shaft, e_fr: float) -> None:
        """Split the step's friction loss ``e_fr`` between Coulomb, brake and gear by their share of the capacity
        in the direction the rotor moved; keep the friction torque acting at the end of the step."""
        moving_up = self._om > 0.0 or (self._om == 0.0 and self._th >= shaft.theta_start)
        gear = shaft.gear_up if moving_up else shaft.gear_down
        capacity = shaft.coulomb + shaft.brake + gear
        if capacity > 0.0:
            self._e_coul += e_fr * shaft.coulomb / capacity
            self._e_brake += e_fr * shaft.brake / capacity
            self._e_gear += e_fr * gear / capacity
        if self._stuck:
            x = self._coef.nr * self._th
            self._friction = -shaft_torque(self._coef.km, self._coef.td, self._ia, self._ib, math.sin(x), math.cos(x),
                                           shaft.load - shaft.stiffness * (self._th - shaft.theta_start))
        else:
            self._friction = -shaft.cap_up if self._om > 0.0 else (shaft.cap_down if self._om < 0.0 else 0.0)

    def _back_emf(self) -> tuple[float, float]:
        x = self._coef.nr * self._th
        return back_emf(self._coef.km, self._om, math.sin(x), math.cos(x))

    def _regulated_voltages(self, ira: float, irb: float, ia: float, ib: float, th: float, om: float,
                            ) -> tuple[float, float]:
        """The averaged regulator's clamped voltages at a state."""
        x = self._coef.nr * th
        return loop_voltages(self.motor, self.driver, ira, irb, ia, ib, *back_emf(self._coef.km, om, math.sin(x),
                                                                                    math.cos(x)))

    def _make_state(self) -> MotorState:
        mot = self.motor
        nr = mot.rotor_teeth
        x = nr * self._th
        msteps = self.driver.microsteps
        phi_cmd = self._k * (0.5 * math.pi / msteps)
        delta = x - phi_cmd
        slips = math.floor(delta / TWO_PI + 0.5)
        e_a, e_b = self._back_emf()
        return MotorState(
            time=self._t, theta=self._th, omega=self._om, i_a=self._ia, i_b=self._ib, v_a=self._va, v_b=self._vb,
            e_a=e_a, e_b=e_b, torque=electromagnetic_torque(mot, self._ia, self._ib, self._th),
            i_ref_a=self._ira if self._enabled else 0.0, i_ref_b=self._irb if self._enabled else 0.0,
            commanded_angle=self._k * self._theta_micro, load_angle=delta - TWO_PI * slips,
            lost_steps=4 * abs(slips), enabled=self._enabled, stuck=self._stuck, friction_torque=self._friction)


def _pwm_pieces(v_a: float, v_b: float, supply: float, h: float) -> list[tuple[float, float, float]]:
    """One PWM period ``h`` as pieces ``(v_a, v_b, length)`` of constant bridge voltages: each phase at
    ``+-supply`` for its duty fraction ``|v|/supply`` (unipolar, slow decay), then 0 V."""
    on_a, on_b = min(1.0, abs(v_a) / supply) * h, min(1.0, abs(v_b) / supply) * h
    full_a, full_b = math.copysign(supply, v_a), math.copysign(supply, v_b)
    cuts = sorted({0.0, on_a, on_b, h})
    pieces = []
    for start, end in itertools.pairwise(cuts):
        middle = 0.5 * (start + end)
        if end > start:
            pieces.append((full_a if middle < on_a else 0.0, full_b if middle < on_b else 0.0, end - start))
    return pieces


def _reference_table(driver: DriverParams) -> list[tuple[float, float]]:
    """Phase current references of one electrical turn (4*microsteps entries), looked up by index mod length."""
    return [current_references(k, driver.microsteps, driver.current_limit) for k in range(4 * driver.microsteps)]

