"""``sim_clock``: publishes ``/clock`` in fixed macro steps and keeps the participants in lockstep.

It advances to t_{k+1} once every live participant has reported ``/lockstep/done`` for t_k (see
:mod:`prosthesis_base.ros.lockstep`); one whose ``done`` says it has nothing to do until a later time
(``time_ref``) is waited for again at the first tick at or after it. One whose ``done`` asks to be woken
(``header.frame_id`` = ``wake``) is woken on ``/lockstep/wake`` at such a tick, once every other participant due
has finished it (and again every ``WAKE_REPEAT_PERIOD`` while it does not answer).

Dead is not slow: a participant is waited for however long it takes, unless
it is known to be gone, within a second of wall time:

- a supervisor that started its process says so on ``/lockstep/exited`` (std_msgs/String, the participant's FQN;
  ``prosthesis bringup`` does, :mod:`prosthesis_stack.supervisor`). The participants in ``supervised`` are
  judged by that alone: a stopped (SIGSTOP) or swapped-out process is slow, not dead;
- any other participant that has been in the DDS graph and is no longer (a clean exit leaves it at once; a
  killed process when the RMW's lease expires, about 20 s for Fast DDS) is gone too;
- ``participant_timeout`` > 0 (default 0 = off) drops one silent that long, whatever the reason.

A dropped participant is reported on ``/diagnostics`` (ERROR) and on the latched ``/lockstep/lost`` (every
participant no longer waited for, comma-separated), where the others learn not to wait for its outputs; the
clock steps on at once and takes it back when it reports again (a respawned process).
``real_time_factor`` > 0 paces the clock against the wall clock; 0 runs as fast as the participants allow.

The participants are the whole graph of the bring-up's description, wherever each node runs (``prosthesis
bringup --nodes`` on several hosts): the first step waits for all of them (up to ``startup_timeout``; a split
bring-up sets it to an hour), naming every few seconds those still missing.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import TimeReference
from std_msgs.msg import String

from prosthesis_base.ros import diagnostics as diag
from prosthesis_base.ros.guard import guarded
from prosthesis_base.ros.intra import recount
from prosthesis_base.ros.lockstep import (
    DONE_TOPIC,
    EXITED_TOPIC,
    FINISHED_TOPIC,
    LATCHED_QOS,
    LOST_TOPIC,
    NS_PER_S,
    SYNC_QOS,
    WAKE_FRAME,
    WAKE_TOPIC,
    ns_to_stamp,
    set_stamp,
    stamp_to_ns,
    steady_clock,
)
from prosthesis_base.ros.parameters import LiveParameters, declare
from prosthesis_base.ros.runtime import run_node
from prosthesis_base.shell_params import ClockParams

# exit notices are kept for a sim_clock that matches the supervisor late (a node that dies during discovery)
EXIT_NOTICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
GRAPH_CHECK_PERIOD = 0.2  # [s] wall: how often a blocked clock asks the DDS graph who is still there
STARTUP_REPORT_PERIOD = 5.0  # [s] wall: how often the clock says whom it still waits for at start-up
WAKE_REPEAT_PERIOD = 0.2  # [s] wall: a wake not answered is sent again (one sent before its reader matched)


class SimClock(Node):
    def __init__(self, **node_options: Any) -> None:
        super().__init__("sim_clock", **node_options)
        self.params = declare(self, ClockParams, read_only=("participants", "start_time", "supervised"))
        p = self.params
        self.t_ns = round(p.start_time * NS_PER_S)
        self._apply(p)
        self.live = LiveParameters(self)
        self.live.track(ClockParams, p, self._apply)
        self.expected = set(p.participants)
        self.waiting = set(self.expected)
        self.lost: set[str] = set()
        self._dropped_at: dict[str, int] = {}  # the clock's time when each lost participant was dropped
        self._resume_at: dict[str, int] = {}  # participants with nothing to do before a later tick (time_ref)
        self.wakers: set[str] = set()  # participants woken on WAKE_TOPIC (their done says so)
        self._woken: set[str] = set()  # those woken for the current tick
        self._woken_wall = 0.0
        self.wakes = 0
        self.seen: set[str] = set()  # participants seen in the DDS graph: leaving it is dying
        self._graph_checked = 0.0
        self.started = not self.expected
        self.steps = 0
        self._published_wall = time.monotonic()
        self._wall_start = time.monotonic()
        self._sim_start = self.t_ns
        self._held = False
        self._startup_reported = time.monotonic()
        self._finished_sent = False
        self._clock_msg = ClockMsg()  # filled in place each tick: publish serializes at once
        self._pub = self.create_publisher(ClockMsg, "/clock", SYNC_QOS)
        self._finished = self.create_publisher(TimeReference, FINISHED_TOPIC, LATCHED_QOS)
        self._lost_pub = self.create_publisher(String, LOST_TOPIC, LATCHED_QOS)
        self._wake_pub = self.create_publisher(TimeReference, WAKE_TOPIC, SYNC_QOS)
        self.create_subscription(TimeReference, DONE_TOPIC, guarded(self, self._on_done), SYNC_QOS)
        self.create_subscription(String, EXITED_TOPIC, guarded(self, self._on_exited), EXIT_NOTICE_QOS)
        self.create_timer(0.02, guarded(self, self._on_wall_timer), clock=steady_clock())
        self.diagnostics = diag.Diagnostics(self, self._report, stamp=lambda: self.t_ns)  # sim time, as all
        self._publish_lost()
        self._publish()

    def _apply(self, p: ClockParams) -> None:
        """Step, pacing, timeouts and end time can change while the clock runs; they act from the next tick."""
        self.params = p
        self.step_ns = round(p.step * NS_PER_S)
        self.end_ns = round(p.end_time * NS_PER_S) if p.end_time else None

    def _publish(self) -> None:
        set_stamp(self._clock_msg.clock, self.t_ns)
        self._pub.publish(self._clock_msg)
        self._published_wall = time.monotonic()

    def _on_done(self, msg: TimeReference) -> None:
        source, t = msg.source, stamp_to_ns(msg.header.stamp)
        if source in self.lost and t >= self._dropped_at[source]:  # alive again (a respawn, or a slow one)
            self.lost.discard(source)
            self.get_logger().warn(f"participant {source} is back")
            self._publish_lost()
            self.diagnostics.publish()  # a monitor learns at once, not at the next periodic report
        if t == self.t_ns and source in self.waiting:
            self._resume_at[source] = stamp_to_ns(msg.time_ref)
            if msg.header.frame_id == WAKE_FRAME:
                self.wakers.add(source)
            else:
                self.wakers.discard(source)
            self.waiting.discard(source)
            self._step_on()

    def _step_on(self) -> None:
        """Advance once nobody is waited for; wake those who wait to be woken once nobody else is."""
        if not self.waiting:
            self._advance()
        elif self.started and self.waiting <= self.wakers:
            self._wake(self.waiting - self._woken)

    def _wake(self, names: set[str]) -> None:
        if not names:
            return
        msg = TimeReference()
        set_stamp(msg.header.stamp, self.t_ns)
        for name in sorted(names):
            msg.source = name
            self._wake_pub.publish(msg)
            self.wakes += 1
        self._woken |= names
        self._woken_wall = time.monotonic()

    def _advance(self) -> None:
        if not self.started:
            self.started = True
            recount(self)  # whoever matched during the start-up handshake gets every tick
            self.get_logger().info(f"all {len(self.expected)} participants ready; stepping")
        if self.end_ns is not None and self.t_ns >= self.end_ns:
            if not self._finished_sent:  # every live participant finished the last step
                msg = TimeReference(source=self.get_fully_qualified_name())
                msg.header.stamp = ns_to_stamp(self.t_ns)
                self._finished.publish(msg)
                self._finished_sent = True
            self._held = True
            return
        if self.params.real_time_factor > 0 and not self._due():
            self._held = True
            return
        self._held = False
        self.t_ns += self.step_ns
        self.steps += 1
        self.waiting = {p for p in self.expected - self.lost if self._resume_at.get(p, 0) <= self.t_ns}
        self._woken = set()
        self._publish()
        if not self.waiting:
            self._held = True
        elif self.waiting <= self.wakers:
            self._wake(self.waiting)

    def _due(self) -> bool:
        sim_elapsed = (self.t_ns + self.step_ns - self._sim_start) / NS_PER_S
        return time.monotonic() - self._wall_start >= sim_elapsed / self.params.real_time_factor

    def _on_wall_timer(self) -> None:
        now = time.monotonic()
        blocked = now - self._published_wall
        if now - self._graph_checked > GRAPH_CHECK_PERIOD:
            self._graph_checked = now
            self._drop(self._left_graph(self.started and blocked > GRAPH_CHECK_PERIOD), "left the DDS graph")
        if not self.started:
            if now - self._wall_start > self.params.startup_timeout:
                self._drop(sorted(self.waiting), "did not start")
            else:
                self._publish()  # repeat t_0 until every participant has matched and answered
                self._report_startup(now)
            return
        if self._held and not self.waiting:
            self._advance()
            return
        if self._woken & self.waiting and now - self._woken_wall > WAKE_REPEAT_PERIOD:
            self._wake(self._woken & self.waiting)
        timeout = self.params.participant_timeout
        if self.waiting and timeout > 0.0 and blocked > timeout:
            self._drop(sorted(self.waiting), "stopped answering")

    def _report_startup(self, now: float) -> None:
        """Say whom the first step still waits for (the nodes of a graph split over hosts start when their host
        does: this names the host that is missing)."""
        if now - self._startup_reported < STARTUP_REPORT_PERIOD:
            return
        self._startup_reported = now
        ready = len(self.expected) - len(self.waiting)
        self.get_logger().info(f"{ready} of {len(self.expected)} participants ready; waiting for "
                               f"{', '.join(sorted(self.waiting))}")

    def _left_graph(self, blocked: bool) -> list[str]:
        """Participants not under a supervisor that were in the DDS graph and are no longer (asked only of those
        the clock is blocked on). Seen first: a node's name reaches the graph after its first messages may."""
        judged = self.expected - set(self.params.supervised)
        if not judged:
            return []
        present = {f"{ns.rstrip('/')}/{name}" for name, ns in self.get_node_names_and_namespaces()}
        gone = (self.waiting & self.seen) - present if blocked else set()
        self.seen |= judged & present
        return sorted(gone)

    def _on_exited(self, msg: String) -> None:
        """A supervisor saw the participant's process exit: gone, step on without it now."""
        if msg.data in self.expected and msg.data not in self.lost:
            self._drop([msg.data], "exited (its supervisor says)")

    def _drop(self, names: list[str], why: str) -> None:
        if not names:
            return
        for name in names:
            self.get_logger().error(f"participant {name} {why}; continuing without it")
            self.lost.add(name)
            self._dropped_at[name] = self.t_ns
        self.waiting -= set(names)
        self._publish_lost()
        self.diagnostics.publish()
        self._step_on()

    def _publish_lost(self) -> None:
        self._lost_pub.publish(String(data=",".join(sorted(self.lost))))

    def _report(self) -> diag.Report:
        level = diag.ERROR if self.lost else diag.OK
        message = f"lost: {', '.join(sorted(self.lost))}" if self.lost else "stepping"
        elapsed = max(time.monotonic() - self._wall_start, 1e-9)
        return level, message, {
            "time": self.t_ns / NS_PER_S,
            "steps": self.steps,
            "steps_per_s": round(self.steps / elapsed, 1),
            "participants": len(self.expected),
            "wakes": self.wakes,
            "lost": ",".join(sorted(self.lost)),
        }


def main(argv: list[str] | None = None) -> int:
    return run_node("sim_clock", SimClock, argv)
