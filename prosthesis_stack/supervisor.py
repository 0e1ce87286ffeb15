"""What happens when a node's process exits on its own: the per-node exit policy, and the supervisor that applies
it to a running :class:`~prosthesis_stack.graph.Graph` (no rclpy here; docs/faults.md, "Supervision").

Policies (``ExitPolicy.action``), per node name (every finger's instance of it):

- ``continue`` (default for the finger nodes and the recorder): the others keep running, and the stack is safe
  without the dead one: the controller FAULTs on a stale input (brake on, motor holding its angle), the brake's
  watchdog engages with no command, and sim_clock, told of the exit at once, steps on without it.
- ``respawn``: start it again with its parameters (those it started with plus every change it accepted since),
  after a back-off of ``respawn_delay * 2**k`` (k = respawns so far, at most ``max_respawn_delay``), at most
  ``max_respawns`` times (then as ``continue``); it rejoins the lockstep by itself.
- ``shutdown`` (default for sim_clock and for a composed graph: without the clock there is no simulation, and a
  composed process is every node): stop every process; the bring-up exits 1.

The supervisor tells sim_clock of every exit through ``notify(fqn)`` (the bring-up publishes it on
``/lockstep/exited``) before it acts on the policy, so the lockstep never waits for a process that is gone, and a
process that is only stopped or slow is never reported: it has not exited.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from prosthesis_base.params import param, positive, validate
from prosthesis_stack.graph import CONTROLLER_NODE, PLANT_NODES, Graph, GraphSpec, node_launches

ACTIONS = ("continue", "respawn", "shutdown")
FINGER_NODES = (*PLANT_NODES, CONTROLLER_NODE)


@dataclass(frozen=True)
class ExitPolicy:
    """What the supervisor does when one node's process exits on its own."""

    action: str = param("continue", "continue without it, respawn it, or shut the graph down", choices=ACTIONS)
    respawn_delay: float = positive(0.5, "back-off before the first respawn; doubles with each one", "s", 3600.0)
    max_respawn_delay: float = positive(30.0, "longest back-off between two respawns", "s", 3600.0)
    max_respawns: int = param(5, "respawns of one node in a run; after that it stays down (continue)", "", 0, 1000)

    def __post_init__(self) -> None:
        validate(self)

    def backoff(self, respawns: int) -> float:
        """Wall time [s] before respawn number ``respawns + 1``."""
        return float(min(self.respawn_delay * 2.0**respawns, self.max_respawn_delay))

    def launch_arguments(self) -> dict[str, Any]:
        """The same policy as launch_ros ``Node(...)`` arguments (launch has a fixed delay, no back-off);
        ``shutdown`` is ``on_exit=Shutdown()`` there (docs/faults.md)."""
        if self.action != "respawn":
            return {}
        return {"respawn": True, "respawn_delay": self.respawn_delay, "respawn_max_retries": self.max_respawns}


DEFAULT_POLICIES: dict[str, ExitPolicy] = {"sim_clock": ExitPolicy("shutdown"), "composed": ExitPolicy("shutdown")}


def policies(default: str = "continue", per_node: Mapping[str, str] | None = None,
             **limits: Any) -> dict[str, ExitPolicy]:
    """Policies by node name: ``default`` for the finger nodes (``shutdown`` also for the recorder, there being
    nothing to respawn a recording into), ``per_node`` on top, ``limits`` (respawn_delay, ...) for all."""
    out = {name: replace(p, **limits) for name, p in DEFAULT_POLICIES.items()}
    names = [*FINGER_NODES, "bag_recorder"] if default == "shutdown" else list(FINGER_NODES)
    out.update({name: ExitPolicy(default, **limits) for name in names})
    out.update({name: ExitPolicy(action, **limits) for name, action in (per_node or {}).items()})
    return out


def supervised(spec: GraphSpec) -> GraphSpec:
    """``spec`` with sim_clock told which participants a supervisor watches (those the graph starts here): it
    judges them by exit notices alone, never by the DDS graph, so a stopped process is waited for however long.
    Those another host starts (``spec.nodes``) are judged by the DDS graph: a clean exit there is seen at once."""
    watched = [p for p in spec.participants() if p not in spec.extra_participants]
    if spec.record:
        watched.append("/bag_recorder")
    if spec.split:
        local = {x.fqn for x in node_launches(spec) if spec.starts(x)}
        watched = [p for p in watched if p in local]
    clock = {**spec.overrides.get("sim_clock", {}), "supervised": watched}
    return replace(spec, overrides={**spec.overrides, "sim_clock": clock})


def exit_reason(code: int) -> str:
    """``SIGKILL`` for a process killed by a signal, ``exit 1`` otherwise."""
    if code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit {code}"


@dataclass
class NodeExits:
    """One node's exits in this run."""

    codes: list[int] = field(default_factory=list)
    respawns: int = 0
    respawn_at: float | None = None  #: monotonic time of the planned respawn


class Supervisor:
    """Applies the exit policies to ``graph``: call :meth:`poll` often (every 50 ms or so).

    ``notify(fqn)`` is called once per exit, before anything else (tell sim_clock); ``changed(fqn)`` returns the
    parameter values the node accepted at run time, for a respawn; ``log`` gets one line per event.
    """

    def __init__(self, graph: Graph, policies: Mapping[str, ExitPolicy], *,
                 notify: Callable[[str], None] = lambda fqn: None,
                 changed: Callable[[str], Mapping[str, Any]] = lambda fqn: {},
                 log: Callable[[str], None] = lambda line: None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.graph = graph
        self.policies = dict(policies)
        self.notify = notify
        self.changed = changed
        self.log = log
        self.clock = clock
        self.exits: dict[str, NodeExits] = {}
        self._down: set[str] = set()

    def policy(self, fqn: str) -> ExitPolicy:
        return self.policies.get(fqn.rsplit("/", 1)[-1], ExitPolicy())

    def poll(self) -> bool:
        """Handle new exits and due respawns. False when the graph must shut down: a ``shutdown`` policy fired,
        or nothing is running and nothing will be respawned."""
        now = self.clock()
        for fqn, code in self.graph.failed().items():
            if fqn not in self._down and not self._handle_exit(fqn, code, now):
                return False
        for fqn in [f for f, e in self.exits.items() if e.respawn_at is not None and now >= e.respawn_at]:
            self._respawn(fqn)
        return len(self._down) < len(self.graph.processes) or any(
            e.respawn_at is not None for e in self.exits.values())

    def _handle_exit(self, fqn: str, code: int, now: float) -> bool:
        self._down.add(fqn)
        record = self.exits.setdefault(fqn, NodeExits())
        record.codes.append(code)
        self.notify(fqn)
        policy = self.policy(fqn)
        what = f"{fqn} exited ({exit_reason(code)})"
        if policy.action == "shutdown":
            self.log(f"{what}; policy shutdown: stopping every node")
            return False
        if policy.action == "respawn" and record.respawns < policy.max_respawns:
            delay = policy.backoff(record.respawns)
            record.respawn_at = now + delay
            self.log(f"{what}; respawning in {delay:g} s ({record.respawns + 1} of {policy.max_respawns})")
        else:
            limit = " (respawn limit reached)" if policy.action == "respawn" else ""
            self.log(f"{what}; continuing without it{limit}")
        return True

    def _respawn(self, fqn: str) -> None:
        record = self.exits[fqn]
        record.respawn_at = None
        record.respawns += 1
        self.graph.restart(fqn, self.changed(fqn))
        self._down.discard(fqn)
        self.log(f"{fqn} respawned")

    @property
    def died(self) -> bool:
        """Some node's process exited on its own during the run."""
        return bool(self.exits)

    def summary(self) -> Iterable[str]:
        """One line per node that died: how often, why, how often it was respawned."""
        for fqn, record in sorted(self.exits.items()):
            reasons = ", ".join(exit_reason(c) for c in record.codes)
            state = "down" if fqn in self._down else "running"
            yield (f"{fqn}: exited {len(record.codes)} time(s) ({reasons}), respawned {record.respawns} "
                   f"time(s), {state} at the end")
