"""The ``gripper_cmd`` action (control_msgs/action/GripperCommand) on the running graph.

- the real ``ros2 action send_goal /finger/gripper_cmd ... --feedback`` against ``prosthesis bringup`` and against
  ``ros2 launch`` (the session's colcon install), lockstep and realtime: SUCCEEDED, stalled, result effort within
  1 N of max_effort;
- a user's rclpy ActionClient: a new goal preempts (ABORTED), a cancel releases (CANCELED, the finger opens), a
  goal while FAULT ABORTS and says why;
- lockstep: a recorded run driven through the action is bit for bit on the plant topics the run driven through
  ``grasp/command`` (a lockstep participant sends the goals at the steps the commander sends its commands), and
  its feedback comes every 50 ms of simulation time;
- without control_msgs the node runs and says in one line why the action is absent.

The control-msgs-kit beside the checkout (``CONTROL_MSGS_KIT``, by default ``../shared/control-msgs-kit``) provides
control_msgs and ``ros2 action``, installed into this venv when missing; with the kit there (or under
``PROSTHESIS_REQUIRE_ROS2=1``, .ci/run) these tests are mandatory, without it they skip.
"""

from __future__ import annotations

import importlib
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from bringup_user import Bringup, Observer
from colcon_ws import REQUIRED
from test_ros2cli import PATIENT, Launched, User, plant_runs

from prosthesis_base.units import NS_PER_S
from prosthesis_control.nodes.gripper_action import FEEDBACK_PERIOD_NS

pytestmark = [pytest.mark.graph]

ROOT = Path(__file__).resolve().parents[1]
KIT = Path(os.environ.get("CONTROL_MSGS_KIT", str(ROOT.parent / "shared" / "control-msgs-kit")))
NS = "/finger"
ACTION = f"{NS}/gripper_cmd"
EFFORT = 15.0
SEND_GOAL = ("ros2", "action", "send_goal", ACTION, "control_msgs/action/GripperCommand",
             f"{{command: {{position: 0.0, max_effort: {EFFORT}}}}}", "--feedback")
RESULT = re.compile(r"Result:\s*position: (\S+)\s*effort: (\S+)\s*stalled: (\w+)\s*reached_goal: (\w+)")
STATUS = re.compile(r"Goal finished with status: (\w+)")
LOG = "finger__grasp_controller"  # the controller's log file in the bring-up's --log-dir


def import_gripper_command() -> Any:
    """control_msgs' GripperCommand; the kit beside the checkout is installed into this venv first when
    control_msgs is missing (as colcon_ws installs the ros2cli kit)."""
    try:
        from control_msgs.action import GripperCommand
    except ImportError:
        if not (KIT / "install.sh").is_file():
            raise
        subprocess.run(["sh", str(KIT / "install.sh"), sys.executable], check=True, timeout=900, capture_output=True)
        importlib.invalidate_caches()
        from control_msgs.action import GripperCommand
    return GripperCommand


@pytest.fixture(scope="session")
def action_type() -> Any:
    """control_msgs' GripperCommand, or skip saying why; a failure when the kit is beside the checkout or
    PROSTHESIS_REQUIRE_ROS2=1 (.ci/run)."""
    try:
        return import_gripper_command()
    except ImportError as error:
        reason = f"control_msgs cannot be imported ({error}): no control-msgs-kit at {KIT}"
        if REQUIRED or (KIT / "install.sh").is_file():
            pytest.fail(reason + " (the kit is there or PROSTHESIS_REQUIRE_ROS2=1: these tests are mandatory)")
        pytest.skip(reason)


def send_goal(argv: list[str], env: dict[str, str], cwd: Path) -> dict[str, Any]:
    """Run ``ros2 action send_goal``; its final status, result and the number of feedback messages."""
    out = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300, check=False)
    text = out.stdout + out.stderr
    status, result = STATUS.search(text), RESULT.search(text)
    assert out.returncode == 0 and status and result, f"ros2 action send_goal:\n{text}"
    position, effort, stalled, reached = result.groups()
    return {"status": status.group(1), "position": float(position), "effort": float(effort),
            "stalled": stalled == "true", "reached_goal": reached == "true", "feedback": text.count("Feedback:"),
            "text": text}


def assert_held(got: dict[str, Any]) -> None:
    assert got["status"] == "SUCCEEDED", got["text"]
    assert got["stalled"] and not got["reached_goal"], got["text"]
    assert abs(got["effort"] - EFFORT) <= 1.0, got["text"]
    assert 0.0 < got["position"] < 1.0 and got["feedback"] >= 1, got["text"]


def stop_daemon(ros2: Path) -> None:
    subprocess.run([str(ros2), "daemon", "stop"], capture_output=True, timeout=60, check=False)


# -- without control_msgs ---------------------------------------------------------------------------------------

ABSENT = """
import sys
sys.modules["control_msgs"] = None  # import control_msgs fails as on a machine without it
import rclpy
from prosthesis_control.nodes.grasp_controller import GraspControllerNode
rclpy.init()
node = GraspControllerNode()
print("action:", node.gripper_action, "targets:", node.target.subscription.topic_name, flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def test_without_control_msgs_the_controller_runs_and_says_once_why_the_action_is_absent(ros_domain: int) -> None:
    out = subprocess.run([sys.executable, "-c", ABSENT], cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    assert "action: None targets: /grasp/command" in out.stdout
    said = [line for line in out.stderr.splitlines() if "gripper_cmd" in line]
    assert len(said) == 1 and "action absent: control_msgs cannot be imported" in said[0], out.stderr
    assert "grasp/command only" in said[0]


def test_with_control_msgs_the_controller_serves_gripper_cmd(action_type: Any, context: Any) -> None:
    from prosthesis_control.nodes.grasp_controller import GraspControllerNode

    node = GraspControllerNode(context=context, namespace=NS)
    try:
        assert node.gripper_action is not None and node.gripper_action.topic == ACTION
    finally:
        node.destroy_node()


# -- ros2 action send_goal against prosthesis bringup ------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_send_goal_against_the_bringup_holds_max_effort(mode: str, action_type: Any, ros2: Path, ros_domain: int,
                                                        tmp_path: Path) -> None:
    params = tmp_path / "patient.yaml"
    params.write_text(PATIENT)
    observer = Observer()
    bringup = Bringup(tmp_path, "--composed", "--mode", mode, "--params-file", str(params))  # not about processes
    try:
        if mode == "realtime":  # a realtime node steps once its inputs come: a goal then meets a turning rotor
            from diagnostic_msgs.msg import DiagnosticArray

            diagnostics: list[Any] = []
            observer.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
            assert observer.wait(lambda: plant_runs(diagnostics, NS), 180.0), "the realtime plant never stepped"
        got = send_goal([str(ros2), *SEND_GOAL[1:]], dict(os.environ), tmp_path)
        assert_held(got)
        assert observer.wait(lambda: observer.state == "HOLDING", 30.0), observer.states
    finally:
        code = bringup.stop()
        observer.close()
        stop_daemon(ros2)
    assert code == 0, "\n".join(bringup.lines)


# -- ros2 action send_goal against ros2 launch -------------------------------------------------------------------


@pytest.fixture
def user(install: Path, ros2: Path, tmp_path: Path, ros_domain: int) -> User:
    return User(install, ros2, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_send_goal_against_ros2_launch_holds_max_effort(mode: str, action_type: Any, user: User) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    params = user.cwd / "patient.yaml"
    params.write_text(PATIENT)
    graph = Launched(user, "prosthesis.launch.py", f"mode:={mode}", f"params_file:={params}")
    try:
        diagnostics = graph.probe.collect(DiagnosticArray, "/diagnostics")
        graph.wait_started(5 if mode == "realtime" else 6)
        assert graph.probe.wait(lambda: plant_runs(diagnostics, NS), 180.0), graph.text()
        assert_held(send_goal(user.argv(*SEND_GOAL), user.env, user.cwd))
        assert graph.stop("sigint") == 0, graph.text()
    finally:
        graph.close()  # also stops the ros2 daemon


# -- a user's ActionClient: preemption, cancel, FAULT ------------------------------------------------------------


class GoalClient:
    """An rclpy ActionClient on the observer's node (its executor thread completes the futures)."""

    def __init__(self, observer: Observer, action_type: Any) -> None:
        from rclpy.action import ActionClient

        self.observer, self.type = observer, action_type
        self.client = ActionClient(observer.node, action_type, ACTION)
        assert observer.wait(self.client.server_is_ready, 180.0), "no gripper_cmd server"

    def send(self, position: float, effort: float, feedback: list[Any] | None = None) -> Any:
        """The accepted goal's handle."""
        goal = self.type.Goal()
        goal.command.position, goal.command.max_effort = position, effort
        future = self.client.send_goal_async(goal, feedback_callback=None if feedback is None else feedback.append)
        assert self.observer.wait(future.done, 60.0), "no goal response"
        handle = future.result()
        assert handle.accepted
        return handle

    def result(self, handle: Any, timeout: float = 240.0) -> tuple[int, Any]:
        future = handle.get_result_async()
        assert self.observer.wait(future.done, timeout), "no result"
        got = future.result()
        return got.status, got.result


def preempt_cancel_and_fault(observer: Observer, bringup: Bringup, action_type: Any) -> None:
    """Paced at real time, so that a goal sent at once after another's acceptance reaches the controller long
    before the other could end (a grasp takes about 0.6 s of simulation time)."""
    from action_msgs.msg import GoalStatus

    goals = GoalClient(observer, action_type)
    first = goals.send(0.0, EFFORT)
    second = goals.send(0.0, 20.0)
    status, _ = goals.result(first)
    assert status == GoalStatus.STATUS_ABORTED, "a newer goal preempts the older"
    assert observer.wait(lambda: "goal ABORTED: preempted by a newer goal" in bringup.log(LOG), 30.0)
    status, result = goals.result(second)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.stalled and abs(result.effort - 20.0) <= 1.0

    status, result = goals.result(goals.send(1.0, 0.0))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached_goal and not result.stalled
    assert observer.wait(lambda: observer.state == "OPEN", 30.0), observer.states
    before = len(observer.states)
    third = goals.send(0.0, EFFORT)
    cancel = third.cancel_goal_async()  # on its way: the finger closes for 0.5 s before it touches
    assert observer.wait(cancel.done, 60.0)
    status, _ = goals.result(third)
    assert status == GoalStatus.STATUS_CANCELED
    after = lambda: [state for _, state, _ in observer.states[before:]]  # noqa: E731
    assert observer.wait(lambda: "CLOSING" in after() and after()[-1] == "OPEN", 60.0), (
        f"a cancel releases and opens: {after()}")

    assert goals.result(goals.send(0.0, EFFORT))[0] == GoalStatus.STATUS_SUCCEEDED
    bringup.signal("force_sensor", signal.SIGKILL)  # stale force data: the controller FAULTs
    assert observer.wait(lambda: observer.state == "FAULT", 120.0), observer.states
    status, result = goals.result(goals.send(0.0, EFFORT))
    assert status == GoalStatus.STATUS_ABORTED and not result.stalled
    assert observer.wait(lambda: "goal ABORTED: the controller is in FAULT (fault: force data" in bringup.log(LOG),
                         30.0), bringup.log(LOG)
    status, result = goals.result(goals.send(1.0, 0.0))  # an opening goal clears the FAULT
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached_goal
    assert observer.wait(lambda: observer.state == "OPEN", 30.0), observer.states


def run_preempt_cancel_and_fault(tmp_path: Path, action_type: Any, ros2: Path) -> None:
    observer = Observer()
    bringup = Bringup(tmp_path, "--real-time-factor", "1")
    try:
        preempt_cancel_and_fault(observer, bringup, action_type)
    finally:
        bringup.stop()
        observer.close()
        stop_daemon(ros2)


@pytest.mark.slow
def test_preempt_cancel_and_fault_through_the_action(action_type: Any, ros2: Path, ros_domain: int,
                                                     tmp_path: Path) -> None:
    run_preempt_cancel_and_fault(tmp_path, action_type, ros2)


@pytest.mark.stress
def test_preempt_cancel_and_fault_every_time_beside_cpu_hogs(action_type: Any, ros2: Path, ros_domain: int,
                                                             tmp_path: Path, cpu_hogs: None) -> None:
    """The scenario above five times beside two CPU hogs (each run counted, none retried)."""
    failures = []
    for run in range(5):
        try:
            folder = tmp_path / f"run{run}"
            folder.mkdir()
            run_preempt_cancel_and_fault(folder, action_type, ros2)
        except AssertionError as error:
            failures.append(f"run {run}: {error}")
    assert not failures, f"{len(failures)} of 5 failed:\n" + "\n".join(failures)


# -- lockstep: the action changes no bit of a recorded run --------------------------------------------------------


SCENARIO_COMMANDS = ((0.05, EFFORT), (0.8, 0.0))
SCENARIO_DURATION = 1.5


def _plant_messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    from prosthesis_stack.bags.reader import open_bag
    from prosthesis_stack.registry import step_topics

    topics = [f"{NS}/{t}" for t in (*step_topics("plant"), "motor/command")]
    out: dict[str, list[tuple[int, bytes]]] = {t: [] for t in topics}
    with open_bag(bag) as reader:
        for m in reader.raw_messages(topics):
            out[m.topic].append((m.timestamp_ns, bytes(m.data)))
    return out


def _record(folder: Path, through_action: bool, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Any]:
    import gripper_user

    from prosthesis_stack import graph_run
    from prosthesis_stack.graph import GraphSpec
    from prosthesis_stack.regress.golden import record_scenario
    from prosthesis_stack.scenarios import Scenario

    if through_action:
        monkeypatch.setattr(graph_run, "Commander", gripper_user.GoalCommander)
    scenario = Scenario(duration=SCENARIO_DURATION, commands=SCENARIO_COMMANDS, name="gripper_action")
    bag = folder / "bag"
    run = record_scenario(GraphSpec(composed=True, record=str(bag), log_dir=str(folder / "logs")), scenario,
                          deadline=240.0)
    monkeypatch.undo()
    return bag, run


@pytest.mark.slow
def test_a_run_driven_through_the_action_is_bit_for_bit_the_grasp_command_run(
        action_type: Any, ros_domain: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    topic_bag, _ = _record(tmp_path / "topic", False, monkeypatch)
    action_bag, run = _record(tmp_path / "action", True, monkeypatch)
    commander = run.commanders[NS]
    expected, got = _plant_messages(topic_bag), _plant_messages(action_bag)
    steps = round(SCENARIO_DURATION * NS_PER_S / 1_000_000) + 1
    for topic, messages in expected.items():
        assert len(messages) == steps, f"{topic}: {len(messages)} messages for {steps} steps"
        assert got[topic] == messages, f"{topic} differs between the action run and the grasp/command run"
    # the first goal held its force before the second (open) preempted it; feedback every 50 ms of sim time
    first, second = commander.outcomes
    assert first[0] == "SUCCEEDED" and first[1].stalled and abs(first[1].effort - EFFORT) <= 1.0
    assert second[0] == "SUCCEEDED" and second[1].reached_goal
    held_s = _first_stamp(action_bag, f"{NS}/grasp/state", "HOLDING") - SCENARIO_COMMANDS[0][0]
    feedback = len(commander.feedback_ticks[0])
    assert abs(feedback - held_s * NS_PER_S / FEEDBACK_PERIOD_NS) <= 2, (
        f"{feedback} feedback messages in the {held_s:.3f} s of sim time the goal ran: one per 50 ms")


def _first_stamp(bag: Path, topic: str, value: str) -> float:
    """Bag time [s] of the first message of ``topic`` whose data is ``value``."""
    from prosthesis_stack.bags.reader import open_bag

    with open_bag(bag) as reader:
        return next(m.timestamp_ns for m in reader.messages([topic]) if m.msg.data == value) / NS_PER_S


# -- the server's rules, one node, no graph -----------------------------------------------------------------------


class FakeHandle:
    """What the server uses of a ServerGoalHandle."""

    def __init__(self, position: float, max_effort: float) -> None:
        from control_msgs.msg import GripperCommand as Command

        self.request = type("Request", (), {"command": Command(position=position, max_effort=max_effort)})()
        self.is_cancel_requested = False
        self.executed = False
        self.feedback: list[Any] = []

    def execute(self) -> None:
        self.executed = True

    def publish_feedback(self, msg: Any) -> None:
        self.feedback.append(msg)


def controller_output(state: str, reason: str = "") -> Any:
    from prosthesis_control.interface import GraspCommand, GraspDiagnostics, GraspState

    return GraspCommand(motor_target=30.0, speed_limit=30.0, motor_enabled=True, brake_engaged=False,
                        state=GraspState(state), reason=reason, force_target=15.0,
                        diagnostics=GraspDiagnostics())


class Server:
    """A GripperAction on a plain node, with the controller's set_target recorded."""

    def __init__(self, context: Any, action_type: Any, accept: bool = True) -> None:
        import rclpy

        from prosthesis_control.grasp import GraspParams
        from prosthesis_control.nodes.gripper_action import GripperAction

        self.node = rclpy.create_node("grasp_controller", namespace=NS, context=context)
        self.acks: list[str] = []
        self.targets: list[tuple[float, float | None]] = []
        self.accept = accept
        self.action = GripperAction(self.node, action_type, GraspParams, self.acks.append)

    def set_target(self, force: float, close_limit: float | None) -> bool:
        self.targets.append((force, close_limit))
        return self.accept

    def goal(self, position: float, max_effort: float) -> FakeHandle:
        handle = FakeHandle(position, max_effort)
        self.action._accepted(handle)  # type: ignore[arg-type]
        return handle

    def step(self, t_s: float, state: str, reason: str = "", commanded: bool = False) -> None:
        self.action.apply(self.set_target, commanded)
        self.action.observe(round(t_s * NS_PER_S), controller_output(state, reason), 30.0, 14.9)

    def ending(self, handle: FakeHandle) -> str | None:
        return self.action.ending(handle)  # type: ignore[arg-type]


@pytest.fixture
def server(action_type: Any, context: Any) -> Iterator[Server]:
    made = Server(context, action_type)
    yield made
    made.node.destroy_node()


def test_a_goal_is_acknowledged_taken_at_the_next_step_and_judged(server: Server) -> None:
    handle = server.goal(0.0, EFFORT)
    assert handle.executed and server.acks == [ACTION] and server.targets == []
    for k in range(6):  # 5 ms apart: feedback at 0 only (50 ms period)
        server.step(k * 0.005, "CLOSING")
    assert server.targets == [(EFFORT, None)] and len(handle.feedback) == 1 and server.ending(handle) is None
    server.step(0.05, "SQUEEZING")
    assert len(handle.feedback) == 2 and not handle.feedback[-1].stalled
    server.step(0.051, "HOLDING", "holding 14.90 N")
    assert server.ending(handle) == "SUCCEEDED"


def test_a_newer_goal_preempts_the_older(server: Server) -> None:
    older = server.goal(0.0, EFFORT)
    server.step(0.0, "CLOSING")
    newer = server.goal(0.0, 20.0)
    assert server.ending(older) == "ABORTED" and server.ending(newer) is None
    server.step(0.001, "CLOSING")
    assert server.targets == [(EFFORT, None), (20.0, None)]


def test_a_cancel_releases(server: Server) -> None:
    handle = server.goal(0.0, EFFORT)
    server.step(0.0, "CLOSING")
    handle.is_cancel_requested = True
    server.step(0.001, "CLOSING")
    assert server.targets[-1] == (0.0, None) and server.ending(handle) == "CANCELED"


def test_a_close_goal_while_fault_aborts_and_an_opening_goal_is_taken(server: Server) -> None:
    server.step(0.0, "FAULT", "fault: stall while closing")
    closing = server.goal(0.0, EFFORT)
    server.step(0.001, "FAULT", "fault: stall while closing")
    assert server.ending(closing) == "ABORTED" and server.targets == []
    opening = server.goal(1.0, 0.0)
    server.step(0.002, "RELEASING")
    assert server.targets == [(0.0, None)] and server.ending(opening) is None


def test_a_goal_the_controller_refuses_aborts(action_type: Any, context: Any) -> None:
    refusing = Server(context, action_type, accept=False)
    try:
        handle = refusing.goal(0.0, EFFORT)
        refusing.step(0.0, "OPEN")
        assert refusing.ending(handle) == "ABORTED"
    finally:
        refusing.node.destroy_node()


def test_an_invalid_goal_aborts_without_a_target(server: Server) -> None:
    handle = server.goal(-0.5, EFFORT)
    server.step(0.0, "OPEN")
    assert server.ending(handle) == "ABORTED" and server.targets == []


def test_a_grasp_command_ends_the_running_goal(server: Server) -> None:
    handle = server.goal(0.0, EFFORT)
    server.step(0.0, "CLOSING")
    server.step(0.001, "RELEASING", commanded=True)
    assert server.ending(handle) == "ABORTED" and server.targets == [(EFFORT, None)]
