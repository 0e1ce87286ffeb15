#!/usr/bin/env python3
"""Your own controller for a prosthesis_stack finger, written against the documented contract only (rclpy and the
standard messages; nothing of prosthesis_stack is imported). See docs/own_controller.md.

It releases the brake, closes until the fingertip force reaches --target, engages the brake and switches the
coils off, holds --hold seconds, switches the coils on, releases the brake, opens, prints a summary line and exits
(0 when the grasp went as planned). Start the plant first, then this script:

    prosthesis bringup --no-controller --mode realtime            python3 examples/own_controller.py --mode realtime
    prosthesis bringup --no-controller --participant /my_controller     python3 examples/own_controller.py
    (or: ros2 launch prosthesis_stack plant.launch.py [mode:=realtime | participants:=/my_controller])

In lockstep it is a participant of the simulation clock: it steps on /clock with the plant, so its runs are
deterministic too (the /lockstep/done handshake, class Lockstep below).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import try_shutdown
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Bool

STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
# realtime: only the newest value counts; a reliable reader would make the plant resend what is already out of date,
# and a deeper queue would hand a slow reader its oldest message first
LATEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
SYNC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE)
NS = 1_000_000_000
BRAKE_ENGAGE_WAIT = 0.03  # [s] least time from the brake command to the coils off
HELD_BAND = 0.1  # the grasp succeeds when the force held with the coils off stays within 10 % of the target


class GraspToForce:
    """The control logic, a plain state machine: (time, force, rotor angle, brake torque) -> commands."""

    def __init__(self, target: float, hold: float) -> None:
        self.target, self.hold = target, hold
        self.state, self.since, self.hold_angle = "RELEASE_BRAKE", 0.0, 0.0
        self.held_force: list[float] = []
        self.peak_force = 0.0

    def _go(self, state: str, t: float) -> None:
        print(f"my_controller: {self.state} -> {state} at t = {t:.3f} s", flush=True)
        self.state, self.since = state, t

    def step(self, t: float, force: float, angle: float, brake: float) -> tuple[float, float, bool, bool]:
        """Returns (target rotor angle [rad], speed limit [rad/s], coils on, brake engaged)."""
        self.peak_force = max(self.peak_force, force)
        s = self.state
        if s == "RELEASE_BRAKE":  # a power-off brake holds the shaft: release it before moving
            if brake < 0.01:
                self._go("CLOSING", t)
            return angle, 0.0, True, False
        if brake > 0.01 and s in ("CLOSING", "OPENING"):  # never drive against the brake (its watchdog tripped)
            return angle, 0.0, True, False
        if s == "CLOSING":  # fast until contact, then slower as the force nears the target
            if force >= self.target:
                self.hold_angle = angle
                self._go("BACKING" if force > (1.0 + 0.5 * HELD_BAND) * self.target else "BRAKING", t)
            return 40.0, 30.0 if force < 1.0 else min(5.0, max(0.5, self.target - force)), True, False
        if s == "BACKING":  # past the target (a force sample came late at the fast approach): ease off, slowly
            if force <= (1.0 + 0.5 * HELD_BAND) * self.target:
                self._go("BRAKING", t)
                return 40.0, 0.5, True, True
            return 0.0, 0.5, True, False
        if s == "BRAKING":  # creep on at the slowest speed until the brake reports its torque: in realtime the
            # newest angle can be older than the newest force (another topic), and holding it backs off the object.
            # Coils off no sooner than BRAKE_ENGAGE_WAIT after the command, as the stack's controller does
            # (brake_engage_wait): a margin, since the motor reads brake/state on its own schedule
            if brake >= 1.5 and t - self.since >= BRAKE_ENGAGE_WAIT:
                self._go("HOLDING", t)
            return 40.0, 0.5, True, True
        if s == "HOLDING":  # coils off: the brake alone holds the grip
            self.held_force.append(force)
            if t - self.since >= self.hold:
                self.hold_angle = angle
                self._go("UNBRAKING", t)
            return self.hold_angle, 30.0, False, True
        if s == "UNBRAKING":  # coils on first (holding where the rotor is), then release the brake
            if t - self.since > 0.02 and brake < 0.01:
                self._go("OPENING", t)
            return self.hold_angle, 30.0, True, t - self.since <= 0.02
        if s == "OPENING" and angle < 0.1 * self.hold_angle:  # back to within a tenth of the travel: open
            self._go("OPEN", t)
        return 0.0, 30.0, True, False

    def summary(self) -> tuple[bool, str]:
        kept = min(self.held_force) if self.held_force else 0.0
        most = max(self.held_force, default=0.0)
        ok = (self.state == "OPEN" and self.peak_force >= self.target
              and (1.0 - HELD_BAND) * self.target <= kept <= most <= (1.0 + HELD_BAND) * self.target)
        verdict = "done" if ok else "FAILED"
        return ok, (f"my_controller: {verdict}: target {self.target:g} N, peak {self.peak_force:.2f} N, held "
                    f"{kept:.2f} N to {most:.2f} N with the coils off, {self.state}")


class Inputs:
    """The newest messages of the topics the controller reads, kept by stamp (lockstep reads the step before)."""

    def __init__(self, node: Node, ns: str, qos: QoSProfile = STATE_QOS) -> None:
        self.topics: dict[str, list[tuple[int, float]]] = {"force": [], "angle": [], "brake": []}
        self.on_message: Callable[[], None] = lambda: None
        node.create_subscription(WrenchStamped, f"{ns}/fingertip/wrench", self._on_force, qos)
        node.create_subscription(JointState, f"{ns}/motor/joint_states", self._on_motor, qos)
        node.create_subscription(WrenchStamped, f"{ns}/brake/state", self._on_brake, qos)

    def _on_force(self, msg: WrenchStamped) -> None:
        self._store("force", msg.header.stamp, msg.wrench.force.z)  # measured grip force [N]

    def _on_motor(self, msg: JointState) -> None:
        self._store("angle", msg.header.stamp, msg.position[0])  # rotor angle [rad]

    def _on_brake(self, msg: WrenchStamped) -> None:
        self._store("brake", msg.header.stamp, msg.wrench.torque.z)  # torque the brake can hold now [N m]

    def _store(self, key: str, stamp: Time, value: float) -> None:
        history = self.topics[key]
        history.append((stamp.sec * NS + stamp.nanosec, float(value)))
        del history[:-50]
        self.on_message()

    def arrived(self, t_ns: int) -> bool:
        return all(h and h[-1][0] >= t_ns for h in self.topics.values())

    def at(self, t_ns: int | None = None) -> tuple[float, float, float]:
        """force, angle, brake torque: the newest values stamped no later than t_ns (the newest if None)."""
        values = []
        for history in self.topics.values():
            older = [v for s, v in history if t_ns is None or s <= t_ns]
            values.append(older[-1] if older else 0.0)
        return values[0], values[1], values[2]


class Commands:
    """motor/command (stamped), motor/enable and brake/command (Bool; brake/command is a heartbeat)."""

    def __init__(self, node: Node, ns: str) -> None:
        self.motor = node.create_publisher(JointState, f"{ns}/motor/command", STATE_QOS)
        self.enable = node.create_publisher(Bool, f"{ns}/motor/enable", STATE_QOS)
        self.brake = node.create_publisher(Bool, f"{ns}/brake/command", STATE_QOS)
        self.frame = f"{ns.strip('/')}/motor_shaft"  # the finger's TF frame (robot_state_publisher's frame_prefix)

    def motor_command(self, t_ns: int, angle: float, speed: float) -> None:
        msg = JointState(name=["motor"], position=[angle], velocity=[speed], effort=[0.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, NS)
        msg.header.frame_id = self.frame
        self.motor.publish(msg)


class Lockstep:
    """A participant of the lockstep protocol, its steps 1-4 (docs/interface.md, "The lockstep protocol").

    ``_on_clock`` takes the ticks (publishing the initial commands on each repeat of t_0); ``_poke`` steps once the
    inputs stamped t_{k-1} are in, hands each changed Bool over once its consumer has finished the step, and
    answers ``done`` once the acknowledgements are in.
    """

    ACK_TIMEOUT = 1.0  # [s] wall: a consumer that never acknowledges (not running) does not stop the simulation

    def __init__(self, node: Node, ns: str, inputs: Inputs, commands: Commands, control: GraspToForce) -> None:
        self.node, self.ns, self.inputs, self.commands, self.control = node, ns, inputs, commands, control
        self.done = node.create_publisher(TimeReference, "/lockstep/done", SYNC_QOS)
        node.create_subscription(Clock, "/clock", self._on_clock, SYNC_QOS)
        node.create_subscription(TimeReference, "/lockstep/ack", self._on_ack, SYNC_QOS)
        inputs.on_message = self._poke
        self.t_prev: int | None = None  # the last tick finished (t_0 until the first step)
        self.pending: int | None = None  # the tick being worked on
        self.computed: int | None = None  # the tick whose commands are computed
        self.started = False
        self.output: tuple[float, float, bool, bool] = (0.0, 0.0, True, True)  # coils on, brake engaged (power-up)
        # Bool topic -> (publisher, the input its consumer publishes every step), value published, unacked changes
        self.bools = {"motor/enable": (commands.enable, "angle"), "brake/command": (commands.brake, "brake")}
        self.sent: dict[str, bool] = {}
        self.unacked: dict[str, float] = {}  # topic -> wall time the change was published

    def _wanted(self, topic: str) -> bool:
        return self.output[2] if topic == "motor/enable" else self.output[3]

    def _publish(self, topic: str) -> None:
        value = self._wanted(topic)
        self.bools[topic][0].publish(Bool(data=value))
        if self.sent.get(topic) != value:
            self.unacked[topic] = time.monotonic()
        self.sent[topic] = value

    def _on_clock(self, msg: Clock) -> None:
        t = msg.clock.sec * NS + msg.clock.nanosec
        if self.t_prev is None or (not self.started and t == self.t_prev):  # t_0, repeated until all answered
            self.t_prev = t
            self.commands.motor_command(t, *self.output[:2])
            for topic in self.bools:
                self._publish(topic)
        elif t > self.t_prev and self.pending is None:
            self.started, self.pending = True, t
        self._poke()

    def _on_ack(self, msg: TimeReference) -> None:
        acked = msg.source.split("|", 1)[-1]  # source = "<consumer node>|<topic>"
        self.unacked = {t: wall for t, wall in self.unacked.items() if f"{self.ns}/{t}" != acked}
        self._poke()

    def _waiting_for_acks(self) -> bool:
        self.unacked = {t: wall for t, wall in self.unacked.items() if time.monotonic() - wall < self.ACK_TIMEOUT}
        return bool(self.unacked)

    def _poke(self) -> None:
        if self.t_prev is None:
            return
        if not self.started:
            if self.inputs.arrived(self.t_prev) and not self._waiting_for_acks():
                self._send_done(self.t_prev)
            return
        if self.pending is None or not self.inputs.arrived(self.t_prev):
            return
        t_to = self.pending
        if self.computed != t_to:
            self.output = self.control.step(t_to / NS, *self.inputs.at(self.t_prev))
            self.commands.motor_command(t_to, *self.output[:2])
            self.computed = t_to
            for topic in self.bools:
                if self.sent.get(topic) == self._wanted(topic):
                    self._publish(topic)  # unchanged: a heartbeat, no handshake
        changes = [t for t in self.bools if self.sent.get(t) != self._wanted(t)]
        for topic in changes:
            if self.inputs.topics[self.bools[topic][1]][-1][0] >= t_to:  # the consumer has finished step k
                self._publish(topic)
        if self._waiting_for_acks() or any(self.sent.get(t) != self._wanted(t) for t in self.bools):
            return
        self.t_prev, self.pending = t_to, None
        self._send_done(t_to)

    def _send_done(self, t_ns: int) -> None:
        msg = TimeReference(source=self.node.get_fully_qualified_name())
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, NS)
        msg.time_ref = msg.header.stamp
        self.done.publish(msg)


class FreeRunning:
    """Realtime: a wall-clock timer reads the newest inputs and publishes every command (the heartbeat)."""

    def __init__(self, node: Node, inputs: Inputs, commands: Commands, control: GraspToForce, rate: float) -> None:
        self.node, self.inputs, self.commands, self.control = node, inputs, commands, control
        node.create_timer(1.0 / rate, self._tick)

    def _tick(self) -> None:
        if not self.inputs.arrived(0):
            return  # the plant is not up yet
        now = self.node.get_clock().now().nanoseconds  # wall time: use_sim_time is false in realtime
        angle, speed, coils, brake = self.control.step(now / NS, *self.inputs.at())
        self.commands.motor_command(now, angle, speed)
        self.commands.enable.publish(Bool(data=coils))
        self.commands.brake.publish(Bool(data=brake))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--namespace", default="/finger")
    parser.add_argument("--target", type=float, default=10.0, help="grip force to close to [N]")
    parser.add_argument("--hold", type=float, default=0.3, help="time to hold on the brake [s]")
    parser.add_argument("--rate", type=float, default=200.0, help="realtime: control rate [Hz]")
    parser.add_argument("--timeout", type=float, default=120.0, help="give up after this many wall seconds")
    args, ros_args = parser.parse_known_args(argv)
    rclpy.init(args=ros_args)
    node = Node("my_controller")
    ns = "/" + args.namespace.strip("/")
    inputs = Inputs(node, ns, STATE_QOS if args.mode == "lockstep" else LATEST_QOS)
    commands = Commands(node, ns)
    control = GraspToForce(args.target, args.hold)
    stepping = Lockstep(node, ns, inputs, commands, control) if args.mode == "lockstep" else FreeRunning(
        node, inputs, commands, control, args.rate)
    deadline = time.monotonic() + args.timeout
    try:
        while control.state != "OPEN" and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    ok, line = control.summary()
    print(line, flush=True)
    del stepping
    node.destroy_node()
    try_shutdown()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
