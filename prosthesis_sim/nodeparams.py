"""Which parameter dataclasses each executable declares, and how a flat parameter set splits into them.

No rclpy here: the bring-up checks a whole graph's parameters with this before any process starts, and the
in-process reference builds its models from the same params-files through it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from prosthesis_control.grasp import GraspParams
from prosthesis_sim.errors import ParameterError
from prosthesis_sim.models.brake import BrakeParams
from prosthesis_sim.models.driver import DriverParams
from prosthesis_sim.models.kinematics import FingerParams
from prosthesis_sim.models.sensor import ForceSensorParams
from prosthesis_sim.models.stepper import StepperParams
from prosthesis_sim.params import from_mapping, param, positive, require, validate

MODES = ("lockstep", "realtime")
# Parameters rclpy itself declares; they belong to no dataclass.
ROS_RESERVED = frozenset({"use_sim_time", "start_type_description_service", "qos_overrides"})


@dataclass(frozen=True)
class ShellParams:
    """How a node runs (not physics): lockstep on /clock, or wall-clock timers at ``update_rate``."""

    mode: str = param("lockstep", "lockstep: step on /clock with the others; realtime: wall-clock timer", choices=MODES)
    update_rate: float = positive(1000.0, "realtime mode: step rate of this node", "Hz", 20000.0)
    input_timeout: float = positive(
        10.0, "wall time to wait for a missing input before stepping without it (lockstep)", "s", 600.0)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class StepperWiring:
    wait_for_command: bool = param(False, "lockstep: wait each step for the controller's stamped motor/command")

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class ClockParams:
    step: float = positive(1e-3, "lockstep macro step", "s", 1.0)
    real_time_factor: float = param(0.0, "simulated seconds per wall second (0 = as fast as possible)", "", 0.0, 1e3)
    participants: tuple[str, ...] = param((), "fully qualified names of the nodes to wait for each step")
    participant_timeout: float = positive(
        20.0, "wall time after which a silent participant is dropped (keep above the nodes' input_timeout)", "s",
        600.0)
    startup_timeout: float = positive(60.0, "wall time to wait for every participant at start-up", "s", 3600.0)
    start_time: float = param(0.0, "simulation time of the first step", "s", 0.0, 1e6)
    end_time: float = param(0.0, "stop advancing at this simulation time (0 = never)", "s", 0.0, 1e6)

    def __post_init__(self) -> None:
        validate(self)
        require(self.end_time == 0.0 or self.end_time > self.start_time, "end_time", self.end_time,
                f"must be 0 or later than start_time = {self.start_time} s", "s")


NODE_PARAMS: dict[str, tuple[type[Any], ...]] = {
    "stepper_driver": (ShellParams, StepperParams, DriverParams, StepperWiring),
    "brake": (ShellParams, BrakeParams),
    "phalanx_dynamics": (ShellParams, FingerParams),
    "force_sensor": (ShellParams, ForceSensorParams),
    "grasp_controller": (ShellParams, GraspParams),
    "sim_clock": (ClockParams,),
}


def declared_params(node: str) -> frozenset[str]:
    """The parameter names ``node`` declares (its dataclasses' fields; ROS's own aside)."""
    return frozenset(f.name for cls in NODE_PARAMS.get(node, ()) for f in fields(cls))


def split_params(node: str, values: Mapping[str, Any], shared: Iterable[str] = ()) -> dict[type[Any], Any]:
    """Build each dataclass of ``node`` from a flat parameter mapping.

    Unknown names are an error (a typo must not pass silently), except ``shared`` ones: parameters of the
    params-file's ``/**`` section, which every node receives and uses only if it declares them.
    """
    classes = NODE_PARAMS.get(node, ())
    known = {f.name: cls for cls in classes for f in fields(cls)}
    ignored = ROS_RESERVED | set(shared)
    for name, value in values.items():
        if name not in known and name not in ignored and classes:
            raise ParameterError(name, value, f"is not a parameter of {node}")
    return {cls: from_mapping(cls, {k: v for k, v in values.items() if known.get(k) is cls}) for cls in classes}


def check_node_params(node: str, values: Mapping[str, Any], shared: Iterable[str] = ()) -> None:
    """Raise :class:`ParameterError` (naming the parameter) if ``node`` would refuse ``values``."""
    split_params(node, values, shared)
