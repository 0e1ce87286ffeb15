"""No silent wait (prosthesis_base.ros.waits): a node blocked longer than WAIT_REPORT_AFTER says what it waits for,
from whom and the likely cause, and ``prosthesis bringup`` shows it on its console; a participant that announces a
later ``time_ref`` keeps the graph running, deterministically; leaving the lockstep never freezes the rest.

Each test runs ``prosthesis bringup`` at its defaults, as a user does, with a small lockstep controller of its own
(``/my_controller``, in this process) where it needs one."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import rclpy
from conftest import failed_runs, wait_for
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from prosthesis_base.ros.lockstep.events import EventPublisher
from prosthesis_base.ros.lockstep.inputs import StampedInput
from prosthesis_base.ros.lockstep.lockstep_participant import LockstepParticipant
from prosthesis_base.ros.lockstep.stamps import set_stamp
from prosthesis_base.ros.lockstep.topics import NEVER_NS
from prosthesis_base.ros.runtime import make_executor
from prosthesis_base.ros.waits import WAIT_REPORT_AFTER
from prosthesis_base.units import NS_PER_S

pytestmark = [pytest.mark.graph, pytest.mark.slow]

PROSTHESIS = Path(sys.executable).with_name("prosthesis")
NS = "/finger"
MS = 1_000_000
SLOWER = 5 * MS  # the test controller's period: it announces time_ref = t + SLOWER at every step
DEEP = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)  # holds the plant's steps between its own
SAID_WITHIN = 60.0 + WAIT_REPORT_AFTER  # [s] wall: start-up of a loaded machine, then the wait's report
RUNS_WITHIN = 240.0  # [s] wall: a bring-up's start-up and a few hundred ms of simulation on a loaded machine


class Bringup:
    """``prosthesis bringup`` with the given flags, its stderr (the console) kept line by line."""

    def __init__(self, cwd: Path, *args: str) -> None:
        self.proc = subprocess.Popen([str(PROSTHESIS), "bringup", *args], cwd=cwd, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def said(self, *parts: str) -> str | None:
        """The first console line holding every one of ``parts``."""
        return next((line for line in list(self.lines) if all(p in line for p in parts)), None)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            code = self.proc.wait(60.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        self._reader.join(timeout=5.0)
        return code

    @property
    def console(self) -> str:
        return "\n".join(self.lines)


@contextmanager
def bringup(cwd: Path, *args: str) -> Iterator[Bringup]:
    b = Bringup(cwd, *args)
    try:
        yield b
    finally:
        b.stop()


class Spun:
    """Nodes of one rclpy context of their own, spun in a thread until closed (a user's separate process)."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = make_executor(self.context)
        self.nodes: list[Node] = []
        self.error: BaseException | None = None
        self._thread: threading.Thread | None = None

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def start(self) -> None:
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:  # the test's wait says so
                if self.context.ok():
                    self.error = exc
                return

    def close(self) -> None:
        """A clean exit: the nodes leave the DDS graph."""
        rclpy.shutdown(context=self.context)
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()


@contextmanager
def spun(*factories: Callable[[Context], Node]) -> Iterator[tuple[Spun, list[Node]]]:
    s = Spun()
    try:
        nodes = [s.add(f(s.context)) for f in factories]
        s.start()
        yield s, nodes
    finally:
        if s.context.ok():
            s.close()


class MyController(Node):
    """A lockstep controller written from docs/own_controller.md with the stack's Participant: it releases the brake,
    drives the motor along a ramp, and steps only every ``period`` (``time_ref`` = t + period), or until
    ``last_step`` and then never again (``time_ref`` = 2^31 - 1 s). It keeps the values it stepped with."""

    def __init__(self, context: Context, period: int = SLOWER, last_step: int | None = None) -> None:
        super().__init__("my_controller", context=context, parameter_overrides=[Parameter("use_sim_time", value=True)])
        self.period, self.last_step = period, last_step
        self.motor = StampedInput(self, JointState, f"{NS}/motor/joint_states", qos=DEEP)
        self.brake = StampedInput(self, WrenchStamped, f"{NS}/brake/state", qos=DEEP)
        self.brake_command = EventPublisher(self, Bool, f"{NS}/brake/command", consumer_progress=self.brake)
        self.command_pub = self.create_publisher(JointState, f"{NS}/motor/command", 10)
        self.command = JointState(name=["motor"], position=[0.0], velocity=[30.0], effort=[0.0])
        self.command.header.frame_id = "motor_shaft"
        self.seen: list[tuple[int, float, float, float]] = []  # (t_from, rotor angle, speed, brake torque)
        self.participant = LockstepParticipant(self, step=self._step, publish_initial=self._publish, inputs=[
            self.motor, self.brake], events=[self.brake_command], resume_at=self._next)

    def _next(self, t_ns: int) -> int:
        return NEVER_NS if self.last_step is not None and t_ns >= self.last_step else t_ns + self.period

    def _publish(self, t_ns: int) -> None:
        self.command.position[0] = min(t_ns / (200 * MS), 1.0) * 20.0  # [rad] a ramp to 20 rad in 0.2 s
        set_stamp(self.command.header.stamp, t_ns)
        self.command_pub.publish(self.command)
        self.brake_command.offer(Bool(data=False))

    def _step(self, t_from: int, t_to: int) -> None:
        motor, brake = self.participant.read(self.motor), self.participant.read(self.brake)
        if motor is not None and brake is not None:  # None: an input whose producer the participant judged lost
            self.seen.append((t_from, float(motor.position[0]), float(motor.velocity[0]),
                              float(brake.wrench.torque.z)))
        self._publish(t_to)


class ClockWatch(Node):
    """The newest /clock time heard [ns], and the stepper driver's /diagnostics values."""

    def __init__(self, context: Context) -> None:
        super().__init__("clock_watch", context=context)
        self.now = -1
        self.driver: list[dict[str, str]] = []
        self.create_subscription(Clock, "/clock", self._on_clock, 10)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)

    def _on_clock(self, msg: Clock) -> None:
        self.now = msg.clock.sec * NS_PER_S + msg.clock.nanosec

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        self.driver += [{kv.key: kv.value for kv in s.values} for s in msg.status if s.name == "finger/stepper_driver"]


@pytest.mark.slow
def test_a_split_graph_without_a_clock_says_so_on_the_console_and_in_the_log(ros_domain: int, tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    with bringup(tmp_path, "--nodes", "stepper_driver,brake", "--log-dir", str(logs)) as b:
        assert wait_for(lambda: b.said("[finger/stepper_driver]", "[WARN]", "no /clock yet") is not None,
                        SAID_WITHIN), b.console
        line = b.said("[finger/stepper_driver]", "no /clock")
        assert line is not None and "sim_clock is not running on any host" in line and "--nodes" in line, line
        assert b.said("[finger/brake]", "no /clock yet: sim_clock is not running") is not None, b.console
    assert "no /clock yet: sim_clock is not running on any host" in (logs / "finger__stepper_driver.log").read_text()


def run_slower_controller(tmp_path: Path, until: int) -> list[tuple[int, float, float, float]]:
    """The plant (composed: the test is about the lockstep protocol, not processes) with /my_controller stepping
    every SLOWER; what the controller stepped with up to ``until``."""
    with bringup(tmp_path, "--composed", "--no-controller", "--participant", "/my_controller") as b, \
            spun(MyController) as (s, (controller,)):
        assert isinstance(controller, MyController)
        reached = wait_for(lambda: s.error is not None or (controller.participant.t_prev is not None
                           and controller.participant.t_prev > until), RUNS_WITHIN)
        assert s.error is None, s.error
        assert reached, (f"the graph froze at t = {controller.participant.t_prev} ns with a controller announcing "
                         f"a later time_ref\n{b.console}")
        return [row for row in controller.seen if row[0] <= until]


@pytest.mark.slow
def test_a_controller_that_announces_a_later_time_ref_keeps_the_graph_running_and_deterministic(
        ros_domain: int, tmp_path: Path) -> None:
    until = 300 * MS
    first = run_slower_controller(tmp_path, until)
    second = run_slower_controller(tmp_path, until)
    assert [row[0] for row in first] == list(range(0, until + 1, SLOWER)), "it steps only at the ticks it named"
    assert first[-1][1] > 5.0, f"the motor followed the commands the driver kept between them: {first[-1]}"
    assert first == second, "the same bits twice: the driver keeps the last command until the announced tick"


@pytest.mark.slow
@pytest.mark.parametrize("leave", ["never again", "clean exit"])
def test_leaving_the_lockstep_never_freezes_the_rest(ros_domain: int, tmp_path: Path, leave: str) -> None:
    """The plant one process per node. (Composed, a CI run once had its ClockWatch hear no /clock at all in 240 s,
    a cause not found: docs/testing.md.)"""
    leaving_the_lockstep(tmp_path, leave, composed=False)


def leaving_the_lockstep(tmp_path: Path, leave: str, *, composed: bool) -> None:
    last = 20 * MS if leave == "never again" else None
    layout = ["--composed"] if composed else []
    with bringup(tmp_path, *layout, "--no-controller", "--participant", "/my_controller") as b, \
            spun(ClockWatch) as (_, (watch,)):
        assert isinstance(watch, ClockWatch)
        with spun(lambda c: MyController(c, last_step=last)) as (s, (controller,)):
            assert isinstance(controller, MyController)
            p = controller.participant
            assert wait_for(lambda: p.resume_ns == NEVER_NS if last is not None else (
                p.t_prev is not None and p.t_prev >= 30 * MS), RUNS_WITHIN), f"never got going\n{b.console}"
            s.close()  # the controller exits
        left_at = watch.now
        assert wait_for(lambda: watch.now > left_at + 500 * MS, RUNS_WITHIN), (
            f"/clock froze at {watch.now / NS_PER_S} s after the controller left ({leave})\n{b.console}")
        if last is not None:  # the driver says whose command it keeps, and until when
            kept = {"command_kept_from": "/my_controller", "command_kept_until": "never"}
            assert wait_for(lambda: any(kept.items() <= d.items() for d in list(watch.driver)), 10.0), watch.driver


@pytest.mark.smoke
@pytest.mark.slow
def test_a_lockstep_controller_against_a_plant_without_participant_gets_the_hint(
        ros_domain: int, tmp_path: Path) -> None:
    with bringup(tmp_path, "--no-controller") as b, spun(lambda c: MyController(c, period=MS)):
        hint = "done from /my_controller, which is not a participant"
        assert wait_for(lambda: b.said("[sim_clock]", hint) is not None, SAID_WITHIN), b.console
        line = b.said("[sim_clock]", "done from /my_controller")
        assert line is not None and "start the plant with --participant /my_controller" in line, line


class RealtimeController(Node):
    """A realtime controller: motor/command stamped with the wall clock every 10 ms, no /lockstep/done."""

    def __init__(self, context: Context) -> None:
        super().__init__("my_controller", context=context)
        self.pub = self.create_publisher(JointState, f"{NS}/motor/command", 10)
        self.create_timer(0.01, self._send)

    def _send(self) -> None:
        msg = JointState(name=["motor"], position=[1.0], velocity=[10.0], effort=[0.0])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)


@pytest.mark.slow
def test_a_realtime_controller_against_a_participant_plant_is_told_the_real_cause(
        ros_domain: int, tmp_path: Path) -> None:
    with bringup(tmp_path, "--no-controller", "--participant", "/my_controller") as b, spun(RealtimeController):
        def told() -> bool:
            clock = b.said("[sim_clock]", "/my_controller, which is running but publishes no /lockstep/done")
            driver = b.said("[finger/stepper_driver]", "from /my_controller", "rejected",
                            "sim_clock meanwhile waits for /my_controller, which is running")
            return clock is not None and driver is not None

        assert wait_for(told, SAID_WITHIN), b.console
        clock = b.said("[sim_clock]", "publishes no /lockstep/done")
        assert clock is not None and "not a lockstep participant" in clock and "--participant" in clock, clock
        driver = b.said("[finger/stepper_driver]", "from /my_controller", "sim_clock meanwhile")
        assert driver is not None and "another clock" in driver and "--mode realtime" in driver, driver



@pytest.mark.stress
@pytest.mark.slow
@pytest.mark.timeout(2400)
@pytest.mark.parametrize("leave", ["never again", "clean exit"])
def test_stress_a_controller_that_leaves_gets_going_every_time(cpu_hogs: None, ros_domain: int, tmp_path: Path,
                                                              leave: str) -> None:
    """Each way of leaving 6 times beside two CPU hogs. The driver once kept a first answer for the producers of a
    skipped input given before discovery had found /my_controller (none), and later one naming its node
    ``_NODE_NAME_UNKNOWN_`` (discovery had matched the publisher before its node's name): either way it waited for
    good for a command the controller, skipping to its announced tick, would not send. The plant one process per
    node, as when the flake showed."""
    failed = failed_runs(6, tmp_path, lambda folder: leaving_the_lockstep(folder, leave, composed=False))
    assert not failed, failed
