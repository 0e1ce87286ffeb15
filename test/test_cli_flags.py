"""The `prosthesis` CLI flags end to end: record --topics/--all/SIGTERM, replay --topics/--remap/--loop/
--start-offset, bag repair of a SIGKILLed recording and of a non-bag, bringup on SIGTERM and with --record.

Every test runs the real console script in a subprocess; a graph test (``graph``) on the test's own ROS domain
(loopback only), talking to it from an rclpy node of its own. The tests that start no node (bag repair of a bag
on disk, the --set parser, the in-process bench) are ROS-free and run beside the graph tests. Waits are conditions
with deadlines, assertions are on content, counts and exit codes (never on wall-clock durations or rates).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import child_pids, stop_process, survivors, wait_for
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from prosthesis_stack.bags.reader import BagError, open_bag, storage_files
from prosthesis_stack.bags.repair import repair_bag
from prosthesis_stack.bags.writer import BagWriter, make_qos

PROSTHESIS = str(Path(sys.executable).parent / "prosthesis")
#: deep enough that no test publishes more: "every message arrives" is then a property of the code under test
DEPTH = 1000
RELIABLE = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE)
EXTRA = "/cli_flags/extra"  # a topic outside the contract list


# -- helpers -----------------------------------------------------------------------------------------------


class Probe:
    """An rclpy node of the test's own: publishers, subscribers that collect what they receive, and the
    recorder's ``messages_written`` from /diagnostics."""

    def __init__(self, context: Context) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self.node = Node("cli_flags_probe", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.written: list[int] = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)

    def spin(self) -> None:
        self.executor.spin_once(timeout_sec=0.02)

    def publisher(self, msg_class: Any, topic: str) -> Publisher:
        return self.node.create_publisher(msg_class, topic, RELIABLE)

    def collect(self, msg_class: Any, topic: str) -> list[Any]:
        """Every ``data`` received on ``topic`` (RELIABLE, depth 1000), in arrival order."""
        got: list[Any] = []
        self.node.create_subscription(msg_class, topic, lambda m: got.append(m.data), RELIABLE)
        return got

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if status.name.endswith(": recorder"):
                values = {kv.key: kv.value for kv in status.values}
                self.written.append(int(values["messages_written"]))

    def wait_written(self, expected: int, timeout: float = 30.0) -> bool:
        """The recorder reports ``expected`` messages written, twice in a row with at most its own
        /diagnostics message in between (so nothing more of ours is in flight)."""
        start = len(self.written)

        def drained() -> bool:
            w = self.written[start:]
            return len(w) >= 2 and w[-1] >= expected and w[-1] - w[-2] <= 1

        return wait_for(drained, timeout, self.spin)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def probe(context: Context) -> Iterator[Probe]:
    p = Probe(context)
    try:
        yield p
    finally:
        p.close()


def start(*args: str) -> subprocess.Popen[str]:
    """``prosthesis ARGS`` with the test's environment (its ROS domain, loopback discovery)."""
    return subprocess.Popen([PROSTHESIS, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))


def stop(proc: subprocess.Popen[str], sig: int, timeout: float = 30.0) -> tuple[str, str]:
    """Send ``sig`` and collect the output (fail if the process does not exit; ``procs`` cleans up)."""
    proc.send_signal(sig)
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"prosthesis did not exit within {timeout} s of signal {sig}")


def finish(proc: subprocess.Popen[str], probe: Probe, timeout: float = 60.0) -> tuple[str, str]:
    """Wait (spinning the probe) for a process that ends on its own; its output."""
    if not wait_for(lambda: proc.poll() is not None, timeout, probe.spin):
        pytest.fail(f"prosthesis did not finish within {timeout} s")
    return proc.communicate(timeout=10)


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen[str]]]:
    """Processes a test starts; any still running at the end (a failed test) is stopped (SIGTERM, then
    SIGKILL), and a bring-up that leads its own process group takes its node processes with it."""
    started: list[subprocess.Popen[str]] = []
    yield started
    for proc in started:
        if proc.poll() is None:
            own_group = os.getpgid(proc.pid) == proc.pid
            stop_process(proc)
            if own_group:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()


def bag_content(path: Path) -> dict[str, list[Any]]:
    """Topic -> decoded messages (rosbags), in bag order."""
    content: dict[str, list[Any]] = {}
    with open_bag(path) as bag:
        for m in bag.messages():
            content.setdefault(m.topic, []).append(m.msg)
    return content


def make_bag(path: Path, topics: dict[str, str], n: int, rate_hz: float = 50.0) -> None:
    """A bag where every topic of ``topics`` (name -> std_msgs type Float64/Int32/String) gets ``n`` messages at
    ``rate_hz`` from bag time 5 s, message i holding i; recorded QoS RELIABLE depth 1000, so the player
    publishes with a history deep enough for the whole bag."""
    from std_msgs.msg import Float64, Int32, String

    classes = {"std_msgs/msg/Float64": (Float64, float), "std_msgs/msg/Int32": (Int32, int),
               "std_msgs/msg/String": (String, str)}
    with BagWriter(path) as bag:
        for topic, msgtype in topics.items():
            bag.add_topic(topic, msgtype, make_qos(depth=DEPTH))
        for i in range(n):
            stamp = 5 * 10**9 + round(i * 1e9 / rate_hz)
            for topic, msgtype in topics.items():
                cls, convert = classes[msgtype]
                bag.write(topic, stamp, serialize_message(cls(data=convert(i))))


def published(out: str) -> tuple[int, int]:
    """(messages, passes) from the player's closing line."""
    m = re.search(r"published (\d+) messages from .* \((\d+) pass(?:es)?,", out)
    assert m, out
    return int(m[1]), int(m[2])


# -- prosthesis record ---------------------------------------------------------------------------------------


@pytest.mark.graph
def test_record_topics_records_only_the_named_topics(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    """--topics: a relative name resolves in --namespace, an absolute one outside the contract is recorded
    too; a contract topic not named and the recorder's own /diagnostics stay out of the bag."""
    from std_msgs.msg import Float64, Int32, String

    bag = tmp_path / "named"
    proc = start("record", "-o", str(bag), "--namespace", "/finger", "--topics", "grasp/command", EXTRA)
    procs.append(proc)
    command = probe.publisher(Float64, "/finger/grasp/command")
    extra = probe.publisher(Int32, EXTRA)
    state = probe.publisher(String, "/finger/grasp/state")  # a default contract topic, not named
    assert wait_for(lambda: command.get_subscription_count() > 0 and extra.get_subscription_count() > 0, 30.0,
                    probe.spin), "the recorder subscribes to the named topics"
    n = 40
    for i in range(n):
        command.publish(Float64(data=float(i)))
        extra.publish(Int32(data=i))
        state.publish(String(data="OPEN"))
    assert probe.wait_written(2 * n), f"recorder wrote {probe.written[-3:]} of {2 * n}"
    assert state.get_subscription_count() == 0, "no subscription on a topic that was not named"
    out, err = stop(proc, signal.SIGINT)
    assert proc.returncode == 0, err
    content = bag_content(bag)
    assert set(content) == {"/finger/grasp/command", EXTRA}, f"only the named topics: {sorted(content)}"
    assert [m.data for m in content["/finger/grasp/command"]] == [float(i) for i in range(n)]
    assert [m.data for m in content[EXTRA]] == list(range(n))
    assert f"bag_recorder: {2 * n} messages on 2 topics" in out, out


@pytest.mark.graph
def test_record_all_records_a_topic_outside_the_contract(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    from std_msgs.msg import Int32

    bag = tmp_path / "everything"
    proc = start("record", "-o", str(bag), "--all")
    procs.append(proc)
    extra = probe.publisher(Int32, EXTRA)
    assert wait_for(lambda: extra.get_subscription_count() > 0, 30.0, probe.spin), (
        "--all subscribes to a topic it discovers on the graph")
    n = 30
    for i in range(n):
        extra.publish(Int32(data=i))
    assert probe.wait_written(n), f"recorder wrote {probe.written[-3:]}"
    _, err = stop(proc, signal.SIGINT)
    assert proc.returncode == 0, err
    with open_bag(bag) as reader:
        topics = reader.topics
    assert topics.get(EXTRA) == "std_msgs/msg/Int32", f"{EXTRA} is recorded with its type: {topics}"
    assert [m.data for m in bag_content(bag)[EXTRA]] == list(range(n))
    assert "/diagnostics" in topics, "--all records the other topics of the graph too"


@pytest.mark.graph
def test_record_stopped_with_sigterm_closes_a_readable_bag(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    """Default topic list (the contract in /finger); SIGTERM is a normal stop: exit 0, metadata.yaml written,
    every message readable and decodable."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    bag = tmp_path / "terminated"
    proc = start("record", "-o", str(bag))
    procs.append(proc)
    joints = probe.publisher(JointState, "/finger/joint_states")
    command = probe.publisher(Float64, "/finger/grasp/command")
    assert wait_for(lambda: joints.get_subscription_count() > 0 and command.get_subscription_count() > 0, 30.0,
                    probe.spin)
    n = 50
    for i in range(n):
        joints.publish(JointState(name=["mcp", "pip", "dip"], position=[0.01 * i] * 3, velocity=[0.0] * 3,
                                  effort=[0.0] * 3))
        command.publish(Float64(data=float(i)))
    assert probe.wait_written(2 * n), f"recorder wrote {probe.written[-3:]} of {2 * n}"
    out, err = stop(proc, signal.SIGTERM)
    assert proc.returncode == 0, f"SIGTERM is a normal stop: {err}"
    assert "Traceback" not in err, err
    assert (bag / "metadata.yaml").exists(), "the bag is closed"
    total = re.search(r"bag_recorder: (\d+) messages on (\d+) topics", out)
    assert total, out
    with open_bag(bag) as reader:
        summary = reader.summary()
    assert summary.message_count == int(total[1]), "metadata.yaml counts what the recorder wrote"
    content = bag_content(bag)  # decodes every message
    assert [list(m.position) for m in content["/finger/joint_states"]] == [[0.01 * i] * 3 for i in range(n)]
    assert [m.data for m in content["/finger/grasp/command"]] == [float(i) for i in range(n)]
    assert sum(map(len, content.values())) == summary.message_count


# -- prosthesis replay ---------------------------------------------------------------------------------------


@pytest.mark.graph
def test_replay_topics_publishes_only_the_named_topics(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    from std_msgs.msg import Float64, Int32, String

    bag = tmp_path / "three_topics"
    n = 25
    make_bag(bag, {"/finger/grasp/command": "std_msgs/msg/Float64", "/finger/grasp/state": "std_msgs/msg/String",
                   EXTRA: "std_msgs/msg/Int32"}, n)
    command = probe.collect(Float64, "/finger/grasp/command")
    state = probe.collect(String, "/finger/grasp/state")
    extra = probe.collect(Int32, EXTRA)
    proc = start("replay", str(bag), "--topics", "/finger/grasp/command", EXTRA, "--wait-for-subscribers", "30")
    procs.append(proc)
    out, err = finish(proc, probe)
    assert proc.returncode == 0, err
    assert published(out) == (2 * n, 1), "the player publishes the named topics only"
    assert wait_for(lambda: len(command) >= n and len(extra) >= n, 10.0, probe.spin)
    assert command == [float(i) for i in range(n)] and extra == list(range(n))
    probe.spin()
    assert state == [], "a topic that was not named is not published"


@pytest.mark.graph
def test_replay_remap_publishes_on_the_new_name(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    from std_msgs.msg import Float64

    bag = tmp_path / "to_remap"
    n = 50
    make_bag(bag, {"/finger/grasp/command": "std_msgs/msg/Float64"}, n)
    original = probe.collect(Float64, "/finger/grasp/command")
    remapped = probe.collect(Float64, "/finger2/grasp/command")
    proc = start("replay", str(bag), "--remap", "/finger/grasp/command:=/finger2/grasp/command",
                 "--wait-for-subscribers", "30")
    procs.append(proc)
    out, err = finish(proc, probe)
    assert proc.returncode == 0, err
    assert published(out) == (n, 1)
    assert wait_for(lambda: len(remapped) >= n, 10.0, probe.spin)
    assert remapped == [float(i) for i in range(n)], "every message arrives on the remapped name, in order"
    probe.spin()
    assert original == [], "nothing is published on the recorded name"


@pytest.mark.graph
@pytest.mark.parametrize("flag", [["--topics", "/finger/grasp/comand"], ["--remap", "/fingr/grasp/command:=/x"]])
def test_replay_refuses_a_topic_the_bag_does_not_hold(ros_domain: int, tmp_path: Path, flag: list[str]) -> None:
    """A misspelt topic is a one-line error with exit code 2 (it would otherwise replay nothing, silently)."""
    bag = tmp_path / "one_topic"
    make_bag(bag, {"/finger/grasp/command": "std_msgs/msg/Float64"}, 5)
    out = subprocess.run([PROSTHESIS, "replay", str(bag), *flag], capture_output=True, text=True, timeout=60)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert "not in the bag" in lines[0] and "/finger/grasp/command" in lines[0], lines[0]


@pytest.mark.graph
def test_replay_loop_plays_the_bag_again_until_sigint(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    from std_msgs.msg import Int32

    bag = tmp_path / "looped"
    n = 20
    make_bag(bag, {EXTRA: "std_msgs/msg/Int32"}, n, rate_hz=100.0)
    got = probe.collect(Int32, EXTRA)
    proc = start("replay", str(bag), "--loop", "--wait-for-subscribers", "30")
    procs.append(proc)

    def passes_started() -> int:
        return 1 + sum(1 for a, b in itertools.pairwise(got) if b < a) if got else 0

    # the third pass has begun: the second one was played to its end
    assert wait_for(lambda: passes_started() >= 3, 60.0, probe.spin), f"received {got}"
    out, err = stop(proc, signal.SIGINT)
    assert proc.returncode == 0, f"SIGINT ends a loop normally: {err}"
    messages, passes = published(out)
    assert passes >= 2 and messages >= 2 * n, out
    wait_for(lambda: len(got) >= messages, 5.0, probe.spin)
    assert got == [i % n for i in range(messages)], "pass after pass, every message, in bag order"


@pytest.mark.graph
def test_replay_start_offset_skips_the_messages_before_it(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    from std_msgs.msg import Int32

    bag = tmp_path / "offset"
    n = 100
    make_bag(bag, {EXTRA: "std_msgs/msg/Int32"}, n, rate_hz=100.0)  # message i at bag time 5 s + i * 10 ms
    got = probe.collect(Int32, EXTRA)
    proc = start("replay", str(bag), "--start-offset", "0.5", "--wait-for-subscribers", "30")
    procs.append(proc)
    out, err = finish(proc, probe)
    assert proc.returncode == 0, err
    assert published(out) == (n - 50, 1), "the 50 messages of the first 0.5 s are skipped"
    assert wait_for(lambda: len(got) >= n - 50, 10.0, probe.spin)
    assert got == list(range(50, n)), "playback starts at the offset"


# -- prosthesis bag repair -----------------------------------------------------------------------------------


@pytest.mark.graph
def test_bag_repair_makes_a_sigkilled_recording_readable(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    from std_msgs.msg import Int32

    bag = tmp_path / "killed"
    proc = start("record", "-o", str(bag), "--topics", EXTRA)  # flushes every 0.5 s (the default)
    procs.append(proc)
    pub = probe.publisher(Int32, EXTRA)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 30.0, probe.spin)
    sent = itertools.count()
    probes = itertools.count()

    def publish_some() -> None:
        for _ in range(5):
            pub.publish(Int32(data=next(sent)))
        probe.spin()

    def flushed_to_disk() -> bool:
        """A copy of what is on disk now repairs into a bag with messages (a flush has happened)."""
        if not bag.exists():
            return False
        copy = tmp_path / f"probe{next(probes)}"
        shutil.copytree(bag, copy)
        try:
            return repair_bag(copy).message_count > 0
        except BagError:
            return False

    assert wait_for(flushed_to_disk, 30.0, publish_some), "the recorder flushes while it records"
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(BagError, match="bag repair"):
        open_bag(bag)

    out = subprocess.run([PROSTHESIS, "bag", "repair", str(bag)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    repaired = re.search(r"repaired mcap bag with (\d+) messages on 1 topics", out.stdout)
    assert repaired, out.stdout
    assert (bag / "metadata.yaml").exists()
    values = [m.data for m in bag_content(bag)[EXTRA]]
    assert len(values) == int(repaired[1]) > 0
    assert values == list(range(len(values))), "what reached disk is a gap-free prefix of what was published"
    assert not bag.with_name("killed.crashed").exists(), "the crashed original is removed"


@pytest.mark.parametrize("kind", ["missing", "file", "empty_dir", "junk_mcap", "junk_db3", "magic_then_junk_mcap"])
def test_bag_repair_of_a_non_bag_is_one_line_and_exit_code_2(tmp_path: Path, kind: str) -> None:
    """Nothing recoverable (even behind a valid MCAP magic): exit 2, and the files are left as they were."""
    path = tmp_path / "not_a_bag"
    junk = b"this is not a bag\n" * 10
    if kind == "magic_then_junk_mcap":
        junk, kind = b"\x89MCAP0\r\n" + junk, "junk_mcap"
    if kind == "file":
        path.write_bytes(junk)
    elif kind != "missing":
        path.mkdir()
        if kind != "empty_dir":
            (path / f"x.{kind.removeprefix('junk_')}").write_bytes(junk)
    before = sorted((p.name, p.read_bytes()) for p in path.iterdir()) if path.is_dir() else None
    out = subprocess.run([PROSTHESIS, "bag", "repair", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out
    err = out.stderr.strip()
    assert len(err.splitlines()) == 1 and err.startswith("prosthesis bag repair: error:"), err
    assert "Traceback" not in out.stderr and str(path) in err, err
    if before is not None:
        assert sorted((p.name, p.read_bytes()) for p in path.iterdir()) == before, "a failed repair changes nothing"
        assert [p.name for p in tmp_path.iterdir()] == ["not_a_bag"], "and leaves no .crashed copy behind"


def test_bag_repair_keeps_the_chunks_before_a_damaged_record(tmp_path: Path) -> None:
    """A byte flipped in the second chunk's schema name (bit rot; MCAP chunks carry no checksum here): repair
    keeps the first chunk and reports what it dropped, instead of a UnicodeDecodeError traceback."""
    from std_msgs.msg import Float64, Int32

    path = tmp_path / "damaged"
    bag = BagWriter(path, flush_interval=3600.0)
    bag.add_topic("/finger/grasp/command", "std_msgs/msg/Float64", make_qos())
    for i in range(10):
        bag.write("/finger/grasp/command", 10**9 + i * 10**6, serialize_message(Float64(data=float(i))))
    bag.flush()  # chunk 1: grasp/command's schema, channel and 10 messages
    bag.add_topic(EXTRA, "std_msgs/msg/Int32", make_qos())
    for i in range(10):
        bag.write(EXTRA, 2 * 10**9 + i * 10**6, serialize_message(Int32(data=i)))
    bag.close()  # chunk 2: EXTRA's schema, channel and messages
    (path / "metadata.yaml").unlink()
    data = bytearray(storage_files(bag.path)[0].read_bytes())
    at = data.find(b"std_msgs/msg/Int32")
    assert at > 0
    data[at] = 0xFF  # not UTF-8
    storage_files(bag.path)[0].write_bytes(bytes(data))
    out = subprocess.run([PROSTHESIS, "bag", "repair", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
    assert len(out.stdout.strip().splitlines()) == 1, out.stdout
    assert "repaired mcap bag with 10 messages on 1 topics" in out.stdout, out.stdout
    assert "undecodable record" in out.stdout, "the summary says why the rest was dropped"
    assert {t: [m.data for m in msgs] for t, msgs in bag_content(path).items()} == {
        "/finger/grasp/command": [float(i) for i in range(10)]}


# -- prosthesis bringup --------------------------------------------------------------------------------------


def _wait_for_sim_time(probe: Probe, seconds: float) -> None:
    """Until /clock reaches ``seconds`` of simulation time (t_0 repeats while the nodes start: not steps)."""
    from rosgraph_msgs.msg import Clock

    latest = [0]

    def on_clock(msg: Any) -> None:
        latest[0] = max(latest[0], msg.clock.sec * 10**9 + msg.clock.nanosec)

    probe.node.create_subscription(Clock, "/clock", on_clock, 10)
    assert wait_for(lambda: latest[0] >= round(seconds * 1e9), 90.0, probe.spin), (
        f"the bring-up steps the simulation (/clock at {latest[0] / 1e9} s)")


@pytest.mark.graph
@pytest.mark.slow
def test_bringup_stops_every_child_on_sigterm(probe: Probe, procs: list[subprocess.Popen[str]]) -> None:
    proc = subprocess.Popen([PROSTHESIS, "bringup"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    procs.append(proc)
    _wait_for_sim_time(probe, 0.1)
    children = child_pids(proc.pid)
    assert len(children) >= 6, "one process per node (5 finger nodes and sim_clock)"
    _, err = stop(proc, signal.SIGTERM)
    assert proc.returncode == 0, f"SIGTERM is a normal stop: {err}"
    assert "Traceback" not in err, err
    assert not (left := survivors(children)), f"no node process outlives the bring-up:\n{left}"


@pytest.mark.graph
@pytest.mark.slow
def test_bringup_record_closes_a_bag_of_every_step_on_sigint(
    probe: Probe, procs: list[subprocess.Popen[str]], tmp_path: Path
) -> None:
    bag = tmp_path / "bringup_bag"
    proc = subprocess.Popen([PROSTHESIS, "bringup", "--record", str(bag)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    procs.append(proc)
    _wait_for_sim_time(probe, 0.2)
    children = child_pids(proc.pid)
    assert len(children) >= 7, "one process per node, the recorder too"
    out, err = stop(proc, signal.SIGINT)
    assert proc.returncode == 0, err
    assert not (left := survivors(children)), f"no node process outlives the bring-up:\n{left}"
    assert f"recording {bag}" in out, out
    assert (bag / "metadata.yaml").exists(), "the recorder closed the bag"
    with open_bag(bag) as reader:
        stamps = [m.timestamp_ns for m in reader.raw_messages(["/finger/joint_states"])]
        counts = {t.name: t.count for t in reader.summary().topics}
    # /clock reached t_200 only once every participant, the recorder too, had finished t_0 ... t_199
    assert len(stamps) >= 200, f"/finger/joint_states: {len(stamps)} messages for at least 200 steps"
    step = 1_000_000
    assert sorted(stamps) == list(range(0, len(stamps) * step, step)), (
        "one joint_states per lockstep step from t_0, none missing (bag time = header stamp)")
    assert counts["/finger/joint_states"] == len(stamps), "metadata.yaml counts every message"


# -- --set: one parser, a typo refused by every command --------------------------------------------------------


SET_COMMANDS = {
    "bringup": [PROSTHESIS, "bringup", "--duration", "0.05"],
    "bringup_realtime": [PROSTHESIS, "bringup", "--mode", "realtime", "--duration", "0.05"],
    "simulate": [PROSTHESIS, "simulate", "--no-progress"],
    "regress": [PROSTHESIS, "regress", str(Path(__file__).parent / "data" / "grasp_hold_release")],
    "golden": [sys.executable, "-m", "prosthesis_stack.regress.golden"],
    "bench": [PROSTHESIS, "bench", "--quick", "--only", "inprocess"],
    "urdf": [PROSTHESIS, "urdf"],
}
TYPOS = {  # the mistyped item -> what the refusal must say: the unknown name, the guess, the valid names
    "node": ("grasp_controler.close_speed=20", ["unknown node 'grasp_controler'", "did you mean grasp_controller",
                                                 "brake, force_sensor, grasp_controller, phalanx_dynamics"]),
    "parameter": ("grasp_controller.close_sped=20", ["grasp_controller has no parameter 'close_sped'",
                                                      "did you mean close_speed", "close_speed, contact_confirm"]),
}


@pytest.mark.graph
@pytest.mark.parametrize("typo", sorted(TYPOS))
@pytest.mark.parametrize("command", sorted(SET_COMMANDS))
def test_a_mistyped_set_exits_2_naming_the_valid_names(ros_domain: int, tmp_path: Path, command: str,
                                                        typo: str) -> None:
    """The console script (or module) itself: exit code 2 before any node starts, the refusal on stderr."""
    item, expected = TYPOS[typo]
    argv = [*SET_COMMANDS[command], "--set", item]
    if command == "golden":
        argv.insert(3, str(tmp_path / "golden"))
    out = subprocess.run(argv, capture_output=True, text=True, timeout=300, cwd=tmp_path, check=False,
                         env=dict(os.environ))
    assert out.returncode == 2, f"{argv}: exit {out.returncode}\n{out.stdout}\n{out.stderr}"
    for text in expected:
        assert text in out.stderr, f"{argv}: the refusal says {text!r}:\n{out.stderr}"
    assert not (tmp_path / "golden").exists() or not any((tmp_path / "golden").iterdir()), "nothing recorded"


def test_bench_runs_on_the_setup_it_is_given(tmp_path: Path) -> None:
    """``prosthesis bench --set``: the sections measure the configuration given (the report names it), and a
    value out of range exits 2 before any section runs."""
    report = tmp_path / "bench.json"
    out = subprocess.run([PROSTHESIS, "bench", "--quick", "--only", "inprocess", "--set",
                          "grasp_controller.close_speed=40", "--json", str(report)], capture_output=True, text=True,
                         timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    figures = json.loads(report.read_text())
    assert figures["machine"]["setup"] == "--set grasp_controller.close_speed=40.0", figures["machine"]
    assert isinstance(figures["inprocess_rtf"], float), figures
    bad = subprocess.run([PROSTHESIS, "bench", "--only", "inprocess", "--set", "grasp_controller.close_speed=-1"],
                         capture_output=True, text=True, timeout=120, check=False)
    assert bad.returncode == 2 and "close_speed = -1.0 rad/s: allowed range" in bad.stderr, bad.stderr


def test_the_valid_spelling_is_parsed_with_the_parameters_type() -> None:
    """The same parser accepts the names it lists (the control of the typo test): a whole number given for a
    float parameter is a float, a ROS parameter of every node (use_sim_time) is known, the recorder's too."""
    from prosthesis_stack.overrides import parse_overrides

    got = parse_overrides(["grasp_controller.close_speed=20", "brake.use_sim_time=true",
                           "bag_recorder.queue_depth=50"])
    assert got == {"grasp_controller": {"close_speed": 20.0}, "brake": {"use_sim_time": True},
                   "bag_recorder": {"queue_depth": 50}}
    assert isinstance(got["grasp_controller"]["close_speed"], float)


@pytest.mark.graph
def test_realtime_bringup_refuses_use_sim_time_true(ros_domain: int) -> None:
    """Realtime nodes run on the wall clock: ``use_sim_time = true`` is refused before anything starts."""
    out = subprocess.run([PROSTHESIS, "bringup", "--mode", "realtime", "--duration", "0.05", "--set",
                          "brake.use_sim_time=true"], capture_output=True, text=True, timeout=120, check=False,
                         env=dict(os.environ))
    assert out.returncode == 2, out.stdout + out.stderr
    assert "/finger/brake: use_sim_time = true in mode realtime" in out.stderr, out.stderr


@pytest.mark.graph
@pytest.mark.parametrize(("flag", "expected"), [
    ("forcesensor=respawn", "unknown node 'forcesensor'; the nodes are bag_recorder, brake, force_sensor"),
    ("force_sensor=restart", "action = restart: must be one of continue, respawn, shutdown"),
])
def test_bringup_refuses_an_on_exit_naming_no_node_or_policy(ros_domain: int, flag: str, expected: str) -> None:
    """``--on-exit NODE=POLICY`` with a mistyped node or policy exits 2 before anything starts, naming them."""
    out = subprocess.run([PROSTHESIS, "bringup", "--duration", "0.05", "--on-exit", flag], capture_output=True,
                         text=True, timeout=120, check=False, env=dict(os.environ))
    assert out.returncode == 2 and expected in out.stderr, out.stdout + out.stderr
