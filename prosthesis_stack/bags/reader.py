"""Read rosbag2 bags (MCAP or SQLite3) with rosbags' AnyReader and the ROS 2 Jazzy typestore.

Every failure to open or read a bag (missing, not a bag, truncated, corrupt, crashed recording without
metadata.yaml) is a :class:`BagError` whose message is one line saying what is wrong and what to do.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Literal

import yaml
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, ConnectionExtRosbag2, Qos
from rosbags.typesys.store import Typestore

from prosthesis_stack.bags.writer import jazzy_typestore


class BagError(Exception):
    """A bag cannot be read: missing, truncated, corrupt or not a rosbag2 bag."""


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int
    serialization_format: str
    offered_qos: tuple[Qos, ...]


@dataclass(frozen=True)
class BagSummary:
    """What ``prosthesis bag info`` prints."""

    path: Path
    storage: str
    files: tuple[str, ...]
    size_bytes: int
    start_ns: int
    end_ns: int
    message_count: int
    ros_distro: str
    topics: tuple[TopicSummary, ...]

    @property
    def duration_ns(self) -> int:
        """Bag time from the first to the last message [ns]."""
        return max(0, self.end_ns - self.start_ns)


@dataclass(frozen=True)
class RawMessage:
    """A message as stored: topic, type, receive timestamp [ns], CDR bytes."""

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


@dataclass(frozen=True)
class DecodedMessage:
    """A message decoded by rosbags (a rosbags dataclass, not an rclpy message)."""

    topic: str
    msgtype: str
    timestamp_ns: int
    msg: object


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text


def storage_files(path: Path) -> list[Path]:
    """Storage files in a bag directory (``*.mcap``, ``*.db3``), sorted."""
    return sorted(p for p in path.iterdir() if p.suffix in {".mcap", ".db3"} and p.is_file())


def _precheck(path: Path) -> None:
    if not path.exists():
        msg = f"bag {path} does not exist"
        raise BagError(msg)
    if not path.is_dir():
        msg = f"{path} is not a rosbag2 bag directory (give the directory that holds metadata.yaml)"
        raise BagError(msg)
    if not (path / "metadata.yaml").exists():
        if storage_files(path):
            msg = (
                f"bag {path} has no metadata.yaml (the recording did not close cleanly); "
                f"run `prosthesis bag repair {path}`"
            )
        else:
            msg = f"{path} is not a rosbag2 bag: no metadata.yaml and no .mcap/.db3 file"
        raise BagError(msg)


def _storage_identifier(path: Path) -> str:
    try:
        info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return str(info.get("storage_identifier", ""))
    except Exception:
        return ""


class BagReader:
    """An open bag. Use as a context manager; every error is a :class:`BagError`."""

    def __init__(self, path: Path | str, *, typestore: Typestore | None = None) -> None:
        self.path = Path(path)
        _precheck(self.path)
        try:
            self._reader = AnyReader([self.path], default_typestore=typestore or jazzy_typestore())
            self._reader.open()
        except Exception as err:
            msg = (
                f"cannot read bag {self.path}: {_one_line(err)}; "
                f"if a recording crashed, run `prosthesis bag repair {self.path}`"
            )
            raise BagError(msg) from err
        self._open = True

    # -- summary ------------------------------------------------------------------------------------------

    @property
    def connections(self) -> list[Connection]:
        """The bag's connections (topic, type, QoS)."""
        return list(self._reader.connections)

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> message type."""
        return {c.topic: c.msgtype for c in self._reader.connections}

    def summary(self) -> BagSummary:
        """What ``prosthesis bag info`` shows: storage, files, duration, topics with counts."""
        reader2 = self._reader.readers[0]
        meta_storage = _storage_identifier(self.path)
        files = tuple(p.name for p in storage_files(self.path))
        size = sum((self.path / f).stat().st_size for f in files)
        topics: list[TopicSummary] = []
        for conn in self._reader.connections:
            ext = conn.ext
            fmt = ext.serialization_format if isinstance(ext, ConnectionExtRosbag2) else "ros1"
            qos = tuple(ext.offered_qos_profiles) if isinstance(ext, ConnectionExtRosbag2) else ()
            topics.append(TopicSummary(conn.topic, conn.msgtype, conn.msgcount, fmt, qos))
        count = self._reader.message_count
        start = self._reader.start_time if count else 0
        # rosbags' end_time is one past the last message
        end = self._reader.end_time - 1 if count else 0
        return BagSummary(
            path=self.path,
            storage=str(meta_storage) or ("mcap" if any(f.endswith(".mcap") for f in files) else "sqlite3"),
            files=files,
            size_bytes=size,
            start_ns=start,
            end_ns=end,
            message_count=count,
            ros_distro=str(getattr(reader2, "ros_distro", "") or ""),
            topics=tuple(sorted(topics, key=lambda t: t.name)),
        )

    # -- messages -----------------------------------------------------------------------------------------

    def _select(self, topics: Collection[str] | None) -> list[Connection]:
        conns = self._reader.connections
        if topics is None:
            return list(conns)
        return [c for c in conns if c.topic in topics]

    def raw_messages(
        self,
        topics: Collection[str] | None = None,
        *,
        start_ns: int | None = None,
        stop_ns: int | None = None,
    ) -> Iterator[RawMessage]:
        """Messages in timestamp order, as stored (CDR bytes). ``topics`` None = all."""
        conns = self._select(topics)
        if not conns:
            return
        try:
            for conn, stamp, data in self._reader.messages(conns, start=start_ns, stop=stop_ns):
                yield RawMessage(conn.topic, conn.msgtype, stamp, bytes(data))
        except BagError:
            raise
        except Exception as err:
            msg = f"bag {self.path} is corrupt or truncated: {_one_line(err)}"
            raise BagError(msg) from err

    def deserialize(self, data: bytes, msgtype: str) -> object:
        """Decode CDR bytes with the bag's typestore (raises BagError on a size mismatch or bad data)."""
        try:
            return self._reader.deserialize(data, msgtype)
        except Exception as err:
            msg = f"cannot decode a {msgtype} message in {self.path}: {_one_line(err)}"
            raise BagError(msg) from err

    def messages(self, topics: Collection[str] | None = None) -> Iterator[DecodedMessage]:
        """Decoded messages in timestamp order."""
        for raw in self.raw_messages(topics):
            yield DecodedMessage(raw.topic, raw.msgtype, raw.timestamp_ns, self.deserialize(raw.data, raw.msgtype))

    # -- context manager ----------------------------------------------------------------------------------

    def close(self) -> None:
        """Close the underlying rosbags reader (idempotent)."""
        if self._open:
            self._open = False
            self._reader.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_val: BaseException | None,
        exc_tb: TracebackType | None,
    ) -> Literal[False]:
        self.close()
        return False


def open_bag(path: Path | str) -> BagReader:
    """Open a bag for reading (BagError if it cannot be read)."""
    return BagReader(path)


def cdr_decodes(data: bytes, msgtype: str, typestore: Typestore | None = None) -> bool:
    """True when rosbags decodes ``data`` as ``msgtype`` exactly (catches the JointState padding trap:
    rclpy adds 8 padding bytes to a JointState with empty arrays and rosbags rejects the size)."""
    store = typestore or jazzy_typestore()
    try:
        store.deserialize_cdr(data, msgtype)
    except Exception:
        return False
    return True
