"""A lean MCAP file writer: chunked, compressed (zstd, lz4) or not, indexed, with a summary.

It writes the records ``mcap.writer.Writer`` writes for a chunked file, following
https://mcap.dev/spec: Header; Schema, Channel and Metadata records; Chunks of Message records,
each followed by its Message Index records; Data End; a summary of Schemas, Channels,
Statistics, Chunk Indexes and Metadata Indexes with Summary Offsets; Footer. It exists because
the recorder's CPU time is taken from the lockstep nodes: a message is encoded with one
``struct`` call straight into the open chunk, where the library builds a record object per
message (``benchmarks/bench_bag_write.py`` compares the two). Reading stays with the ``mcap``
library, and the tests check its readers against what this writes.

Unlike the library, it writes schemas and channels as top-level records as soon as they are
added (before any chunk that uses them, so a file cut short keeps them) and a data section CRC.
A chunk goes to the OS as soon as it is full (:data:`CHUNK_SIZE` bytes); a SIGKILL loses at most
the chunk being filled.

Chunks are compressed as the ``mcap`` C++ writer that rosbag2 uses compresses them by default:
``zstd`` at its "Default" level (zstd level 1), or ``lz4`` (the LZ4 frame format the MCAP
specification names), or not at all (``none``). The writer runs in the recorder's process or in
its writer child, never in the lockstep nodes.
"""

from __future__ import annotations

import struct
import sys
import zlib
from array import array
from collections.abc import Mapping
from collections.abc import Callable
from typing import BinaryIO, Literal, get_args

__all__ = ["CHUNK_SIZE", "COMPRESSIONS", "MAGIC", "Compression", "McapFile"]

Compression = Literal["zstd", "lz4", "none"]
COMPRESSIONS: tuple[str, ...] = get_args(Compression)
"""The chunk compressions, the first the default (the project's; rosbag2's MCAP writer compresses
nothing by default)."""
ZSTD_LEVEL = 1
"""The ``mcap`` C++ library's ``CompressionLevel::Default`` for zstd."""

MAGIC = b"\x89MCAP0\r\n"
CHUNK_SIZE = 64 * 1024

# Record opcodes (https://mcap.dev/spec#opcodes).
_HEADER = 0x01
_FOOTER = 0x02
_SCHEMA = 0x03
_CHANNEL = 0x04
_MESSAGE = 0x05
_CHUNK = 0x06
_MESSAGE_INDEX = 0x07
_CHUNK_INDEX = 0x08
_STATISTICS = 0x0B
_METADATA = 0x0C
_METADATA_INDEX = 0x0D
_SUMMARY_OFFSET = 0x0E
_DATA_END = 0x0F

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""opcode, record length, channel id, sequence, log time, publish time (then the data)."""
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
_RECORD_HEAD = struct.Struct("<BQ")
_LITTLE = sys.byteorder == "little"


def _str(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw)) + raw


def _str_map(values: Mapping[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in values.items())
    return struct.pack("<I", len(body)) + body


def _u16_u64_map(values: Mapping[int, int]) -> bytes:
    body = b"".join(struct.pack("<HQ", k, v) for k, v in values.items())
    return struct.pack("<I", len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return _RECORD_HEAD.pack(opcode, len(body)) + body


class McapFile:
    """Write one MCAP file to ``stream`` (opened for binary writing, positioned at 0)."""

    def __init__(self, stream: BinaryIO, *, profile: str, library: str,
                 compression: Compression = "none") -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"chunk compression {compression!r}: not one of {COMPRESSIONS}")
        self.compression: Compression = compression
        self._compression_name = "" if compression == "none" else compression
        self._compress: Callable[[bytes | bytearray], bytes] | None = None
        if compression == "zstd":
            import zstandard

            self._compress = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
        elif compression == "lz4":
            import lz4.frame

            self._compress = lambda data: bytes(lz4.frame.compress(bytes(data)))
        self._stream = stream
        self._pos = 0
        self._data_crc = 0
        """CRC-32 of the file so far (magic included), until Data End: the data section CRC."""
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._metadata_index: list[bytes] = []
        self._chunk_index: list[bytes] = []
        self._counts: dict[int, int] = {}
        self._message_count = 0
        """Messages in the chunks written so far; likewise their earliest and latest log time."""
        self._start_time: int | None = None
        self._end_time = 0
        self._chunk = bytearray()
        self._chunk_start = 0
        self._chunk_end = 0
        self._chunk_messages = 0
        self._index: dict[int, array[int]] = {}
        self._finished = False
        self._write(MAGIC)
        self._write(_record(_HEADER, _str(profile) + _str(library)))

    def _write(self, data: bytes | bytearray, *, data_section: bool = True) -> None:
        self._stream.write(data)
        self._pos += len(data)
        if data_section:
            self._data_crc = zlib.crc32(data, self._data_crc)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A schema record; returns its id (from 1: 0 means "no schema")."""
        schema_id = len(self._schemas) + 1
        record = _record(_SCHEMA, struct.pack("<H", schema_id) + _str(name) + _str(encoding)
                         + struct.pack("<I", len(data)) + data)
        self._schemas.append(record)
        self._write(record)
        return schema_id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int,
                    metadata: Mapping[str, str]) -> int:
        """A channel record; returns its id (from 1, as the ``mcap`` library numbers them)."""
        channel_id = len(self._channels) + 1
        record = _record(_CHANNEL, struct.pack("<HH", channel_id, schema_id) + _str(topic)
                         + _str(message_encoding) + _str_map(metadata))
        self._channels.append(record)
        self._counts[channel_id] = 0
        self._write(record)
        self._stream.flush()  # a file cut short still names its channels (and their schemas)
        return channel_id

    def add_metadata(self, name: str, values: Mapping[str, str]) -> None:
        """A metadata record, indexed in the summary; goes to the OS at once."""
        self._close_chunk()
        record = _record(_METADATA, _str(name) + _str_map(values))
        self._metadata_index.append(
            _record(_METADATA_INDEX, struct.pack("<QQ", self._pos, len(record)) + _str(name)))
        self._write(record)
        self._stream.flush()

    def add_message(self, channel_id: int, sequence: int, log_time: int, data: bytes) -> None:
        """One message, with its log time as its publish time (as rosbag2 writes them)."""
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = array("Q")
        index.append(log_time)
        index.append(len(chunk))
        chunk += _MESSAGE_HEAD.pack(_MESSAGE, _MESSAGE_FIELDS + len(data), channel_id, sequence,
                                    log_time, log_time)
        chunk += data
        if self._chunk_messages == 0:
            self._chunk_start = self._chunk_end = log_time
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        self._chunk_messages += 1
        self._counts[channel_id] += 1
        if len(chunk) >= CHUNK_SIZE:
            self._close_chunk()

    def _close_chunk(self) -> None:
        """Write the chunk being filled and its message indexes; hand them to the OS."""
        if not self._chunk_messages:
            return
        records = self._chunk  # replaced by a new buffer below, so not copied
        data = records if self._compress is None else self._compress(records)
        head = (struct.pack("<QQQI", self._chunk_start, self._chunk_end, len(records),
                            zlib.crc32(records))
                + _str(self._compression_name) + struct.pack("<Q", len(data)))
        chunk_offset = self._pos
        self._write(_RECORD_HEAD.pack(_CHUNK, len(head) + len(data)) + head)
        self._write(data)
        chunk_length = self._pos - chunk_offset
        index_start = self._pos
        offsets: dict[int, int] = {}
        for channel_id, entries in self._index.items():
            if not _LITTLE:
                entries.byteswap()
            offsets[channel_id] = self._pos
            self._write(_record(_MESSAGE_INDEX, struct.pack("<HI", channel_id, 8 * len(entries))
                                + entries.tobytes()))
        self._chunk_index.append(_record(_CHUNK_INDEX, (
            struct.pack("<QQQQ", self._chunk_start, self._chunk_end, chunk_offset, chunk_length)
            + _u16_u64_map(offsets) + struct.pack("<Q", self._pos - index_start)
            + _str(self._compression_name) + struct.pack("<QQ", len(data), len(records)))))
        self._stream.flush()
        if self._start_time is None or self._chunk_start < self._start_time:
            self._start_time = self._chunk_start
        self._end_time = max(self._end_time, self._chunk_end)
        self._message_count += self._chunk_messages
        self._chunk = bytearray()
        self._index = {}
        self._chunk_messages = 0

    @property
    def time_range(self) -> tuple[int | None, int]:
        """(earliest, latest) log time of every message added so far, the open chunk's too."""
        start, end = self._start_time, self._end_time
        if self._chunk_messages:
            start = self._chunk_start if start is None else min(start, self._chunk_start)
            end = max(end, self._chunk_end)
        return start, end

    def finish(self) -> None:
        """Last chunk, Data End, summary section, Footer and the closing magic (once)."""
        if self._finished:
            return
        self._finished = True
        self._close_chunk()
        self._write(_record(_DATA_END, struct.pack("<I", self._data_crc)), data_section=False)
        summary_start = self._pos
        summary = bytearray()
        offsets = bytearray()
        statistics = _record(_STATISTICS, struct.pack(
            "<QHIIIIQQ", self._message_count, len(self._schemas), len(self._channels), 0,
            len(self._metadata_index), len(self._chunk_index), self._start_time or 0,
            self._end_time) + _u16_u64_map(self._counts))
        for opcode, group in ((_SCHEMA, self._schemas), (_CHANNEL, self._channels),
                              (_STATISTICS, [statistics]), (_CHUNK_INDEX, self._chunk_index),
                              (_METADATA_INDEX, self._metadata_index)):
            if not group:
                continue
            group_start = summary_start + len(summary)
            for record in group:
                summary += record
            offsets += _record(_SUMMARY_OFFSET, struct.pack(
                "<BQQ", opcode, group_start, summary_start + len(summary) - group_start))
        summary_offset_start = summary_start + len(summary)
        summary += offsets
        footer_head = struct.pack("<BQQQ", _FOOTER, 8 + 8 + 4, summary_start,
                                  summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._write(summary, data_section=False)
        self._write(footer_head + struct.pack("<I", crc), data_section=False)
        self._write(MAGIC, data_section=False)
        self._stream.flush()
