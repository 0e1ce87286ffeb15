"""Callbacks that fail loudly: an exception ends the process with exit code 1 instead of a silent hang.

rclpy's EventsExecutor swallows exceptions raised in callbacks and the node then stops responding; every
callback of this package is wrapped with :func:`guarded` so that a bug shows as a traceback and a non-zero exit.
(Signals never raise inside a callback: :mod:`prosthesis_base.ros.runtime` turns them into a stop request.)
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable
from functools import wraps
from typing import Any, TypeVar

from rclpy.node import Node
from rclpy.utilities import try_shutdown

F = TypeVar("F", bound=Callable[..., Any])


class _Failure:
    happened = False


def failed() -> bool:
    return _Failure.happened


def report_failure(message: str) -> None:
    """A failure that is not an exception in a callback (a bag that cannot be closed): stderr, exit code 1."""
    _Failure.happened = True
    print(message, file=sys.stderr)


def guarded(node: Node, fn: F) -> F:
    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except Exception:
            if not node.context.ok():  # a signal shut the context down under this callback: a normal exit
                return None
            report_failure(f"{node.get_fully_qualified_name()}: callback {getattr(fn, '__qualname__', fn)} failed:")
            traceback.print_exc()
            try_shutdown(context=node.context)
            return None

    return wrapper  # type: ignore[return-value]
