"""The grasp state machine: what each state does in one step (the package docstring describes it). No rclpy."""

from __future__ import annotations

from prosthesis_control.force_law import back_off_angle, squeeze_rate
from prosthesis_control.grasp.actuators import Unlock
from prosthesis_control.grasp.core import GraspCore, Phase
from prosthesis_control.grasp.faults import FAULTS
from prosthesis_control.interface import FaultKind, GraspInputs, GraspState, brake_time, motor_time
from prosthesis_control.measured import TIME_EPS


class GraspController(GraspCore):
    """Grasp a target force, hold it on the brake with the motor off, release. See the package docstring."""

    def _advance(self, inputs: GraspInputs, dt: float, stale: bool, fresh: bool) -> None:
        state = self._state
        if state is GraspState.OPEN:
            self._step_open(inputs, dt)
        elif state is GraspState.CLOSING:
            self._step_closing(inputs, dt, stale, fresh)
        elif state is GraspState.SQUEEZING:
            self._step_squeezing(inputs, dt, stale)
        elif state is GraspState.HOLDING:
            self._step_holding(inputs, stale)
        elif state is GraspState.RELEASING:
            self._step_releasing(inputs, dt)
        else:
            self._step_fault(inputs, stale)

    def _step_open(self, inputs: GraspInputs, dt: float) -> None:
        p = self.params
        if self._phase is Phase.UNLOCK:
            if not self._freed_to_open(inputs):
                return
            self._phase = Phase.ACTIVE
        if self._command > p.open_angle:
            self._command = max(self._command - p.release_speed * dt, p.open_angle)
        else:
            self._command = min(self._command + p.release_speed * dt, p.open_angle)

    def _step_closing(self, inputs: GraspInputs, dt: float, stale: bool, fresh: bool) -> None:
        p = self.params
        if self._check_stale(inputs, stale) or self._lost_steps_while_closing(inputs):
            return
        if self._phase is Phase.UNLOCK and not self._unlocked(inputs, "close"):
            return
        if fresh:
            touching = self._m.force >= p.contact_threshold or inputs.force_saturated
            if touching and self._m.angle >= p.open_angle + p.free_travel:
                if self._contact_samples == 0:
                    self._command = self._m.angle  # halt at the first sign of contact
                    self._estimator.anchor(self._m.force)
                self._contact_samples += 1
                if self._contact_samples >= p.contact_confirm_samples:
                    self._enter(
                        GraspState.SQUEEZING,
                        f"contact at {self._m.force:.2f} N, motor angle {self._m.angle:.3f} rad",
                        keep_command=True,
                    )
                    self._check_overforce(inputs)
                    return
            else:
                self._contact_samples = 0
        moving = self._contact_samples == 0
        if moving and self._close_limit is not None:
            moving = self._close_to_limit(self._close_limit, dt)
        elif moving:
            self._command = self._clamp_command(self._command + p.close_speed * dt)
            if self._m.angle >= p.max_motor_angle - p.position_tolerance:
                self._fault(
                    FaultKind.END_OF_TRAVEL,
                    f"no contact before max travel ({p.max_motor_angle:g} rad); force {self._m.force:.2f} N "
                    f"< contact_threshold {p.contact_threshold:g} N"
                )
                return
        if self._stall.update(motor_time(inputs), self._m.angle, self._command, moving):
            self._fault(
                FaultKind.STALL,
                f"stall while closing: less than {p.stall_min_progress:g} rad of travel in "
                f"{self._stall.current_window:g} s at {self._m.angle:.3f} rad without contact force",
                "stalls",
            )

    def _lost_steps_while_closing(self, inputs: GraspInputs) -> bool:
        """Steps lost while closing (True: this step is theirs). With the force past contact, the rotor ran onto the
        object before the contact was seen (a late force sample at ``close_speed``) and stalled there: that is the
        contact, not a blind rotor. The driver reports its offset and the targets allow for it (:meth:`_enter`),
        so the grasp squeezes on from where the rotor stands. The driver's report can come before the force sample
        that shows the contact, so the rotor is held where it stands for up to ``sensor_timeout`` while it comes;
        lost steps with no contact force by then are a FAULT (a jam or an overload), held at that same target."""
        p = self.params
        lost = inputs.lost_steps - self._lost_base
        if lost <= p.lost_steps_limit:
            self._lost_since = None
            return False
        touching = self._m.force >= p.contact_threshold or inputs.force_saturated
        if touching and self._m.angle >= p.open_angle + p.free_travel:
            self._lost_since = None
            self._enter(GraspState.SQUEEZING, f"contact at {self._m.force:.2f} N: the rotor stalled on the object "
                        f"({lost} steps lost, allowed for)")
            return True
        if self._lost_since is None:
            self._lost_since = inputs.time
            self._command, self._driver_offset = self._m.angle, self._offset_now  # held where it stands
            self._reason = f"{lost} steps lost while closing: held, waiting for a force sample"
        if inputs.time - self._lost_since < p.sensor_timeout:
            return True
        held, offset = self._command, self._driver_offset
        self._lost_since = None
        self._check_lost_steps(inputs)
        self._command = self._fault_angle = held  # the FAULT holds the rotor where it was held
        self._driver_offset = offset
        return True

    def _close_to_limit(self, limit: float, dt: float) -> bool:
        """CLOSING with a close limit: ramp to it at ``close_speed`` and wait there; True while still moving."""
        p = self.params
        if abs(self._m.angle - limit) <= p.position_tolerance:
            self._command = limit
            self._reason = f"at the close limit {limit:.3f} rad without contact"
            return False
        step = p.close_speed * dt
        ramped = max(self._command - step, limit) if self._command > limit else min(self._command + step, limit)
        self._command = self._clamp_command(ramped)
        return True

    def _step_squeezing(self, inputs: GraspInputs, dt: float, stale: bool) -> None:
        p = self.params
        t = inputs.time
        if self._check_stale(inputs, stale) or self._check_lost_steps(inputs):
            return
        if self._check_overforce(inputs):
            return
        if self._phase is Phase.UNLOCK:
            if not self._unlocked(inputs, "squeeze"):
                return
            self._estimator.anchor(self._m.force)
            self._stall.reset()
        if self._phase is Phase.LOCK:
            reported = brake_time(inputs) - self._act.brake_since  # how long after the engage the report is
            if self._act.holds(t, p):
                self._act.set_motor(False, t)
                self._state = GraspState.HOLDING
                self._reason = f"holding {self._m.force:.2f} N on the brake, motor off"
            elif reported >= p.brake_engage_timeout:
                self._count("brake_timeouts")
                self._fault(
                    FaultKind.BRAKE_ENGAGE,
                    f"brake reports {inputs.brake_torque:.3f} N*m {reported * 1e3:.0f} ms after engage, "
                    f"needs {p.brake_holding_torque:.3f} N*m: motor kept on"
                )
            return

        setpoint = self._setpoint()
        force = self._m.force
        if force < 0.5 * p.contact_threshold:
            self._count("contact_losses")
            self._enter(GraspState.CLOSING, f"contact lost: force {force:.2f} N, closing again")
            return
        stiffness = self._estimator.update(force)
        error = setpoint - force
        if self._overforce_since is not None:
            self._command = min(self._command, back_off_angle(self._m.angle, force, setpoint, stiffness))
        else:
            self._command += squeeze_rate(error, stiffness, p.squeeze_gain, p.squeeze_speed_max) * dt
        self._command = self._clamp_command(self._command)

        if self._stall.update(motor_time(inputs), self._m.angle, self._command, True):
            self._fault(
                FaultKind.STALL,
                f"stall while squeezing: less than {p.stall_min_progress:g} rad of travel in "
                f"{self._stall.current_window:g} s at {force:.2f} N of {setpoint:.2f} N",
                "stalls",
            )
            return
        if error > p.force_tolerance and self._m.angle >= p.max_motor_angle - p.position_tolerance:
            self._fault(FaultKind.END_OF_TRAVEL, f"end of travel at {force:.2f} N before the target {setpoint:.2f} N")
            return
        if abs(error) <= p.force_tolerance:
            if self._settle_since is None:
                self._settle_since = t
            elif t - self._settle_since >= p.settle_time:
                self._hold(t, force)
        else:
            self._settle_since = None

    def _step_holding(self, inputs: GraspInputs, stale: bool) -> None:
        p = self.params
        if self._check_stale(inputs, stale) or self._hold_lost(inputs):
            return
        self._check_overforce(inputs)
        setpoint = self._setpoint()
        force = self._m.force
        if self._overforce_since is not None:
            self._enter(GraspState.SQUEEZING, f"over-force {force:.1f} N while holding: backing off")
            return
        drop = setpoint - force
        if drop < p.slip_min_drop:
            self._below_band_since = None
            return
        if drop > p.slip_drop_fraction * setpoint:
            self._count("slips")
            self._count("regrips")
            self._target = min(setpoint * (1.0 + p.slip_margin), p.force_ceiling)
            self._enter(
                GraspState.SQUEEZING,
                f"slip: force {force:.2f} N below {setpoint * (1.0 - p.slip_drop_fraction):.2f} N, "
                f"re-grip to {self._setpoint():.2f} N",
            )
        elif drop <= p.hold_band * setpoint:
            self._below_band_since = None
        elif self._below_band_since is None:
            self._below_band_since = inputs.time
        elif inputs.time - self._below_band_since >= p.hold_band_time - TIME_EPS:
            self._count("resqueezes")
            self._enter(
                GraspState.SQUEEZING,
                f"creep: force {force:.2f} N below the hold band {setpoint * (1.0 - p.hold_band):.2f} N, "
                f"re-squeeze to {setpoint:.2f} N",
            )

    def _hold(self, t: float, force: float) -> None:
        """The force has settled: hold it. Here on the brake: engage it; SQUEEZING's LOCK phase then waits for
        its torque and switches the motor off."""
        self._phase = Phase.LOCK
        self._act.set_brake(True, t)
        self._reason = f"settled at {force:.2f} N: engaging the brake"

    def _hold_lost(self, inputs: GraspInputs) -> bool:
        """FAULT (returns True) when what holds the object while HOLDING gives way: here the brake's torque."""
        p = self.params
        if inputs.brake_torque < p.brake_holding_torque:
            self._fault(
                FaultKind.BRAKE_HOLD,
                f"brake lost holding torque ({inputs.brake_torque:.3f} N*m < {p.brake_holding_torque:.3f} N*m)"
            )
            return True
        return False

    def _unlocked(self, inputs: GraspInputs, action: str) -> bool:
        """The UNLOCK phase of CLOSING and SQUEEZING: True once the brake is free (the motion then starts from the
        rotor's angle); a brake still holding after ``brake_release_timeout`` is a BRAKE_RELEASE FAULT."""
        result = self._act.unlock(inputs.time, self.params)
        if result is Unlock.TIMEOUT:
            self._count("brake_timeouts")
            self._fault(FaultKind.BRAKE_RELEASE,
                        f"brake still reports {inputs.brake_torque:.3f} N*m after release: cannot {action}")
        if result is not Unlock.FREE:
            return False
        self._phase = Phase.ACTIVE
        self._command = self._m.angle
        return True

    def _freed_to_open(self, inputs: GraspInputs) -> bool:
        """The UNLOCK phase of OPEN and RELEASING: the rotor held where it is until the brake is free. A brake
        still holding ``brake_release_timeout`` after the release is waited for, said in the reason and counted
        once: opening against it would lose steps, and the driver's position with them (a controller respawned
        on a held finger whose release the brake has not heard yet; the next grasp then squeezed blind)."""
        self._command = self._m.angle
        result = self._act.unlock(inputs.time, self.params)
        if result is Unlock.TIMEOUT and not self._release_overdue:
            self._release_overdue = True
            self._count("brake_timeouts")
            self._reason = (f"brake still reports {inputs.brake_torque:.3f} N*m after release timeout: "
                            "waiting for it to free before opening")
        return result is Unlock.FREE

    def _step_releasing(self, inputs: GraspInputs, dt: float) -> None:
        p = self.params
        if self._phase is Phase.UNLOCK:
            if not self._freed_to_open(inputs):
                return
            self._phase = Phase.ACTIVE
            self._command = self._m.angle
            self._stall.reset()
        self._command = self._clamp_command(max(self._command - p.release_speed * dt, p.open_angle))
        if abs(self._m.angle - p.open_angle) <= p.position_tolerance:
            self._state = GraspState.OPEN
            self._reason = "open"
            self._command = p.open_angle
            return
        if self._stall.update(motor_time(inputs), self._m.angle, self._command, True):
            self._fault(
                FaultKind.STALL,
                f"stall while opening: less than {p.stall_min_progress:g} rad of travel in "
                f"{self._stall.current_window:g} s at {self._m.angle:.3f} rad",
                "stalls",
            )

    def _step_fault(self, inputs: GraspInputs, stale: bool) -> None:
        """Stop at the fault angle with the motor, then hold it on the brake; coils off while the brake holds,
        unless the fault needs them."""
        t = inputs.time
        self._command = self._fault_angle
        if not self._act.brake_on and self._stopped(t):
            self._act.set_brake(True, t)
        self._act.set_motor(FAULTS[self._fault_kind].needs_motor or not self._act.holds(t, self.params), t)
        self._cause_present = self._fault_cause(inputs, stale)

    def _fault_cause(self, inputs: GraspInputs, stale: bool) -> bool | None:
        """Whether the cause of the present fault is still there (None: not observable while in FAULT)."""
        p = self.params
        kind = self._fault_kind
        if kind is FaultKind.STALE_FORCE:
            return stale
        if kind is FaultKind.OVERFORCE:
            return self._m.force > p.max_grip_force or inputs.force_saturated
        if kind in (FaultKind.BRAKE_ENGAGE, FaultKind.BRAKE_HOLD):
            return inputs.brake_torque < p.brake_holding_torque
        return None
