"""Stall detection from position progress over a time window (docs/reference.md section 4).

Velocity alone is a poor stall signal (it hangs in simulation, and a stepper that lost synchronism can
oscillate with non-zero velocity while going nowhere). Here a motor is stalled when, while the controller
asks for motion, the measured angle has not moved by ``min_progress`` for ``window`` seconds although the
command is still at least ``min_progress`` ahead of it.
"""

from __future__ import annotations


class StallMonitor:
    """Progress-over-a-window stall detector; O(1) memory and work per step.

    The reference point ``(time, angle)`` moves each time the motor has made ``min_progress`` of travel
    (in either direction), so the detector fires ``window`` seconds after the last real progress.
    """

    __slots__ = ("_armed", "_ref_angle", "_ref_time", "min_progress", "window")

    def __init__(self, window: float, min_progress: float) -> None:
        self.window = window
        self.min_progress = min_progress
        self._armed = False
        self._ref_time = 0.0
        self._ref_angle = 0.0

    def reset(self) -> None:
        """Forget the reference point (call when the commanded motion changes character)."""
        self._armed = False

    def update(self, time: float, angle: float, commanded_angle: float, active: bool) -> bool:
        """True when the motor is stalled.

        ``time`` [s], ``angle`` measured rotor angle [rad], ``commanded_angle`` the target sent to the
        driver [rad], ``active`` whether the controller is asking for motion at this step.
        """
        if not active:
            self._armed = False
            return False
        if not self._armed or abs(angle - self._ref_angle) >= self.min_progress:
            self._armed = True
            self._ref_time = time
            self._ref_angle = angle
            return False
        return time - self._ref_time >= self.window and abs(commanded_angle - angle) >= self.min_progress
