"""Intra-process delivery between composed nodes (prosthesis_base.ros.intra): in memory inside the process, DDS
for whoever listens from outside, and the same run bit for bit as without it."""

from __future__ import annotations

import array
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import wait_for

from prosthesis_base.ros.intra import IntraProcess, clone, intra_process

pytestmark = pytest.mark.graph


# --- copies -----------------------------------------------------------------------------------------------------


def test_a_clone_equals_its_message_and_shares_nothing_mutable() -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from sensor_msgs.msg import JointState

    js = JointState(name=["a", "b"], position=[1.0, 2.0], velocity=[3.0, 4.0], effort=[5.0, 6.0])
    js.header.stamp.sec, js.header.frame_id = 7, "motor_shaft"
    copy = clone(js)
    assert copy == js
    js.position[0] = 9.0
    js.header.stamp.sec = 8
    js.name.append("c")
    assert (copy.position[0], copy.header.stamp.sec, list(copy.name)) == (1.0, 7, ["a", "b"])
    assert isinstance(copy.position, array.array)

    pose = PoseWithCovarianceStamped()
    pose.pose.covariance[3] = 1.5  # a fixed-size array: numpy, where a slice would be a view
    pose_copy = clone(pose)
    pose.pose.covariance[3] = 2.5
    assert pose_copy.pose.covariance[3] == 1.5 and isinstance(pose_copy.pose.covariance, np.ndarray)

    diag = DiagnosticArray(status=[DiagnosticStatus(name="x", values=[KeyValue(key="k", value="v")])])
    diag_copy = clone(diag)
    diag.status[0].values[0].value = "w"
    assert diag_copy.status[0].values[0].value == "v"


# --- the registry in one process ---------------------------------------------------------------------------------


class _Pair:
    """Two intra-process nodes of one context: ``talker`` publishes a JointState it refills in place, ``listener``
    keeps what it gets and answers each message on ``echo`` from inside its callback."""

    def __init__(self, context: Any) -> None:
        from rclpy.node import Node
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64

        from prosthesis_base.ros.lockstep import STATE_QOS
        from prosthesis_base.ros.runtime import make_executor

        node = intra_process(Node)
        self.talker = node("talker", context=context)
        self.listener = node("listener", context=context)
        self.msg = JointState(name=["m"], position=[0.0], velocity=[0.0], effort=[0.0])
        self.pub = self.talker.create_publisher(JointState, "state", STATE_QOS)
        self.received: list[Any] = []
        self.answers: list[float] = []
        self.in_callback = False
        self.nested = False
        self.sub = self.listener.create_subscription(JointState, "state", self._on_state, STATE_QOS)
        self.answer_pub = self.listener.create_publisher(Float64, "answer", STATE_QOS)
        self.talker.create_subscription(Float64, "answer", self._on_answer, STATE_QOS)
        self.executor = make_executor(context)
        for n in (self.talker, self.listener):
            self.executor.add_node(n)
        self.registry = IntraProcess.of(context)

    def _on_state(self, msg: Any) -> None:
        from std_msgs.msg import Float64

        self.nested = self.nested or self.in_callback
        self.in_callback = True
        self.received.append(msg)
        self.answer_pub.publish(Float64(data=msg.position[0]))
        self.in_callback = False

    def _on_answer(self, msg: Any) -> None:
        self.answers.append(msg.data)

    def publish(self, values: range) -> None:
        for i in values:
            self.msg.position[0] = float(i)  # in place, as the node shells do
            self.pub.publish(self.msg)

    def spin_until(self, condition: Any) -> bool:
        return wait_for(condition, 10.0, lambda: self.executor.spin_once(timeout_sec=0.01))

    def close(self) -> None:
        self.executor.shutdown()
        for n in (self.talker, self.listener):
            n.destroy_node()


@pytest.fixture
def pair(context: Any) -> Iterator[_Pair]:
    p = _Pair(context)
    try:
        yield p
    finally:
        p.close()


def test_messages_between_nodes_of_one_process_are_handed_over_in_memory(pair: _Pair) -> None:
    pair.publish(range(5))
    assert not pair.received, "nothing is delivered inside publish()"
    assert pair.spin_until(lambda: len(pair.answers) == 5)
    assert [m.position[0] for m in pair.received] == [0.0, 1.0, 2.0, 3.0, 4.0], (
        "each message as it was published, in order, though the publisher refilled it in place")
    assert pair.answers == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert not pair.nested, "a callback never runs inside another"
    local = pair.registry.local_subscription(pair.sub)
    assert local is not None and local.received_in_memory == 5 and local.echoes_dropped == 0, (
        "no subscriber outside the process: nothing went through DDS")


def test_a_subscriber_in_another_process_gets_every_message_and_the_local_one_each_once(pair: _Pair) -> None:
    """DDS carries the messages out of the process when someone outside listens; the local subscription drops
    the DDS copies of what it got in memory."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.utilities import try_shutdown
    from sensor_msgs.msg import JointState

    from prosthesis_base.ros.lockstep import STATE_QOS
    from prosthesis_base.ros.runtime import make_executor

    outside = Context()  # a context of its own: another DDS participant, as another process is
    rclpy.init(context=outside)
    observer = Node("observer", context=outside)
    seen: list[float] = []
    observer.create_subscription(JointState, "/state", lambda m: seen.append(m.position[0]), STATE_QOS)
    executor = make_executor(outside)
    executor.add_node(observer)
    stop = threading.Event()
    thread = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.01) for _ in iter(stop.is_set, True)])
    thread.start()
    try:
        assert pair.spin_until(lambda: pair.pub.get_subscription_count() == 2), "the observer matched the talker"
        for batch in range(4):  # within KEEP_LAST depth 10, on both paths
            pair.publish(range(5 * batch, 5 * batch + 5))
            assert pair.spin_until(lambda b=batch: len(pair.answers) == 5 * b + 5 and len(seen) == 5 * b + 5)
        local = pair.registry.local_subscription(pair.sub)
        assert local is not None
        assert pair.spin_until(lambda: local.echoes_dropped == 20), "each DDS copy reached the local one, dropped"
        assert seen == [float(i) for i in range(20)], "the outside subscriber got every message, in order"
        assert [m.position[0] for m in pair.received] == [float(i) for i in range(20)], "and the local one each once"
    finally:
        stop.set()
        thread.join()
        executor.shutdown()
        observer.destroy_node()
        try_shutdown(context=outside)


def test_a_destroyed_subscription_gets_nothing_more(pair: _Pair) -> None:
    pair.publish(range(3))
    pair.listener.destroy_subscription(pair.sub)
    pair.publish(range(3, 6))
    pair.spin_until(lambda: False if pair.registry.queue else True)
    assert not pair.received and pair.registry.local_subscription(pair.sub) is None


def test_keep_last_depth_bounds_what_waits_in_memory(pair: _Pair) -> None:
    pair.publish(range(15))  # depth 10, nobody spinning meanwhile: the oldest five are dropped, as DDS would
    assert pair.spin_until(lambda: len(pair.answers) == 10)
    assert [m.position[0] for m in pair.received] == [float(i) for i in range(5, 15)]
