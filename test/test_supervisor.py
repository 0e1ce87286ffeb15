"""The exit policies of :mod:`prosthesis_stack.supervisor` on a stand-in graph (no processes): what is told to
sim_clock, when a node is respawned (exponential back-off, a limit), when everything stops."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pytest

from prosthesis_base.errors import ParameterError
from prosthesis_stack.graph import GraphSpec
from prosthesis_stack.supervisor import ExitPolicy, Supervisor, policies, supervised

SENSOR = "/finger/force_sensor"


class StandInGraph:
    """What the supervisor uses of a Graph: ``processes``, ``failed()`` and ``restart()``."""

    def __init__(self, names: list[str]) -> None:
        self.processes: dict[str, int | None] = dict.fromkeys(names)  # exit code, None = running
        self.restarted: list[tuple[str, dict[str, Any]]] = []

    def failed(self) -> dict[str, int]:
        return {n: c for n, c in self.processes.items() if c is not None}

    def restart(self, fqn: str, changed: Mapping[str, Any] | None = None) -> None:
        self.processes[fqn] = None
        self.restarted.append((fqn, dict(changed or {})))


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def supervisor(graph: StandInGraph, exit_policies: dict[str, ExitPolicy], clock: Clock,
               told: list[str]) -> Supervisor:
    return Supervisor(graph, exit_policies, notify=told.append,  # type: ignore[arg-type]  # a stand-in Graph
                      changed=lambda fqn: {"noise_std": 0.02}, clock=clock)


def test_continue_tells_sim_clock_once_and_keeps_the_rest_running() -> None:
    graph, clock, told = StandInGraph([SENSOR, "/sim_clock"]), Clock(), []
    sup = supervisor(graph, policies(), clock, told)
    graph.processes[SENSOR] = -9
    assert sup.poll() and sup.poll(), "the others go on"
    assert told == [SENSOR], "sim_clock is told of each exit exactly once"
    assert not graph.restarted
    assert list(sup.summary()) == [f"{SENSOR}: exited 1 time(s) (SIGKILL), respawned 0 time(s), down at the end"]


def test_respawn_backs_off_exponentially_with_the_changed_parameters_up_to_the_limit() -> None:
    graph, clock, told = StandInGraph([SENSOR, "/sim_clock"]), Clock(), []
    sup = supervisor(graph, policies("respawn", respawn_delay=0.5, max_respawns=3), clock, told)
    respawned_at = []
    for _ in range(4):
        graph.processes[SENSOR] = 1
        died, before = clock.now, len(graph.restarted)
        while len(graph.restarted) == before and clock.now - died < 100.0:
            assert sup.poll()
            clock.now += 0.25
        if len(graph.restarted) > before:
            respawned_at.append(clock.now - 0.25 - died)
    assert respawned_at == [0.5, 1.0, 2.0], f"back-off 0.5, 1, 2 s, then no fourth respawn: {respawned_at}"
    assert graph.restarted[0] == (SENSOR, {"noise_std": 0.02}), "respawned with the values it had accepted"
    assert told == [SENSOR] * 4
    assert list(sup.summary()) == [f"{SENSOR}: exited 4 time(s) (exit 1, exit 1, exit 1, exit 1), respawned 3 time(s), "
                                   "down at the end"]


def test_shutdown_policy_and_the_clock_stop_everything() -> None:
    graph = StandInGraph([SENSOR, "/sim_clock"])
    sup = supervisor(graph, policies("shutdown"), Clock(), [])
    assert sup.poll()
    graph.processes[SENSOR] = -15
    assert not sup.poll(), "--on-exit shutdown: a node's exit stops the graph"
    graph2 = StandInGraph([SENSOR, "/sim_clock"])
    graph2.processes["/sim_clock"] = 0
    assert not supervisor(graph2, policies(), Clock(), []).poll(), "without the clock there is no simulation"


def test_per_node_policy_overrides_the_default() -> None:
    chosen = policies("continue", {"force_sensor": "respawn"})
    assert chosen["force_sensor"].action == "respawn" and chosen["brake"].action == "continue"
    assert chosen["sim_clock"].action == "shutdown"
    assert chosen["force_sensor"].launch_arguments() == {"respawn": True, "respawn_delay": 0.5,
                                                         "respawn_max_retries": 5}
    with pytest.raises(ParameterError, match="action"):
        policies("restart")


def test_supervised_names_the_participants_the_graph_starts() -> None:
    spec = supervised(GraphSpec(extra_participants=["/grasp_commander"], record="bag"))
    watched = spec.overrides["sim_clock"]["supervised"]
    assert "/finger/force_sensor" in watched and "/bag_recorder" in watched
    assert "/grasp_commander" not in watched, "a participant the graph does not start is judged by the DDS graph"
