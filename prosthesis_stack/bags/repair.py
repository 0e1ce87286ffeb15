"""Turn what a crashed recording left on disk into a readable bag (like ``ros2 bag reindex``, plus salvage).

A recorder killed with SIGKILL leaves a bag directory without ``metadata.yaml``:

- MCAP: the header and the chunks that :meth:`BagWriter.flush` completed, maybe one chunk cut short, and no
  summary or footer (rosbags refuses such a file). Repair reads the records in file order, keeps every
  complete chunk (and unchunked message) up to the first truncated or undecodable record, and rewrites them
  into a fresh, indexed MCAP file.
- SQLite3: the database as of the last commit plus maybe a hot rollback journal. Repair opens it read-write
  (SQLite rolls the journal back), and copies topics and messages into a fresh bag.

In both cases the original directory is moved aside to ``<bag>.crashed`` while the new bag is written at the
original path; it is deleted afterwards unless ``keep_original``. If anything fails the original is put back.
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import decompress, get_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from prosthesis_stack.bags.reader import BagError, open_bag, storage_files
from prosthesis_stack.bags.writer import BagWriter, Storage, jazzy_typestore

MCAP_MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_DATA_END = 0x0F


@dataclass
class RepairReport:
    """What a repair found and wrote."""

    path: Path
    storage: str
    already_readable: bool = False
    counts: dict[str, int] = field(default_factory=dict)
    dropped_bytes: int = 0
    stop_reason: str = ""
    kept_original: Path | None = None

    @property
    def message_count(self) -> int:
        """Messages recovered, all topics."""
        return sum(self.counts.values())

    def summary_line(self) -> str:
        """The one line ``prosthesis bag repair`` prints."""
        if self.already_readable:
            return f"{self.path}: bag is readable ({self.message_count} messages), nothing to repair"
        tail = f"; dropped {self.dropped_bytes} bytes at the end ({self.stop_reason})" if self.dropped_bytes else ""
        kept = f"; original kept in {self.kept_original}" if self.kept_original else ""
        return (
            f"{self.path}: repaired {self.storage} bag with {self.message_count} messages "
            f"on {len(self.counts)} topics{tail}{kept}"
        )


@dataclass(frozen=True)
class _Topic:
    name: str
    msgtype: str
    qos: list[Qos]
    msgdef: str | None
    rihs01: str | None


@dataclass(frozen=True)
class _Message:
    topic: str
    timestamp_ns: int
    data: bytes


@dataclass
class _Salvage:
    dropped_bytes: int = 0
    stop_reason: str = ""


def _definition(msgtype: str, encoding: str, text: str) -> tuple[str | None, str | None]:
    """Message definition and RIHS01 hash for a type from a bag; (None, None) = use the Jazzy typestore."""
    if msgtype in jazzy_typestore().fielddefs or encoding != "ros2msg" or not text:
        return None, None
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, msgtype))
    return text, store.hash_rihs01(msgtype)


# -- MCAP ------------------------------------------------------------------------------------------------


def _string(bio: BytesIO) -> str:
    (n,) = struct.unpack("<I", bio.read(4))
    return bio.read(n).decode()


def _bytes(bio: BytesIO) -> bytes:
    (n,) = struct.unpack("<I", bio.read(4))
    return bio.read(n)


def _records(data: bytes, start: int, report: _Salvage | None) -> Iterator[tuple[int, bytes]]:
    """(opcode, content) of complete records from ``start``; stops at the first truncated one."""
    pos = start
    end = len(data)
    while pos < end:
        if pos + 9 > end:
            if report is not None:
                report.dropped_bytes, report.stop_reason = end - pos, "truncated record header"
            return
        op = data[pos]
        (size,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + 9 + size > end:
            if report is not None:
                report.dropped_bytes, report.stop_reason = end - pos, f"truncated record 0x{op:02x}"
            return
        yield op, data[pos + 9 : pos + 9 + size]
        pos += 9 + size
        if op == OP_FOOTER:
            return


def _salvage_mcap(path: Path, report: _Salvage) -> Iterator[_Topic | _Message]:
    data = path.read_bytes()
    if not data.startswith(MCAP_MAGIC):
        msg = f"{path} is not an MCAP file (bad magic); nothing to salvage"
        raise BagError(msg)
    schemas: dict[int, tuple[str, str, str]] = {}
    channels: dict[int, str] = {}

    def handle(op: int, rec: bytes) -> list[_Topic | _Message]:
        if op == OP_SCHEMA:
            bio = BytesIO(rec)
            (sid,) = struct.unpack("<H", bio.read(2))
            name, encoding = _string(bio), _string(bio)
            schemas[sid] = (name, encoding, _bytes(bio).decode())
        elif op == OP_CHANNEL:
            bio = BytesIO(rec)
            cid, sid = struct.unpack("<HH", bio.read(4))
            topic = _string(bio)
            _string(bio)  # message encoding: cdr
            meta = _bytes(bio)
            if cid in channels or sid not in schemas:
                return []
            msgtype, encoding, text = schemas[sid]
            msgdef, rihs01 = _definition(msgtype, encoding, text)
            qos = get_qos(meta)
            channels[cid] = topic
            return [_Topic(topic, msgtype, qos, msgdef, rihs01)]
        elif op == OP_MESSAGE:
            cid, _seq, log_time = struct.unpack_from("<HIQ", rec, 0)
            if cid in channels:
                return [_Message(channels[cid], log_time, bytes(rec[22:]))]
        return []

    pos = len(MCAP_MAGIC)
    for op, rec in _records(data, pos, report):
        start, pos = pos, pos + 9 + len(rec)
        if op in (OP_FOOTER, OP_DATA_END):
            return
        items: list[_Topic | _Message] = []
        try:
            if op == OP_CHUNK:
                bio = BytesIO(rec)
                _start, _end, size, crc = struct.unpack("<QQQI", bio.read(28))
                compression = _string(bio)
                (csize,) = struct.unpack("<Q", bio.read(8))
                try:
                    inner = decompress(bio.read(csize), compression, size, crc)
                except Exception as err:
                    report.dropped_bytes, report.stop_reason = len(rec), f"damaged chunk: {err}"
                    return
                for iop, irec in _records(inner, 0, None):
                    items += handle(iop, irec)
            else:
                items = handle(op, rec)
        except Exception as err:  # any damage (bad lengths, UTF-8, QoS YAML, msg definition): stop here
            reason = " ".join(str(err).split()) or type(err).__name__
            report.dropped_bytes, report.stop_reason = len(data) - start, f"undecodable record 0x{op:02x}: {reason}"
            return
        yield from items


# -- SQLite3 ---------------------------------------------------------------------------------------------


def _salvage_sqlite(path: Path, report: _Salvage) -> Iterator[_Topic | _Message]:
    try:
        conn = sqlite3.connect(f"file:{path}", uri=True)
    except sqlite3.Error as err:
        msg = f"cannot open {path}: {err}"
        raise BagError(msg) from err
    try:
        try:
            defs = {
                row[0]: (row[1], row[2])
                for row in conn.execute(
                    "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
                )
            }
        except sqlite3.Error:
            defs = {}
        try:
            rows = conn.execute(
                "SELECT id, name, type, offered_qos_profiles FROM topics ORDER BY id"
            ).fetchall()
        except sqlite3.Error as err:
            msg = f"{path} has no readable topics table: {err}"
            raise BagError(msg) from err
        names: dict[int, str] = {}
        for tid, name, msgtype, qos_text in rows:
            encoding, text = defs.get(msgtype, ("", ""))
            msgdef, rihs01 = _definition(msgtype, encoding, text)
            names[tid] = name
            try:
                qos = parse_qos(qos_text) if qos_text else []
            except Exception:
                qos = []
            yield _Topic(name, msgtype, qos, msgdef, rihs01)
        try:
            for tid, stamp, data in conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
                if tid in names:
                    yield _Message(names[tid], int(stamp), bytes(data))
        except sqlite3.Error as err:
            report.stop_reason = f"database damaged: {err}"
    finally:
        conn.close()


# -- public ----------------------------------------------------------------------------------------------


def _readable(path: Path) -> dict[str, int] | None:
    """Per-topic counts when the bag opens and every message reads; None otherwise."""
    if not (path / "metadata.yaml").exists():
        return None
    try:
        with open_bag(path) as bag:
            counts: dict[str, int] = {}
            for raw in bag.raw_messages():
                counts[raw.topic] = counts.get(raw.topic, 0) + 1
            return counts
    except BagError:
        return None


def _aside_path(path: Path) -> Path:
    candidate = path.with_name(path.name + ".crashed")
    n = 1
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.name}.crashed{n}")
    return candidate


def repair_bag(path: Path | str, *, keep_original: bool = False, force: bool = False) -> RepairReport:
    """Rebuild a readable bag at ``path`` from what reached disk; BagError when there is nothing to salvage."""
    path = Path(path)
    if not path.is_dir():
        msg = f"bag {path} does not exist or is not a directory"
        raise BagError(msg)
    files = storage_files(path)
    if not files:
        msg = f"{path} holds no .mcap or .db3 file: nothing to repair"
        raise BagError(msg)
    storage: Storage = "mcap" if files[0].suffix == ".mcap" else "sqlite3"
    if not force and (counts := _readable(path)) is not None:
        return RepairReport(path, storage, already_readable=True, counts=counts)

    aside = _aside_path(path)
    path.rename(aside)
    salvage = _Salvage()
    report = RepairReport(path, storage)
    try:
        with BagWriter(path, storage, flush_interval=3600.0, fsync=False) as out:
            for file in storage_files(aside):
                items = _salvage_mcap(file, salvage) if file.suffix == ".mcap" else _salvage_sqlite(file, salvage)
                for item in items:
                    if isinstance(item, _Topic):
                        if not out.has_topic(item.name):
                            out.add_topic(item.name, item.msgtype, item.qos, msgdef=item.msgdef, rihs01=item.rihs01)
                    else:
                        out.write(item.topic, item.timestamp_ns, item.data)
            out.set_custom_data("prosthesis_stack.repaired", "true")
            report.counts = out.counts
        if not any(report.counts.values()):  # keep the original: it may be worth a closer look
            why = f" ({salvage.stop_reason})" if salvage.stop_reason else ""
            msg = f"{path}: no message could be recovered{why}; the bag is left as it was"
            raise BagError(msg)
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)
        aside.rename(path)
        raise
    report.dropped_bytes = salvage.dropped_bytes
    report.stop_reason = salvage.stop_reason
    if keep_original:
        report.kept_original = aside
    else:
        shutil.rmtree(aside)
    return report
