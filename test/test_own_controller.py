"""Bring your own controller (docs/own_controller.md): the stamps a node can use, the brake heartbeat, and the
standalone example controller run against the stack in both modes, as a user would run it."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from conftest import stop_process, wait_for
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from prosthesis_base.ros import diagnostics as diag
from prosthesis_base.ros.lockstep.stamps import ns_to_stamp
from prosthesis_base.units import NS_PER_S
from prosthesis_sim.nodes.brake import BrakeNode
from prosthesis_sim.nodes.force_sensor import ForceSensorNode
from prosthesis_sim.nodes.stepper_driver import StepperDriverNode
from prosthesis_stack.bags.reader import open_bag

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
EXAMPLE = ROOT / "examples" / "own_controller.py"
MS = 1_000_000


@contextmanager
def in_process(cls: type[Any], mode: str = "lockstep", **params: Any) -> Iterator[Any]:
    """A node in a context of its own, never spun: the test delivers /clock ticks and messages itself."""
    context = Context()
    rclpy.init(context=context)
    overrides = [Parameter("mode", value=mode), *(Parameter(k, value=v) for k, v in params.items())]
    node = cls(namespace="/finger", context=context, parameter_overrides=overrides)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def tick(node: Any, t_ns: int) -> None:
    node.participant._on_clock(Clock(clock=ns_to_stamp(t_ns)))


def command(stamp: Time, angle: float = 1.0) -> JointState:
    msg = JointState(name=["motor"], position=[angle], velocity=[10.0], effort=[0.0])
    msg.header.stamp = stamp
    return msg


def wall_stamp() -> Time:
    return ns_to_stamp(time.time_ns())


# -- the stamps a node can use (docs/interface.md, "The lockstep protocol", "Stamps") ----------------


@pytest.mark.graph
def test_a_wall_stamped_command_in_lockstep_is_rejected_with_a_warning_naming_topic_and_reason(ros_domain: int) -> None:
    with in_process(StepperDriverNode) as node:
        tick(node, 0)
        tick(node, MS)
        node.command._on_message(command(wall_stamp()))
        assert node.command.rejected == 1 and node.command.latest is None, (
            "a wall-clock stamp is no simulation time: never used (until now it waited forever, silently)")
        level, message, values = diag.Diagnostics(node, node._report)._rejections(*node._report()[:2])
        assert level == diag.WARN and "rejected /finger/motor/command" in message and "another clock" in message, (
            message)
        assert "use_sim_time" in message, "the reason says how to stamp instead"
        assert values["rejected /finger/motor/command"] == 1, "counted per topic"


@pytest.mark.graph
def test_a_command_stamped_one_step_ahead_is_held_until_its_tick(ros_domain: int) -> None:
    """A producer's step-k output may arrive before this node's own /clock tick t_k: it is not rejected."""
    with in_process(StepperDriverNode) as node:
        tick(node, 0)
        tick(node, MS)
        msg = command(ns_to_stamp(2 * MS))
        node.command._on_message(msg)
        assert node.command.rejected == 0 and node.command.latest is None, "held, not yet used"
        tick(node, 2 * MS)
        assert node.command.latest is msg and node.command.rejected == 0, "used once the simulation is there"


@pytest.mark.graph
def test_a_command_stamped_beyond_the_next_step_is_rejected_as_ahead_of_the_simulation_clock(
        ros_domain: int) -> None:
    with in_process(StepperDriverNode) as node:
        tick(node, 0)
        tick(node, MS)
        node.command._on_message(command(ns_to_stamp(12 * MS)))  # stamped for "now + 10 ms"
        assert node.command.rejected == 0, "not judged before the next tick"
        tick(node, 2 * MS)
        assert node.command.rejected == 1 and "ahead of the simulation clock" in node.command.last_rejection, (
            "no node stepping on this clock can be 10 steps ahead of it")


@pytest.mark.graph
def test_a_command_older_than_stale_after_is_rejected_as_stale(ros_domain: int) -> None:
    with in_process(StepperDriverNode) as node:  # stale_after: 1 s of simulation time
        tick(node, 0)
        tick(node, MS)
        tick(node, 2 * NS_PER_S)
        node.command._on_message(command(ns_to_stamp(MS)))
        assert node.command.rejected == 1 and node.command.last_rejection.startswith("stale"), (
            node.command.last_rejection)


@pytest.mark.graph
def test_start_up_repeats_before_the_first_tick_are_kept_not_rejected(ros_domain: int) -> None:
    """While t_0 repeats every node republishes its t_0 outputs; a node whose /clock is late must not count them."""
    with in_process(StepperDriverNode) as node:
        for _ in range(100):
            node.command._on_message(command(ns_to_stamp(0)))
        assert node.command.rejected == 0
        tick(node, 0)
        assert node.command.latest is not None and node.command.latest_stamp_ns == 0


@pytest.mark.graph
def test_realtime_uses_an_unstamped_command_and_rejects_one_from_the_future(ros_domain: int) -> None:
    with in_process(StepperDriverNode, mode="realtime") as node:
        node.command._on_message(command(Time()))  # as `ros2 topic pub` sends it
        assert node.command.rejected == 0 and node.command.latest is not None, "realtime uses the newest command"
        node.command._on_message(command(ns_to_stamp(time.time_ns() + 10 * NS_PER_S)))
        assert node.command.rejected == 1 and "ahead of the wall clock" in node.command.last_rejection, (
            "kept, a future stamp would make every later command look older")


def wall_wrench(torque: float = 0.0) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = wall_stamp()
    msg.wrench.torque.z = torque
    return msg


@pytest.mark.graph
def test_a_realtime_node_steps_only_once_every_input_it_steps_on_has_come(ros_domain: int) -> None:
    """Realtime start-up, as lockstep's repeated t_0: the plant's processes come up one by one (seconds apart on a
    loaded machine), and a stepper that turned its rotor before the phalanx ran drove the finger through the object
    unseen (the sensor read 0 N of a finger nobody simulated): 72 N for a 10 N target."""
    with in_process(StepperDriverNode, mode="realtime") as node:
        node.command._on_message(command(Time(), angle=30.0))
        published = node.joint_pub.publish
        sent: list[float] = []
        node.joint_pub.publish = lambda msg: (sent.append(msg.position[0]), published(msg))
        for _ in range(3):
            node.participant._on_wall_tick()
        assert node.participant.steps == 0 and sent == [0.0, 0.0, 0.0], (
            "no step before motor/load and brake/state came: the initial outputs, at every tick")
        node.brake._on_message(wall_wrench(0.0))
        node.participant._on_wall_tick()
        assert node.participant.steps == 0, "motor/load (the phalanx) is still missing"
        node.load._on_message(wall_wrench(0.0))
        node.participant._on_wall_tick()
        assert node.participant.steps == 1, "then it steps"

        def turned() -> bool:  # a wall tick steps by the wall time since the last: the first micro-step takes a while
            node.participant._on_wall_tick()
            return node.drive.state.commanded_angle > 0.0

        assert wait_for(turned, 10.0), "and turns"
    with in_process(ForceSensorNode, mode="realtime") as sensor:
        for _ in range(3):
            sensor.participant._on_wall_tick()
        assert sensor.participant.steps == 0, "a sensor reads nothing before contact/wrench came"


# -- brake/command is a heartbeat ---------------------------------------------------------------------------


@pytest.mark.graph
def test_one_release_without_a_heartbeat_trips_the_watchdog_and_says_so(ros_domain: int) -> None:
    with in_process(BrakeNode) as node:
        timeout = node.params.command_timeout
        node.command._on_message(Bool(data=False))
        t = 0
        for _ in range(round(timeout * 1e3) - 10):  # released well within the timeout (release_time 40 ms)
            node._step(t, t + MS)
            t += MS
        assert node.brake.state.holding_torque == 0.0, "false releases the brake"
        for _ in range(round(timeout * 1e3) + 30):
            node._step(t, t + MS)
            t += MS
        level, message, values = node._report()
        assert node.brake.state.holding_torque > 0.0, "no command for command_timeout: the power-off brake engages"
        assert level == diag.WARN and "watchdog" in message and "command_timeout" in message, message
        assert values["watchdog_trips"] == 1 and values["command_timeout"] == timeout


@pytest.mark.graph
def test_a_heartbeat_keeps_the_brake_released(ros_domain: int) -> None:
    with in_process(BrakeNode) as node:
        t = 0
        for k in range(500):
            if k % 50 == 0:  # every 50 ms, half the command timeout
                node.command._on_message(Bool(data=False))
            node._step(t, t + MS)
            t += MS
        assert node.brake.state.holding_torque == 0.0 and node.watchdog_trips == 0, (
            "a repeated false is a heartbeat: the watchdog never trips")


# -- the example controller against the stack, as a user runs it --------------------------------------------


def start(args: list[str], log: Path, env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
    return subprocess.Popen(args, stdout=log.open("wb"), stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=env or dict(os.environ), start_new_session=True)


def run_example(tmp: Path, *args: str, timeout: float = 300.0) -> str:
    out = subprocess.run([sys.executable, str(EXAMPLE), *args], capture_output=True, text=True, timeout=timeout,
                         cwd=tmp, env=dict(os.environ))
    assert out.returncode == 0, f"the example controller failed:\n{out.stdout}\n{out.stderr}"
    return out.stdout


def stop_bringup(proc: subprocess.Popen[bytes]) -> None:
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C
    try:
        assert proc.wait(60) == 0, "Ctrl-C ends the bring-up with exit code 0"
    finally:
        stop_process(proc)


def grasp_series(bag: Path) -> dict[str, np.ndarray]:
    with open_bag(bag) as reader:
        force = [(m.msg.header.stamp.sec * NS_PER_S + m.msg.header.stamp.nanosec, m.msg.wrench.force.z)
                 for m in reader.messages(["/finger/fingertip/wrench"])]  # type: ignore[attr-defined]
        angle = [m.msg.position[0] for m in reader.messages(["/finger/motor/joint_states"])]  # type: ignore[attr-defined]
        stamps = [m.msg.header.stamp.sec + m.msg.header.stamp.nanosec * 1e-9  # type: ignore[attr-defined]
                  for m in reader.messages(["/diagnostics"])]
    return {"t": np.array([t for t, _ in force]), "force": np.array([f for _, f in force]),
            "angle": np.array(angle), "diagnostics_stamps": np.array(stamps)}


def lockstep_run(tmp: Path, name: str) -> tuple[str, dict[str, np.ndarray]]:
    bag, logs = tmp / f"{name}_bag", tmp / f"{name}_logs"
    plant = start([str(BIN / "prosthesis"), "bringup", "--composed", "--no-controller", "--participant",
                   "/my_controller", "--record", str(bag), "--log-dir", str(logs)], tmp / f"{name}_bringup.log")
    try:
        out = run_example(tmp, "--target", "10", "--hold", "0.2")
    finally:
        stop_bringup(plant)
    return out, grasp_series(bag)


@pytest.mark.graph
@pytest.mark.slow
def test_the_example_controller_joins_the_lockstep_and_its_runs_are_bit_identical(ros_domain: int,
                                                                                  tmp_path: Path) -> None:
    out, first = lockstep_run(tmp_path, "first")
    assert "my_controller: done" in out and "OPEN" in out, out
    held = first["force"][first["force"] > 0.5]
    assert held.max() >= 10.0 and held.max() < 13.0, "closes to the 10 N target (stopping at it, small overshoot)"
    assert first["angle"][-1] < 0.1 * first["angle"].max(), "and opens again"
    _, second = lockstep_run(tmp_path, "second")
    n = min(len(first["t"]), len(second["t"]))
    assert n > 1000 and np.array_equal(first["t"][:n], second["t"][:n])
    assert np.array_equal(first["force"][:n], second["force"][:n]), (
        "a participant steps with the plant: the same run, bit for bit, whatever the scheduling")


@pytest.mark.slow
@pytest.mark.graph
def test_diagnostics_of_a_lockstep_bag_are_all_in_simulation_time(ros_domain: int, tmp_path: Path) -> None:
    """sim_clock included (it used to stamp wall time while every other node stamped simulation time)."""
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    plant = start([str(BIN / "prosthesis"), "bringup", "--composed", "--record", str(bag), "--duration", "2.5",
                   "--log-dir", str(logs)], tmp_path / "bringup.log")
    try:
        assert plant.wait(300) == 0, (tmp_path / "bringup.log").read_text()
    finally:
        stop_process(plant)
    with open_bag(bag) as reader:
        statuses = [(m.msg.header.stamp.sec + m.msg.header.stamp.nanosec * 1e-9, s.name)  # type: ignore[attr-defined]
                    for m in reader.messages(["/diagnostics"]) for s in m.msg.status]  # type: ignore[attr-defined]
    names = {name for _, name in statuses}
    assert "sim_clock" in names and "finger/stepper_driver" in names, names
    assert all(0.0 <= t <= 2.5 for t, _ in statuses), (
        f"one time base in lockstep, simulation time: {sorted({(round(t, 3), n) for t, n in statuses})[-3:]}")


@pytest.mark.slow
@pytest.mark.graph
def test_the_example_controller_free_running_in_realtime_closes_holds_and_releases(
        context: Context, tmp_path: Path) -> None:
    """Realtime: the plant on wall-clock timers, the controller a wall-clock loop. On this shared 2-core machine a
    process can stall for longer than the brake's 0.1 s heartbeat: the test gives it 0.5 s, as a user on a slow
    link would (docs/own_controller.md)."""
    from diagnostic_msgs.msg import DiagnosticArray

    from prosthesis_base.ros.runtime import make_executor

    probe = rclpy.create_node("diagnostics_probe", context=context)
    stamps: list[float] = []
    probe.create_subscription(DiagnosticArray, "/diagnostics",
                              lambda m: stamps.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9), 10)
    executor = make_executor(context)
    executor.add_node(probe)
    plant = start([str(BIN / "prosthesis"), "bringup", "--no-controller", "--mode", "realtime", "--namespace",
                   "/finger", "--set", "brake.command_timeout=0.5"], tmp_path / "bringup.log")
    try:
        out = run_example(tmp_path, "--mode", "realtime", "--target", "10", "--hold", "0.3", "--timeout", "120")
        assert wait_for(lambda: len(stamps) >= 4, 30.0, lambda: executor.spin_once(timeout_sec=0.05))
    finally:
        stop_bringup(plant)
        executor.shutdown()
        probe.destroy_node()
    assert "my_controller: done" in out, out
    now = time.time()
    assert all(abs(t - now) < 300.0 for t in stamps), "one time base in realtime: wall time"


SUMMARY = re.compile(r"my_controller: (done|FAILED): target ([\d.]+) N, peak ([\d.]+) N, held ([\d.]+) N to ([\d.]+) N")
STRESS_RUNS = 6


def realtime_example_run(tmp: Path, name: str) -> str:
    """The realtime plant started, and the example at once after it (as a user types the two commands), the plant
    with an empty numba cache, as from a fresh install: every compiled kernel is built in its node's start-up."""
    cold = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / f"{name}_numba_cache"))
    plant = start([str(BIN / "prosthesis"), "bringup", "--no-controller", "--mode", "realtime", "--set",
                   "brake.command_timeout=1.0", "--log-dir", str(tmp / f"{name}_logs")], tmp / f"{name}_bringup.log",
                  cold)
    try:
        out = subprocess.run([sys.executable, str(EXAMPLE), "--mode", "realtime", "--timeout", "120"],
                             capture_output=True, text=True, timeout=300, cwd=tmp, env=dict(os.environ))
    finally:
        stop_bringup(plant)
    return out.stdout + out.stderr


@pytest.mark.graph
@pytest.mark.slow
@pytest.mark.stress
def test_the_realtime_example_started_with_the_plant_holds_its_target_beside_cpu_hogs(
        ros_domain: int, tmp_path: Path, cpu_hogs: None) -> None:
    """Started right after the plant, the example closes only once the whole plant runs (each realtime node steps
    once every input it steps on has come, and the phalanx compiles its finger before it publishes), so it holds its
    10 N target within HELD_BAND every time. Without either, a phalanx that came up, or stalled compiling, after
    the closing began let the rotor run on unseen: 32 N to 72 N held."""
    verdicts = []
    for k in range(STRESS_RUNS):
        out = realtime_example_run(tmp_path, f"run{k}")
        found = SUMMARY.search(out)
        verdicts.append(found.group(0) if found else out[-2000:])
    print("\n".join(verdicts))
    failed = [v for v in verdicts if not v.startswith("my_controller: done")]
    assert not failed, f"{len(failed)} of {STRESS_RUNS} runs failed:\n" + "\n".join(verdicts)
    for verdict in verdicts:
        found = SUMMARY.search(verdict)
        assert found is not None
        target, kept, most = float(found.group(2)), float(found.group(4)), float(found.group(5))
        assert 0.9 * target <= kept <= most <= 1.1 * target, verdict


def test_a_finger_compiles_its_integrator_when_it_is_built_not_at_its_first_step() -> None:
    """phalanx_dynamics builds its finger before it publishes: compiled then, the node never stalls in its first step
    (1 s and more from a fresh install's empty cache) while the realtime stepper turns the rotor on unseen."""
    probe = ("from prosthesis_sim.models import finger_kernel; from prosthesis_sim.models.finger import FingerSide, "
             "object_for; from prosthesis_sim.models.kinematics.params import FingerParams; "
             "p = FingerParams(); "
             "FingerSide(p, object_for(p)); print(len(getattr(finger_kernel.integrate, 'signatures', [None])))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, check=True)
    assert int(out.stdout) >= 1, "the integrator is compiled (or loaded from numba's cache) with the finger"
