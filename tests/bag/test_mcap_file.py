"""The project's MCAP writer, checked by the ``mcap`` library's readers and against its writer."""

import io
import struct
import zlib

import pytest
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Chunk, Message
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from swarm_nf_ros.bag.mcap_file import CHUNK_SIZE, McapFile

TOPICS = ["/clock", "/poses", "/agent_0/action"]


def _messages(n: int) -> list[tuple[int, int, bytes]]:
    """(channel, log time, data): sizes that vary and log times that sometimes go back."""
    return [(k % 3, 1_000 + 10 * k - (25 if k % 7 == 3 else 0), bytes([k % 251]) * (8 + k % 90))
            for k in range(n)]


def _ours(messages: list[tuple[int, int, bytes]], compression: str = "none") -> bytes:
    buf = io.BytesIO()
    out = McapFile(buf, profile="ros2", library="test", compression=compression)
    out.add_metadata("first", {"scenario": "x"})
    schema = out.add_schema("rosgraph_msgs/msg/Clock", "ros2msg", b"builtin_interfaces/Time clock")
    ids = [out.add_channel(topic, "cdr", schema, {"topic_type_hash": "RIHS01_0"})
           for topic in TOPICS]
    seq = [0, 0, 0]
    for ch, t, data in messages:
        out.add_message(ids[ch], seq[ch], t, data)
        seq[ch] += 1
    out.add_metadata("last", {"k": "v"})
    out.finish()
    return buf.getvalue()


def _library(messages: list[tuple[int, int, bytes]],
             compression: CompressionType = CompressionType.NONE) -> bytes:
    buf = io.BytesIO()
    writer = Writer(buf, chunk_size=CHUNK_SIZE, compression=compression)
    writer.start(profile="ros2", library="test")
    writer.add_metadata("first", {"scenario": "x"})
    schema = writer.register_schema(name="rosgraph_msgs/msg/Clock", encoding="ros2msg",
                                    data=b"builtin_interfaces/Time clock")
    ids = [writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema,
                                   metadata={"topic_type_hash": "RIHS01_0"}) for topic in TOPICS]
    seq = [0, 0, 0]
    for ch, t, data in messages:
        writer.add_message(ids[ch], log_time=t, data=data, publish_time=t, sequence=seq[ch])
        seq[ch] += 1
    writer.add_metadata("last", {"k": "v"})
    writer.finish()
    return buf.getvalue()


def _read(raw: bytes, reader_cls: type) -> list[tuple[str, int, int, int, bytes]]:
    reader = reader_cls(io.BytesIO(raw), validate_crcs=True)
    return [(c.topic, m.sequence, m.log_time, m.publish_time, m.data)
            for _, c, m in reader.iter_messages(log_time_order=False)]


def test_the_library_reads_back_what_its_own_writer_wrote():
    messages = _messages(6000)
    ours, theirs = _ours(messages), _library(messages)
    for reader_cls in (NonSeekingReader, SeekingReader):
        assert _read(ours, reader_cls) == _read(theirs, reader_cls)
    a, b = SeekingReader(io.BytesIO(ours)), SeekingReader(io.BytesIO(theirs))
    sa, sb = a.get_summary(), b.get_summary()
    assert sa is not None and sb is not None
    assert sa.statistics == sb.statistics
    assert sa.statistics.chunk_count > 3 and sa.statistics.message_count == 6000
    assert sa.schemas == sb.schemas and sa.channels == sb.channels
    # (chunk boundaries differ: the library also puts schemas and channels into the first chunk)
    assert all(i.uncompressed_size < CHUNK_SIZE + 200 for i in sa.chunk_indexes)
    assert [m.name for m in a.iter_metadata()] == [m.name for m in b.iter_metadata()]
    assert a.get_header() == b.get_header()


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_compressed_chunks_read_back_as_the_librarys_own(compression):
    messages = _messages(6000)
    ours = _ours(messages, compression)
    theirs = _library(messages, CompressionType[compression.upper()])
    plain = _ours(messages)
    for reader_cls in (NonSeekingReader, SeekingReader):
        assert _read(ours, reader_cls) == _read(theirs, reader_cls) == _read(plain, reader_cls)
    summary = SeekingReader(io.BytesIO(ours)).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 3
    for index in summary.chunk_indexes:
        assert index.compression == compression
        assert index.compressed_size < index.uncompressed_size <= CHUNK_SIZE + 200
    assert len(ours) < len(plain) / 2  # the messages repeat bytes: they compress
    chunks = [r for r in StreamReader(io.BytesIO(ours), emit_chunks=True, validate_crcs=True)
              .records if isinstance(r, Chunk)]
    assert [c.compression for c in chunks] == [compression] * len(chunks)
    assert [(c.uncompressed_size, len(c.data)) for c in chunks] == [
        (i.uncompressed_size, i.compressed_size) for i in summary.chunk_indexes]


def test_an_unknown_compression_is_refused():
    with pytest.raises(ValueError, match="chunk compression 'gzip'"):
        McapFile(io.BytesIO(), profile="ros2", library="test", compression="gzip")  # type: ignore


def test_indexes_point_at_the_records():
    raw = _ours(_messages(3000))
    reader = SeekingReader(io.BytesIO(raw), validate_crcs=True)
    # Time-ordered and topic-filtered reading goes through the chunk and message indexes.
    times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=True)]
    assert times == sorted(t for _, t, _ in _messages(3000))
    poses = [m.sequence for _, _, m in reader.iter_messages(topics=["/poses"])]
    assert poses == list(range(1000))
    summary = reader.get_summary()
    assert summary is not None
    for index in summary.chunk_indexes:
        assert raw[index.chunk_start_offset] == 0x06  # a Chunk record
        for offset in index.message_index_offsets.values():
            assert raw[offset] == 0x07  # a Message Index record
        end = index.chunk_start_offset + index.chunk_length
        assert index.message_index_length == sum(
            9 + struct.unpack_from("<Q", raw, o + 1)[0] for o in index.message_index_offsets.values())
        assert raw[end] == 0x07


def test_footer_crc_covers_the_summary():
    raw = _ours(_messages(500))
    footer_at = len(raw) - 8 - (1 + 8 + 8 + 8 + 4)
    opcode, _length, summary_start, summary_offset_start, crc = struct.unpack_from(
        "<BQQQI", raw, footer_at)
    assert opcode == 0x02 and summary_start < summary_offset_start < footer_at
    assert crc == zlib.crc32(raw[summary_start:footer_at + 1 + 8 + 8 + 8])
    list(StreamReader(io.BytesIO(raw), validate_crcs=True).records)  # chunk and data CRCs


def test_a_flipped_byte_fails_the_crc_checks():
    raw = _ours(_messages(500))
    reader = SeekingReader(io.BytesIO(raw))
    summary = reader.get_summary()
    assert summary is not None
    index = summary.chunk_indexes[0]
    broken = bytearray(raw)
    broken[index.chunk_start_offset + index.chunk_length - 5] ^= 0xFF  # inside a message's data
    with pytest.raises(CRCValidationError):
        list(StreamReader(io.BytesIO(bytes(broken)), validate_crcs=True).records)
    data_end = summary.chunk_indexes[-1].chunk_start_offset - 1  # a byte of the metadata record
    broken = bytearray(raw)
    broken[data_end] ^= 0x01
    with pytest.raises((CRCValidationError, McapError)):
        list(StreamReader(io.BytesIO(bytes(broken)), validate_crcs=True).records)


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_a_file_cut_mid_chunk_keeps_its_channels_and_full_chunks(compression):
    messages = _messages(4000 if compression == "none" else 12000)
    buf = io.BytesIO()
    out = McapFile(buf, profile="ros2", library="test", compression=compression)
    schema = out.add_schema("s", "ros2msg", b"")
    for topic in TOPICS:
        out.add_channel(topic, "cdr", schema, {})
    for k, (ch, t, data) in enumerate(messages):
        out.add_message(ch + 1, k, t, data)
    on_disk = buf.getvalue()  # what the OS has without finish(): the open chunk is in memory
    records = []
    with pytest.raises(EndOfFile):
        for record in StreamReader(io.BytesIO(on_disk), emit_chunks=True).records:
            records.append(record)
    assert [type(r).__name__ for r in records[:5]] == [
        "Header", "Schema", "Channel", "Channel", "Channel"]
    kept = [(m.channel_id - 1, m.log_time, m.data) for r in records if isinstance(r, Chunk)
            for m in breakup_chunk(r, validate_crc=True) if isinstance(m, Message)]
    assert sum(isinstance(r, Chunk) for r in records) >= 3
    assert kept == messages[:len(kept)]
    lost = sum(1 + 8 + 22 + len(d) for _, _, d in messages[len(kept):])
    assert 0 < lost <= CHUNK_SIZE


def test_channels_reach_the_file_before_any_message(tmp_path):
    path = tmp_path / "x.mcap"
    with open(path, "wb") as fh:  # buffered, as BagWriter opens it
        out = McapFile(fh, profile="ros2", library="test")
        schema = out.add_schema("s", "ros2msg", b"")
        out.add_channel("/clock", "cdr", schema, {})
        out.add_message(1, 0, 5, b"abc")
        records = []
        with pytest.raises(EndOfFile):
            for record in StreamReader(io.BytesIO(path.read_bytes())).records:
                records.append(type(record).__name__)
        assert records == ["Header", "Schema", "Channel"]
