"""The plant and controller composed: the configuration both the node graph and the in-process reference use.

:class:`PlantConfig` is built from the same params-files the nodes read (``config/*.yaml``), through the same
parameter dataclasses (:mod:`prosthesis_sim.nodeparams`), so the reference and the graph cannot disagree about
a number. :func:`rod_drive` is the one place the motor angle becomes the drive-rod position (eq. 1, last row).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from prosthesis_control.grasp import GraspParams
from prosthesis_sim import config
from prosthesis_sim.models.brake import BrakeParams
from prosthesis_sim.models.contact import ObjectParams
from prosthesis_sim.models.driver import DriverParams
from prosthesis_sim.models.finger import object_for
from prosthesis_sim.models.kinematics import FingerParams
from prosthesis_sim.models.sensor import ForceSensorParams
from prosthesis_sim.models.stepper import StepperParams
from prosthesis_sim.nodeparams import ClockParams, split_params
from prosthesis_sim.params import require


def rod_drive(finger: FingerParams, theta: float, omega: float) -> tuple[float, float]:
    """Drive-rod motor-end position [m] and speed [m/s] for rotor angle/speed: dl = r_d dθ / G (eq. 1)."""
    scale = finger.pulley_radius / finger.gear_ratio
    return scale * theta, scale * omega


@dataclass(frozen=True)
class PlantConfig:
    """Every model's parameters, as the nodes would get them from the same params-files."""

    motor: StepperParams = field(default_factory=StepperParams)
    driver: DriverParams = field(default_factory=DriverParams)
    brake: BrakeParams = field(default_factory=BrakeParams)
    finger: FingerParams = field(default_factory=FingerParams)
    sensor: ForceSensorParams = field(default_factory=ForceSensorParams)
    grasp: GraspParams = field(default_factory=GraspParams)
    step: float = 1e-3

    def __post_init__(self) -> None:
        require(self.driver.gear_ratio == self.finger.gear_ratio, "gear_ratio", self.driver.gear_ratio,
                f"stepper_driver and phalanx_dynamics must agree (phalanx_dynamics has {self.finger.gear_ratio}); "
                "set it once in the params-file's /** section")

    @property
    def obj(self) -> ObjectParams:
        return object_for(self.finger)

    @classmethod
    def from_files(
        cls,
        files: Sequence[str | Path] = (),
        overrides: Mapping[str, Mapping[str, Any]] | None = None,
        *,
        defaults: bool = True,
    ) -> PlantConfig:
        """The shipped presets (unless ``defaults=False``), then ``files``, then per-node ``overrides``."""
        merged = config.merge([*(config.default_files() if defaults else []), *files])
        extra = overrides or {}
        shared = merged.get(config.WILDCARD, {}).keys()

        def node(name: str) -> dict[type[Any], Any]:
            return split_params(name, {**config.node_params(merged, name), **extra.get(name, {})}, shared)

        stepper = node("stepper_driver")
        clock = node("sim_clock")
        return cls(
            motor=stepper[StepperParams],
            driver=stepper[DriverParams],
            brake=node("brake")[BrakeParams],
            finger=node("phalanx_dynamics")[FingerParams],
            sensor=node("force_sensor")[ForceSensorParams],
            grasp=node("grasp_controller")[GraspParams],
            step=clock[ClockParams].step,
        )
