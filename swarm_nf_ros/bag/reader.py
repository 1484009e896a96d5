"""Reading bags, intact or damaged: every message that is on disk, in file order.

The reader walks the MCAP records itself (no index needed), so a bag whose recorder was killed
still yields every complete chunk. A damaged stretch costs only the records it touches: the
walk goes on at the next chunk, schema, channel or metadata record that reads whole. A message
that does not decode is counted per topic and skipped. :meth:`BagReader.problems` says what was
wrong; nothing here raises for damage found inside the file.
"""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import struct
import zlib
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Schema

from swarm_nf_ros.bag.description import RunDescription
from swarm_nf_ros.bag.mcap_file import MAGIC
from swarm_nf_ros.bag.writer import BagError, BagWriter, QosSpec
from swarm_nf_ros.errors import describe_os_error

__all__ = [
    "DAMAGE", "NO_CHANNEL", "BagReader", "ChunkInfo", "Decoder", "RawMessage", "decoded",
    "recover",
]

DAMAGE: tuple[type[Exception], ...] = (
    McapError, EOFError, ValueError, KeyError, struct.error, zstandard.ZstdError, RuntimeError,
    OSError, MemoryError, OverflowError)
"""What the ``mcap`` library's readers raise on a damaged file (a cut record, a bad CRC, a
chunk that does not decompress: lz4 raises RuntimeError; a length that asks for more memory
than there is)."""

MAX_METADATA_BYTES = 4 * 2**20
"""A metadata.yaml larger than this is not read (a 64-agent run's is some 150 KiB)."""
MAX_RECORD_BYTES = 2**30
"""A record, or a chunk's content, claiming more than this is taken as damage."""
MAX_PROBLEM_LINES = 4
"""Damage lines :meth:`BagReader.problems` names; the rest are counted."""

NO_CHANNEL = "(no channel record)"
"""The topic under which messages whose channel is not on disk are counted."""

_HEAD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_MESSAGE_INDEX, _OP_METADATA, _OP_DATA_END = 7, 0x0C, 0x0F
_SUMMARY_ONLY = frozenset({_OP_FOOTER, 0x08, 0x0A, 0x0B, 0x0D, 0x0E})
"""Opcodes of the summary section (chunk, attachment and metadata indexes, statistics, summary
offsets) and the footer: the data section is over."""
_RESYNC = re.compile(rb"[\x03\x04\x06\x0c]")
"""Opcodes the walk may pick up again at after damage: schema, channel, chunk, metadata."""
_COMPRESSIONS = ("", "zstd", "lz4")


class _Unreadable(Exception):
    """A record whose fields do not read."""


class _Cursor:
    """Little-endian reads from one record's bytes; running past the end is :class:`_Unreadable`."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self.data):
            raise _Unreadable
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return int(_U16.unpack(self.take(2))[0])

    def u32(self) -> int:
        return int(_U32.unpack(self.take(4))[0])

    def u64(self) -> int:
        return int(_U64.unpack(self.take(8))[0])

    def text(self) -> str:
        try:
            return self.take(self.u32()).decode("utf-8")
        except UnicodeDecodeError:
            raise _Unreadable from None

    def text_map(self) -> dict[str, str]:
        length = self.u32()
        end = self.pos + length
        out: dict[str, str] = {}
        while self.pos < end:
            key = self.text()
            out[key] = self.text()
        if self.pos != end:
            raise _Unreadable
        return out

    @property
    def done(self) -> bool:
        return self.pos == len(self.data)


@dataclass(frozen=True)
class RawMessage:
    topic: str
    type: str
    log_time: int
    data: bytes
    schema: Schema
    ordinal: int
    """Its place among the messages on disk (0, 1, ...): the same in every walk of a bag."""


@dataclass(frozen=True)
class ChunkInfo:
    """A chunk on disk: where it starts, its compression, its size packed and unpacked."""

    offset: int
    compression: str
    compressed_size: int
    uncompressed_size: int


@dataclass(frozen=True)
class _Chunk:
    info: ChunkInfo
    crc: int
    data: bytes


@dataclass(frozen=True)
class _Metadata:
    name: str
    values: dict[str, str]


@dataclass(frozen=True)
class _Header:
    profile: str


@dataclass(frozen=True)
class _Message:
    channel_id: int
    log_time: int
    data: bytes


@dataclass(frozen=True)
class _DataEnd:
    crc: int


_Record = _Header | Schema | Channel | _Metadata | _Chunk | _Message | _DataEnd | None


def _parse(opcode: int, body: bytes) -> _Record:
    """The record of ``opcode``, or None for a kind the reader passes over; a record whose
    fields do not fill ``body`` exactly is :class:`_Unreadable`."""
    c = _Cursor(body)
    record: _Record
    if opcode == _OP_HEADER:
        record = _Header(c.text())
        c.text()
    elif opcode == _OP_SCHEMA:
        record = Schema(id=c.u16(), name=c.text(), encoding=c.text(), data=c.take(c.u32()))
    elif opcode == _OP_CHANNEL:
        record = Channel(id=c.u16(), schema_id=c.u16(), topic=c.text(),
                         message_encoding=c.text(), metadata=c.text_map())
    elif opcode == _OP_METADATA:
        record = _Metadata(c.text(), c.text_map())
    elif opcode == _OP_CHUNK:
        _start, _end, size, crc = _CHUNK_HEAD.unpack(c.take(_CHUNK_HEAD.size))
        compression = c.text()
        if compression not in _COMPRESSIONS:
            raise _Unreadable
        data = c.take(c.u64())
        record = _Chunk(ChunkInfo(0, compression, len(data), size), crc, data)
    elif opcode == _OP_MESSAGE:
        channel_id, _seq, log_time, _publish = _MESSAGE.unpack(c.take(_MESSAGE.size))
        record = _Message(channel_id, log_time, body[c.pos:])
        c.pos = len(body)
    elif opcode == _OP_DATA_END:
        record = _DataEnd(c.u32())
    elif opcode == _OP_MESSAGE_INDEX:
        c.u16()
        c.take(c.u32())
        record = None
    else:
        c.pos = len(body)
        record = None
    if not c.done:
        raise _Unreadable
    return record


def _chunk_content(chunk: _Chunk) -> bytes:
    """The chunk's records, decompressed; :class:`_Unreadable` if they do not decompress."""
    info = chunk.info
    if info.uncompressed_size > MAX_RECORD_BYTES:
        raise _Unreadable(f"claims {info.uncompressed_size} bytes of records")
    try:
        if info.compression == "zstd":
            return bytes(zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=info.uncompressed_size))
        if info.compression == "lz4":
            import lz4.frame

            return bytes(lz4.frame.decompress(chunk.data))
    except (zstandard.ZstdError, RuntimeError, MemoryError, OverflowError, ValueError) as exc:
        raise _Unreadable(f"does not decompress ({exc})") from None
    return chunk.data


@dataclass
class BagReader:
    """A bag folder (``metadata.yaml`` + ``*_0.mcap``) or one ``.mcap`` file."""

    path: Path
    mcap_path: Path = field(init=False)
    metadata: dict[str, Any] | None = field(init=False, default=None)
    """metadata.yaml's ``rosbag2_bagfile_information``, if it reads as a map."""
    damage: list[str] = field(init=False, default_factory=list)
    profile: str = field(init=False, default="")
    custom: dict[str, str] = field(init=False, default_factory=dict)
    """The run's description (scenario, agents, ...) from the bag's ``swarm_nf`` record."""
    description: RunDescription = field(init=False, default_factory=RunDescription)
    """The recorded run, from the ``swarm_nf`` record and ``metadata.yaml``'s custom data
    (which the recorder completes at close: the lost messages)."""
    size: int = field(init=False, default=0)
    intact: bool = field(init=False, default=False)
    """The file ends with the MCAP magic (it was closed)."""
    _skipped: dict[str, set[int]] = field(init=False, default_factory=dict, repr=False)
    _crc_checked: bool = field(init=False, default=False, repr=False)

    def __post_init__(self) -> None:
        path = self.path
        meta_custom: dict[str, str] = {}
        if path.is_dir():
            files = sorted(p for p in path.glob("*.mcap") if p.is_file())
            if not files:
                raise BagError(f"{path}: not a bag (no .mcap file in the folder)")
            self.mcap_path = files[0]
            meta_custom = self._read_metadata(path / "metadata.yaml")
        elif path.is_file():
            self.mcap_path = path
        else:
            raise BagError(f"{path}: no such bag")
        try:
            with open(self.mcap_path, "rb") as fh:
                head = fh.read(len(MAGIC))
                self.size = fh.seek(0, 2)
                fh.seek(max(0, self.size - len(MAGIC)))
                tail = fh.read()
        except OSError as exc:
            raise BagError(f"{self.mcap_path}: cannot read ({describe_os_error(exc)})") from None
        if not head:
            raise BagError(f"{self.mcap_path}: empty file")
        if head != MAGIC:
            raise BagError(f"{self.mcap_path}: not an MCAP file (bad magic)")
        if self.size < len(MAGIC) + _HEAD.size:
            raise BagError(f"{self.mcap_path}: {self.size} bytes, cut off before its first "
                           "record")
        # A closed file has a header, a footer and the magic at both ends: 2 x 8 + 17 + 29.
        self.intact = tail == MAGIC and self.size >= 62
        self._read_description()
        run, problems = RunDescription.read({**self.custom, **meta_custom})
        self.description = run
        for problem in problems:
            self.note(f"{self.path}: {problem}")
        if not self.intact:
            self.note(f"{self.mcap_path}: truncated (no end magic); "
                       f"`swarm-nf bag recover` rebuilds it")

    def note(self, line: str) -> None:
        """Add a line to :attr:`damage` (once)."""
        if line not in self.damage:
            self.damage.append(line)

    def _read_metadata(self, meta: Path) -> dict[str, str]:
        """Read metadata.yaml into :attr:`metadata`; returns its custom data. Whatever is wrong
        with it is damage: the messages are in the MCAP file."""
        if not meta.is_file():
            self.note(f"{self.path}: metadata.yaml is missing")
            return {}
        try:
            size = meta.stat().st_size
            if size > MAX_METADATA_BYTES:
                self.note(f"{meta}: {size} bytes, too large for rosbag2 metadata (not read)")
                return {}
            text = meta.read_bytes().decode("utf-8")
            doc = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        except OSError as exc:
            self.note(f"{meta}: cannot read ({describe_os_error(exc)})")
            return {}
        except UnicodeDecodeError:
            self.note(f"{meta}: not rosbag2 metadata (not UTF-8 text)")
            return {}
        except (yaml.YAMLError, RecursionError) as exc:
            why = getattr(exc, "problem", None) or str(exc).split("\n")[0] or type(exc).__name__
            self.note(f"{meta}: not rosbag2 metadata (not YAML: {why})")
            return {}
        info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
        if not isinstance(info, dict):
            self.note(f"{meta}: not rosbag2 metadata (no rosbag2_bagfile_information map)")
            return {}
        self.metadata = info
        custom = info.get("custom_data")
        if custom is None:
            return {}
        if not isinstance(custom, dict):
            self.note(f"{meta}: custom_data is a {type(custom).__name__}, not a map; "
                       "left out")
            return {}
        out: dict[str, str] = {}
        for key, value in custom.items():
            if isinstance(value, (str, int, float)) and not isinstance(value, bool):
                out[str(key)] = str(value)
            else:
                self.note(f"{meta}: custom_data {str(key)[:60]!r} is a "
                           f"{type(value).__name__}, not text; left out")
        return out

    def meta_text(self, key: str, default: str) -> str:
        """A text field of metadata.yaml, or ``default`` where it is missing or not text."""
        value = (self.metadata or {}).get(key)
        return value if isinstance(value, str) else default

    def _read_description(self) -> None:
        """The ``swarm_nf`` metadata record, written before the first message."""
        for record in self._records(chunks=True):
            if isinstance(record, _Header):
                self.profile = record.profile
                if self.profile != "ros2":
                    raise BagError(
                        f"{self.mcap_path}: MCAP profile {self.profile!r}, not 'ros2'")
            elif isinstance(record, _Metadata) and record.name == "swarm_nf":
                self.custom = dict(record.values)
                return
            elif isinstance(record, (_Chunk, _Message)):
                return

    def _records(self, chunks: bool = False) -> Iterator[_Record]:
        """The records on disk in file order, up to Data End; a chunk's records in its place
        (with ``chunks``, the chunk itself). Damage is noted, never raised."""
        try:
            with open(self.mcap_path, "rb") as fh:
                yield from self._walk(fh, chunks)
        except OSError as exc:
            self.note(f"{self.mcap_path}: cannot read ({describe_os_error(exc)})")

    def _walk(self, fh: BinaryIO, chunks: bool) -> Iterator[_Record]:
        pos = resume = len(MAGIC)
        while pos + _HEAD.size <= self.size:
            found = self._record_at(fh, pos)
            again = None
            if found is None:
                # Pick up again after the last record read; records passed over since (message
                # indexes) may have had a wrong length.
                again = self._resync(fh, resume)
                if again is None:
                    if self.intact or not self._cut_here(fh, pos):
                        self.note(f"{self.mcap_path}: unreadable from byte {pos} to the end")
                    return  # else the record the file was cut in: the truncation says it
                at, found = again
                self.note(f"{self.mcap_path}: bytes {min(pos, at)}-{at} unreadable, skipped")
            start = pos if again is None else again[0]
            pos, opcode, record = found
            if isinstance(record, _DataEnd):
                self._check_data_crc(fh, start, record.crc)
                return
            if opcode in _SUMMARY_ONLY:
                if self.intact:
                    self.note(f"{self.mcap_path}: no Data End record before byte {start}")
                return
            if record is None:
                continue
            resume = pos
            if isinstance(record, _Chunk) and not chunks:
                yield from self._chunk_records(record)
            else:
                yield record

    def _check_data_crc(self, fh: BinaryIO, end: int, crc: int) -> None:
        """Note a data section (bytes before Data End at ``end``) that fails its CRC."""
        if self._crc_checked or not crc:
            return
        self._crc_checked = True
        fh.seek(0)
        got = 0
        for at in range(0, end, 1 << 20):
            got = zlib.crc32(fh.read(min(1 << 20, end - at)), got)
        if got != crc:
            self.note(f"{self.mcap_path}: its data section fails its CRC (bytes in it changed)")

    def _cut_here(self, fh: BinaryIO, pos: int) -> bool:
        """The record at ``pos`` runs past the end of the file."""
        fh.seek(pos)
        head = fh.read(_HEAD.size)
        return len(head) < _HEAD.size or _HEAD.unpack(head)[1] > self.size - pos - _HEAD.size

    def _record_at(self, fh: BinaryIO, pos: int,
                   strict: bool = False) -> tuple[int, int, _Record] | None:
        """(offset after it, opcode, record) of the record at ``pos``, or None where none
        reads. A chunk whose record length is wrong is read by its own fields if its CRC
        then holds. ``strict``: only the kinds the walk picks up again at."""
        fh.seek(pos)
        head = fh.read(_HEAD.size)
        if len(head) < _HEAD.size:
            return None
        opcode, length = _HEAD.unpack(head)
        if not 1 <= opcode <= 0x0F and opcode < 0x80:
            return None  # no such record (0x80 and up are private records, passed over)
        left = self.size - pos - _HEAD.size
        if strict and opcode not in (_OP_SCHEMA, _OP_CHANNEL, _OP_CHUNK, _OP_METADATA):
            return None
        if opcode == _OP_CHUNK:
            return self._chunk_at(fh, pos, length, left)
        if length > min(left, MAX_RECORD_BYTES):
            return None
        try:
            record = _parse(opcode, fh.read(length))
        except (_Unreadable, struct.error):
            return None
        if isinstance(record, _Header) and pos != len(MAGIC):
            return None
        return pos + _HEAD.size + length, opcode, record

    def _chunk_at(self, fh: BinaryIO, pos: int, length: int,
                  left: int) -> tuple[int, int, _Record] | None:
        """The chunk at ``pos``, its size taken from its own fields."""
        fixed = _CHUNK_HEAD.size + 4  # then the compression's name, the records' length
        try:
            c = _Cursor(fh.read(fixed))
            c.take(_CHUNK_HEAD.size)
            name_length = c.u32()
            if name_length > 4:
                return None
            fh.seek(pos + _HEAD.size + fixed)
            rest = _Cursor(fh.read(name_length + 8))
            rest.take(name_length)
            own = fixed + name_length + 8 + rest.u64()
        except (_Unreadable, struct.error):
            return None
        if own > min(left, MAX_RECORD_BYTES):
            return None
        fh.seek(pos + _HEAD.size)
        try:
            record = _parse(_OP_CHUNK, fh.read(own))
        except (_Unreadable, struct.error):
            return None
        assert isinstance(record, _Chunk)
        if own != length:
            try:
                content = _chunk_content(record)
            except _Unreadable:
                return None
            if zlib.crc32(content) != record.crc:
                return None
            self.note(f"{self.mcap_path}: chunk at byte {pos}: record length {length}, its "
                       f"fields say {own} (read by its fields, its CRC holds)")
        info = ChunkInfo(pos, record.info.compression, record.info.compressed_size,
                         record.info.uncompressed_size)
        return pos + _HEAD.size + own, _OP_CHUNK, _Chunk(info, record.crc, record.data)

    def _resync(self, fh: BinaryIO, start: int) -> tuple[int, tuple[int, int, _Record]] | None:
        """The first schema, channel, chunk or metadata record at or after ``start`` that
        reads whole, with its offset; None if there is none before the end of the file."""
        block = 1 << 20
        for at in range(start, self.size, block):
            fh.seek(at)
            data = fh.read(block)
            for m in _RESYNC.finditer(data):
                found = self._record_at(fh, at + m.start(), strict=True)
                if found is not None:
                    return at + m.start(), found
        return None

    def _chunk_records(self, chunk: _Chunk) -> Iterator[_Record]:
        where = f"{self.mcap_path}: chunk at byte {chunk.info.offset}"
        try:
            content = _chunk_content(chunk)
        except _Unreadable as exc:
            self.note(f"{where} {exc}; skipped")
            return
        if chunk.crc and zlib.crc32(content) != chunk.crc:
            self.note(f"{where} fails its CRC (its messages are read as they are)")
        pos = 0
        while pos < len(content):
            if pos + _HEAD.size > len(content):
                opcode, length = 0, len(content)  # not even a record's head: unreadable
            else:
                opcode, length = _HEAD.unpack_from(content, pos)
            body_at = pos + _HEAD.size
            if length > len(content) - body_at or (
                    opcode == _OP_MESSAGE and length < _MESSAGE.size):
                self.note(f"{where}: unreadable after byte {pos} of its records")
                return
            pos = body_at + length
            if opcode == _OP_MESSAGE:
                channel_id, _seq, log_time, _publish = _MESSAGE.unpack_from(content, body_at)
                yield _Message(channel_id, log_time, content[body_at + _MESSAGE.size:pos])
            elif opcode in (_OP_SCHEMA, _OP_CHANNEL):
                try:
                    yield _parse(opcode, content[body_at:pos])
                except (_Unreadable, struct.error):
                    self.note(f"{where}: a schema or channel record does not read")

    def messages(self) -> Iterator[RawMessage]:
        """Every message on disk, in file order; a message whose channel or schema is not on
        disk is counted (under :data:`NO_CHANNEL`) and skipped."""
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        ordinal = 0
        for record in self._records():
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, _Message):
                ch = channels.get(record.channel_id)
                schema = None if ch is None else schemas.get(ch.schema_id)
                if ch is None or schema is None:
                    self._skipped.setdefault(NO_CHANNEL, set()).add(ordinal)
                else:
                    yield RawMessage(ch.topic, schema.name, record.log_time, record.data,
                                     schema, ordinal)
                ordinal += 1

    def chunks(self) -> Iterator[ChunkInfo]:
        """The chunks on disk, in file order."""
        for record in self._records(chunks=True):
            if isinstance(record, _Chunk):
                yield record.info

    def topics(self) -> dict[str, tuple[str, QosSpec]]:
        """Topic -> (type, QoS) from the channels on disk."""
        out: dict[str, tuple[str, QosSpec]] = {}
        schemas: dict[int, str] = {}
        for record in self._records():
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel) and record.schema_id in schemas:
                out[record.topic] = (schemas[record.schema_id], _qos(record))
        return out

    def skip(self, msg: RawMessage) -> None:
        """Count ``msg`` as a message that does not decode (once, however often it is read)."""
        self._skipped.setdefault(msg.topic, set()).add(msg.ordinal)

    @property
    def skipped(self) -> dict[str, int]:
        """Topic -> messages skipped as not decoding."""
        return {t: len(s) for t, s in sorted(self._skipped.items())}

    def problems(self) -> list[str]:
        """What was wrong, a line each: the damage (the first :data:`MAX_PROBLEM_LINES`, then
        how many more), then the messages skipped per topic."""
        lines = [d if len(d) <= 300 else d[:297] + "..." for d in self.damage]
        if len(lines) > MAX_PROBLEM_LINES:
            more = len(lines) - MAX_PROBLEM_LINES
            lines = [*lines[:MAX_PROBLEM_LINES], f"and {more} more damaged stretch(es)"]
        skipped = self.skipped
        if skipped:
            per_topic = ", ".join(f"{t}: {n}" for t, n in skipped.items())
            lines.append(f"{self.path}: skipped {sum(skipped.values())} message(s) that do not "
                         f"decode: {per_topic}")
        return lines


def _qos(channel: Channel) -> QosSpec:
    """The first offered QoS profile of a channel's metadata; the defaults where it does not
    read."""
    try:
        qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or [{}]
        q = qos[0] if isinstance(qos, list) and qos and isinstance(qos[0], dict) else {}
        return QosSpec(depth=int(q.get("depth", 10)),
                       reliability=str(q.get("reliability", "reliable")),
                       durability=str(q.get("durability", "volatile")))
    except (yaml.YAMLError, RecursionError, ValueError, TypeError, OverflowError):
        return QosSpec()


class Decoder:
    """CDR bytes to message objects (mcap_ros2's decoder, from the bag's schemas)."""

    def __init__(self) -> None:
        from mcap_ros2.decoder import DecoderFactory

        self._factory = DecoderFactory()
        self._decoders: dict[int, Callable[[bytes], Any] | None] = {}

    def __call__(self, msg: RawMessage) -> Any:
        """The message's content; :class:`ValueError` if it does not decode."""
        if msg.schema.id not in self._decoders:
            try:  # the schema parser prints what it cannot parse: the problems say it instead
                with contextlib.redirect_stderr(io.StringIO()):
                    decode = self._factory.decoder_for("cdr", msg.schema)
            except Exception:  # noqa: BLE001 - a schema text from disk that does not parse
                decode = None
            self._decoders[msg.schema.id] = decode
        decode = self._decoders[msg.schema.id]
        if decode is None:
            raise ValueError(f"no decoder for {msg.type}")
        try:
            return decode(msg.data)
        except Exception as exc:  # noqa: BLE001 - bytes from disk: any failure means junk
            raise ValueError(f"{msg.topic}: does not decode as {msg.type}") from exc


def decoded(
    reader: BagReader, only: Collection[str] | Callable[[str], bool] | None = None
) -> Iterator[tuple[RawMessage, Any]]:
    """Messages with their decoded content; a message that does not decode is counted
    (:meth:`BagReader.skip`) and left out. With ``only`` (topic names, or a test of a topic
    name), messages of other topics come with None instead, undecoded."""
    decode = Decoder()
    wanted: dict[str, bool] = {}
    for msg in reader.messages():
        if only is not None:
            want = wanted.get(msg.topic)
            if want is None:
                want = wanted[msg.topic] = bool(
                    only(msg.topic) if callable(only) else msg.topic in only)
            if not want:
                yield msg, None
                continue
        try:
            content = decode(msg)
        except ValueError:
            reader.skip(msg)
            continue
        yield msg, content


def recover(broken: Path, out: Path) -> tuple[Path, int, list[str]]:
    """Write every readable message of ``broken`` into a new, valid bag folder ``out``;
    returns the folder, the message count and what was wrong with ``broken``. A topic whose
    type is not installed here is left out (named in what was wrong). If ``out`` cannot be
    written (a full disk), nothing is kept of it and :class:`BagError` says why."""
    from swarm_nf_ros.bag.msgdefs import definition_text
    from swarm_nf_ros.errors import SwarmNfError

    reader = BagReader(broken)
    topics: dict[str, tuple[str, QosSpec]] = {}
    for topic, (type_name, qos) in reader.topics().items():
        try:
            definition_text(type_name)
        except SwarmNfError:
            reader.note(f"{broken}: topic {topic[:60]!r} of type {type_name[:60]!r}, not "
                         "installed here: left out")
            continue
        topics[topic] = (type_name, qos)
    messages = [m for m in reader.messages() if m.topic in topics]
    if not messages:
        raise BagError(f"{'; '.join(reader.problems()) or broken}: no readable message to "
                       "recover; nothing written")
    _check_room(out)
    writer = BagWriter(out.parent, out.name, custom_data=reader.custom)
    try:
        for topic, (type_name, qos) in topics.items():
            writer.add_topic(topic, type_name, qos)
        for msg in messages:
            writer.write(msg.topic, msg.data, msg.log_time)
        writer.close()
    except OSError as exc:
        _discard(writer)
        raise BagError(f"{writer.folder}: cannot write the recovered bag "
                       f"({describe_os_error(exc)}); nothing kept, {broken} is unchanged"
                       ) from None
    return writer.folder, len(messages), reader.problems()


MIN_FREE_BYTES = 16 * 1024
"""Free space below which :func:`recover` does not start a bag (the bag's first records would
not fit, and a writer that fails while it opens cannot be cleaned up)."""


def _check_room(out: Path) -> None:
    where = out.parent
    while not where.exists() and where != where.parent:
        where = where.parent
    try:
        free = shutil.disk_usage(where).free
    except OSError:
        return  # BagWriter says what is wrong with the folder
    if free < MIN_FREE_BYTES and not out.exists():
        raise BagError(f"{out}: cannot write the recovered bag (only {free} bytes free on "
                       f"{where}); nothing written")


def _discard(writer: BagWriter) -> None:
    """Close and remove a bag that could not be written."""
    try:
        writer._file.close()  # noqa: SLF001 - BagWriter has no way to abandon a bag
    except OSError:
        pass  # its buffer could not be flushed: the file is closed all the same
    shutil.rmtree(writer.folder, ignore_errors=True)
