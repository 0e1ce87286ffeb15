"""The frame of the grasp state machine: what it keeps, how targets are taken, states entered, faults raised and
the commands built. What each state does in a step is :mod:`prosthesis_control.grasp.machine`. No rclpy."""

from __future__ import annotations

import math
from enum import Enum

from prosthesis_control.force_law import StiffnessEstimator
from prosthesis_control.grasp.actuators import Actuators
from prosthesis_control.grasp.faults import FAULTS
from prosthesis_control.grasp.params import GraspParams
from prosthesis_control.interface import (
    Counters,
    FaultKind,
    FaultStatus,
    GraspCommand,
    GraspDiagnostics,
    GraspInputs,
    GraspState,
    brake_time,
    clamped_target,
    driver_offset,
)
from prosthesis_control.measured import Measured
from prosthesis_control.stall import StallMonitor

_MAX_DT = 0.05
"""Longest time step [s] the integrators accept; a longer gap (a paused clock) is treated as this long."""


class Phase(Enum):
    """Sub-phase of a state: brake being unlocked, the state's own motion, brake being locked."""

    UNLOCK = 0
    ACTIVE = 1
    LOCK = 2


class GraspCore:
    """The grasp controller's state and bookkeeping (the package docstring describes the machine).

    ``set_target`` takes ``grasp/command``; ``step`` runs one control period with the latest inputs and
    returns the commands. A new target takes effect at the next ``step``.
    """

    _counters: Counters

    def __init__(self, params: GraspParams | None = None) -> None:
        self.params = params if params is not None else GraspParams()
        p = self.params
        self._estimator = StiffnessEstimator(
            p.sensor_lag, p.stiffness_min, p.stiffness_prior, p.stiffness_force_margin
        )
        self._stall = StallMonitor(p.stall_window, p.stall_min_progress)
        self.reset()

    # ------------------------------------------------------------------ public API

    def retune(self, params: GraspParams) -> None:
        """New parameters from the next :meth:`step` on, keeping the state, the target, the stiffness estimate and
        its reference, the stall window's reference and the counters."""
        self.params = params
        est = self._estimator
        est.sensor_lag, est.stiffness_min = params.sensor_lag, params.stiffness_min
        est.stiffness_prior, est.force_margin = params.stiffness_prior, params.stiffness_force_margin
        self._stall.window, self._stall.min_progress = params.stall_window, params.stall_min_progress

    @property
    def state(self) -> GraspState:
        """The state after the last :meth:`step`."""
        return self._state

    @property
    def diagnostics(self) -> GraspDiagnostics:
        """Counters since construction or :meth:`reset`."""
        return self._counters.snapshot

    def reset(self) -> None:
        """Back to OPEN with no target, as after power-up (the power-off brake assumed engaged)."""
        p = self.params
        self._state = GraspState.OPEN
        self._phase = Phase.UNLOCK
        self._reason = "power-up"
        self._pending: float | None = None
        self._pending_limit: float | None = None
        self._target = 0.0
        self._close_limit: float | None = None
        self._last_time: float | None = None
        self._m = Measured(p.open_angle)
        self._command = p.open_angle
        self._fault_angle = p.open_angle
        self._fault_kind = FaultKind.STALE_FORCE
        self._fault_since = 0.0
        self._cause_present: bool | None = None
        self._waiting = ""
        self._act = Actuators()
        self._contact_samples = 0
        self._release_overdue = False
        self._lost_since: float | None = None
        self._settle_since: float | None = None
        self._below_band_since: float | None = None
        self._overforce_since: float | None = None
        self._lost_base = 0
        self._lost_now = 0
        self._offset_now = 0.0
        self._driver_offset = 0.0
        self._stall.reset()
        self._estimator.reset(p.open_angle)
        self._counters = Counters()

    def set_target(self, force_N: float, close_limit: float | None = None) -> bool:
        """``grasp/command``: target grip force [N], taken as :func:`~prosthesis_control.interface.clamped_target`
        says; 0 releases and opens. Rejections and clamps are counted; True when accepted.

        ``close_limit`` [rad]: without contact the finger closes to this rotor angle and waits there (CLOSING)
        instead of closing to ``max_motor_angle`` (where no contact is a FAULT); contact still squeezes to the
        target. None (``grasp/command``): the whole travel. A NaN limit is rejected, others are clamped to the
        travel.
        """
        p = self.params
        value = clamped_target(force_N, p.max_grip_force, p.contact_threshold)
        if value is None or (close_limit is not None and not math.isfinite(close_limit)):
            self._count("rejected_targets")
            return False
        if value != force_N:
            self._count("clamped_targets")
        self._pending = value
        self._pending_limit = None if close_limit is None else min(max(close_limit, p.open_angle),
                                                                    p.max_motor_angle)
        return True

    def step(self, inputs: GraspInputs) -> GraspCommand:
        """Run one control period at ``inputs.time`` and return the commands (cheap; called at 1 kHz)."""
        p = self.params
        t = inputs.time
        if self._last_time is None:
            dt = 0.0
            self._act.motor_since = t
            self._act.brake_since = t
            if math.isfinite(inputs.motor_angle):
                self._m.angle = inputs.motor_angle
                self._command = inputs.motor_angle
                self._estimator.reset(inputs.motor_angle)
            self._lost_base = inputs.lost_steps
        else:
            dt = t - self._last_time
            if not dt > 0.0:
                dt = 0.0
            elif dt > _MAX_DT:
                dt = _MAX_DT
        self._last_time = t

        self._lost_now = inputs.lost_steps
        self._offset_now = driver_offset(inputs)
        fresh = self._m.ingest(inputs, self._counters)
        self._estimator.track(self._m.angle, dt)
        stale = self._m.stale(t, p.sensor_timeout)

        self._act.report(inputs.brake_torque, brake_time(inputs))
        if self._state is GraspState.FAULT and not FAULTS[self._fault_kind].latched and not stale:
            self._resume_after_fault()
        if self._pending is not None:
            self._apply_target(inputs, stale)

        self._advance(inputs, dt, stale, fresh)
        return self._output()

    def _advance(self, inputs: GraspInputs, dt: float, stale: bool, fresh: bool) -> None:
        """What the present state does in this step (``dt`` [s] since the last one; the force data ``stale``, or a
        ``fresh`` sample): :class:`~prosthesis_control.grasp.machine.GraspController`."""
        raise NotImplementedError

    # ------------------------------------------------------------------ inputs and targets

    def _setpoint(self) -> float:
        return min(self._target, self.params.force_ceiling)

    def _resume_after_fault(self) -> None:
        """A self-clearing fault whose cause is gone: resume to the target (a newer pending one wins)."""
        if self._pending is None:
            self._pending = self._target

    def _apply_target(self, inputs: GraspInputs, stale: bool) -> None:
        target = self._pending
        assert target is not None
        state = self._state
        p = self.params
        if target == 0.0:
            self._pending = None
            self._waiting = ""
            self._target = 0.0
            self._close_limit = None
            if state not in (GraspState.OPEN, GraspState.RELEASING):
                self._enter(GraspState.RELEASING, "target 0 N: release and open")
            return
        if (stale or inputs.missing) and state in (GraspState.OPEN, GraspState.RELEASING, GraspState.FAULT):
            self._waiting = self._wait_reason(inputs, target)  # no grasp on missing or stale data: keep it pending
            return
        self._pending = None
        self._waiting = ""
        previous = self._setpoint()
        self._target = target
        self._close_limit = self._pending_limit
        reason = f"target {target:g} N"
        in_contact = not stale and self._m.force >= p.contact_threshold
        if state is GraspState.OPEN:
            self._enter(GraspState.CLOSING, reason + ": closing")
        elif state is GraspState.SQUEEZING:
            self._settle_since = None
            if self._phase is Phase.LOCK and abs(self._setpoint() - previous) > p.force_tolerance:
                self._enter(GraspState.SQUEEZING, reason + ": re-squeeze")
        elif state is GraspState.HOLDING:
            if abs(self._setpoint() - self._m.force) > p.force_tolerance:
                self._enter(GraspState.SQUEEZING, reason + ": re-squeeze")
        elif state in (GraspState.RELEASING, GraspState.FAULT):
            if in_contact:
                self._enter(GraspState.SQUEEZING, reason + ": squeezing the object in contact")
            else:
                self._enter(GraspState.CLOSING, reason + ": closing")

    def _wait_reason(self, inputs: GraspInputs, target: float) -> str:
        if inputs.missing:
            return f"target {target:g} N waits for {inputs.missing} (never received)"
        return (f"target {target:g} N waits for fresh force data (force data {self._m.age(inputs.time)}, "
                f"sensor_timeout {self.params.sensor_timeout * 1e3:.1f} ms)")

    # ------------------------------------------------------------------ transitions and actuators

    def _count(self, name: str) -> None:
        self._counters.count(name)

    def _enter(self, state: GraspState, reason: str, keep_command: bool = False) -> None:
        assert self._last_time is not None
        self._state = state
        self._reason = reason
        self._phase = Phase.ACTIVE if self._act.brake_free else Phase.UNLOCK
        self._settle_since = None
        self._below_band_since = None
        self._contact_samples = 0
        self._release_overdue = False
        self._lost_since = None
        self._stall.reset()
        if not keep_command:
            self._command = self._m.angle
        self._driver_offset = self._offset_now  # the steps lost so far are accounted for: the targets allow for them
        if state in (GraspState.CLOSING, GraspState.SQUEEZING):
            self._lost_base = self._lost_now
        if state is GraspState.SQUEEZING and self._phase is Phase.ACTIVE and not keep_command:
            self._estimator.anchor(self._m.force)

    def _fault(self, kind: FaultKind, reason: str, counter: str | None = None) -> None:
        """Enter FAULT: motor target frozen at the fault angle; the brake clamps once the motor has stopped the rotor
        there (at once if it stands, :meth:`_stopped`); the coils stay off only if the brake already holds."""
        t = self._last_time
        assert t is not None
        self._count("faults")
        if counter is not None:
            self._count(counter)
        self._state = GraspState.FAULT
        self._reason = "fault: " + reason
        self._fault_kind, self._fault_since, self._cause_present = kind, t, True
        self._phase = Phase.ACTIVE
        self._fault_angle = self._m.angle
        self._command = self._m.angle
        self._driver_offset = self._offset_now  # held where it stands, whatever steps it lost
        if self._stopped(t):
            self._act.set_brake(True, t)
        self._act.set_motor(FAULTS[kind].needs_motor or not self._act.holds(t, self.params), t)
        self._settle_since = None
        self._stall.reset()

    def _stopped(self, t: float) -> bool:
        """FAULT may clamp the brake: the rotor stands at the fault angle (``brake_engage_speed``,
        ``position_tolerance``), or ``fault_stop_timeout`` has passed since the fault. A brake clamped on a rotor
        still turning at the closing speed would stop it against the driver's ramp: steps lost for nothing."""
        p = self.params
        standing = (abs(self._m.velocity) <= p.brake_engage_speed
                    and abs(self._m.angle - self._fault_angle) <= p.position_tolerance)
        return standing or t - self._fault_since >= p.fault_stop_timeout

    def _check_lost_steps(self, inputs: GraspInputs) -> bool:
        if inputs.lost_steps - self._lost_base > self.params.lost_steps_limit:
            self._fault(
                FaultKind.LOST_STEPS,
                f"driver lost {inputs.lost_steps - self._lost_base} steps while {self._state.value}: "
                "the rotor is not where it was commanded, squeezing would be blind",
                "lost_step_faults",
            )
            return True
        return False

    def _check_stale(self, inputs: GraspInputs, stale: bool) -> bool:
        if stale:
            self._fault(
                FaultKind.STALE_FORCE,
                f"force data {self._m.age(inputs.time)} > sensor_timeout {self.params.sensor_timeout * 1e3:.1f} ms "
                f"while {self._state.value}",
                "stale_faults",
            )
            return True
        return False

    def _check_overforce(self, inputs: GraspInputs) -> bool:
        """Track force above max_grip_force; FAULT (returns True) when it does not clear in time."""
        p = self.params
        over = self._m.force > p.max_grip_force or inputs.force_saturated
        if not over:
            self._overforce_since = None
            return False
        if self._overforce_since is None:
            self._overforce_since = inputs.time
            self._count("overforce_events")
        elif inputs.time - self._overforce_since > p.overforce_timeout:
            self._fault(
                FaultKind.OVERFORCE,
                f"force {self._m.force:.1f} N above max_grip_force {p.max_grip_force:g} N for more than "
                f"overforce_timeout {p.overforce_timeout:g} s"
            )
            return True
        return False

    def _clamp_command(self, value: float) -> float:
        p = self.params
        lead = p.max_command_lead
        value = min(value, p.max_motor_angle, self._m.angle + lead)
        return max(value, p.open_angle, self._m.angle - lead)

    def _fault_status(self) -> FaultStatus:
        rule = FAULTS[self._fault_kind]
        return FaultStatus(kind=self._fault_kind, reason=self._reason, since=self._fault_since,
                           cause_present=self._cause_present, latched=rule.latched, clear=rule.clear,
                           motor_on=self._act.energised)

    # ------------------------------------------------------------------ output

    def _target_for_the_driver(self) -> float:
        """The rotor-angle command plus the driver's offset, never past the travel (or past where the rotor
        stands, when it is outside the travel): a wrong offset report cannot drive the finger out of its range."""
        p = self.params
        target = self._command + self._driver_offset
        return min(max(target, min(p.open_angle, self._m.angle)), max(p.max_motor_angle, self._m.angle))

    def _output(self) -> GraspCommand:
        p = self.params
        state = self._state
        if self._phase is not Phase.ACTIVE or state in (GraspState.HOLDING, GraspState.FAULT):
            speed = p.squeeze_speed_max
        elif state is GraspState.CLOSING:
            speed = p.close_speed
        elif state is GraspState.SQUEEZING:
            speed = p.squeeze_speed_max
        else:
            speed = p.release_speed
        holding = state in (GraspState.SQUEEZING, GraspState.HOLDING, GraspState.FAULT)
        return GraspCommand(
            motor_target=self._target_for_the_driver(),
            speed_limit=speed,
            motor_enabled=self._act.energised,
            brake_engaged=self._act.brake_on,
            state=state,
            reason=self._reason,
            force_target=self._setpoint() if holding or state is GraspState.CLOSING else 0.0,
            diagnostics=self.diagnostics,
            fault=self._fault_status() if state is GraspState.FAULT else None,
            waiting=self._waiting,
        )
