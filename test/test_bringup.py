"""Bring-up: realtime mode, a hand of fingers, the plant for an external controller, the CLI's signals,
and the ament_python layout (`colcon build`, the ament index, an executable started from the install)."""

from __future__ import annotations

import itertools
import os
import py_compile
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import rclpy
from conftest import child_pids, stop_process, survivors, wait_for
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import try_shutdown
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from prosthesis_base.ros.runtime import make_executor
from prosthesis_stack.graph import Graph, GraphSpec
from prosthesis_stack.graph_run import run_scenario
from prosthesis_stack.registry import names
from prosthesis_stack.scenarios import Scenario

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PATIENT_TIMEOUTS = ("sensor_timeout", "brake_release_timeout", "brake_engage_timeout")
#: [s] a realtime controller stepping at 35 Hz beside two CPU hogs sees three angles in the default 0.1 s window,
#: each tens of ms old: it takes a starved plant for a stalled motor
PATIENT_STALL_WINDOW = 0.5
EXECUTABLES = ("stepper_driver", "brake", "phalanx_dynamics", "force_sensor", "grasp_controller", "sim_clock",
               "bag_recorder", "bag_player", "prosthesis")


@pytest.mark.slow
def test_realtime_mode_runs_the_same_topics_on_wall_clock_timers(ros_domain: int) -> None:
    # a loaded machine delays wall-clock messages beyond the controller's 50 ms stale-sensor and 150 ms
    # brake-release limits now and then (it FAULTs, as it should): this test is about the mode, so it allows
    # the controller longer timeouts
    patient = {"sensor_timeout": 1.0, "brake_release_timeout": 1.0, "brake_engage_timeout": 1.0}
    spec = GraphSpec(mode="realtime", composed=True, overrides={"grasp_controller": patient})
    run = run_scenario(spec, Scenario(duration=1.5, commands=((0.05, 20.0),)), deadline=60)
    watch = run.commanders["/finger"].watch
    assert watch.states[:2] == ["OPEN", "CLOSING"], "a grasp/command starts closing in realtime mode too"
    stamps = watch.series["motor_angle"].t
    # the rate a loaded machine achieves is a benchmark figure (prosthesis bench: realtime jitter), not a test
    assert len(stamps) > 10 and stamps[-1] - stamps[0] >= 1.0, (
        "motor/joint_states is published from the node's wall-clock timer all through the run")
    assert abs(stamps[-1] - time.time()) < 60.0, "stamps are wall-clock time in realtime mode"
    repeats = stamps.index(next(t for t in stamps if t != stamps[0]))  # the initial sample until the node steps
    assert all(b > a for a, b in itertools.pairwise(stamps[repeats - 1:])), (
        "stamps increase once the node steps (before, its initial outputs repeat their first stamp, as t_0 does "
        "in lockstep)")


def test_a_hand_of_fingers_runs_in_separate_namespaces(ros_domain: int) -> None:
    scenario = Scenario(duration=0.6, commands=((0.05, 20.0),))
    run = run_scenario(GraphSpec(fingers=2, composed=True), scenario, deadline=120)
    assert set(run.commanders) == {"/finger1", "/finger2"}
    for ns, commander in run.commanders.items():
        assert commander.watch.states[:2] == ["OPEN", "CLOSING"], f"{ns} got its own grasp/command"
        assert len(commander.watch.series["contact_force"].t) > 400, f"{ns} publishes its own contract topics"


@pytest.mark.slow
def test_the_plant_alone_follows_an_external_controller(context: Context) -> None:
    """--no-controller: a user's controller on motor/command and brake/command drives the plant.

    Like a real power-off brake, it must be released before the motor moves: a stepper driven against the
    engaged brake loses steps (the physics, not a fault of the driver model)."""
    from geometry_msgs.msg import WrenchStamped

    node = Node("external_controller", context=context)
    command = node.create_publisher(JointState, "/finger/motor/command", 10)
    brake = node.create_publisher(Bool, "/finger/brake/command", 10)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    angles: list[float] = []
    brake_torque: list[float] = []
    node.create_subscription(JointState, "/finger/motor/joint_states", lambda m: angles.append(m.position[0]), qos)
    node.create_subscription(WrenchStamped, "/finger/brake/state", lambda m: brake_torque.append(m.wrench.torque.z),
                             qos)
    executor = make_executor(context)
    executor.add_node(node)

    def control(target: float) -> None:
        command.publish(JointState(name=["motor"], position=[target], velocity=[20.0], effort=[0.0]))
        brake.publish(Bool(data=False))
        executor.spin_once(timeout_sec=0.02)

    with Graph(GraphSpec(controller=False)) as graph:
        assert wait_for(lambda: bool(brake_torque) and brake_torque[-1] == 0.0, 90.0, lambda: control(0.0)), (
            "brake/command false releases the brake")
        assert wait_for(lambda: bool(angles) and abs(angles[-1] - 3.0) < 0.01, 90.0, lambda: control(3.0)), (
            f"the stepper follows an external motor/command (last angle {angles[-1] if angles else None})")
        assert not graph.failed()


@pytest.mark.slow
def test_bringup_cli_stops_every_child_on_sigint(ros_domain: int, tmp_path: Path) -> None:
    proc = subprocess.Popen([str(BIN / "prosthesis"), "bringup"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node("clock_probe", context=ctx)
        times: list[int] = []
        node.create_subscription(Clock, "/clock", lambda m: times.append(m.clock.sec * 10**9 + m.clock.nanosec), 10)
        executor = make_executor(ctx)
        executor.add_node(node)
        # /clock repeats t_0 while the nodes start: wait for simulation time itself to advance
        stepping = wait_for(lambda: bool(times) and times[-1] >= 100_000_000, 60.0,
                            lambda: executor.spin_once(timeout_sec=0.05))
    finally:
        try_shutdown(context=ctx)
    if not stepping:  # a bring-up left running would pollute the next test on this domain
        stop_process(proc)
    assert stepping, "the bring-up steps the simulation"
    children = child_pids(proc.pid)
    assert len(children) >= 6, "one process per node (5 finger nodes and sim_clock)"
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 0, "Ctrl-C is a normal stop"
    assert not (left := survivors(children)), f"no node process outlives the bring-up:\n{left}"


def test_bringup_fails_fast_on_an_impossible_parameter(ros_domain: int) -> None:
    out = subprocess.run([str(BIN / "prosthesis"), "bringup", "--set", "brake.r_int=0.05"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "r_int" in out.stderr, "one line naming the parameter"


def test_colcon_sees_an_ament_python_package() -> None:
    out = subprocess.run([str(BIN / "colcon"), "list", "--base-paths", str(ROOT)], capture_output=True, text=True,
                         timeout=120, check=True)
    assert re.search(r"prosthesis_stack\s+\S+\s+\(ros\.ament_python\)", out.stdout), (
        f"package.xml must validate so colcon builds it as ament_python: {out.stdout}")


def test_colcon_installs_every_executable_where_ros2_run_looks(colcon_install: Path) -> None:
    package = colcon_install / "prosthesis_stack"  # the session's build (test/colcon_ws.py)
    for name in EXECUTABLES:
        assert (package / "lib" / "prosthesis_stack" / name).is_file(), f"lib/prosthesis_stack/{name}"
    assert (package / "share" / "ament_index" / "resource_index" / "packages" / "prosthesis_stack").is_file()
    for shipped in ("package.xml", "config/finger.yaml", "launch/prosthesis.launch.py"):
        assert (package / "share" / "prosthesis_stack" / shipped).is_file(), f"share/prosthesis_stack/{shipped}"


def test_an_executable_from_the_colcon_install_publishes(colcon_install: Path, context: Context) -> None:
    package = colcon_install / "prosthesis_stack"
    site = next((package / "lib").glob("python3*/site-packages"))
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(package))
    exe = package / "lib" / "prosthesis_stack" / "brake"
    proc = subprocess.Popen([str(exe), "--ros-args", "-r", "__ns:=/finger", "-p", "mode:=realtime"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        node = Node("install_probe", context=context)
        from geometry_msgs.msg import WrenchStamped

        got: list[float] = []
        node.create_subscription(WrenchStamped, "/finger/brake/state", lambda m: got.append(m.wrench.torque.z), 10)
        executor = make_executor(context)
        executor.add_node(node)
        assert wait_for(lambda: len(got) > 10, 60.0, lambda: executor.spin_once(timeout_sec=0.05)), (
            "the installed brake executable publishes brake/state")
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(20)


def test_launch_files_compile_and_take_their_nodes_from_the_graph() -> None:
    """The launch files start what `prosthesis bringup` starts (test_ros2cli.py runs them with `ros2 launch`)."""
    files = sorted((ROOT / "launch").glob("*.launch.py"))
    assert {f.name for f in files} >= {"prosthesis.launch.py", "hand.launch.py", "plant.launch.py", "record.launch.py"}
    for launch in files:
        py_compile.compile(str(launch), doraise=True)
    assert "node_launches(spec)" in (ROOT / "launch" / "prosthesis.launch.py").read_text(), (
        "the node list and the parameters come from prosthesis_stack.graph, not from a list of their own")
    for name in names("plant", "controller", "clock"):
        assert (BIN / name).exists(), f"{name} is a console script of the package"


@pytest.mark.slow
def test_demo_grasps_records_summarises_and_plots(ros_domain: int, tmp_path: Path,
                                                  capfd: pytest.CaptureFixture[str]) -> None:
    """`make demo`'s job, shortened (composed graph, 0.2 s hold): exit 0 only if the grasp ended OPEN; the run
    folder holds the closed bag, the node logs and the PNG; the summary compares with the in-process reference."""
    from prosthesis_stack.bags.reader import open_bag
    from prosthesis_stack.cli.main import main as prosthesis

    rc = prosthesis(["demo", "--composed", "--hold", "0.2", "--out", str(tmp_path)])
    out = capfd.readouterr().out
    assert rc == 0, out
    (folder,) = tmp_path.iterdir()
    assert (folder / "bag" / "metadata.yaml").exists() and (folder / "logs").is_dir()
    assert (folder / "grasp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open_bag(folder / "bag") as reader:
        topics = {t.name: t.count for t in reader.summary().topics}
    assert topics["/finger/contact/wrench"] > 2000, "every lockstep step of the 2.15 s run is in the bag"
    assert "brake hold:" in out and "in-process reference: max force" in out, out


@pytest.mark.slow
def test_a_split_bringup_composed_and_recording_steps_as_one_graph(ros_domain: int, tmp_path: Path) -> None:
    """Two bring-ups of one description (here on one machine; test_hosts.py puts them on two hosts): the plant
    composed in one process, sim_clock, the controller and the recorder in the other; the recording holds every
    step of every per-step topic, and both stop at --duration."""
    bag = tmp_path / "bag"
    common = [str(BIN / "prosthesis"), "bringup", "--record", str(bag), "--duration", "0.2"]
    plant = subprocess.Popen([*common, "--composed", "--nodes", ",".join(names("plant"))],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rest = subprocess.Popen([*common, "--nodes", "sim_clock,grasp_controller,bag_recorder"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out_rest, _ = rest.communicate(timeout=180)
        out_plant, _ = plant.communicate(timeout=60)
    finally:
        for proc in (plant, rest):
            if proc.poll() is None:
                stop_process(proc)
    assert rest.returncode == 0 and plant.returncode == 0, out_rest + out_plant
    assert "1 process(es)" in out_plant and "here: /finger/stepper_driver" in out_plant
    from prosthesis_stack.bags.reader import open_bag
    from prosthesis_stack.registry import step_topics

    with open_bag(bag) as reader:
        counts = {t.name: t.count for t in reader.summary().topics}
    for topic in step_topics("plant", "controller"):
        assert counts[f"/finger/{topic}"] == 201, f"{topic}: {counts.get(f'/finger/{topic}')} of 201 steps"


#: the newest sample only: a reader slower than the 500 Hz sensor would otherwise see a backlog's oldest
NEWEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
HELD_SAMPLES = 25  # force samples seen while every finger holds


class HandObserver:
    """A user's rclpy program watching a hand: each finger's grasp/state and sensor, and /diagnostics (a command
    before every plant node steps meets a rotor that cannot turn yet: the controller FAULTs on a stall, rightly)."""

    def __init__(self, context: Context, namespaces: list[str]) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from std_msgs.msg import Float64, String

        self.node = Node("hand_observer", context=context)
        self.states: dict[str, list[str]] = {ns: [] for ns in namespaces}
        self.forces: dict[str, list[float]] = {ns: [] for ns in namespaces}
        self.statuses: dict[str, tuple[str, dict[str, str]]] = {}
        self.commands: dict[str, Any] = {}
        for ns in namespaces:
            self.node.create_subscription(String, f"{ns}/grasp/state", lambda m, ns=ns: self._on_state(ns, m.data),
                                          100)
            self.node.create_subscription(WrenchStamped, f"{ns}/fingertip/wrench",
                                          lambda m, ns=ns: self.forces[ns].append(m.wrench.force.z), NEWEST)
            self.commands[ns] = self.node.create_publisher(Float64, f"{ns}/grasp/command", 10)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 100)
        self.executor = make_executor(context)
        self.executor.add_node(self.node)
        self._float = Float64

    def _on_state(self, ns: str, state: str) -> None:
        if not self.states[ns] or self.states[ns][-1] != state:
            self.states[ns].append(state)

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            self.statuses[status.name] = (status.message, {v.key: v.value for v in status.values})

    def plant_runs(self) -> bool:
        """Every plant node of every finger steps (its /diagnostics count steps): a command now meets a plant."""
        return all(int(self.statuses.get(f"{ns.strip('/')}/{node}", ("", {}))[1].get("steps", "0")) > 0
                   for ns in self.states for node in names("plant"))

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        return wait_for(condition, timeout, lambda: self.executor.spin_once(timeout_sec=0.02))

    def command(self, force: float) -> None:
        for pub in self.commands.values():
            pub.publish(self._float(data=force))

    def story(self) -> str:
        return f"states {self.states}\n" + "\n".join(f"{name}: {message!r} {values}"
                                                      for name, (message, values) in sorted(self.statuses.items()))

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def split_realtime_hand(context: Context) -> dict[str, float]:
    """The plant of two realtime fingers composed in one bring-up, their controllers in another, and a user's
    program commanding 20 N once the plant runs: each finger grasps and holds, never FAULTs. Returns the forces held.
    Composed: eight plant processes beside two CPU hogs step at 35-65 Hz, where the rotor loses steps closing freely
    (the co-simulation at 15-30 ms steps, a realtime limit of this machine, not the split this is about)."""
    namespaces = ["/finger1", "/finger2"]
    common = [str(BIN / "prosthesis"), "bringup", "--mode", "realtime", "--fingers", "2"]
    patient = [f"--set=grasp_controller.{name}=2.0" for name in PATIENT_TIMEOUTS]
    patient.append(f"--set=grasp_controller.stall_window={PATIENT_STALL_WINDOW}")
    plant = subprocess.Popen([*common, "--composed", "--nodes", ",".join(names("plant")),
                              "--set=brake.command_timeout=1.0"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    controllers = subprocess.Popen([*common, "--nodes", "grasp_controller", *patient], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
    observer = HandObserver(context, namespaces)
    try:
        assert observer.wait(lambda: observer.plant_runs() and all(observer.states.values()), 180.0), (
            observer.story())
        observer.command(20.0)
        assert observer.wait(lambda: all(s[-1] in ("HOLDING", "FAULT") for s in observer.states.values()), 180.0), (
            observer.story())
        for ns in namespaces:
            assert "FAULT" not in observer.states[ns] and observer.states[ns][-1] == "HOLDING", observer.story()
        seen = {ns: len(forces) for ns, forces in observer.forces.items()}
        assert observer.wait(lambda: all(len(observer.forces[ns]) - seen[ns] >= HELD_SAMPLES for ns in namespaces),
                             60.0), observer.story()
        for ns in namespaces:  # the hold band of the controller: 5 % of the target, then it re-squeezes
            assert observer.states[ns][-1] == "HOLDING" and abs(observer.forces[ns][-1] - 20.0) <= 1.0, (
                f"{ns} holds {observer.forces[ns][-1]:.2f} N for 20 N: {observer.story()}")
        assert plant.poll() is None and controllers.poll() is None
        held = {ns: observer.forces[ns][-1] for ns in namespaces}
    finally:
        observer.close()
        stop_process(plant)
        stop_process(controllers)
    assert plant.returncode == 0 and controllers.returncode == 0
    return held


@pytest.mark.slow
def test_a_split_realtime_hand_closes_with_its_controllers_in_another_bringup(context: Context) -> None:
    """Realtime, two fingers: the plant nodes from one bring-up, the controllers from another (test_hosts.py
    measures this between two hosts); a user's program commands 20 N and both fingers grasp and hold it, never
    FAULT. The controllers get the patience of a slow link (a loaded 2-core machine stalls processes beyond the
    default 50 ms stale-sensor limit: a FAULT then is right, and not what this test is about)."""
    split_realtime_hand(context)


SPLIT_STRESS_RUNS = 5


@pytest.mark.slow
@pytest.mark.stress
def test_a_split_realtime_hand_holds_every_time_beside_cpu_hogs(context: Context, cpu_hogs: None) -> None:
    """The split realtime hand N times beside two CPU hogs: no FAULT, every finger holds 20 N each time (every run
    is made; the failures are counted, each with its states and the controllers' fault messages)."""
    outcomes = []
    for _ in range(SPLIT_STRESS_RUNS):
        try:
            outcomes.append(f"held {split_realtime_hand(context)}")
        except AssertionError as failure:
            lines = str(failure).splitlines()
            outcomes.append(" ".join(["FAILED", lines[0], *(line[:200] for line in lines if "FAULT:" in line)]))
    print("\n".join(outcomes))
    failed = [o for o in outcomes if o.startswith("FAILED")]
    assert not failed, f"{len(failed)} of {SPLIT_STRESS_RUNS} runs failed:\n" + "\n".join(outcomes)
