"""A lockstep participant with nothing to do until a later time says so in its ``done`` (``time_ref``): sim_clock
steps on without it and waits for it again at the first tick at or after that time; the participant then steps
over the ticks in between at once. The commander (scripted user) does so between its commands, so its process is
off the path of every other step, and the run stays bit-identical."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from conftest import wait_for
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import TimeReference

from prosthesis_base.ros.lockstep import FINISHED_TOPIC, LATCHED_QOS, NEVER_NS, Participant
from prosthesis_base.ros.runtime import make_executor
from prosthesis_stack.nodes.sim_clock import SimClock

pytestmark = pytest.mark.graph

MS = 1_000_000
END_MS = 40


class Stepper(Node):
    """A participant without inputs that records the (t_from, t_to) of every step it takes."""

    def __init__(self, name: str, context: Context, resume_at: Callable[[int], int] | None) -> None:
        super().__init__(name, context=context, parameter_overrides=[Parameter("use_sim_time", value=True)])
        self.steps: list[tuple[int, int]] = []
        self.participant = Participant(self, step=lambda a, b: self.steps.append((a, b)),
                                       publish_initial=lambda t0: None, resume_at=resume_at)


def run_clock(context: Context, resume: dict[str, Callable[[int], int] | None]) -> dict[str, Stepper]:
    nodes = {name: Stepper(name, context, r) for name, r in resume.items()}
    clock = SimClock(context=context, parameter_overrides=[
        Parameter("participants", value=[f"/{n}" for n in nodes]),
        Parameter("end_time", value=END_MS * MS / 1e9)])
    finished: list[TimeReference] = []
    clock.create_subscription(TimeReference, FINISHED_TOPIC, finished.append, LATCHED_QOS)
    executor = make_executor(context)
    for node in [*nodes.values(), clock]:
        executor.add_node(node)
    try:
        assert wait_for(lambda: bool(finished), 30.0, lambda: executor.spin_once(timeout_sec=0.05)), (
            f"sim_clock stopped at {clock.t_ns / MS} ms of {END_MS}")
        assert clock.steps == END_MS
    finally:
        executor.shutdown()
    return nodes


def test_a_participant_is_waited_for_only_at_the_times_it_names(context: Context) -> None:
    every_10_ms = run_clock(context, {"every": None, "sparse": lambda t: t + 10 * MS})
    ticks = [(k * MS, (k + 1) * MS) for k in range(END_MS)]
    assert every_10_ms["every"].steps == ticks
    assert every_10_ms["sparse"].steps == [(k * MS, (k + 10) * MS) for k in range(0, END_MS, 10)]


def test_a_participant_that_needs_no_further_step_is_not_waited_for_again(context: Context) -> None:
    nodes = run_clock(context, {"every": None, "first_only": lambda t: 5 * MS if t < 5 * MS else NEVER_NS})
    assert len(nodes["every"].steps) == END_MS
    assert nodes["first_only"].steps == [(0, 5 * MS)]
