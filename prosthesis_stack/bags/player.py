"""Replay timing without ROS: when each recorded message is due on the wall clock.

A message recorded at bag time ``t`` is due at wall time ``w0 + (t - t0) / rate + paused``, where ``t0`` is
the bag start plus the start offset, ``w0`` the wall time playback (or the current loop) began, and ``paused``
the wall time spent paused so far. Messages before ``t0`` are skipped. Messages come in timestamp order
(rosbags yields them so); a message whose stamp is earlier than its predecessor's is due at once.

:class:`Player` drives a message source through :class:`PlaybackClock` and calls ``emit`` for each message
when due; it never sleeps in fixed steps but waits on a condition variable, so pause, resume and stop act at
once. The rclpy node (``prosthesis_stack.nodes.bag_player``) only supplies the source and ``emit``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


class PlaybackError(ValueError):
    """Bad playback options."""


@dataclass(frozen=True)
class PlaybackOptions:
    """rate: bag seconds per wall second (2 = twice as fast); start_offset: bag seconds to skip."""

    rate: float = 1.0
    start_offset: float = 0.0
    loop: bool = False

    def __post_init__(self) -> None:
        if not self.rate > 0.0:
            msg = f"rate = {self.rate} must be > 0 (1 = recorded speed)"
            raise PlaybackError(msg)
        if self.start_offset < 0.0:
            msg = f"start_offset = {self.start_offset} s must be >= 0"
            raise PlaybackError(msg)


class PlaybackClock:
    """Maps bag time to wall time at ``rate``, with pause and resume. Thread-safe through :class:`Player`."""

    def __init__(self, rate: float, monotonic: Callable[[], float] = time.monotonic) -> None:
        if not rate > 0.0:
            msg = f"rate = {rate} must be > 0"
            raise PlaybackError(msg)
        self.rate = rate
        self._now = monotonic
        self._wall0 = monotonic()
        self._bag0 = 0
        self._paused_at: float | None = None
        self._paused_total = 0.0

    def start(self, bag_origin_ns: int) -> None:
        """Bag time ``bag_origin_ns`` is now."""
        self._bag0 = bag_origin_ns
        self._wall0 = self._now()
        self._paused_total = 0.0
        if self._paused_at is not None:
            self._paused_at = self._wall0

    @property
    def paused(self) -> bool:
        """True between :meth:`pause` and :meth:`resume`."""
        return self._paused_at is not None

    def pause(self) -> None:
        """Freeze bag time now."""
        if self._paused_at is None:
            self._paused_at = self._now()

    def resume(self) -> None:
        """Let bag time run again, shifted by the pause."""
        if self._paused_at is not None:
            self._paused_total += self._now() - self._paused_at
            self._paused_at = None

    def due(self, stamp_ns: int) -> float:
        """Wall time (monotonic) at which bag time ``stamp_ns`` is due (ignores a pause in progress)."""
        return self._wall0 + self._paused_total + (stamp_ns - self._bag0) / 1e9 / self.rate

    def wait_time(self, stamp_ns: int) -> float | None:
        """Seconds until ``stamp_ns`` is due (<= 0: due now); None while paused."""
        if self._paused_at is not None:
            return None
        return self.due(stamp_ns) - self._now()

    def playing_time(self) -> float:
        """Wall seconds since :meth:`start`, not counting pauses."""
        now = self._paused_at if self._paused_at is not None else self._now()
        return now - self._wall0 - self._paused_total

    def bag_time_ns(self) -> int:
        """The bag time that corresponds to now (frozen while paused)."""
        return self._bag0 + round(self.playing_time() * self.rate * 1e9)


@dataclass
class PlaybackStats:
    """What a playback did. ``bag_s`` and ``wall_s`` cover the last pass from its first message to the last
    one emitted (bag seconds, and wall seconds not counting pauses): ``wall_s`` is ``bag_s / rate`` plus at
    most ``max_late_s``, never less."""

    published: int = 0
    skipped: int = 0
    loops: int = 0
    max_late_s: float = 0.0
    bag_s: float = 0.0
    wall_s: float = 0.0


class Player(Generic[T]):
    """Emit ``(stamp_ns, item)`` pairs from ``source()`` at their due wall time.

    ``source`` is called once per pass (again for every loop) and yields pairs in timestamp order.
    ``emit(stamp_ns, item)`` publishes one item. Call :meth:`run` in one thread; :meth:`pause`,
    :meth:`resume` and :meth:`stop` from any other.
    """

    def __init__(
        self,
        source: Callable[[], Iterable[tuple[int, T]]],
        emit: Callable[[int, T], None],
        options: PlaybackOptions | None = None,
        monotonic: Callable[[], float] = time.monotonic,
    ) -> None:
        self.options = options or PlaybackOptions()
        self._source = source
        self._emit = emit
        self._monotonic = monotonic
        self.clock = PlaybackClock(self.options.rate, monotonic)
        self._cond = threading.Condition()
        self._stopped = False
        self.stats = PlaybackStats()

    # -- control from other threads ------------------------------------------------------------------------

    def pause(self) -> None:
        """Hold playback (any thread)."""
        with self._cond:
            self.clock.pause()
            self._cond.notify_all()

    def resume(self) -> None:
        """Continue playback (any thread)."""
        with self._cond:
            self.clock.resume()
            self._cond.notify_all()

    def stop(self) -> None:
        """End playback; :meth:`run` returns (any thread)."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()

    @property
    def paused(self) -> bool:
        """True while playback is held."""
        with self._cond:
            return self.clock.paused

    @property
    def stopped(self) -> bool:
        """True once :meth:`stop` was called."""
        return self._stopped

    # -- playback ------------------------------------------------------------------------------------------

    def _wait_until_due(self, stamp_ns: int) -> bool:
        """Block until ``stamp_ns`` is due; False when stopped."""
        with self._cond:
            while not self._stopped:
                remaining = self.clock.wait_time(stamp_ns)
                if remaining is not None and remaining <= 0.0:
                    self.stats.max_late_s = max(self.stats.max_late_s, -remaining)
                    return True
                self._cond.wait(timeout=remaining)
            return False

    def run(self) -> PlaybackStats:
        """Play until the source is exhausted (forever with loop) or :meth:`stop`."""
        offset_ns = round(self.options.start_offset * 1e9)
        while not self._stopped:
            origin: int | None = None
            latest = 0
            emitted = 0
            for stamp, item in self._source():
                if origin is None:
                    origin = stamp + offset_ns
                    with self._cond:
                        self.clock.start(origin)
                if stamp < origin:
                    self.stats.skipped += 1
                    continue
                latest = max(latest, stamp)
                if not self._wait_until_due(latest):
                    return self.stats
                self._emit(stamp, item)
                self.stats.published += 1
                self.stats.bag_s = (latest - origin) / 1e9
                self.stats.wall_s = self.clock.playing_time()
                emitted += 1
            self.stats.loops += 1
            if not self.options.loop or emitted == 0:
                break
        return self.stats
