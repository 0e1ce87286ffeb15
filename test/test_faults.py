"""Faults where users meet them: a node's process dies, or stalls, in the running graph (docs/faults.md).

The kill tests drive ``prosthesis bringup`` as a user runs it (a subprocess from another working directory, at
its defaults) and watch it from this process as the ``ros2`` tools would (:mod:`bringup_user`): wall times are
measured from the signal to what the observer hears, simulation times from the stamps on the contract topics.
The lockstep tests (a stalled participant, one leaving without a supervisor, the overloaded stepper) run
:func:`prosthesis_stack.graph_run.run_scenario`, whose scripted commander is itself a lockstep participant, so
two runs compare step by step.
"""

from __future__ import annotations

import dataclasses
import itertools
import re
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from bringup_user import Bringup, Observer, bringup_and_observer
from conftest import failed_runs, survivors
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from prosthesis_base.ros.lockstep.stamps import stamp_to_ns
from prosthesis_base.units import NS_PER_S
from prosthesis_control.grasp import GraspController
from prosthesis_control.interface import initial_grasp_inputs
from prosthesis_sim.models.brake import Brake
from prosthesis_stack.graph import Graph, GraphSpec
from prosthesis_stack.graph_run import GraphRun, run_scenario
from prosthesis_stack.nodes.commander import Commander
from prosthesis_stack.reference import Simulation
from prosthesis_stack.scenarios import Scenario
from prosthesis_stack.supervisor import supervised
from prosthesis_stack.system import SystemConfig

NS = "/finger"
SENSOR, CONTROLLER, STEPPER, BRAKE = (f"{NS}/{n}" for n in ("force_sensor", "grasp_controller",
                                                            "stepper_driver", "brake"))
PROBE_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
STEP = 1e-3
FORCE_TOLERANCE = 0.4  # [N] the controller's force_tolerance: a HOLD is within it of the target
TARGET, SECOND = 20.0, 25.0
BRAKE_PARAMS = SystemConfig.from_files().brake
FULL_TORQUE = Brake(BRAKE_PARAMS, engaged=True).advance(0.5).holding_torque
OLD_PARTICIPANT_TIMEOUT = 20.0  # [s] wall: what used to drop a silent participant (and Fast DDS's default lease)


@dataclass
class Probe:
    """Subscriptions of an external diagnostic tool, spun in a thread of its own (own rclpy context)."""

    context: Context = field(default_factory=Context)
    diagnostics: list[tuple[str, int, str, dict[str, str]]] = field(default_factory=list)
    motor_command: list[tuple[float, float]] = field(default_factory=list)
    driver: list[tuple[float, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("fault_probe", context=self.context)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, PROBE_QOS)
        self.node.create_subscription(JointState, f"{NS}/motor/command", self._on_command, PROBE_QOS)
        self.node.create_subscription(JointState, f"{NS}/motor/driver", self._on_driver, PROBE_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                return

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.diagnostics.append(("/" + s.name, s.level[0] if isinstance(s.level, bytes) else int(s.level),
                                     s.message, {kv.key: kv.value for kv in s.values}))

    def _on_command(self, msg: JointState) -> None:
        self.motor_command.append((stamp_to_ns(msg.header.stamp) / NS_PER_S, float(msg.position[0])))

    def _on_driver(self, msg: JointState) -> None:
        self.driver.append((stamp_to_ns(msg.header.stamp) / NS_PER_S, float(msg.position[2])))

    def status(self, name: str) -> list[tuple[int, str, dict[str, str]]]:
        return [(lvl, m, v) for n, lvl, m, v in list(self.diagnostics) if n == name]

    def close(self) -> None:
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def probe(ros_domain: int) -> Iterator[Probe]:
    p = Probe()
    try:
        yield p
    finally:
        p.close()


class StateLog:
    """The grasp state as the test process sees it, with the commander's sim time at that moment."""

    def __init__(self) -> None:
        self.changes: list[tuple[float, str]] = []

    def update(self, commander: Commander) -> str | None:
        state = commander.watch.state
        if state is not None and (not self.changes or self.changes[-1][1] != state):
            self.changes.append((commander.now_ns / NS_PER_S, state))
        return state

    def first(self, state: str, after: float = 0.0) -> float | None:
        return next((t for t, s in self.changes if s == state and t >= after), None)


def series(commander: Commander, key: str) -> tuple[np.ndarray, np.ndarray]:
    s = commander.watch.series[key]
    order = np.argsort(np.asarray(s.t, dtype=float), kind="stable")
    return np.asarray(s.t, dtype=float)[order], np.asarray(s.values, dtype=float)[order]


def sim_clock_log(log_dir: Path) -> str:
    return (log_dir / "sim_clock.log").read_text(errors="replace")


def last_before(rows: list[tuple[float, float, float]], t: float) -> float:
    """The value of the newest sample stamped no later than ``t``."""
    return max(((s, v) for s, v, _ in rows if s <= t), default=(t, float("nan")))[1]


def logged_at(log: str, *needles: str) -> float | None:
    """The wall stamp [s since the epoch] of the first line of a node's log holding every one of ``needles``."""
    line = next((ln for ln in log.splitlines() if all(n in ln for n in needles)), None)
    stamp = re.search(r"\[(\d+\.\d+)\]", line) if line is not None else None
    return float(stamp.group(1)) if stamp is not None else None


@pytest.mark.graph
def test_force_sensor_killed_while_holding(ros_domain: int, tmp_path: Path) -> None:
    """``prosthesis bringup`` at its defaults, 20 N grasp, SIGKILL of force_sensor while HOLDING: the supervisor
    tells sim_clock within 1.5 s of wall time (docs/faults.md), the controller steps on without the sensor within
    0.5 s of that and FAULTs within 0.5 s more, the brake holds, >= 95 % of the grip is kept; the bring-up goes on
    and exits 1 naming the dead node. The times are the wall stamps of the nodes' own log lines: an observer's
    arrival times add its own queue of seven 1 kHz topics, seconds on a loaded machine."""
    with bringup_and_observer(tmp_path) as (bringup, obs):
        obs.hold(TARGET)
        grip = obs.contact.last()
        killed = bringup.signal("force_sensor", signal.SIGKILL)
        killed_epoch = time.time() - (time.monotonic() - killed)  # the kill on the clock of the nodes' log lines
        assert obs.wait(lambda: obs.first("FAULT", killed) is not None, 60.0), f"no FAULT: {obs.states[-3:]}"
        t_dead = max(t for t, _, _ in obs.measured.rows)  # the dead sensor's last reading
        assert obs.wait(lambda: obs.now >= t_dead + 0.5, 60.0), f"simulation time stopped at {obs.now:.3f} s"
        told = lambda: [v for lvl, _, v, w in obs.status(CONTROLLER) if lvl == 2 and w >= killed]  # noqa: E731
        assert obs.wait(lambda: bool(told()), 60.0), "no FAULT on /diagnostics"
        lost = [(lvl, w) for lvl, m, _, w in obs.status("/sim_clock") if f"lost: {SENSOR}" in m]
        code = bringup.stop()
    assert lost and lost[0][0] == 2, f"the lost participant is an ERROR on /diagnostics: {lost[:1]}"
    controller = bringup.log("finger__grasp_controller")
    learned = logged_at(bringup.log("sim_clock"), "participant /finger/force_sensor exited (its supervisor says)")
    stepped_on = logged_at(controller, "fingertip/wrench: nothing for t =", "its producer is gone")
    faulted = logged_at(controller, "[ERROR]", "FAULT: fault: force data")
    assert learned is not None, "sim_clock heard of the exit from the supervisor"
    assert stepped_on is not None and faulted is not None, controller
    learned, stepped_on, faulted = (t - killed_epoch for t in (learned, stepped_on, faulted))
    assert learned <= 1.5, f"sim_clock learned of the exit {learned:.2f} s after the kill"
    assert stepped_on - learned <= 0.5, f"the controller stepped on {stepped_on - learned:.2f} s after sim_clock knew"
    assert faulted - stepped_on <= 0.5, f"FAULT {faulted - stepped_on:.2f} s after the controller stepped on"
    held = [v for t, v, _ in obs.brake.since(t_dead)]
    assert held and min(held) >= 0.95 * FULL_TORQUE, f"brake let go: {min(held):.3f} of {FULL_TORQUE:.3f} N*m"
    kept = [v for t, v, _ in obs.contact.since(t_dead)]
    assert len(kept) > 100 and min(kept) >= 0.95 * grip, f"grip fell {grip:.2f} -> {min(kept):.2f} N"
    assert code == 1, f"a node died: exit code 1, got {code}"
    assert bringup.said(f"{SENSOR}: exited 1 time(s) (SIGKILL), respawned 0 time(s), down at the end"), bringup.lines
    status = told()[0]
    assert (status["fault"], status["fault_cause_present"], status["fault_latched"]) == (
        "stale_force", "True", "False"), status
    assert float(status["fault_since"]) == pytest.approx(t_dead + 0.05, abs=1.5e-3), (status, t_dead)
    assert status["fault_clear"].startswith("clears by itself once force data is fresh again"), status
    print(f"\nsensor SIGKILL while HOLDING (wall, nodes' logs): sim_clock told {learned:.3f} s, controller on "
          f"{stepped_on:.3f} s, FAULT {faulted:.3f} s after the kill; brake >= {min(held):.3f} N*m "
          f"({min(held) / FULL_TORQUE:.1%} of full); grip {grip:.2f} -> min {min(kept):.2f} N "
          f"({min(kept) / grip:.1%}); sim time {t_dead:.3f} -> {obs.now:.3f} s")


@pytest.mark.graph
def test_controller_killed_while_closing_the_watchdog_engages_the_brake(ros_domain: int, tmp_path: Path) -> None:
    """SIGKILL of grasp_controller while CLOSING (brake released), bring-up at its defaults: no brake/command for
    command_timeout, the brake's watchdog engages it, full torque within command_timeout + engage_time of sim time
    after the controller's last command; simulation goes on."""
    limit = BRAKE_PARAMS.command_timeout + BRAKE_PARAMS.engage_time
    with bringup_and_observer(tmp_path) as (bringup, obs):
        obs.grasp(TARGET)
        # at the brake's release (about 0.1 s into a 0.5 s close): the observer hears the graph a little late
        released = lambda: obs.state == "CLOSING" and obs.brake.last() == 0.0  # noqa: E731
        assert obs.wait(released, 240.0), f"never CLOSING with the brake released: {obs.states}"
        killed = bringup.signal("grasp_controller", signal.SIGKILL)
        heard_at_kill = obs.now
        assert obs.wait(lambda: bool(obs.motor_command.rows) and obs.now >= obs.motor_command.rows[-1][0] + 0.5,
                        60.0), f"simulation time stopped at {obs.now:.3f} s"
        code = bringup.stop()
    t_last = max(t for t, _, _ in obs.motor_command.rows)  # the dead controller's last command
    brake = sorted((t, v) for t, v, _ in obs.brake.rows)
    assert last_before(obs.brake.rows, t_last) == 0.0, "the brake was not released when the controller died"
    rising = next(t for t, v in brake if t > t_last and v > 0.0)
    engaged = next(t for t, v in brake if t > t_last and v >= 0.95 * FULL_TORQUE)
    assert rising - t_last >= BRAKE_PARAMS.command_timeout - STEP, f"engaged {rising - t_last:.4f} s: too early"
    assert engaged - t_last <= limit + 2 * STEP, (
        f"95 % of full torque {engaged - t_last:.4f} s after the last command: later than command_timeout "
        f"{BRAKE_PARAMS.command_timeout} s + engage_time {BRAKE_PARAMS.engage_time} s")
    assert min(v for t, v in brake if t >= engaged) >= 0.95 * FULL_TORQUE, "the brake let go again"
    assert any(v.get("watchdog_tripped") == "True" and lvl == 1 for lvl, _, v, _ in obs.status(BRAKE))
    assert code == 1 and bringup.said(f"{CONTROLLER}: exited 1 time(s) (SIGKILL)"), bringup.lines
    print(f"\ncontroller SIGKILL while CLOSING (heard t={heard_at_kill:.3f} s at the kill, wall {killed:.1f}): last "
          f"command t={t_last:.3f} s, brake "
          f"torque rises after {(rising - t_last) * 1e3:.0f} ms, 95 % of {FULL_TORQUE:.3f} N*m after "
          f"{(engaged - t_last) * 1e3:.1f} ms (limit {limit * 1e3:.0f} ms) of sim time")


@dataclass
class Regrasp:
    """What a user saw after a respawned force_sensor: the wall time from the sensor's first reading to HOLDING
    (None: no HOLD within :data:`REGRASP_WALL`), the grip then, the states, the controller's fault messages and how
    often the brake's watchdog engaged it for want of brake/command since the kill."""

    held_after: float | None
    grip: float
    states: list[str]
    faults: list[str]
    brake_trips: int = 0


class StampObserver(Observer):
    """An observer whose time is the newest stamp it heard, /clock or the sensor's (realtime has no /clock)."""

    @property
    def now(self) -> float:
        stamps = [rows.rows[-1][0] for rows in (self.clock, self.measured) if rows.rows]
        return max(stamps, default=0.0)


@contextmanager
def observed_bringup(cwd: Path, *args: str) -> Iterator[tuple[Bringup, Observer]]:
    observer = StampObserver()
    bringup = Bringup(cwd, *args)
    try:
        yield bringup, observer
    finally:
        bringup.stop()
        observer.close()


REGRASP_WALL = 10.0  # [s] wall, from the respawned sensor's first reading to HOLDING (docs/faults.md)
RESEND_PERIOD = 2.0  # [s] wall between a user's repeated commands


def regrasp_after_sensor_respawn(tmp_path: Path, mode: str, resend: bool) -> Regrasp:
    """``prosthesis bringup --respawn`` at its defaults: SIGKILL force_sensor while HOLDING 20 N; as soon as the new
    process exists, release and grasp 25 N at once (and, with ``resend``, repeat the 25 N every 2 s as a user
    would); wait for HOLDING after the new sensor's first reading."""
    with observed_bringup(tmp_path, "--respawn", "--mode", mode) as (bringup, obs):
        obs.hold(TARGET)
        old = bringup.pid("force_sensor")
        trips = obs.brake_trips()
        killed = bringup.signal("force_sensor", signal.SIGKILL)
        assert obs.wait(lambda: bringup.pid("force_sensor") not in (None, old), 60.0), bringup.lines
        spawned = time.monotonic()
        obs.command.publish(Float64(data=0.0))  # two commands, as a user types them: the release is under way
        released = lambda: any(s in ("RELEASING", "OPEN") for _, s, w in obs.states if w >= spawned)  # noqa: E731
        assert obs.wait(released, 60.0), f"the release never came: {obs.states[-3:]}"
        obs.command.publish(Float64(data=SECOND))
        reading = lambda: next((w for _, _, w in obs.measured.since(0.0) if w >= spawned), None)  # noqa: E731
        assert obs.wait(lambda: reading() is not None, 120.0), "the respawned sensor never published"
        back = reading()
        assert back is not None
        holding = lambda: obs.state == "HOLDING" and obs.first("HOLDING", back) is not None  # noqa: E731
        sent = spawned
        while not holding() and time.monotonic() < back + REGRASP_WALL:
            if resend and time.monotonic() >= sent + RESEND_PERIOD:
                obs.command.publish(Float64(data=SECOND))
                sent = time.monotonic()
            obs.wait(holding, min(0.1, max(0.0, back + REGRASP_WALL - time.monotonic())))
        held = obs.first("HOLDING", back)
        if held is not None:  # the grip once the brake holds and the motor is off: 0.2 s of sim into HOLDING
            obs.wait(lambda: obs.now >= held[0] + 0.2, 60.0)
        grip = obs.contact.last()
        trips = obs.brake_trips() - trips
        code = bringup.stop()
    assert code == 1 and bringup.said(f"{SENSOR}: exited 1 time(s) (SIGKILL), respawned 1 time(s)"), bringup.lines
    faults = sorted({m for lvl, m, _, w in obs.status(CONTROLLER) if lvl == 2 and w >= killed})
    return Regrasp(None if held is None else held[2] - back, float(grip), [s for _, s, w in obs.states
                                                                           if w >= killed], faults, trips)


@pytest.mark.graph
@pytest.mark.parametrize("resend", [True, False], ids=["resent", "once"])
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_grasp_commanded_as_a_respawned_sensor_comes_back_holds(mode: str, resend: bool, ros_domain: int,
                                                                  tmp_path: Path) -> None:
    """Release and grasp the moment the respawned force_sensor exists: the grasp waits for fresh force data (it
    used to CLOSE on the stale data, FAULT at once and stay there until commanded again), then closes and HOLDs
    within 10 s of wall time of the sensor's first reading, whether the user re-sends or not. The grip is asserted
    within force_tolerance: where the grasp starts from (the braked finger, or one the release has begun to open)
    depends on when, in wall time, the sensor is back."""
    run = regrasp_after_sensor_respawn(tmp_path, mode, resend)
    assert run.held_after is not None, f"no HOLD {REGRASP_WALL} s after the sensor was back: {run}"
    assert run.states[-2:] == ["SQUEEZING", "HOLDING"], run.states
    assert abs(run.grip - SECOND) <= FORCE_TOLERANCE, run
    print(f"\n{mode} respawned sensor, release + grasp at once{', re-sent every 2 s' if resend else ''}: HOLDING "
          f"{run.held_after:.2f} s (wall) after its first reading, at {run.grip:.2f} N; states {run.states}; "
          f"faults {run.faults}")


@pytest.mark.stress
@pytest.mark.graph
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_stress_a_single_grasp_after_a_sensor_respawn_holds(mode: str, cpu_hogs: None, ros_domain: int,
                                                            tmp_path: Path) -> None:
    """The user's run beside two CPU hogs, 5 times, the grasp sent once. Lockstep: before the grasp waited for
    fresh force data, it FAULTed on the stale data ("force data ... old > sensor_timeout while CLOSING") and
    stayed in FAULT. Realtime: a starved sensor FAULTs the closing finger for a moment; before FAULT stopped the
    rotor before clamping it, the brake clamped it at 70 rad/s, steps were lost and the FAULT latched."""
    runs = []
    for k in range(5):
        (tmp_path / str(k)).mkdir()
        runs.append(regrasp_after_sensor_respawn(tmp_path / str(k), mode, resend=False))
        print(f"\nrun {k}: {runs[-1]}", flush=True)
    failed = [r for r in runs if r.held_after is None]
    print(f"\n{len(failed)} of {len(runs)} runs did not HOLD; " + "; ".join(
        f"{r.held_after} s {r.grip:.2f} N {r.states}" for r in runs))
    assert not failed, failed


REALTIME_GRASP_RUNS = 5


def realtime_grasp_at_defaults(tmp_path: Path) -> str:
    """A realtime bring-up at its defaults grasps 20 N as soon as its controller listens (the stepper may still
    wait in its start-up gate for its load and brake): '' when it HOLDs with no FAULT and
    no watchdog trip during the grasp, else what went wrong (states, the controller's faults, the brake's trips,
    the longest steps of the controller and the brake)."""
    with observed_bringup(tmp_path, "--mode", "realtime") as (bringup, obs):
        before = obs.brake_trips()  # the brake held anyway before the grasp: a trip then changed nothing
        obs.grasp(TARGET)
        obs.wait(lambda: obs.state in ("HOLDING", "FAULT"), 240.0)
        settled = time.monotonic()  # a brake report made after the grasp settled counts every trip before
        reported = lambda: all(any(w > settled + 0.1 for *_, w in obs.status(n)) for n in (BRAKE, CONTROLLER))  # noqa: E731
        assert obs.wait(reported, 30.0), f"no brake and controller reports after the grasp: {obs.states}"
        trips = obs.brake_trips() - before
        faults = sorted({f"{m} {v.get('fault_clear', '')}" for lvl, m, v, _ in obs.status(CONTROLLER) if lvl == 2})
        states = [s for _, s, _ in obs.states]
        bringup.stop()
    if states[-1:] == ["HOLDING"] and "FAULT" not in states and not trips:
        return ""
    steps = {name: longest_gap(rows.rows) for name, rows in (("controller", obs.motor_command), ("brake", obs.brake))}
    return f"states {states}, watchdog trips {trips}, faults {faults}, longest steps [s] {steps}"


def longest_gap(rows: list[tuple[float, Any, float]]) -> float:
    """The longest interval between consecutive stamps of a node's output (its longest step)."""
    stamps = sorted(t for t, _, _ in rows)
    return round(max((b - a for a, b in itertools.pairwise(stamps)), default=0.0), 4)


@pytest.mark.stress
@pytest.mark.graph
@pytest.mark.timeout(1800)
def test_stress_a_realtime_grasp_at_defaults_never_trips_the_brake_watchdog(cpu_hogs: None, ros_domain: int,
                                                                            tmp_path: Path) -> None:
    """A realtime bring-up at its defaults beside two CPU hogs grasps 20 N, 5 times: each HOLDs, with no FAULT and
    no trip of the brake's watchdog (a controller that is alive keeps feeding it, however late the brake steps)."""
    outcomes = []
    for k in range(REALTIME_GRASP_RUNS):
        (tmp_path / str(k)).mkdir()
        outcomes.append(realtime_grasp_at_defaults(tmp_path / str(k)))
        print(f"\nrun {k}: {outcomes[-1] or 'held'}", flush=True)
    failed = [o for o in outcomes if o]
    assert not failed, f"{len(failed)} of {REALTIME_GRASP_RUNS} runs failed: {failed}"


@pytest.mark.graph
def test_respawned_controller_is_back_and_a_new_grasp_completes(ros_domain: int, tmp_path: Path) -> None:
    """``prosthesis bringup --respawn``: the controller SIGKILLed while HOLDING is started again with its
    parameters, rejoins the lockstep, and a new 25 N command completes (HOLDING at 25 N). The command is repeated
    until the grasp settles, as a user would (the first may reach a controller not yet matched): a respawned
    controller starts as at power-up, OPEN, so it opens the finger (lets go of what it held) before the new
    grasp."""
    node = "grasp_controller"
    fqn = f"{NS}/{node}"
    with bringup_and_observer(tmp_path, "--respawn") as (bringup, obs):
        obs.hold(TARGET)
        killed = bringup.signal(node, signal.SIGKILL)
        assert obs.wait(lambda: bringup.said(f"{fqn} respawned"), 60.0), bringup.lines
        back = lambda: f"participant {fqn} is back" in bringup.log("sim_clock")  # noqa: E731
        assert obs.wait(back, 120.0), "the respawned node never rejoined the lockstep"
        rejoined = time.monotonic()
        settled = lambda: (obs.state == "HOLDING" and obs.first("HOLDING", rejoined) is not None  # noqa: E731
                           and abs(obs.contact.last() - SECOND) <= 0.05 * SECOND)
        deadline = time.monotonic() + 240.0
        while not settled() and time.monotonic() < deadline:  # repeated until the (new) controller hears it
            obs.command.publish(Float64(data=SECOND))
            obs.wait(lambda: obs.first("SQUEEZING", rejoined) is not None or obs.first("CLOSING", rejoined)
                     is not None, 1.0)
            obs.wait(settled, 30.0)
        grip = obs.contact.last()
        code = bringup.stop()
    faults = sorted({m for lvl, m, _, w in obs.status(CONTROLLER) if lvl == 2 and w >= rejoined})
    said = list(dict.fromkeys(m for _, m, _, w in obs.status(CONTROLLER) if w >= killed))[:40]
    driver = [v.get("lost_steps") for _, _, v, w in obs.status(STEPPER) if w >= killed][-1:]
    clock_log = bringup.log("sim_clock")[-3000:]
    assert settled(), (f"no new grasp after the respawn: {obs.states[-6:]}, contact {grip:.2f} N at sim time "
                       f"{obs.now:.3f} s; faults {faults}; the driver's lost steps {driver}; what the controller "
                       f"said since the kill: {said}\n{clock_log}")
    assert code == 1 and bringup.said(f"{fqn}: exited 1 time(s) (SIGKILL), respawned 1 time(s), running at the end")
    print(f"\n--respawn {node}: back in the lockstep {rejoined - killed:.1f} s (wall) after the kill, new grasp "
          f"HOLDING at {grip:.2f} N of {SECOND} N; states {[s for _, s, _ in obs.states[-5:]]}, faults {faults}")


@pytest.mark.stress
@pytest.mark.graph
@pytest.mark.timeout(2400)
def test_stress_a_respawned_controller_grasps_again(cpu_hogs: None, ros_domain: int, tmp_path: Path) -> None:
    """The respawned-controller run 6 times beside two CPU hogs: once in a CI run the new grasp squeezed to 72 N
    and FAULTed, for good."""
    failed = failed_runs(6, tmp_path, lambda folder: test_respawned_controller_is_back_and_a_new_grasp_completes(
        ros_domain, folder))
    assert not failed, failed


@pytest.mark.graph
def test_on_exit_shutdown_stops_everything_with_exit_code_1(ros_domain: int, tmp_path: Path) -> None:
    """``--on-exit shutdown`` (scripted runs): one node dying stops every process; the exit code is 1 and the
    summary names the node and its signal."""
    bringup = Bringup(tmp_path, "--on-exit", "shutdown")
    observer = Observer()
    try:
        assert observer.wait(lambda: observer.now > 0.05, 180.0), "the clock never ran"
        children = [bringup.pid(n) for n in ("stepper_driver", "phalanx_dynamics", "force_sensor", "sim_clock")]
        bringup.signal("brake", signal.SIGKILL)
        assert observer.wait(lambda: bringup.proc.poll() is not None, 60.0), "the bring-up kept running"
    finally:
        code = bringup.stop()
        observer.close()
    assert code == 1, code
    assert bringup.said(f"{BRAKE} exited (SIGKILL); policy shutdown: stopping every node"), bringup.lines
    assert bringup.said(f"{BRAKE}: exited 1 time(s) (SIGKILL)"), bringup.lines
    left = survivors([pid for pid in children if pid is not None])
    assert not left, f"a node outlived the bring-up:\n{left}"


def observed(run: GraphRun) -> dict[str, dict[float, object]]:
    """Every watched topic's value by stamp (the watcher may miss samples; what it has is compared)."""
    watch = run.commanders[NS].watch
    assert watch is not None
    return {key: dict(zip(s.t, s.values, strict=True)) for key, s in watch.series.items()}


@pytest.mark.graph
def test_a_stalled_participant_is_waited_for_and_the_run_stays_bit_identical(tmp_path: Path,
                                                                             ros_domain: int) -> None:
    """SIGSTOP phalanx_dynamics for longer than the old participant_timeout (20 s) and input_timeout (10 s) while
    closing, then SIGCONT: nobody is dropped, nothing goes stale, and every sample is bit-identical to an
    undisturbed run (supervised graph at default timeouts)."""
    scenario = Scenario(duration=1.0, commands=((0.05, TARGET),))
    spec = supervised(GraphSpec(log_dir=str(tmp_path / "logs")))
    undisturbed = observed(run_scenario(spec, scenario, deadline=600.0))
    marks: dict[str, float] = {}

    def during(graph: Graph, commanders: dict[str, Commander]) -> None:
        now = commanders[NS].now_ns / NS_PER_S
        process = graph.processes[f"{NS}/phalanx_dynamics"]
        if "stop" not in marks and now >= 0.3:
            process.send_signal(signal.SIGSTOP)
            marks["stop"], marks["stop_wall"] = now, time.monotonic()
        elif "cont" not in marks and "stop" in marks and time.monotonic() - marks["stop_wall"] > 1.05 * (
                OLD_PARTICIPANT_TIMEOUT):
            marks["clock_during_stop"] = commanders[NS].now_ns / NS_PER_S - marks["stop"]
            process.send_signal(signal.SIGCONT)
            marks["cont"] = time.monotonic() - marks["stop_wall"]

    stalled_spec = supervised(GraphSpec(log_dir=str(tmp_path / "stalled_logs")))
    stalled = observed(run_scenario(stalled_spec, scenario, during=during, deadline=600.0))
    assert "cont" in marks, f"the stall was not injected: {marks}"
    assert marks["clock_during_stop"] <= 0.01, "the clock stepped on without the stopped participant"
    common = {k: sorted(undisturbed[k].keys() & stalled[k].keys()) for k in undisturbed}
    assert all(len(c) > 100 for c in common.values()), {k: len(c) for k, c in common.items()}
    differ = {k: t for k, c in common.items() for t in c if undisturbed[k][t] != stalled[k][t]}
    assert not differ, f"the stalled run departs from the undisturbed one: {sorted(differ.items())[:3]}"
    log = (tmp_path / "stalled_logs" / "sim_clock.log").read_text()
    assert "continuing without it" not in log, "a slow participant was dropped"
    print(f"\nSIGSTOP phalanx_dynamics {marks['cont']:.1f} s at t={marks['stop']:.3f} s: no drop, "
          f"{sum(len(c) for c in common.values())} samples compared, all bit-identical")


@pytest.mark.graph
def test_a_participant_leaving_without_a_supervisor_is_seen_in_the_dds_graph(probe: Probe, tmp_path: Path) -> None:
    """No supervisor (run_scenario): force_sensor ends cleanly (SIGTERM) while HOLDING; sim_clock sees it leave
    the DDS graph within 1 s of wall time and steps on, the controller FAULTs on the stale force with the brake on
    and the grip kept; restarted, the sensor rejoins and a new command recovers the grasp at 25 N."""
    log_dir = tmp_path / "logs"
    states = StateLog()
    marks: dict[str, float] = {}

    def during(graph: Graph, commanders: dict[str, Commander]) -> None:
        c = commanders[NS]
        now = c.now_ns / NS_PER_S
        state = states.update(c)
        if "kill" not in marks and state == "HOLDING":
            marks.setdefault("holding", now)
            if now >= marks["holding"] + 0.1:
                graph.kill(SENSOR, signal.SIGTERM)
                marks["kill"], marks["kill_wall"] = now, time.monotonic()
        if "kill" in marks and "seen" not in marks and any(
                lvl == 2 and SENSOR in m for lvl, m, _ in probe.status("/sim_clock")):
            marks["seen"] = time.monotonic() - marks["kill_wall"]
        if "kill" in marks and "restart" not in marks and state == "FAULT" and now >= marks["kill"] + 0.15:
            graph.restart(SENSOR)
            marks["restart"] = now

    scenario = Scenario(duration=2.6, commands=((0.05, TARGET), (1.5, SECOND)))
    run = run_scenario(GraphSpec(log_dir=str(log_dir)), scenario, during=during, deadline=600.0)
    c = run.commanders[NS]
    assert {"kill", "restart"} <= marks.keys(), f"fault not injected: {marks}, states {states.changes}"
    log = sim_clock_log(log_dir)
    assert f"participant {SENSOR} left the DDS graph" in log
    assert marks.get("seen", 99.0) <= 1.0, f"sim_clock reported it gone {marks.get('seen')} s after it left"
    assert f"participant {SENSOR} is back" in log
    t_meas, _ = series(c, "measured_force")
    t_dead = float(t_meas[t_meas <= marks["kill"] + 0.05].max())
    t_fault = states.first("FAULT", after=marks["kill"] - 0.01)
    assert t_fault is not None and 0.0 < t_fault - t_dead <= 0.050 + 0.012, (t_fault, t_dead)
    t_brake, brake = series(c, "brake_torque")
    held = brake[(t_brake >= t_dead) & (t_brake <= marks["restart"])]
    assert held.size and held.min() >= 0.95 * FULL_TORQUE, "brake not holding while the sensor is gone"
    t_contact, contact = series(c, "contact_force")
    after = contact[(t_contact >= t_dead) & (t_contact <= marks["restart"])]
    assert after.size > 50 and after.min() >= 0.95 * TARGET, f"grip fell to {after.min():.2f} N"
    late = contact[t_contact >= scenario.duration - 0.1]
    assert states.changes[-1][1] == "HOLDING" and abs(late.mean() - SECOND) <= 1.0, (states.changes, late.mean())
    print(f"\nsensor SIGTERM, no supervisor: sim_clock saw it leave the DDS graph {marks['seen']:.3f} s "
          f"after; FAULT {(t_fault - t_dead) * 1e3:.0f} ms (sim) after its last sample; recovered to "
          f"{late.mean():.2f} N")


@pytest.mark.graph
def test_overloaded_stepper_lost_steps_fault(probe: Probe, tmp_path: Path) -> None:
    """A 60 N target on a driver with a lowered current limit overloads the motor: the driver loses steps and
    reports them (stall on /diagnostics), the controller FAULTs and stops advancing the motor target."""
    spec = GraphSpec(log_dir=str(tmp_path / "logs"), overrides={"stepper_driver": {"current_limit": 0.8}})
    states = StateLog()

    def during(graph: Graph, commanders: dict[str, Commander]) -> None:
        states.update(commanders[NS])

    duration = 1.3
    run = run_scenario(spec, Scenario(duration=duration, commands=((0.05, 60.0),)), during=during, deadline=90.0)
    assert states.changes and states.changes[-1][1] == "FAULT", states.changes
    lost = [(t, n) for t, n in sorted(probe.driver) if n > 0]
    assert lost, "driver never reported lost steps"
    t_lost = lost[0][0]
    cmd = sorted(probe.motor_command)
    before = max(p for t, p in cmd if t <= t_lost + 2 * STEP)
    after = [p for t, p in cmd if t >= t_lost + 3 * STEP]
    assert after and max(after) <= before + 1e-9, "controller kept squeezing after the motor lost steps"
    assert max(after) - min(after) <= 1e-9, "motor target still moving in FAULT"
    stepper = probe.status(STEPPER)
    assert any(lvl == 1 and v["stall"] == "True" and int(v["lost_steps"]) > 0 for lvl, _, v in stepper), stepper[-1:]
    ctrl = probe.status(CONTROLLER)
    assert any(lvl == 2 and v["state"] == "FAULT" and int(v["lost_step_faults"]) >= 1 for lvl, _, v in ctrl), \
        ctrl[-1:]
    _, contact = series(run.commanders[NS], "contact_force")
    print(f"\noverload: first lost step t={t_lost:.3f} s, motor target frozen at {before:.3f} rad, "
          f"peak contact {contact.max():.1f} N of 60 N; wall {run.wall_time:.1f} s; states {states.changes}")




def test_a_controller_restarted_on_a_held_finger_unlocks_without_slipping_and_grasps_again() -> None:
    """In-process: a fresh GraspController (what a respawn starts) on a finger held at 20 N. Power-up assumes the
    rotor at open_angle; before, it drove there against the still-engaged brake, the motor slipped 48 steps and the
    next grasp ran away to 97 N (overforce FAULT). Now it holds the rotor until the brake is free: no lost step,
    and the next 25 N grasp HOLDs at 25 N."""
    sim = Simulation(SystemConfig.from_files(), coupling="jacobi")
    for k in range(1500):
        if k == 50:
            sim.set_target(TARGET)
        held = sim.step()
    assert held.command.state.value == "HOLDING"
    sim.controller = GraspController(sim.cfg.grasp)
    sim.signals = dataclasses.replace(sim.signals, command=sim.controller.step(initial_grasp_inputs(
        held.stamp_ns / NS_PER_S)))
    states = []
    for k in range(3000):
        if k == 2000:
            sim.set_target(SECOND)
        s = sim.step()
        states.append(s.command.state.value)
        assert s.motor.lost_steps == held.motor.lost_steps, f"the motor slipped at step {k} ({states[-1]})"
    assert states[-1] == "HOLDING" and abs(s.finger.normal_force - SECOND) <= 0.02 * SECOND, (
        f"{sorted(set(states))}, {s.finger.normal_force:.2f} N")
