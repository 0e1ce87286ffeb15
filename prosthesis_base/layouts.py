"""The joint layouts of the motor's JointState topics: which quantity each array element is.

A JointState carries a ``name`` array and its values at the same indices. The motor topics' layouts are fixed; they
are named here once for the stepper driver that publishes them, the controller that reads them and the stand-ins
of the bench. (The finger's ``joint_states`` layout is the ``joint_names`` parameter of ``phalanx_dynamics``.)
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class JointLayout:
    """The joint names of one JointState topic (relative to the finger namespace), in their array order."""

    topic: str
    names: tuple[str, ...]

    def index(self, joint: str) -> int:
        """The array index of ``joint``; ValueError names the layout's joints."""
        if joint not in self.names:
            msg = f"{self.topic} has no joint {joint!r}; its joints are {', '.join(self.names)}"
            raise ValueError(msg)
        return self.names.index(joint)


MOTOR = JointLayout("motor/joint_states", ("motor",))
"""position: rotor angle [rad], velocity: speed [rad/s], effort: electromagnetic torque [N m]."""
MOTOR_COMMAND = JointLayout("motor/command", ("motor",))
"""position: target rotor angle [rad], velocity: optional speed limit [rad/s]."""
MOTOR_PHASES = JointLayout("motor/phases", ("phase_a", "phase_b"))
"""position: current [A], velocity: terminal voltage [V], effort: back-EMF [V]."""
MOTOR_DRIVER = JointLayout("motor/driver", ("commanded", "load_angle", "lost_steps"))
"""position only: micro-step commanded rotor angle [rad], electrical load angle [rad], full steps lost so far."""
LOST_STEPS = MOTOR_DRIVER.index("lost_steps")
"""The index of the lost-step count in ``motor/driver``'s position array."""
COMMANDED = MOTOR_DRIVER.index("commanded")
"""The index of the driver's commanded (step-count) rotor angle in ``motor/driver``'s position array."""

LAYOUTS = (MOTOR, MOTOR_COMMAND, MOTOR_PHASES, MOTOR_DRIVER)
