"""Start-up and shut-down shared by every executable: loopback DDS by default, one stop signal, clean exit codes.

Exit codes: 0 after a normal shutdown (Ctrl-C, SIGINT, SIGTERM, or a node asking to stop), 1 when a callback
raised (traceback on stderr) or the process hung (every thread's stack on stderr: an executor that stopped
turning for :data:`HANG_TIMEOUT_S`, or a shutdown still running :data:`SHUTDOWN_TIMEOUT_S` after the stop), 2 when a
parameter or a config file is invalid (one line on stderr naming it, no traceback).

Signals are handled here, once, and never raise. By default ``rclpy.init()`` installs rclpy's own SIGINT/SIGTERM
handler: it shuts the context down and then calls Python's default SIGINT handler, so a ``KeyboardInterrupt`` is
raised at whatever Python line the main thread runs next. Under the EventsExecutor that line is usually Python
code the C++ executor calls (``rclpy/event_handler.py`` ``__exit__`` of an event it is dispatching), where
pybind11 cannot carry the exception: ``terminate called after throwing an instance of
'pybind11::error_already_set' ... KeyboardInterrupt``, ``Fatal Python error: Aborted`` (exit -6). And once
rclpy has shut down it uninstalls its handler, so the second SIGINT of a terminal's Ctrl-C (the whole process
group gets one, then ``ros2 launch`` sends its own) kills the process (exit -2). So rclpy is initialised with
``SignalHandlerOptions.NO`` and SIGINT and SIGTERM only set a stop event, also when the parent started the process
with SIGINT ignored (a background job); the spin loop checks it between executor slices of 0.1 s, then the
nodes are destroyed and the context shut down in that order. A node ends the process the same way with
:func:`request_stop` (a recording's duration, a bag played to its end).
"""

from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType

import rclpy
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from prosthesis_base.errors import ConfigError, ParameterError
from prosthesis_base.ros.discovery import default_discovery
from prosthesis_base.ros.guard import failed

EXIT_BAD_CONFIG = 2
SPIN_SLICE_S = 0.1
"""Longest time a stop request waits for the spin loop to notice it."""
DRAIN_S = 0.5
"""After a stop, how long nodes with messages still in flight (``in_flight()``) are spun for them."""
QUIET_S = 0.02
"""After a stop and once nothing is in flight, an executor idle this long [s] has delivered everything queued."""
STOP_WITH_PARENT = "PROSTHESIS_STOP_WITH_PARENT"
"""Environment variable: the process id of the launcher; a process started with it stops (as on SIGTERM) when that
process dies. The launch files set it to the ``ros2 launch`` process: launch exits on SIGTERM without stopping its
children (upstream behaviour, it warns of orphans), which would leave a lockstep graph running with nobody to
stop it."""
SHUTDOWN_TIMEOUT_S = 8.0
"""[s] after a stop: a process still alive then prints every thread's stack and exits with code 1 (shorter than
the bring-up's 10 s before SIGKILL, so the stack reaches the log)."""
HANG_TIMEOUT_S = 60.0
"""[s] an executor that has not turned for this long is hung: every thread's stack on stderr, exit code 1.
A main thread blocked below Python (in rclpy, the rmw or DDS) never runs a stop signal's handler, so without this
a hung node would outlive its launcher for ever. Longer than any callback may take (a cold numba cache compiles
the kernels in the first step's callback); off while a debugger traces the process."""
REARM_S = 1.0
"""[s] how often the executor pushes the hang deadline back, at most (one re-arm costs about 60 us)."""

_stop = threading.Event()


def make_executor(context: Context | None = None, kind: str = "events") -> rclpy.executors.Executor:
    """``events``: the EventsExecutor where rclpy has it (several times the step rate of the default executor);
    ``single``: the SingleThreadedExecutor."""
    if kind not in ("events", "single"):
        raise ConfigError(f"executor = {kind!r}: must be events or single")
    if kind == "events":
        try:
            from rclpy.experimental.events_executor import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:  # pragma: no cover - older rclpy
            pass
    return SingleThreadedExecutor(context=context)


def request_stop() -> None:
    """End :func:`spin` (and so :func:`run_nodes`) as a SIGINT would; safe from any thread and callback."""
    _stop.set()


def stop_requested() -> bool:
    return _stop.is_set()


def _on_stop_signal(signum: int, frame: FrameType | None) -> None:
    _stop.set()
    _exit_if_alive_after(SHUTDOWN_TIMEOUT_S)


def _exit_if_alive_after(timeout_s: float) -> None:
    """In ``timeout_s``: every thread's stack on stderr, then exit code 1, unless pushed back or the process has
    ended. faulthandler's timer is a C thread: neither a held GIL nor a blocked main thread stops it."""
    faulthandler.dump_traceback_later(timeout_s, exit=True)


class HangWatchdog:
    """Ends a process whose executor stopped turning (:data:`HANG_TIMEOUT_S`): a steady timer of the executor's
    calls :meth:`beat`, so a main thread blocked anywhere lets the deadline pass.

    Its clock goes on while the process is stopped: Ctrl-Z (SIGTSTP) pauses it until the process is continued
    (:func:`_on_terminal_stop`); a process stopped with SIGSTOP for longer counts as hung when continued."""

    @staticmethod
    def period_s() -> float:
        return min(REARM_S, HANG_TIMEOUT_S / 4)

    def beat(self) -> None:
        if sys.gettrace() is None and not _stop.is_set():  # stopping: the shutdown's deadline stands (drain spins)
            _exit_if_alive_after(HANG_TIMEOUT_S)

    def watch(self, node: Node) -> None:
        """Armed now, pushed back by a timer of ``node`` (wall time, also in lockstep)."""
        self.beat()
        node.create_timer(self.period_s(), self.beat, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def pause(self) -> None:
        """Until the next :meth:`beat`."""
        faulthandler.cancel_dump_traceback_later()


_watchdog = HangWatchdog()


def _on_terminal_stop(signum: int, frame: FrameType | None) -> None:
    """Ctrl-Z: stop as by default, the hang watchdog paused while stopped."""
    _watchdog.pause()
    signal.signal(signal.SIGTSTP, signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGTSTP)  # stopped here until SIGCONT
    signal.signal(signal.SIGTSTP, _on_terminal_stop)


def install_stop_handlers() -> None:
    """SIGINT and SIGTERM request a stop instead of raising (see the module docstring). Main thread only: where
    a caller spins in another thread, it stops the spin itself (``spin(executor, stop=...)``)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_stop_signal)
        signal.signal(signal.SIGTERM, _on_stop_signal)
        if signal.getsignal(signal.SIGTSTP) is signal.SIG_DFL:  # not where the parent ignores it
            signal.signal(signal.SIGTSTP, _on_terminal_stop)


def ignore_stop_signals() -> None:
    """Once stopping, further SIGINT/SIGTERM are ignored until the process ends: the second signal of a Ctrl-C
    must not kill a process that is already closing its bag and its DDS participant (rclpy's shutdown and
    Python's finalization would otherwise restore the default action). A hung shutdown still ends with
    SIGKILL, as ``ros2 launch`` escalates."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def stop_with_parent(parent_pid: int) -> None:
    """Linux: SIGTERM to this process when its parent ``parent_pid`` dies (``prctl(PR_SET_PDEATHSIG)``), see
    :data:`STOP_WITH_PARENT`."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGTERM))
    if os.getppid() != parent_pid:  # the parent died before the request was in place
        request_stop()


def init(argv: Sequence[str] | None = None, context: Context | None = None) -> None:
    """``rclpy.init`` without rclpy's signal handlers, the stop handlers installed, discovery on loopback with the
    stack's Fast DDS profile (:mod:`prosthesis_base.ros.discovery`)."""
    default_discovery()
    _stop.clear()
    install_stop_handlers()
    parent = os.environ.get(STOP_WITH_PARENT, "")
    if parent.isdigit():
        stop_with_parent(int(parent))
    rclpy.init(args=list(argv) if argv is not None else sys.argv, context=context,
               signal_handler_options=SignalHandlerOptions.NO)


def spin(executor: rclpy.executors.Executor, stop: threading.Event | None = None) -> None:
    """Spin in slices until a stop is requested (``stop``, or the process-wide one) or the context shuts down.

    (EventsExecutor.spin() of this rclpy never runs callbacks; its spin_once does, so loop on that.)
    """
    event = _stop if stop is None else stop
    context = executor.context
    while context.ok() and not event.is_set():
        try:
            executor.spin_once(timeout_sec=SPIN_SLICE_S)
        except ExternalShutdownException:
            return
        except RuntimeError:
            if context.ok():
                raise
            return  # a failed callback shut the context down in the middle of a dispatch


def drain(executor: rclpy.executors.Executor, nodes: Sequence[Node], timeout_s: float = DRAIN_S) -> None:
    """Spin a little longer for nodes that expect messages already sent (``in_flight()``: the recorder): while one
    says so, then until the executor has had nothing to do for :data:`QUIET_S` (what no ``in_flight()`` waits
    for, such as the unstamped messages of the last step, may still be queued behind it); at most ``timeout_s``."""
    waiting = [n for n in nodes if callable(getattr(n, "in_flight", None))]
    if not waiting:
        return
    deadline = time.monotonic() + timeout_s
    while executor.context.ok() and time.monotonic() < deadline:
        if any(n.in_flight() for n in waiting):  # type: ignore[attr-defined]
            executor.spin_once(timeout_sec=0.02)
            continue
        started = time.monotonic()
        executor.spin_once(timeout_sec=QUIET_S)
        if time.monotonic() - started >= QUIET_S:  # it waited the whole slice: nothing left to do
            return


def close(executor: rclpy.executors.Executor, nodes: Sequence[Node]) -> None:
    """The executor first, then the nodes. The other way round, the EventsExecutor's shutdown released the last
    use of entities the nodes had already asked to destroy, so they were destroyed inside it: a node's QoS event
    handler (``event_handler.py __exit__``) then now and then deadlocked with Fast DDS, and the process hung."""
    for node in nodes:
        executor.remove_node(node)
    executor.shutdown()
    for node in nodes:
        node.destroy_node()


def run_nodes(
    name: str,
    factory: Callable[[], Sequence[Node]],
    argv: Sequence[str] | None = None,
    *,
    bad_config: tuple[type[Exception], ...] = (),
) -> int:
    """Init rclpy, build the nodes (failing fast on bad parameters), spin them on one executor until a stop.

    ``bad_config`` adds exception types that mean "the user's configuration cannot work" (exit code 2 with
    the one-line message, like :class:`ParameterError`). Two hooks a node may define: ``executor_kind``
    (``events`` or ``single``, the executor it wants: the recorder's parameter) and ``in_flight() -> bool``
    (messages already sent when the stop comes: it is spun up to :data:`DRAIN_S` more for them).
    """
    init(argv)
    refused: tuple[type[Exception], ...] = (ParameterError, ConfigError, *bad_config)
    try:
        try:
            nodes = factory()
        except refused as exc:
            print(f"{name}: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        gc.freeze()  # start-up objects leave the collector's view: shorter pauses while stepping
        executor = make_executor(kind=next((n.executor_kind for n in nodes if hasattr(n, "executor_kind")), "events"))
        for node in nodes:
            executor.add_node(node)
        if nodes:
            _watchdog.watch(nodes[0])
        try:
            spin(executor)
            ignore_stop_signals()
            _exit_if_alive_after(SHUTDOWN_TIMEOUT_S)  # whatever stopped the spin
            drain(executor, nodes)
        finally:
            ignore_stop_signals()
            close(executor, nodes)
        return 1 if failed() else 0
    finally:
        ignore_stop_signals()
        try_shutdown()


def run_node(name: str, factory: Callable[[], Node], argv: Sequence[str] | None = None) -> int:
    """:func:`run_nodes` for one executable = one node."""
    return run_nodes(name, lambda: [factory()], argv)
