"""A recorder stopped mid-run for longer than Fast DDS's shared-memory health check (1 s):
it is not cut off. With the world waiting for it, the run ends exit 0 with every step in the
bag; with the world not waiting, what it lost is counted and the bag is still finished."""

import json
import os
import signal
import time
from pathlib import Path

import yaml

from swarm_nf_ros.ros.runtime import spin_until
from tests.ros.test_launch import (
    _assert_every_step_recorded,
    _child,
    _launch_recorded,
    _watching,
)

STOP_S = 3.0


def _stop_recorder(domain_id: int, root: Path, *extra: str) -> tuple[int, str, Path, int]:
    """A recorded 12-trial run whose recorder is stopped for :data:`STOP_S` once the first
    episode has ended; the launcher's exit code, its stderr, its output folder, and how many
    steps the world made while the recorder was stopped."""
    launcher, out = _launch_recorded(domain_id, root, 12, "stopped", *extra)
    with _watching(domain_id, launcher) as watch:
        assert spin_until(watch.executor, lambda: watch.kinds.count("end") >= 1, 120)
        recorder = _child(launcher.pid, "swarm_nf_ros.ros.recorder")
        ticks, stopped_at = watch.ticks, time.monotonic()
        os.kill(recorder, signal.SIGSTOP)
        try:
            spin_until(watch.executor, lambda: time.monotonic() - stopped_at >= STOP_S,
                       STOP_S + 1)
            during = watch.ticks - ticks
        finally:
            os.kill(recorder, signal.SIGCONT)
        _, stderr = launcher.communicate(timeout=300)
    return launcher.returncode, stderr, out, during


def test_a_recorder_stopped_for_3_s_holds_the_world_and_records_every_step(domain_id, tmp_path):
    code, stderr, out, during = _stop_recorder(domain_id, tmp_path)
    assert during <= 91, f"the world made {during} steps past a stopped recorder"
    assert code == 0, stderr[-4000:]
    bag = tmp_path / "bags" / "stopped"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert "swarm_nf.lost_messages" not in meta["custom_data"]
    record = json.loads((out / "run.json").read_text())
    assert record["end"] == "finished" and len(record["episodes"]) == 12
    _assert_every_step_recorded(bag)


def test_a_recorder_that_lost_messages_still_finishes_its_bag(domain_id, tmp_path):
    """The world not waiting for it (``--recorder-window 0``): DDS drops what the writers no
    longer hold. The recorder counts the loss per topic from the writers' sequence numbers,
    finishes the bag and fails in one line naming it. Or, in some runs (docs/bags.md: Fast
    DDS's shared-memory health check), the world's writers never reach it again: it then ends
    by its world timeout, saying it was cut off, with the bag finished all the same."""
    code, stderr, out, during = _stop_recorder(domain_id, tmp_path, "--recorder-window", "0")
    assert during > 150, f"too few steps ({during}) while stopped to lose any"
    assert code == 1, stderr[-4000:]
    failed = [line for line in stderr.splitlines() if line.startswith("ERROR: ")]
    assert len(failed) == 1 and failed[0].startswith("ERROR: recorder: "), stderr[-4000:]
    cut_off = "while it is still on the graph: the recorder was cut off" in failed[0]
    assert cut_off or ("message(s) lost (" in failed[0] and "/swarm/poses: " in failed[0]), \
        failed[0]
    assert "killed by SIGKILL" not in stderr
    bag = tmp_path / "bags" / "stopped"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    lost = json.loads(meta["custom_data"].get("swarm_nf.lost_messages", "{}"))
    recorded = {t["topic_metadata"]["name"]: t["message_count"]
                for t in meta["topics_with_message_count"]}
    record = json.loads((out / "run.json").read_text())
    states = sum(e["steps"] for e in record["episodes"]) + len(record["episodes"])
    for topic in ("/swarm/poses", "/clock"):  # one a step: recorded and lost are all of them
        if cut_off:  # what came after its last message is neither recorded nor counted
            assert recorded[topic] + lost.get(topic, 0) < states, topic
        else:
            assert lost[topic] > 0 and recorded[topic] + lost[topic] == states, topic
    if not cut_off:
        assert recorded["/swarm/episode"] >= 2 * 12 + 1, "it heard the run to its end"
