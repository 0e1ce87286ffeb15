"""Start-up and shut-down shared by every executable: loopback DDS by default, clean exit codes.

Exit codes: 0 after a normal shutdown (Ctrl-C, SIGTERM), 2 when a parameter or a config file is invalid
(one line on stderr naming it, no traceback).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import try_shutdown

from prosthesis_sim.errors import ConfigError, ParameterError

EXIT_BAD_CONFIG = 2


def default_to_loopback() -> None:
    """A simulator should not join whatever ROS graph is on the LAN unless the user asks for it."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def make_executor() -> rclpy.executors.Executor:
    """EventsExecutor where rclpy has it (several times the step rate of the default executor)."""
    try:
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor()
    except ImportError:  # pragma: no cover - older rclpy
        return SingleThreadedExecutor()


def run_node(name: str, factory: Callable[[], Node], argv: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node (failing fast on bad parameters), spin until shutdown."""
    default_to_loopback()
    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    try:
        try:
            node = factory()
        except (ParameterError, ConfigError) as exc:
            print(f"{name}: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        executor = make_executor()
        executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.remove_node(node)
            node.destroy_node()
        return 0
    finally:
        try_shutdown()
