"""What a live recording needs beyond :class:`~prosthesis_stack.bags.writer.BagWriter`, without ROS: a bag written
from a queue by a thread of its own, and the bag times of a lockstep recording.

The recorder node (``prosthesis_stack.nodes.bag_recorder``) only subscribes and hands the CDR bytes over.
"""

from __future__ import annotations

import sqlite3
import struct
import threading
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

from rosbags.interfaces import Qos

from prosthesis_stack.bags.reader import cdr_decodes
from prosthesis_stack.bags.writer import BagWriter, BagWriterError, jazzy_typestore

STAMP_TYPES = frozenset({"std_msgs/msg/Header", "builtin_interfaces/msg/Time"})


def is_stamped(msgtype: str) -> bool:
    """True when the first field of ``msgtype`` is a Header or a Time (the CDR then starts with the stamp)."""
    try:
        fields = jazzy_typestore().fielddefs[msgtype][1]
    except KeyError:
        return False
    if not fields:
        return False
    _, (_, detail) = fields[0]
    return isinstance(detail, str) and detail in STAMP_TYPES


def cdr_stamp_ns(data: bytes) -> int | None:
    """The leading stamp (sec int32, nanosec uint32) of a CDR-encoded stamped message, in ns."""
    if len(data) < 12:
        return None
    fmt = "<iI" if data[1] & 1 else ">iI"  # encapsulation id: CDR_LE = 0x0001, CDR_BE = 0x0000
    sec, nanosec = struct.unpack_from(fmt, data, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


@dataclass
class WriteCounts:
    """What the writer thread could not do; read by the recorder's diagnostics."""

    write_errors: int = 0
    undecodable: int = 0
    undecodable_by_topic: dict[str, int] = field(default_factory=dict)


class QueuedWriter:
    """A bag written by a thread of its own from a queue the subscriptions append to (a slow disk never stalls
    them). The bag is opened, written, flushed every ``flush_interval`` and closed in that thread (SQLite
    connections belong to one thread). A topic enters the bag with its first message, with the QoS profiles its
    publishers offered (``offered_qos(topic)``, asked in the writer thread when the subscriber knew none)."""

    def __init__(self, path: str, storage: str, *, flush_interval: float, custom_data: Mapping[str, str],
                 offered_qos: Callable[[str], list[Qos]], verify_cdr: bool = False,
                 log_error: Callable[[str], None] = print) -> None:
        self.counts = WriteCounts()
        self.max_backlog = 0
        self._offered_qos = offered_qos
        self._verify = verify_cdr
        self._log_error = log_error
        self._queue: deque[tuple[str, str, int, bytes, list[Qos] | None]] = deque()
        self._announced: set[str] = set()
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(path, storage, flush_interval, dict(custom_data)),
                                        name="bag_writer", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise self._error

    @property
    def path(self) -> str:
        return str(self.writer.path)

    def put(self, topic: str, msgtype: str, stamp_ns: int, data: bytes, offered: Iterable[Qos] = ()) -> None:
        """Queue one message (executor thread); ``offered``: the topic's QoS profiles, used with its first one."""
        if topic not in self._announced:
            self._announced.add(topic)
            self._queue.append((topic, msgtype, -1, b"", list(offered)))
        self._queue.append((topic, msgtype, stamp_ns, data, None))
        self.max_backlog = max(self.max_backlog, len(self._queue))

    def close(self) -> None:
        """Write what is queued and close the bag (summary, index, metadata.yaml). Raises what closing raised."""
        self._stop.set()
        self._thread.join()
        if self._error is not None:
            raise self._error

    def _run(self, path: str, storage: str, flush_interval: float, custom_data: dict[str, str]) -> None:
        try:
            self.writer = BagWriter(path, storage, flush_interval=flush_interval)
            for key, value in custom_data.items():
                self.writer.set_custom_data(key, value)
        except BaseException as err:
            self._error = err
            return
        finally:
            self._ready.set()
        while True:
            stopping = self._stop.wait(0.005)
            self._drain()
            if stopping:
                break
            try:
                self.writer.flush_if_due()
            except (BagWriterError, OSError, sqlite3.Error) as err:
                self.counts.write_errors += 1
                self._log_error(f"cannot flush {self.writer.path}: {err}")
        try:
            self.writer.close()
        except BaseException as err:
            self._error = err

    def _drain(self) -> None:
        queue = self._queue
        while queue:
            topic, msgtype, stamp, data, offered = queue.popleft()
            try:
                if offered is not None:
                    if not self.writer.has_topic(topic):
                        self.writer.add_topic(topic, msgtype, offered or self._offered_qos(topic))
                    continue
                self.writer.write(topic, stamp, data)
            except (BagWriterError, OSError, sqlite3.Error) as err:
                self.counts.write_errors += 1
                if self.counts.write_errors == 1:
                    self._log_error(f"cannot write {topic}: {err}")
                continue
            if self._verify and not cdr_decodes(data, msgtype):
                self.counts.undecodable += 1
                by_topic = self.counts.undecodable_by_topic
                by_topic[topic] = by_topic.get(topic, 0) + 1


class LockstepStamps:
    """Bag times of a lockstep recording, so the bag is the same however the messages were scheduled.

    A stamped message (first field a Header or a Time) gets its stamp; an unstamped one (String, Bool, Float64)
    and ``/diagnostics`` get the current step's time: the newest of the stamps seen on ``step_topics`` (which
    include ``/clock``). While t_0 repeats at start-up every participant republishes its initial outputs: a
    ``step_topics`` message, or any stamped one, with the same bag time as the one before on its topic (for an
    unstamped one, also the same bytes) is a repeat, and dropped (:meth:`stamp` returns None).
    """

    def __init__(self, step_topics: Iterable[str], stamped: Callable[[str], bool]) -> None:
        self.step_topics = frozenset(step_topics)
        self._is_stamped = stamped
        self._stamped: dict[str, bool] = {}
        self._last: dict[str, tuple[int, bytes]] = {}
        self.now_ns = -1
        self.repeats_dropped = 0

    def tick(self, t_ns: int | None) -> None:
        """The newest ``/clock`` tick the recorder saw (also when ``/clock`` itself is not recorded)."""
        if t_ns is not None and t_ns > self.now_ns:
            self.now_ns = t_ns

    def stamp(self, topic: str, data: bytes) -> int | None:
        """The bag time of ``data`` on ``topic``, or None for a start-up repeat."""
        stamped = self._stamped.get(topic)
        if stamped is None:
            # /diagnostics carries one status per node, of different steps: the step time orders the bag
            stamped = self._stamped[topic] = topic != "/diagnostics" and self._is_stamped(topic)
        t = cdr_stamp_ns(data) if stamped else None
        if t is None:
            t = max(self.now_ns, 0)
        step_topic = topic in self.step_topics
        if step_topic or stamped:  # a stamped observation topic (motor/driver) repeats its t_0 outputs too
            last = self._last.get(topic)
            if last is not None and last[0] == t and (stamped or last[1] == data):
                self.repeats_dropped += 1
                return None
            self._last[topic] = (t, b"" if stamped else data)
            if step_topic and stamped and t > self.now_ns:
                self.now_ns = t
        return t
