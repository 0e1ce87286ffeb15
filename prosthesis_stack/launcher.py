"""The console scripts' target: a stop signal that comes while an executable is still importing ends it quietly.

Importing a node (rclpy, numpy, scipy) takes a second or more on a loaded machine; ``ros2 launch`` sends SIGINT to
every process at Ctrl-C, also to those still importing, where Python's default handler raises KeyboardInterrupt in
the middle of an import and prints a traceback. The launcher installs a handler that exits with 0 instead (nothing
has started yet, so there is nothing to clean up), then imports the executable's module; the node's own start-up
(:func:`prosthesis_base.ros.runtime.init`) replaces the handler with the one that stops a running node cleanly.

Standard library and the registry only, so that the handler is in place before anything heavy is imported.
"""

from __future__ import annotations

import importlib
import signal
import sys
from collections.abc import Callable
from types import FrameType
from typing import Any

from prosthesis_stack import registry


def _exit_quietly(signum: int, frame: FrameType | None) -> None:
    raise SystemExit(0)


def run(name: str, *args: Any) -> int | None:
    """Run the registry's executable ``name`` (``args`` passed on) with the quiet start-up handlers in place."""
    signal.signal(signal.SIGINT, _exit_quietly)
    signal.signal(signal.SIGTERM, _exit_quietly)
    module, attr = registry.executable(name).entry_point.split(":")
    main: Callable[..., int | None] = getattr(importlib.import_module(module), attr)
    return main(*args)


def __getattr__(name: str) -> Callable[..., int | None]:
    """``prosthesis_stack.launcher:<executable>`` as a console-script target (the scripts call it with no args)."""
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        registry.executable(name)
    except KeyError as exc:
        raise AttributeError(str(exc)) from None
    return lambda *args: run(name, *args)


if __name__ == "__main__":  # pragma: no cover - python -m prosthesis_stack.launcher NAME [ARGS]
    executable = sys.argv.pop(1)
    sys.exit(run(executable))
