"""The motor and brake commands of the grasp controller, and the one way the brake is released. No rclpy.

A spring-applied brake holds the object while the motor is off, so the two are sequenced: every release goes
through :meth:`Actuators.unlock` (coils energised first, the brake released ``brake_release_lead`` later, motion
only once the brake reports no torque), and the coils may go off only while :meth:`Actuators.holds` (the brake
was engaged long enough and reports holding torque). The held object is never left unsupported.
"""

from __future__ import annotations

from enum import Enum

from prosthesis_control.grasp.params import GraspParams


class Unlock(Enum):
    """Where a brake release stands."""

    WAIT = 0
    """Still releasing."""
    FREE = 1
    """The brake reports no torque: the motor may move."""
    TIMEOUT = 2
    """The brake still reports torque ``brake_release_timeout`` after the release."""


class Actuators:
    """What the controller commands the coils and the brake to, and since when (sim time [s])."""

    __slots__ = ("brake_free", "brake_on", "brake_reported", "brake_since", "brake_torque", "motor_on", "motor_since")

    def __init__(self) -> None:
        self.motor_on = False
        self.motor_since = 0.0
        self.brake_on = True
        """Power-up: a power-off brake is engaged."""
        self.brake_since = 0.0
        self.brake_free = False
        """The brake has reported no torque since it was last released."""
        self.brake_torque = 0.0
        """The brake's latest holding-torque report [N·m]."""
        self.brake_reported = 0.0
        """The time that report describes [s]."""

    @property
    def energised(self) -> bool:
        """The coils carry current: commanded on, or with the brake released (never a free, unheld rotor)."""
        return self.motor_on or not self.brake_on

    def set_motor(self, on: bool, t: float) -> None:
        if on != self.motor_on:
            self.motor_on = on
            self.motor_since = t

    def set_brake(self, on: bool, t: float) -> None:
        if on != self.brake_on:
            self.brake_on = on
            self.brake_since = t
        if on:
            self.brake_free = False

    def report(self, torque: float, reported: float) -> None:
        """The brake's holding torque [N·m] as it was at time ``reported`` [s]."""
        self.brake_torque = torque
        self.brake_reported = reported

    @property
    def reported_since_command(self) -> bool:
        """The latest brake report describes a time after the last brake command. Only such a report tells
        whether that command took effect: one from before it (a brake that reports late) may still show the
        torque, or the lack of it, of the command before."""
        return self.brake_reported > self.brake_since

    def holds(self, t: float, p: GraspParams) -> bool:
        """The brake was commanded on ``brake_engage_wait`` ago or more and reports holding torque since."""
        return (self.brake_on and t - self.brake_since >= p.brake_engage_wait and self.reported_since_command
                and self.brake_torque >= p.brake_holding_torque)

    def unlock(self, t: float, p: GraspParams) -> Unlock:
        """One step of the release: motor on at the held angle, brake released after the lead, wait for a report
        of no brake torque since the release (the release timeout is judged in the report's time)."""
        self.set_motor(True, t)
        if self.brake_on:
            if t - self.motor_since >= p.brake_release_lead:
                self.set_brake(False, t)
            return Unlock.WAIT
        if self.reported_since_command and self.brake_torque <= p.brake_free_torque:
            self.brake_free = True
            return Unlock.FREE
        if self.brake_reported - self.brake_since >= p.brake_release_timeout:
            return Unlock.TIMEOUT
        return Unlock.WAIT
