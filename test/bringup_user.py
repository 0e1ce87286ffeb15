"""``prosthesis bringup`` driven as a user drives it: a subprocess started from another working directory with its
defaults, and a separate rclpy process (this one: a context and executor of its own, spun in a thread) that
commands the finger, watches the contract topics and sets parameters over the wire, as ``ros2 topic pub``,
``ros2 topic echo`` and ``ros2 param set`` would.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.context import Context
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from prosthesis_base.ros.lockstep.stamps import stamp_to_ns
from prosthesis_base.ros.runtime import make_executor
from prosthesis_base.units import NS_PER_S

BIN = Path(__file__).resolve().parents[1] / ".venv" / "bin"
NS = "/finger"
WATCH_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
ROS_OWN = ("use_sim_time", "start_type_description_service", "qos_overrides")


class Bringup:
    """The ``prosthesis bringup`` process (its stderr kept line by line) and the node processes it started."""

    def __init__(self, cwd: Path, *args: str) -> None:
        self.log_dir = cwd / "logs"
        self.proc = subprocess.Popen([str(BIN / "prosthesis"), "bringup", "--log-dir", str(self.log_dir), *args],
                                     cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def pid(self, node: str) -> int | None:
        """PID of the running process of ``node`` (executable name) among the bring-up's children."""
        out = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid", str(self.proc.pid)], capture_output=True,
                             text=True, check=False).stdout
        for row in out.splitlines():
            pid, _, args = row.strip().partition(" ")
            if f"bin/{node} " in args or args.endswith(f"bin/{node}"):
                return int(pid)
        return None

    def signal(self, node: str, sig: int) -> float:
        """Send ``sig`` to ``node``'s process; returns the wall time (time.monotonic()) it was sent."""
        pid = self.pid(node)
        assert pid is not None, f"no {node} process under the bring-up"
        os.kill(pid, sig)
        return time.monotonic()

    def said(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def stop(self, timeout: float = 60.0) -> int:
        """Ctrl-C, as a user ends it; the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        self._reader.join(timeout=5.0)
        return code

    def log(self, name: str) -> str:
        path = self.log_dir / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""


@dataclass
class Samples:
    """(stamp or sim time [s], value, monotonic wall time of arrival) of one topic."""

    rows: list[tuple[float, Any, float]] = field(default_factory=list)

    def since(self, t: float) -> list[tuple[float, Any, float]]:
        return [r for r in list(self.rows) if r[0] >= t]

    def last(self) -> Any:
        return self.rows[-1][1] if self.rows else None


class Observer:
    """A user's rclpy process: commands, watches and sets parameters on one finger of a running bring-up."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("fault_observer", context=self.context)
        self.clock = Samples()
        self.contact, self.measured, self.brake, self.motor_command = Samples(), Samples(), Samples(), Samples()
        self.states: list[tuple[float, str, float]] = []  # (sim time when heard, state, wall time)
        self.diagnostics: list[tuple[str, int, str, dict[str, str], float]] = []  # ..., wall time heard
        n = self.node
        n.create_subscription(Clock, "/clock", self._on_clock, WATCH_QOS)
        n.create_subscription(String, f"{NS}/grasp/state", self._on_state, WATCH_QOS)
        self._wrench(f"{NS}/contact/wrench", self.contact, lambda m: m.wrench.force.z)
        self._wrench(f"{NS}/fingertip/wrench", self.measured, lambda m: m.wrench.force.z)
        self._wrench(f"{NS}/brake/state", self.brake, lambda m: m.wrench.torque.z)
        n.create_subscription(JointState, f"{NS}/motor/command", self._on_command, WATCH_QOS)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, WATCH_QOS)
        self.command = n.create_publisher(Float64, f"{NS}/grasp/command", 10)
        self.error: Exception | None = None
        self._clients: dict[str, Any] = {}
        self.executor = make_executor(self.context)  # EventsExecutor: keeps up with a graph running flat out
        self.executor.add_node(n)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:  # a failing callback ends the observer: say so in the next wait
                if self.context.ok():
                    self.error = exc
                return

    def _wrench(self, topic: str, into: Samples, get: Callable[[WrenchStamped], float]) -> None:
        def on_message(msg: WrenchStamped) -> None:
            into.rows.append((stamp_to_ns(msg.header.stamp) / NS_PER_S, float(get(msg)), time.monotonic()))

        self.node.create_subscription(WrenchStamped, topic, on_message, WATCH_QOS)

    def _on_clock(self, msg: Clock) -> None:
        self.clock.rows.append((stamp_to_ns(msg.clock) / NS_PER_S, None, time.monotonic()))

    def _on_state(self, msg: String) -> None:
        if not self.states or self.states[-1][1] != msg.data:
            self.states.append((self.now, msg.data, time.monotonic()))

    def _on_command(self, msg: JointState) -> None:
        self.motor_command.rows.append((stamp_to_ns(msg.header.stamp) / NS_PER_S, float(msg.position[0]),
                                        time.monotonic()))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            level = s.level[0] if isinstance(s.level, bytes) else int(s.level)
            self.diagnostics.append(("/" + s.name, level, s.message, {kv.key: kv.value for kv in s.values},
                                     time.monotonic()))

    @property
    def now(self) -> float:
        """Latest simulation time heard on /clock [s]."""
        return self.clock.rows[-1][0] if self.clock.rows else 0.0

    @property
    def state(self) -> str | None:
        return self.states[-1][1] if self.states else None

    def first(self, state: str, after_wall: float = 0.0) -> tuple[float, str, float] | None:
        return next((s for s in list(self.states) if s[1] == state and s[2] >= after_wall), None)

    def status(self, name: str) -> list[tuple[int, str, dict[str, str], float]]:
        """``name``'s reports: level, message, values, wall time heard."""
        return [(lvl, m, v, w) for n, lvl, m, v, w in list(self.diagnostics) if n == name]

    def brake_trips(self) -> int:
        """How often the brake's watchdog engaged it for want of brake/command (its newest report)."""
        return max((int(v.get("watchdog_trips", "0")) for _, _, v, _ in self.status(f"{NS}/brake")), default=0)

    def errors(self, name: str) -> list[str]:
        """The distinct ERROR messages ``name`` reported, in order."""
        return list(dict.fromkeys(m for lvl, m, _, _ in self.status(name) if lvl == 2))

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Poll ``condition`` (the thread spins meanwhile) until it holds or ``timeout`` wall seconds pass."""
        deadline = time.monotonic() + timeout
        idle = threading.Event()
        while time.monotonic() < deadline:
            if self.error is not None:
                raise RuntimeError("the observer's executor stopped") from self.error
            if condition():
                return True
            idle.wait(0.01)  # polling interval of a deadline wait
        return condition()

    def grasp(self, force: float, timeout: float = 180.0) -> None:
        """Publish a grip target once the controller listens and the clock runs."""
        assert self.wait(lambda: self.command.get_subscription_count() > 0 and self.now > 0.0, timeout), (
            "the bring-up never came up: no controller on grasp/command or no /clock")
        self.command.publish(Float64(data=force))

    def hold(self, force: float, timeout: float = 240.0) -> float:
        """Grasp ``force`` and wait until HOLDING has lasted 0.1 s of sim time; the sim time it started."""
        self.grasp(force)
        assert self.wait(lambda: self.state == "HOLDING", timeout), (
            f"never HOLDING: {self.states}; the controller's errors: {self.errors(f'{NS}/grasp_controller')}; "
            f"the brake's watchdog trips: {self.brake_trips()}")
        held_at = self.now
        assert self.wait(lambda: self.now >= held_at + 0.1, 60.0), "the clock stopped while HOLDING"
        return held_at

    # --- parameters, as ros2 param does it: the node's parameter services
    def _call(self, node: str, service: str, srv: Any, request: Any, timeout: float = 30.0) -> Any:
        """One call; the client is kept for the next (as a parameter tool keeps its clients: creating hundreds of
        DDS endpoints one after the other is discovery churn that a graph running flat out answers late)."""
        name = f"{node}/{service}"
        if name not in self._clients:
            self._clients[name] = self.node.create_client(srv, name)
        client = self._clients[name]
        assert self.wait(client.service_is_ready, timeout), f"{name} never offered"
        future = client.call_async(request)
        assert self.wait(future.done, timeout), f"no answer from {name}"
        return future.result()

    def parameters(self, node: str) -> dict[str, tuple[Any, ParameterDescriptor]]:
        """Every parameter of ``node`` but ROS's own (``use_sim_time``, ``qos_overrides.*``, ...): name -> (value,
        descriptor)."""
        listed = self._call(node, "list_parameters", ListParameters, ListParameters.Request()).result.names
        out: dict[str, tuple[Any, ParameterDescriptor]] = {}
        for name in (n for n in listed if not n.startswith(ROS_OWN)):
            values = self._call(node, "get_parameters", GetParameters, GetParameters.Request(names=[name])).values
            if values:  # a parameter declared without a value (an empty list) has none to get
                described = self._call(node, "describe_parameters", DescribeParameters,
                                       DescribeParameters.Request(names=[name])).descriptors
                out[name] = (parameter_value_to_python(values[0]), described[0])
        return out

    def set(self, node: str, name: str, value: Any) -> SetParametersResult:
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self._call(node, "set_parameters", SetParameters, request).results[0]

    def close(self) -> None:
        rclpy.shutdown(context=self.context)
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()


@contextmanager
def bringup_and_observer(cwd: Path, *args: str) -> Iterator[tuple[Bringup, Observer]]:
    """A running bring-up and an observer; the bring-up is stopped (Ctrl-C) at the end whatever happens."""
    observer = Observer()
    bringup = Bringup(cwd, *args)
    try:
        yield bringup, observer
    finally:
        bringup.stop()
        observer.close()
