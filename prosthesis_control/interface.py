"""The controller seam's types: what every finger controller is told, what it answers, how it is called. No rclpy.

In the spirit of ros2_control's ``controller_interface``: a controller is an object behind the small fixed
interface :class:`Controller`, chosen by name (:mod:`prosthesis_control.controller`) and parameterised by its own
parameter dataclass. The node and the in-process reference speak only these types: they translate topics to
:class:`GraspInputs` and :class:`GraspCommand` back to topics, and never name one controller's fields.
"""

from __future__ import annotations

import math
from dataclasses import fields
from enum import Enum
from numbers import Real
from typing import Protocol, TypeVar

from prosthesis_base.records import record


class GraspState(str, Enum):
    """The published ``grasp/state`` values (docs/interface.md)."""

    OPEN = "OPEN"
    CLOSING = "CLOSING"
    SQUEEZING = "SQUEEZING"
    HOLDING = "HOLDING"
    RELEASING = "RELEASING"
    FAULT = "FAULT"

    def __str__(self) -> str:
        return self.value


class FaultKind(str, Enum):
    """What a FAULT is about (``fault`` on ``/diagnostics``; docs/faults.md)."""

    STALE_FORCE = "stale_force"
    LOST_STEPS = "lost_steps"
    STALL = "stall"
    END_OF_TRAVEL = "end_of_travel"
    OVERFORCE = "overforce"
    BRAKE_RELEASE = "brake_release"
    BRAKE_ENGAGE = "brake_engage"
    BRAKE_HOLD = "brake_hold"

    def __str__(self) -> str:
        return self.value


@record
class FaultStatus:
    """The FAULT the controller is in: what, since when, whether its cause is still there, how it clears."""

    kind: FaultKind
    reason: str
    """The fault text."""
    since: float
    """Sim time the fault came [s]."""
    cause_present: bool | None
    """The cause is still there (True), gone (False) or cannot be observed while in FAULT (None: latched faults
    of motion, whose cause shows only when the finger moves again)."""
    latched: bool
    clear: str
    motor_on: bool
    """The coils are energised (holding the angle) at this step."""


@record
class GraspInputs:
    """What the controller sees at one step (all SI; angles are motor rotor angles)."""

    time: float
    """Sim time of this step [s]."""
    force: float
    """Latest measured normal fingertip force [N], positive pressing."""
    force_stamp: float
    """Sim time of that measurement [s]; staleness = time − force_stamp."""
    force_saturated: bool
    """The sensor reports its range end: the true force is at least ``force``."""
    motor_angle: float
    """Rotor angle [rad], positive closing."""
    motor_velocity: float
    """Rotor speed [rad/s]."""
    brake_torque: float
    """Holding torque the brake can apply right now [N·m]; 0 = released."""
    lost_steps: int
    """Full steps the driver's step count is off the rotor by (0 until it loses steps)."""
    motor_stamp: float = -1.0
    """Time [s] the motor angle describes (its message's stamp; < 0: not known, taken as ``time``): the stall
    window is judged in it, so a plant that steps late is not a motor that does not move."""
    motor_commanded: float = math.nan
    """The rotor angle the driver's own step count stands for [rad] (NaN: not known). Once steps are lost it is
    off the true rotor angle by the lost steps, and a target the driver is sent moves the rotor to the target
    minus that offset."""
    brake_stamp: float = -1.0
    """Time [s] the brake torque describes (its message's stamp; < 0: not known, taken as ``time``): the brake's
    engage and release timeouts are judged in it, so a brake whose report comes late is not one that does not
    clamp."""
    missing: str = ""
    """The inputs never received yet (comma-separated topics; a realtime node before its first message): their
    fields above are placeholders, so no grasp starts on them."""


def motor_time(inputs: GraspInputs) -> float:
    """The time the motor angle of ``inputs`` describes [s]: its stamp, or the step's time if not known."""
    return inputs.motor_stamp if inputs.motor_stamp >= 0.0 else inputs.time


def driver_offset(inputs: GraspInputs) -> float:
    """How far the driver's step count is off the rotor [rad], 0 while it has lost no steps (or does not say
    where its count stands): added to a rotor-angle target, the driver moves the rotor to that target, not to the
    target minus the steps it lost."""
    if inputs.lost_steps > 0 and math.isfinite(inputs.motor_commanded) and math.isfinite(inputs.motor_angle):
        return inputs.motor_commanded - inputs.motor_angle
    return 0.0


def brake_time(inputs: GraspInputs) -> float:
    """The time the brake torque of ``inputs`` describes [s]: its stamp, or the step's time if not known."""
    return inputs.brake_stamp if inputs.brake_stamp >= 0.0 else inputs.time


@record
class GraspDiagnostics:
    """Event counters since construction or :meth:`Controller.reset` (REP 107 key-values); a controller leaves
    the ones of events it does not have at 0."""

    slips: int = 0
    regrips: int = 0
    resqueezes: int = 0
    stalls: int = 0
    rejected_targets: int = 0
    clamped_targets: int = 0
    rejected_inputs: int = 0
    overforce_events: int = 0
    saturated_samples: int = 0
    stale_faults: int = 0
    lost_step_faults: int = 0
    brake_timeouts: int = 0
    contact_losses: int = 0
    faults: int = 0


@record
class GraspCommand:
    """What the controller commands at one step."""

    motor_target: float
    """Target rotor angle [rad] (``motor/command`` position)."""
    speed_limit: float
    """Rotor speed limit [rad/s] (``motor/command`` velocity)."""
    motor_enabled: bool
    """Energise the coils (``motor/enable``)."""
    brake_engaged: bool
    """Engage the brake (``brake/command``)."""
    state: GraspState
    """``grasp/state``."""
    reason: str
    """Why the controller is in this state; for FAULT the fault text."""
    force_target: float
    """Force setpoint being regulated or held [N]; 0 when open or releasing."""
    diagnostics: GraspDiagnostics
    fault: FaultStatus | None = None
    """The fault while in FAULT, else None."""
    waiting: str = ""
    """Why a commanded target has not been applied yet (it waits for fresh force data); empty when none waits."""


class Counters:
    """The event counters behind :class:`GraspDiagnostics`: counted in place, one snapshot built per change."""

    __slots__ = ("_counts", "_snapshot")

    def __init__(self) -> None:
        self._counts = {f.name: 0 for f in fields(GraspDiagnostics)}
        self._snapshot: GraspDiagnostics | None = GraspDiagnostics()

    def count(self, name: str) -> None:
        """One more event ``name`` (a field of :class:`GraspDiagnostics`)."""
        self._counts[name] += 1
        self._snapshot = None

    @property
    def snapshot(self) -> GraspDiagnostics:
        """The counts now."""
        if self._snapshot is None:
            self._snapshot = GraspDiagnostics(**self._counts)
        return self._snapshot


def clamped_target(force_N: object, max_grip_force: float, contact_threshold: float) -> float | None:
    """A ``grasp/command`` target [N] as every controller takes it: None (rejected) for NaN, inf and non-numbers;
    else clamped to ``[0, max_grip_force]``, and a positive value below ``contact_threshold`` raised to it (a
    force the contact detector cannot see cannot be regulated)."""
    if isinstance(force_N, bool) or not isinstance(force_N, Real) or not math.isfinite(force_N):
        return None
    value = float(force_N)
    if value < 0.0:
        return 0.0
    if value > max_grip_force:
        return max_grip_force
    if 0.0 < value < contact_threshold:
        return contact_threshold
    return value


def initial_grasp_inputs(t: float) -> GraspInputs:
    """What the controller is told at t_0, before any input has arrived (the node and the reference use it)."""
    return GraspInputs(time=t, force=0.0, force_stamp=t, force_saturated=False, motor_angle=0.0,
                       motor_velocity=0.0, brake_torque=0.0, lost_steps=0)


class Travel(Protocol):
    """What the seam needs of every controller's parameters: the rotor travel the finger moves in (the
    ``gripper_cmd`` action maps its opening onto it: :mod:`prosthesis_control.gripper_goal`)."""

    @property
    def open_angle(self) -> float:
        """Rotor angle of the open finger [rad]."""

    @property
    def max_motor_angle(self) -> float:
        """Rotor angle of the fully closed finger, the end of travel [rad]."""

    @property
    def position_tolerance(self) -> float:
        """Rotor angle error counted as arrived [rad]."""


P = TypeVar("P", bound=Travel)


class Controller(Protocol[P]):
    """A finger controller: a force target in, one step of inputs -> the actuator commands out.

    ``step`` is deterministic in its inputs (time comes only from :attr:`GraspInputs.time`). ``params`` is the
    controller's own parameter dataclass (its entry in :data:`prosthesis_control.controller.CONTROLLERS`).
    """

    params: P

    def retune(self, params: P) -> None:
        """New parameters from the next :meth:`step` on (a runtime parameter change), keeping the state."""

    def set_target(self, force_N: float, close_limit: float | None = None) -> bool:
        """Take a ``grasp/command`` target [N] (0 = release and open); False when it is rejected. ``close_limit``
        [rad]: without contact close no further than this rotor angle (None: the whole travel)."""

    def step(self, inputs: GraspInputs) -> GraspCommand:
        """Run one control period with the latest inputs and return the commands."""

    def reset(self) -> None:
        """Back to the power-up state: open, no target."""
