"""Bags this project writes, read back by readers it did not write, and the bad-input ladder."""

import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from swarm_nf_ros.bag.reader import BagReader
from swarm_nf_ros.bag.writer import BagError, BagWriter, QosSpec
from swarm_nf_ros.cli import main

CLOCK = "rosgraph_msgs/msg/Clock"


def _clock_cdr(sec: int) -> bytes:
    return b"\x00\x01\x00\x00" + sec.to_bytes(4, "little") + (0).to_bytes(4, "little")


def _write(root: Path, name: str, n: int) -> Path:
    with BagWriter(root, name, {"swarm_nf.scenario": "test", "swarm_nf.agents": "1"}) as w:
        w.add_topic("/clock", CLOCK, QosSpec(depth=50, durability="transient_local"))
        for i in range(n):
            w.write("/clock", _clock_cdr(i), 1_000 + i)
    return root / name


def test_writer_output_reads_back_with_rosbags_and_mcap_ros2(tmp_path):
    bag = _write(tmp_path, "b", 500)
    assert sorted(p.name for p in bag.iterdir()) == ["b_0.mcap", "metadata.yaml"]
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        (conn,) = reader.connections
        assert conn.msgtype == CLOCK and conn.msgcount == 500
        secs = [reader.deserialize(raw, conn.msgtype).clock.sec for _, _, raw in reader.messages()]
    assert secs == list(range(500))
    with open(bag / "b_0.mcap", "rb") as fh:
        mcap = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert mcap.get_header().profile == "ros2"
        summary = mcap.get_summary()
        (schema,) = summary.schemas.values()
        assert schema.name == CLOCK and schema.encoding == "ros2msg"
        assert b"\nMSG: builtin_interfaces/Time\n" in schema.data
        (channel,) = summary.channels.values()
        assert channel.message_encoding == "cdr"
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        assert "transient_local" in channel.metadata["offered_qos_profiles"]
        assert "rosbag2" in {m.name for m in mcap.iter_metadata()}
        assert len(list(mcap.iter_decoded_messages())) == 500


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_bag_info_shows_the_chunk_compression(tmp_path, capsys, compression):
    with BagWriter(tmp_path, "c", {"swarm_nf.scenario": "test"}, compression=compression) as w:
        w.add_topic("/clock", CLOCK, QosSpec(depth=50))
        for i in range(20_000):
            w.write("/clock", _clock_cdr(i), 1_000 + i)
    assert main(["bag", "info", str(tmp_path / "c")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("Compression:"))
    assert line.startswith(f"Compression:       {compression} (chunks: ")
    if compression != "none":
        ratio = float(line.rsplit(", ", 1)[1].rstrip("x)"))
        assert ratio > 2  # /clock messages differ in a few bytes only
    with AnyReader([tmp_path / "c"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        secs = [r.deserialize(raw, c.msgtype).clock.sec for c, _, raw in r.messages()]
    assert secs == list(range(20_000))


def test_an_unknown_bag_compression_is_refused(tmp_path, capsys):
    with pytest.raises(BagError, match="bag compression 'gzip': must be one of zstd, lz4, none"):
        BagWriter(tmp_path, "g", compression="gzip")  # type: ignore[arg-type]
    assert not (tmp_path / "g").exists()
    assert main(["run", "--bag-compression", "gzip"]) == 2
    assert "invalid choice: 'gzip'" in capsys.readouterr().err


def test_a_bag_never_overwrites(tmp_path):
    _write(tmp_path, "b", 1)
    with pytest.raises(BagError, match="exists already, not overwriting"):
        BagWriter(tmp_path, "b")


def test_info_reports_messages_the_recorder_lost(tmp_path, capsys):
    with BagWriter(tmp_path, "lossy", {"swarm_nf.scenario": "test"}) as w:
        w.add_topic("/clock", CLOCK, QosSpec(depth=50))
        w.write("/clock", _clock_cdr(0), 1_000)
        w.set_custom("swarm_nf.lost_messages", '{"/clock": 7, "/swarm/poses": 5}')
    assert main(["bag", "info", str(tmp_path / "lossy")]) == 0
    out = capsys.readouterr().out
    assert "Lost messages:     12 (7 on /clock, 5 on /swarm/poses)" in out
    assert main(["bag", "info", str(_write(tmp_path, "whole", 3))]) == 0
    assert "Lost messages" not in capsys.readouterr().out


def _one_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ERROR: "), err
    return err[0]


def test_bad_input_ladder(tmp_path, capsys):
    (tmp_path / "notabag").mkdir()
    assert main(["bag", "info", str(tmp_path / "notabag")]) == 2
    assert "not a bag" in _one_error(capsys)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    assert main(["bag", "info", str(empty)]) == 2
    assert "empty file" in _one_error(capsys)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello, this is not mcap")
    assert main(["bag", "info", str(junk)]) == 2
    assert "bad magic" in _one_error(capsys)
    other = tmp_path / "other.mcap"
    with open(other, "wb") as fh:
        w = Writer(fh)
        w.start(profile="x-other", library="test")
        w.finish()
    assert main(["bag", "info", str(other)]) == 2
    assert "profile 'x-other'" in _one_error(capsys)
    bag = _write(tmp_path, "nometa", 10)
    (bag / "metadata.yaml").unlink()
    assert main(["bag", "info", str(bag)]) == 2
    out = capsys.readouterr()
    assert "Messages:          10" in out.out and "metadata.yaml is missing" in out.err


def test_truncated_bag_reports_what_is_readable(tmp_path, capsys):
    bag = _write(tmp_path, "whole", 20_000)
    data = (bag / "whole_0.mcap").read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut_0.mcap").write_bytes(data[: len(data) // 2])
    assert main(["bag", "info", str(cut)]) == 2
    out = capsys.readouterr()
    count = int(next(l for l in out.out.splitlines() if l.startswith("Messages:")).split()[1])
    assert 0 < count < 20_000
    assert "truncated" in out.err


def test_sigkill_then_recover(tmp_path):
    script = textwrap.dedent(f"""
        import os, signal
        from swarm_nf_ros.bag.writer import BagWriter, QosSpec
        w = BagWriter({str(tmp_path)!r}, "killed", {{"swarm_nf.scenario": "test"}})
        w.add_topic("/clock", "{CLOCK}", QosSpec())
        for i in range(30_000):
            w.write("/clock", b"\\x00\\x01\\x00\\x00" + i.to_bytes(4, "little") + bytes(4), i)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", script], timeout=60)
    assert proc.returncode == -signal.SIGKILL
    broken = tmp_path / "killed"
    assert not (broken / "metadata.yaml").exists()
    assert main(["bag", "recover", str(broken), str(tmp_path / "fixed")]) == 0
    with AnyReader([tmp_path / "fixed"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        secs = [r.deserialize(raw, c.msgtype).clock.sec for c, _, raw in r.messages()]
    # Every complete chunk survived: at most one chunk (64 KiB, ~1800 such messages) is lost.
    assert secs == list(range(len(secs))) and 30_000 - len(secs) < 64 * 1024 // 36
    assert BagReader(tmp_path / "fixed").custom["swarm_nf.scenario"] == "test"
