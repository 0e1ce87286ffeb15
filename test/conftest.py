"""Shared test fixtures: a ROS domain of each test's own, on loopback, and condition waits with deadlines."""

from __future__ import annotations

import contextlib
import gc
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from prosthesis_base import domains
from prosthesis_base.ros.discovery import use_stack_profile

pytest_plugins = ["colcon_ws"]  # the ros2 command and the colcon install, once per session

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # nothing a test starts leaves this machine
use_stack_profile()  # the tests' own participants (probes, commanders) announce as the stack's processes do
# Every process a test starts inherits this mark (through bring-ups and launch files too), so whatever outlives its
# test can be found and stopped, orphans included.
SESSION_MARK = "PROSTHESIS_TEST_SESSION"
os.environ[SESSION_MARK] = str(os.getpid())
# A shell starts a background job (`make test &`) with SIGINT ignored, and every child inherits that: `ros2 launch`
# would then not hear the Ctrl-C a test sends it. The tests' children get the default SIGINT of a terminal.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _environment(pid: int) -> dict[str, str]:
    try:
        raw = Path(f"/proc/{pid}/environ").read_bytes()
    except OSError:  # gone, or not ours to read
        return {}
    return dict(item.split("=", 1) for item in raw.decode(errors="replace").split("\0") if "=" in item)


def leftover_processes(domain: int | None = None) -> list[int]:
    """Processes this session started (on ``domain``, if given) that are still running."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        env = _environment(int(entry.name))
        if env.get(SESSION_MARK) != os.environ[SESSION_MARK]:
            continue
        if (domain is None or env.get("ROS_DOMAIN_ID") == str(domain)) and alive(int(entry.name)):
            found.append(int(entry.name))
    return found


def kill_leftovers(domain: int | None = None) -> list[str]:
    """SIGKILL what :func:`leftover_processes` finds; what each was doing (:func:`describe`) before it was killed."""
    killed = []
    for pid in leftover_processes(domain):
        try:
            what = describe(pid)
            os.kill(pid, signal.SIGKILL)
        except (OSError, ProcessLookupError):
            continue
        killed.append(what)
    return killed


def stacks(pid: int) -> str:
    """Every thread's stack of a live process, Python frames and native ones (py-spy, a test extra)."""
    spy = shutil.which("py-spy") or str(Path(sys.executable).parent / "py-spy")
    try:
        dump = subprocess.run([spy, "dump", "--native", "--pid", str(pid)], capture_output=True,
                              text=True, timeout=60, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"(no stacks: {exc})"
    return dump.stdout + dump.stderr


def describe(pid: int) -> str:
    """A process for a failure message: command line, state, parent, its signals (was SIGTERM, bit 0x4000, left
    pending, blocked or caught?), where each thread sleeps, and every thread's stack."""
    status = dict(line.split(":\t", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines()
                  if ":\t" in line)
    command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    lines = [f"{pid} state={status.get('State')} ppid={status.get('PPid')} {command}",
             "  " + " ".join(f"{key}={status.get(key)}" for key in ("SigPnd", "ShdPnd", "SigBlk", "SigIgn", "SigCgt"))]
    for task in sorted(Path(f"/proc/{pid}/task").iterdir()):
        with contextlib.suppress(OSError):
            lines.append(f"  thread {task.name} {(task / 'comm').read_text().strip()} {(task / 'wchan').read_text()}")
    return "\n".join([*lines, stacks(pid)])


def survivors(pids: list[int]) -> str:
    """:func:`describe` of each of ``pids`` still alive ('' when none is): to tell a hung shutdown from a lost
    signal."""
    return "\n".join(describe(pid) for pid in pids if alive(pid))


def release_ros_entities() -> None:
    """Collect the nodes a test left behind: a shut-down rclpy context keeps its nodes' DDS endpoints alive
    (matched by the next test on the same domain, and loading this process) until their handles are freed."""
    gc.collect()


@contextmanager
def claimed_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """A ROS_DOMAIN_ID no other test or bench run (in any process) is using; set in os.environ while it lasts
    (the file-locked allocator of :mod:`prosthesis_base.domains`)."""
    try:
        with domains.claimed_domain() as domain:
            monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
            monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            try:
                yield domain
            finally:
                release_ros_entities()
                killed = kill_leftovers(domain)
                if killed:
                    warnings.warn(f"processes outlived their test on ROS domain {domain}, killed: {killed}",
                                  stacklevel=1)
    except domains.NoFreeDomainError as exc:
        pytest.fail(str(exc))


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """A ROS domain of this test's own (see :func:`claimed_domain`)."""
    with claimed_domain(monkeypatch) as domain:
        yield domain


@pytest.fixture(scope="module")
def module_ros_domain() -> Iterator[int]:
    """A ROS domain shared by the tests of one module (for module-scoped graph runs)."""
    with pytest.MonkeyPatch.context() as mp, claimed_domain(mp) as domain:
        yield domain


@pytest.fixture
def context(ros_domain: int) -> Iterator[Any]:
    """An rclpy context of the test's own, on the test's own ROS domain."""
    import rclpy
    from rclpy.context import Context
    from rclpy.utilities import try_shutdown

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        try_shutdown(context=ctx)
        release_ros_entities()


def wait_for(condition: Callable[[], bool], timeout: float, poll: Callable[[], None] | None = None) -> bool:
    """Poll ``condition`` until it holds or ``timeout`` seconds pass; ``poll`` spins an executor meanwhile."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        if poll is not None:
            poll()
        else:
            time.sleep(0.01)  # polling interval of a deadline wait, not a fixed delay
    return condition()


def child_pids(pid: int) -> list[int]:
    """The direct children of process ``pid``."""
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True, check=False)
    return [int(x) for x in out.stdout.split()]


def alive(pid: int) -> bool:
    """Process ``pid`` exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    return stat.exists() and stat.read_text().split()[2] != "Z"


def stop_process(proc: subprocess.Popen[Any], timeout: float = 10.0) -> None:
    """SIGTERM a process the test started; SIGKILL it if it has not exited within ``timeout`` seconds."""
    proc.terminate()
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


ROS_FIXTURES = frozenset({"ros_domain", "module_ros_domain", "context"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under ``pytest -n 2 --dist loadgroup`` (``make test``) every graph test runs on one worker, one graph at a
    time as in a serial run, while the other worker takes the ROS-free tests. Nothing is retried: a test that fails
    once fails the run (docs/testing.md). ``stress`` tests run only when asked for (``make stress``)."""
    asked_for_stress = re.search(r"(?<!not )\bstress\b", config.getoption("markexpr") or "") is not None
    skip_stress = pytest.mark.skip(reason="a stress run: make stress (or pytest -m stress)")
    for item in items:
        if item.get_closest_marker("graph") is not None:
            item.add_marker(pytest.mark.xdist_group("graph"))
        if item.get_closest_marker("stress") is not None and not asked_for_stress:
            item.add_marker(skip_stress)


def failed_runs(count: int, tmp_path: Path, run: Callable[[Path], None]) -> list[str]:
    """``run`` ``count`` times, each in a folder of its own under ``tmp_path``: the first line of each failure
    (the whole of it printed, with every run's outcome, for the stress log)."""
    failed = []
    for k in range(count):
        folder = tmp_path / str(k)
        folder.mkdir()
        try:
            run(folder)
        except AssertionError as err:
            failed.append(f"run {k}: {str(err).splitlines()[0]}")
            print(f"\nrun {k}: {err}", flush=True)
        print(f"\nrun {k}: {'failed' if failed and failed[-1].startswith(f'run {k}:') else 'ok'}", flush=True)
    return failed


@pytest.fixture
def cpu_hogs() -> Iterator[None]:
    """Two busy processes (one per core of this 2-core machine) for as long as the test runs: the load at which
    the suite's flakes showed, so that a stress test reproduces them (``make stress``)."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


ROS_FREE_NICENESS = 10


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    """Under xdist a ROS-free test runs at a lower CPU priority, so that the graph test on the other worker (a
    realtime plant keeping 1 kHz, a lockstep ping-pong) gets the core it would have in a serial run."""
    lower = hasattr(item.config, "workerinput") and item.get_closest_marker("graph") is None
    before = os.getpriority(os.PRIO_PROCESS, 0)
    if lower:
        os.setpriority(os.PRIO_PROCESS, 0, max(before, ROS_FREE_NICENESS))
    try:
        return (yield)
    finally:
        if lower:  # not root: the worker stays niced, graph tests included (no worse than before)
            with contextlib.suppress(PermissionError):
                os.setpriority(os.PRIO_PROCESS, 0, before)


def pytest_runtest_setup(item: pytest.Item) -> None:
    """A test that claims a ROS domain starts nodes: it must say so with ``@pytest.mark.graph`` (``-m "not graph"``
    then runs the ROS-free suite)."""
    uses_ros = ROS_FIXTURES & set(getattr(item, "fixturenames", ()))
    if uses_ros and item.get_closest_marker("graph") is None:
        pytest.fail(f"{item.nodeid} uses {', '.join(sorted(uses_ros))}: mark it @pytest.mark.graph", pytrace=False)


@pytest.hookimpl(trylast=True)
def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    session.config.stash[EXIT_STATUS] = int(exitstatus)


EXIT_STATUS = pytest.StashKey[int]()


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """End the run once pytest has reported: a DDS participant or executor thread left behind by a failed graph test
    can block the interpreter's finalisation for ever (a CI run sat 64 minutes after its summary)."""
    kill_leftovers()
    if hasattr(config, "workerinput") or EXIT_STATUS not in config.stash or "pytest" not in sys.argv[0]:
        return  # an xdist worker, or pytest run inside another program: leave that process alone
    lingering = [t.name for t in threading.enumerate() if t is not threading.main_thread() and not t.daemon]
    if lingering:
        print(f"conftest: ending the run with non-daemon threads still running: {lingering}", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(config.stash[EXIT_STATUS])
