"""The in-process reference: plant + sensor + the same controller, integrated in one process.

The discrete signal chain is exactly the node graph's (docs/architecture.md): at every macro step each component
reads what the others published at the end of the previous step, so the controller sees the sensor one step late,
the motor and the brake apply the controller's command one step late, the sensor samples the contact force one
step late. Only the physical coupling across the drive rod differs between the two ``coupling`` modes:

- ``"monolithic"`` (the reference): motor and finger exchange rod position and load every finger sub-step
  (0.1 ms), i.e. as one system to within the sub-step;
- ``"jacobi"``: they exchange once per macro step with the other side's last outputs, which is what the
  separate ``stepper_driver`` and ``phalanx_dynamics`` nodes do; the node graph must reproduce this bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from prosthesis_base.units import NS_PER_S
from prosthesis_control.controller import SensorFullScale, make_controller, saturated
from prosthesis_control.interface import GraspCommand, GraspInputs, initial_grasp_inputs
from prosthesis_sim.models.brake import Brake, BrakeState
from prosthesis_sim.models.finger import FingerSide, FingerState
from prosthesis_sim.models.kinematics.params import rod_drive
from prosthesis_sim.models.sensor import ForceSensor, SensorReading
from prosthesis_sim.models.stepper.drive import StepperDrive
from prosthesis_sim.models.stepper.params import EnergyLedger, MotorState
from prosthesis_stack.scenarios import SCENARIOS, Scenario
from prosthesis_stack.system import SystemConfig

COUPLINGS = ("monolithic", "jacobi")

FloatArray = npt.NDArray[np.float64]


# Columns recorded at every macro step: name -> unit.
COLUMNS: dict[str, str] = {
    "time": "s",
    "motor_angle": "rad",
    "motor_velocity": "rad/s",
    "motor_torque": "N*m",
    "phase_a_current": "A",
    "phase_b_current": "A",
    "phase_a_voltage": "V",
    "phase_b_voltage": "V",
    "lost_steps": "1",
    "load_torque": "N*m",
    "brake_torque": "N*m",
    "rod_force": "N",
    "contact_force": "N",
    "tangential_force": "N",
    "measured_force": "N",
    "force_target": "N",
    "motor_target": "rad",
    "motor_enabled": "1",
    "brake_engaged": "1",
    "electrical_energy": "J",
    "copper_heat": "J",
}


@dataclass
class SimResult:
    """Time series of a run, one row per macro step (``t = 0`` is the initial state). SI units: see ``units``."""

    columns: dict[str, FloatArray]
    joint_names: tuple[str, ...]
    joint_positions: FloatArray  # (steps, joints) [rad]
    joint_velocities: FloatArray
    states: list[str]
    units: dict[str, str] = field(default_factory=lambda: dict(COLUMNS))

    def __getitem__(self, name: str) -> FloatArray:
        return self.columns[name]

    @property
    def time(self) -> FloatArray:
        """The time column [s]."""
        return self.columns["time"]


@dataclass
class _Signals:
    """What every component published at the end of the last step (the graph's topics)."""

    motor: MotorState
    brake: BrakeState
    finger: FingerState
    sensor: SensorReading
    command: GraspCommand
    stamp_ns: int
    energy: EnergyLedger
    """The motor's energy ledger since t = 0 (not a topic: the reference's own bookkeeping)."""


class _Recorder:
    def __init__(self) -> None:
        self.rows: dict[str, list[float]] = {name: [] for name in COLUMNS}
        self.q: list[tuple[float, ...]] = []
        self.qd: list[tuple[float, ...]] = []
        self.states: list[str] = []

    def add(self, s: _Signals) -> None:
        m, f, c = s.motor, s.finger, s.command
        values = (s.stamp_ns / NS_PER_S, m.theta, m.omega, m.torque, m.i_a, m.i_b, m.v_a, m.v_b,
                  float(m.lost_steps), f.motor_load_torque, s.brake.holding_torque, f.rod_force, f.normal_force,
                  f.tangential_force, s.sensor.force, c.force_target, c.motor_target, float(c.motor_enabled),
                  float(c.brake_engaged), s.energy.electrical_in, s.energy.copper)
        for name, value in zip(COLUMNS, values, strict=True):
            self.rows[name].append(value)
        self.q.append(f.positions)
        self.qd.append(f.velocities)
        self.states.append(c.state.value)

    def result(self, joint_names: tuple[str, ...]) -> SimResult:
        cols = {name: np.asarray(v, dtype=float) for name, v in self.rows.items()}
        return SimResult(cols, joint_names, np.asarray(self.q), np.asarray(self.qd), self.states)


class Simulation:
    """Plant + controller stepped one macro step at a time (what :func:`simulate` loops over)."""

    def __init__(self, cfg: SystemConfig, coupling: str = "monolithic") -> None:
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling = {coupling!r}: must be one of {', '.join(COUPLINGS)}")
        self.cfg = cfg
        self.coupling = coupling
        self.step_ns = round(cfg.step * NS_PER_S)
        self.drive = StepperDrive(cfg.motor, cfg.driver)
        self.brake = Brake(cfg.brake, engaged=True)
        self.finger = FingerSide(cfg.finger, cfg.obj)
        self.sensor = ForceSensor(cfg.sensor)
        self.controller = make_controller(cfg.controller, cfg.control)
        self._full_scale = SensorFullScale(cfg.sensor.range_max)
        self._exchanges = max(1, round(cfg.step / cfg.finger.substep))
        first = self.sensor.sample(0.0, 0.0)
        self.signals = _Signals(self.drive.state, self.brake.state, self.finger.state, first,
                                self.controller.step(initial_grasp_inputs(0.0)), 0, self.drive.energy)

    def set_target(self, force: float) -> None:
        """``grasp/command``: the controller takes the new force target [N] at the next step."""
        self.controller.set_target(force)

    def step(self) -> _Signals:
        """Advance every component one macro step (the lockstep table in docs/architecture.md)."""
        prev = self.signals
        t_from, t_to = prev.stamp_ns, prev.stamp_ns + self.step_ns
        dt = (t_to - t_from) / NS_PER_S
        command = self.controller.step(self._controller_inputs(prev, t_to))
        self._apply_command(prev.command)
        motor, finger = self._advance_rod_coupled(prev, dt)
        brake = self.brake.advance(dt)
        reading = self.sensor.sample(t_to / NS_PER_S, prev.finger.normal_force)
        self.signals = _Signals(motor, brake, finger, reading, command, t_to, self.drive.energy)
        return self.signals

    def _controller_inputs(self, prev: _Signals, t_to: int) -> GraspInputs:
        return GraspInputs(
            time=t_to / NS_PER_S,
            force=prev.sensor.force,
            force_stamp=prev.stamp_ns / NS_PER_S,
            force_saturated=saturated(prev.sensor.force, self._full_scale),
            motor_angle=prev.motor.theta,
            motor_velocity=prev.motor.omega,
            brake_torque=prev.brake.holding_torque,
            brake_stamp=prev.stamp_ns / NS_PER_S,
            lost_steps=prev.motor.lost_steps,
            motor_commanded=prev.motor.commanded_angle,
        )

    def _apply_command(self, cmd: GraspCommand) -> None:
        """The stepper driver and brake nodes apply the controller's previous command."""
        self.drive.command(cmd.motor_target, cmd.speed_limit if cmd.speed_limit else None)
        if cmd.motor_enabled != self.drive.enabled:
            self.drive.set_enabled(cmd.motor_enabled)
        self.brake.command(cmd.brake_engaged)

    def _advance_rod_coupled(self, prev: _Signals, dt: float) -> tuple[MotorState, FingerState]:
        brake_torque = max(prev.brake.holding_torque, 0.0)
        if self.coupling == "jacobi":
            x, v = rod_drive(self.cfg.finger, prev.motor.theta, prev.motor.omega)
            motor = self.drive.advance(dt, prev.finger.motor_load_torque, brake_torque)
            return motor, self.finger.advance(dt, x, v)
        h = dt / self._exchanges
        theta, omega, load = prev.motor.theta, prev.motor.omega, prev.finger.motor_load_torque
        for _ in range(self._exchanges - 1):  # within the step only the rod's motion and load are exchanged
            x, v = rod_drive(self.cfg.finger, theta, omega)
            theta, omega = self.drive.advance_motion(h, load, brake_torque)
            load = self.finger.advance_load(h, x, v)
        x, v = rod_drive(self.cfg.finger, theta, omega)
        return self.drive.advance(h, load, brake_torque), self.finger.advance(h, x, v)


def simulate(cfg: SystemConfig | None = None, scenario: Scenario | str = "grasp_hold_release",
             coupling: str = "monolithic", progress: Any = None) -> SimResult:
    """Run a whole grasp scenario in one process and return its time series (SI units)."""
    cfg = cfg or SystemConfig.from_files()
    sc = SCENARIOS[scenario] if isinstance(scenario, str) else scenario
    sim = Simulation(cfg, coupling)
    rec = _Recorder()
    rec.add(sim.signals)
    commands = sorted((round(t * NS_PER_S), f) for t, f in sc.commands)
    moves = sorted((round(t * NS_PER_S), p) for t, p in sc.object_moves)
    steps = round(sc.duration / cfg.step)
    for k in range(steps):
        t_from = k * sim.step_ns
        while commands and commands[0][0] <= t_from:
            sim.set_target(commands.pop(0)[1])
        while moves and moves[0][0] <= t_from:
            sim.finger.set_object_position(moves.pop(0)[1])
        rec.add(sim.step())
        if progress is not None:
            progress(k + 1, steps)
    return rec.result(tuple(cfg.finger.joint_names))
