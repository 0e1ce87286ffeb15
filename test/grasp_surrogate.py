"""A deterministic surrogate plant for grasp-controller tests (not the real plant models).

- Motor: when enabled, the rotor moves towards the commanded angle at most ``speed_limit·dt`` per step
  (an ideal position-commanded stepper); a ``blocked_angle`` stops it there (a jammed finger). When
  disabled and the brake holds less than the load needs, the compressed rod/object spring drives the
  rotor back at ``backdrive_speed`` (the object would be dropped).
- Contact: true normal force ``k·max(0, θ − θ_contact)``; moving ``contact_angle`` models a slip (object
  moves away) or an external push (object pushed into the finger).
- Sensor: first-order lag ``sensor_lag`` on the true force, sampled and held every ``sample_period``,
  optional seeded Gaussian noise, saturation at ``range_max``; ``freeze_sensor()`` stops new samples.
- Brake: holding torque follows the command through first-order lags (engage / release time constants).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from prosthesis_control.interface import Controller, GraspCommand, GraspInputs, GraspState


@dataclass
class Surrogate:
    """The plant state and its parameters (mutable on purpose: tests inject events)."""

    stiffness: float = 20.0
    """k [N/rad of motor angle]."""
    contact_angle: float = 3.0
    """Motor angle [rad] at which the finger touches the object."""
    sensor_lag: float = 0.003
    noise_std: float = 0.0
    range_max: float = 150.0
    seed: int = 0
    dt: float = 0.001
    sample_period: float = 0.001
    """Sensor sample-and-hold period [s] (the stamp is the sample instant)."""
    brake_nominal: float = 2.36
    brake_engage_tau: float = 0.008
    brake_release_tau: float = 0.012
    load_lever: float = 0.005
    """Shaft torque per newton of grip [N·m/N]; the brake must hold ``load_lever·F``."""
    backdrive_speed: float = 20.0
    motor_torque: float = 0.4
    """Stepper holding torque [N·m]: a brake holding more than this stops the rotor."""
    blocked_angle: float | None = None
    step_offset: float = 0.0
    """How far the driver's step count is off the rotor [rad] (steps it lost): the rotor goes to the commanded
    target minus this, and the driver reports its count at the rotor angle plus this."""

    time: float = 0.0
    angle: float = 0.0
    velocity: float = 0.0
    sensed: float = 0.0
    brake_torque: float = 2.36
    brake_engaged: bool = True
    lost_steps: int = 0
    frozen: bool = False
    fights: int = 0
    drops: int = 0
    stamp: float = 0.0
    reading: float = 0.0
    _rng: np.random.Generator = field(init=False, repr=False)
    _next_sample: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    @property
    def true_force(self) -> float:
        return self.stiffness * max(0.0, self.angle - self.contact_angle)

    def freeze_sensor(self) -> None:
        self.frozen = True

    def unfreeze_sensor(self) -> None:
        self.frozen = False

    def inputs(self) -> GraspInputs:
        due = self.time >= self._next_sample - 1e-9
        if due:
            self._next_sample = self.time + self.sample_period
        if due and not self.frozen:
            noise = self.noise_std * float(self._rng.standard_normal()) if self.noise_std > 0.0 else 0.0
            self.reading = min(max(self.sensed + noise, 0.0), self.range_max)
            self.stamp = self.time
        return GraspInputs(
            time=self.time,
            force=self.reading,
            force_stamp=self.stamp,
            force_saturated=self.reading >= self.range_max,
            motor_angle=self.angle,
            motor_velocity=self.velocity,
            brake_torque=self.brake_torque,
            lost_steps=self.lost_steps,
            motor_commanded=self.angle + self.step_offset,
        )

    def advance(self, cmd: GraspCommand) -> None:
        dt = self.dt
        before = self.angle
        if cmd.motor_enabled:
            if self.brake_torque < self.motor_torque:
                goal = cmd.motor_target - self.step_offset
                step = max(-cmd.speed_limit * dt, min(cmd.speed_limit * dt, goal - self.angle))
                moved = self.angle + step
                if self.blocked_angle is not None:
                    moved = min(moved, max(self.angle, self.blocked_angle))
                self.angle = moved
            elif abs(cmd.motor_target - self.step_offset - self.angle) > 0.01:
                self.fights += 1  # the motor is commanded to move against an engaged brake
        elif self.brake_torque < self.load_lever * self.true_force:
            self.drops += 1  # nothing holds the rotor: the rod spring back-drives it, the grip is lost
            self.angle = max(self.contact_angle, self.angle - self.backdrive_speed * dt)
        self.velocity = (self.angle - before) / dt
        self.sensed += (self.true_force - self.sensed) * (1.0 - math.exp(-dt / self.sensor_lag))
        target = self.brake_nominal if cmd.brake_engaged else 0.0
        tau = self.brake_engage_tau if cmd.brake_engaged else self.brake_release_tau
        self.brake_torque += (target - self.brake_torque) * (1.0 - math.exp(-dt / tau))
        if not cmd.brake_engaged and self.brake_torque < 1e-4:
            self.brake_torque = 0.0
        self.time = round(self.time + dt, 9)


@dataclass
class Trace:
    """Per-step record of a closed-loop run."""

    time: list[float] = field(default_factory=list)
    state: list[GraspState] = field(default_factory=list)
    true_force: list[float] = field(default_factory=list)
    measured: list[float] = field(default_factory=list)
    angle: list[float] = field(default_factory=list)
    motor_enabled: list[bool] = field(default_factory=list)
    brake_engaged: list[bool] = field(default_factory=list)
    brake_torque: list[float] = field(default_factory=list)
    commands: list[GraspCommand] = field(default_factory=list)

    def states_visited(self) -> list[GraspState]:
        """The state sequence with repeats collapsed."""
        out: list[GraspState] = []
        for s in self.state:
            if not out or out[-1] is not s:
                out.append(s)
        return out

    def current(self) -> GraspState:
        """The state at the last recorded step."""
        return self.state[-1]

    def first(self, state: GraspState) -> int:
        """Index of the first step in ``state`` (ValueError if never)."""
        return self.state.index(state)


def run(controller: Controller[Any], plant: Surrogate, duration: float, trace: Trace | None = None) -> Trace:
    """Close the loop for ``duration`` seconds of sim time: inputs at t, command, plant advances to t+dt."""
    trace = trace if trace is not None else Trace()
    for _ in range(round(duration / plant.dt)):
        inputs = plant.inputs()
        cmd = controller.step(inputs)
        trace.time.append(plant.time)
        trace.state.append(cmd.state)
        trace.true_force.append(plant.true_force)
        trace.measured.append(inputs.force)
        trace.angle.append(plant.angle)
        trace.motor_enabled.append(cmd.motor_enabled)
        trace.brake_engaged.append(cmd.brake_engaged)
        trace.brake_torque.append(plant.brake_torque)
        trace.commands.append(cmd)
        plant.advance(cmd)
    return trace


def run_until(
    controller: Controller[Any], plant: Surrogate, state: GraspState, timeout: float, trace: Trace | None = None
) -> Trace:
    """Run until the controller reports ``state`` (or ``timeout`` seconds passed)."""
    trace = trace if trace is not None else Trace()
    for _ in range(round(timeout / plant.dt)):
        run(controller, plant, plant.dt, trace)
        if trace.state[-1] is state:
            break
    return trace
