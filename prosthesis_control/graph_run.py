"""Run a scenario through the real node graph and collect what an external subscriber sees.

Used by ``prosthesis demo``, the graph tests and ``prosthesis regress``. The graph's processes are started by
:class:`prosthesis_control.graph.Graph`; this process adds the :class:`~prosthesis_control.commander.Commander`
(a lockstep participant) and waits on conditions with deadlines, never on fixed sleeps.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import TimeReference

from prosthesis_control.commander import Commander
from prosthesis_control.graph import Graph, GraphSpec
from prosthesis_sim.nodes.lockstep import DONE_TOPIC, SYNC_QOS, stamp_to_ns
from prosthesis_sim.nodes.runtime import default_to_loopback, make_executor
from prosthesis_sim.simulate import Scenario

COMMANDER = "/grasp_commander"
END_PATIENCE = 15.0  # wall seconds the participants get to finish the last step before the graph stops


class _Progress:
    """The last step each lockstep participant reported done."""

    def __init__(self, node: Node) -> None:
        self.done: dict[str, int] = {}
        node.create_subscription(TimeReference, DONE_TOPIC, self._on_done, SYNC_QOS)

    def _on_done(self, msg: TimeReference) -> None:
        self.done[msg.source] = max(self.done.get(msg.source, -1), stamp_to_ns(msg.header.stamp))

    def all_done(self, participants: set[str], t_ns: int) -> bool:
        return all(self.done.get(p, -1) >= t_ns for p in participants)


class GraphError(RuntimeError):
    """The graph did not come up, a process died, or a deadline passed."""


@dataclass
class GraphRun:
    """What the commanders saw, per finger namespace, and the wall time the run took."""

    commanders: dict[str, Commander]
    wall_time: float
    sim_time: float
    exit_codes: dict[str, int] = field(default_factory=dict)


def run_scenario(
    spec: GraphSpec,
    scenario: Scenario,
    *,
    deadline: float = 300.0,
    during: Callable[[Graph, dict[str, Commander]], None] | None = None,
    watch: bool = True,
) -> GraphRun:
    """Bring ``spec`` up, play ``scenario`` on every finger, stop at ``scenario.duration`` of sim time.

    ``during(graph, commanders)`` is called between executor spins (fault injection). Raises GraphError if a
    process exits early or ``deadline`` (wall seconds) passes.
    """
    default_to_loopback()
    names = [f"{COMMANDER}_{i}" for i in range(spec.fingers)] if spec.fingers > 1 else [COMMANDER]
    spec = replace(spec, extra_participants=[*spec.extra_participants, *names], end_time=scenario.duration)
    context = Context()
    rclpy.init(context=context)
    executor = make_executor(context)
    try:
        commanders = {
            ns: Commander(scenario.commands, namespace=ns, mode=spec.mode, name=name.strip("/"), watch=watch,
                          context=context)
            for ns, name in zip(spec.namespaces(), names, strict=True)
        }
        for node in commanders.values():
            executor.add_node(node)
        progress = _Progress(next(iter(commanders.values()))) if spec.mode == "lockstep" else None
        with Graph(spec) as graph:
            start = time.monotonic()

            def finished() -> bool:
                return all(c.elapsed >= scenario.duration - 1e-9 for c in commanders.values())

            def spin() -> None:
                executor.spin_once(timeout_sec=0.05)
                if during is not None:
                    during(graph, commanders)
                died = {k: v for k, v in graph.failed().items() if k not in graph.expected_exits}
                if died:
                    raise GraphError(f"graph processes exited early: {died}")
                if time.monotonic() - start > deadline:
                    raise GraphError(f"scenario not finished after {deadline} s of wall time")

            while not finished():
                spin()
            wall = time.monotonic() - start
            if progress is not None:  # let every live participant (a recorder too) finish the last step
                everyone = set(graph.participants()) - graph.expected_exits
                end_ns = round(scenario.duration * 1e9)
                patience = time.monotonic() + END_PATIENCE
                while not progress.all_done(everyone, end_ns) and time.monotonic() < patience:
                    spin()
            codes = graph.failed()
        return GraphRun(commanders, wall, scenario.duration, codes)
    finally:
        executor.shutdown()
        try_shutdown(context=context)
