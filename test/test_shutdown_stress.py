"""A terminal's Ctrl-C of a lockstep plant whose own controller has run (as test_ros2cli's
TestLockstepParticipantLaunch), beside two CPU hogs, many times: every node ends its shutdown and exits 0 (a node
whose shutdown hangs prints every thread's stack and exits 1 after runtime.SHUTDOWN_TIMEOUT_S)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import alive, child_pids, failed_runs, stop_process, survivors, wait_for

from prosthesis_base.ros.runtime import SHUTDOWN_TIMEOUT_S

pytestmark = [pytest.mark.graph, pytest.mark.stress]

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
BROKEN = ("Traceback", "terminate called", "Fatal Python error", "Timeout (", "KeyboardInterrupt")
RUNS = 10


def waits_for_the_participant(logs: Path) -> bool:
    clock = logs / "sim_clock.log"
    return clock.exists() and "waiting for /lockstep/done" in clock.read_text()


def ctrl_c_after_a_grasp(run_dir: Path) -> str:
    """One run: '' when every process ended cleanly, else what went wrong (exit codes, logs, survivors' stacks).
    The grasp only brings the graph to where the flake showed: its own result is printed, not judged here."""
    logs = run_dir / "logs"
    proc = subprocess.Popen([str(BIN / "prosthesis"), "bringup", "--no-controller", "--participant", "/my_controller",
                             "--log-dir", str(logs)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        assert wait_for(lambda: waits_for_the_participant(logs), 240.0), "sim_clock waits for /my_controller"
        grasp = subprocess.run([sys.executable, str(ROOT / "examples" / "own_controller.py"), "--hold", "0.2"],
                               capture_output=True, text=True, timeout=600)
        print(f"\nown_controller exit {grasp.returncode}: {grasp.stdout.strip().splitlines()[-1:]}", flush=True)
        children = child_pids(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        # the stacks of a node still shutting down as its deadline nears: where it hangs, if it does
        wait_for(lambda: not any(alive(pid) for pid in children), SHUTDOWN_TIMEOUT_S - 2.0)
        left = survivors(children)
        out = proc.communicate(timeout=120)[0].decode(errors="replace")
    finally:
        stop_process(proc)
    broken = {p.name: p.read_text(errors="replace") for p in logs.iterdir()}
    broken = {name: text for name, text in broken.items() if any(b in text for b in BROKEN)}
    if proc.returncode == 0 and not broken and not left:
        return ""
    return f"bringup exit {proc.returncode}\n{out[-3000:]}\n{broken}\n{left}"


@pytest.mark.timeout(3600)
def test_stress_ctrl_c_of_a_lockstep_plant_ends_every_node_cleanly(cpu_hogs: None, ros_domain: int,
                                                                   tmp_path: Path) -> None:
    failures = []
    for k in range(RUNS):
        (tmp_path / str(k)).mkdir()
        problem = ctrl_c_after_a_grasp(tmp_path / str(k))
        print(f"\nrun {k}: {'FAILED' if problem else 'ok'}", flush=True)
        if problem:
            failures.append((k, problem))
    print(f"\n{len(failures)} of {RUNS} Ctrl-C runs did not end cleanly")
    assert not failures, failures



def every_node_ends_cleanly(run_dir: Path) -> None:
    """test_install's start of every node executable at once, each answering a parameter call, then one Ctrl-C
    for all: each exits 0 with no traceback (a teardown that hangs ends with the shutdown watchdog's stacks and
    exit code 1)."""
    from test_install import every_node_answers_and_ends_cleanly, popen

    env = dict(os.environ)
    every_node_answers_and_ends_cleanly(lambda name, args, log: popen([str(BIN / name), *args], log, env, run_dir),
                                        run_dir)


@pytest.mark.timeout(3600)
def test_stress_every_node_started_at_once_ends_cleanly_on_one_ctrl_c(cpu_hogs: None, ros_domain: int,
                                                                      tmp_path: Path) -> None:
    """The CI failure of test_install.py, RUNS times: sim_clock hung in rclpy's destroy_node after the Ctrl-C."""
    failed = failed_runs(RUNS, tmp_path, every_node_ends_cleanly)
    assert not failed, failed
