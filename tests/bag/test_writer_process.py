import os
import select
import signal
import subprocess
import sys
import textwrap

import pytest
import yaml
from mcap.reader import make_reader

from swarm_nf_ros.bag.writer import BagError, BagWriter, QosSpec
from swarm_nf_ros.bag.writer_process import BagWriterProcess

CLOCK = "rosgraph_msgs/msg/Clock"
POSES = "geometry_msgs/msg/PoseArray"


def _cdr(i: int, size: int) -> bytes:
    return b"\x00\x01\x00\x00" + i.to_bytes(4, "little") + bytes(size)


def _fill(w, n: int) -> None:
    w.add_topic("/clock", CLOCK, QosSpec(depth=100))
    w.add_topic("/swarm/poses", POSES, QosSpec(depth=100, durability="transient_local"))
    for i in range(n):
        w.write("/clock", _cdr(i, 4), 1_000 + 2 * i)
        w.write("/swarm/poses", _cdr(i, 120 + i % 7), 1_001 + 2 * i)
        if i % 37 == 0:
            w.flush()
    w.set_custom("swarm_nf.lost_messages", "{}")


def _messages(bag):
    with open(bag / f"{bag.name}_0.mcap", "rb") as fh:
        reader = make_reader(fh)
        return [(c.topic, m.log_time, m.sequence, m.data) for _, c, m in reader.iter_messages()]


def _info(bag):
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_the_child_writes_the_same_bag_as_the_writer(tmp_path):
    with BagWriter(tmp_path, "direct", {"swarm_nf.scenario": "t"}) as w:
        _fill(w, 3000)
    w = BagWriterProcess(tmp_path, "child", {"swarm_nf.scenario": "t"})
    _fill(w, 3000)
    w.close()
    w.close()  # twice is fine
    assert _messages(tmp_path / "child") == _messages(tmp_path / "direct")
    direct, child = _info(tmp_path / "direct"), _info(tmp_path / "child")
    assert child["message_count"] == 6000
    assert child["custom_data"] == direct["custom_data"] == {
        "swarm_nf.scenario": "t", "swarm_nf.lost_messages": "{}"}
    assert child["topics_with_message_count"] == direct["topics_with_message_count"]


def test_an_existing_bag_is_refused_in_one_line(tmp_path):
    (tmp_path / "b").mkdir()
    with pytest.raises(BagError, match=r"b exists already, not overwriting$"):
        BagWriterProcess(tmp_path, "b")


def test_the_bag_is_finalised_when_its_parent_dies(tmp_path):
    """SIGKILL of the recording process: the child still closes the bag with what it got."""
    script = textwrap.dedent(f"""
        import os, signal
        from swarm_nf_ros.bag.writer import QosSpec
        from swarm_nf_ros.bag.writer_process import BagWriterProcess
        w = BagWriterProcess({str(tmp_path)!r}, "b")
        w.add_topic("/clock", {CLOCK!r}, QosSpec())
        for i in range(500):
            w.write("/clock", b"\\x00\\x01\\x00\\x00" + bytes(8), 1000 + i)
        w.flush()
        w.write("/clock", b"never sent", 5000)
        print(w._proc.pid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", script], timeout=60, stdout=subprocess.PIPE)
    assert proc.returncode == -signal.SIGKILL
    try:
        child = os.pidfd_open(int(proc.stdout))
    except ProcessLookupError:
        child = None  # already gone
    if child is not None:
        ended, _, _ = select.select([child], [], [], 30)  # readable once the process has ended
        os.close(child)
        assert ended, "the orphaned writer did not end"
    assert (tmp_path / "b" / "metadata.yaml").exists()
    assert _info(tmp_path / "b")["message_count"] == 500
    assert [t for _, t, _, _ in _messages(tmp_path / "b")] == list(range(1000, 1500))


def test_the_child_ignores_the_interrupt_its_process_group_gets(tmp_path):
    w = BagWriterProcess(tmp_path, "b")
    _fill(w, 100)
    w.flush()
    os.kill(w._proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the whole group
    _fill(w, 100)
    w.close()
    assert _info(tmp_path / "b")["message_count"] == 400
