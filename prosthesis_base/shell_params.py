"""How the nodes run and how the lockstep clock steps (not physics): the shell's parameter dataclasses.

No rclpy here: the bring-up checks a whole graph's parameters with these before any process starts.
"""

from __future__ import annotations

from dataclasses import dataclass

from prosthesis_base.params import param, positive, require, validate

MODES = ("lockstep", "realtime")
# Parameters rclpy itself declares; they belong to no dataclass.
ROS_RESERVED = frozenset({"use_sim_time", "start_type_description_service", "qos_overrides"})


@dataclass(frozen=True)
class ShellParams:
    """How a node runs (not physics): lockstep on /clock, or wall-clock timers at ``update_rate``."""

    mode: str = param("lockstep", "lockstep: step on /clock with the others; realtime: wall-clock timer", choices=MODES)
    update_rate: float = positive(1000.0, "realtime mode: step rate of this node", "Hz", 20000.0)
    input_timeout: float = param(
        0.0, "lockstep: wall time after which a late input is given up (0 = never: a slow producer is waited for, "
        "a dead one is known from sim_clock at once)", "s", 0.0, 600.0)
    stale_after: float = positive(
        1.0, "lockstep: a stamped input this much older than the simulation clock is rejected as stale", "s", 1e6)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class CommandWiring:
    """Whether a node that applies a controller's stamped command waits for it each lockstep step."""

    wait_for_command: bool = param(False, "lockstep: wait each step for the controller's stamped motor/command")

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class ClockParams:
    """``sim_clock``: the lockstep macro step, its pacing, and whom it waits for."""

    step: float = positive(1e-3, "lockstep macro step", "s", 1.0)
    real_time_factor: float = param(0.0, "simulated seconds per wall second (0 = as fast as possible)", "", 0.0, 1e3)
    participants: tuple[str, ...] = param((), "fully qualified names of the nodes to wait for each step")
    participant_timeout: float = param(
        0.0, "wall time after which a silent participant is dropped (0 = never: a slow one is waited for, a dead one "
        "is dropped at once)", "s", 0.0, 600.0)
    supervised: tuple[str, ...] = param(
        (), "participants whose process a supervisor watches: their exit comes on /lockstep/exited, the DDS graph is "
        "not asked (a stopped process is slow, not dead)")
    startup_timeout: float = positive(60.0, "wall time to wait for every participant at start-up", "s", 3600.0)
    start_time: float = param(0.0, "simulation time of the first step", "s", 0.0, 1e6)
    end_time: float = param(0.0, "stop advancing at this simulation time (0 = never)", "s", 0.0, 1e6)

    def __post_init__(self) -> None:
        validate(self)
        require(self.end_time == 0.0 or self.end_time > self.start_time, "end_time", self.end_time,
                f"must be 0 or later than start_time = {self.start_time} s", "s")
