"""Runtime parameter changes take effect at a step boundary that a replay can find again (docs/faults.md).

A ``set_parameters`` request is checked at once (:class:`~prosthesis_base.ros.parameters.LiveParameters`: a refused
value changes nothing), but an accepted change waits for the first step that starts at or after the node's
simulation time when it was accepted, which is the ``stamp`` of the change's ``/parameter_events`` message. So a
change never lands in the middle of a step, and a replay that sets the same values at the same stamps applies each
at the same step. The core then takes the new parameters with its ``retune`` method, keeping its dynamic state.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from rclpy.node import Node

T = TypeVar("T")


class StepBoundaryChanges:
    """Accepted parameter changes of one node, queued until the step they belong to."""

    def __init__(self, node: Node) -> None:
        self._clock = node.get_clock()
        self._queue: list[tuple[int, Callable[[], None]]] = []

    def deferred(self, apply: Callable[[T], None]) -> Callable[[T], None]:
        """A ``LiveParameters.track`` callback that queues ``apply(new_params)`` stamped with the node's time now."""

        def on_change(params: T) -> None:
            stamp = self._clock.now().nanoseconds
            self._queue.append((stamp, lambda: apply(params)))

        return on_change

    def apply_due(self, t_from_ns: int) -> None:
        """Call at the start of the step from ``t_from_ns``: applies, in order, every change stamped no later."""
        due = [apply for stamp, apply in self._queue if stamp <= t_from_ns]
        self._queue = [(stamp, apply) for stamp, apply in self._queue if stamp > t_from_ns]
        for apply in due:
            apply()
