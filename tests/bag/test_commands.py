"""`swarm-nf bag episodes / export / info` on small bags written here, message by message."""

import json

import pytest
from rclpy.serialization import serialize_message

from swarm_nf_ros.bag.commands import episodes, export
from swarm_nf_ros.bag.description import LOST_MESSAGES, RunDescription
from swarm_nf_ros.bag.reader import BagReader
from swarm_nf_ros.bag.writer import BagError, BagWriter, QosSpec
from swarm_nf_ros.cli import main
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import EpisodeEnded, EpisodeRecord, EpisodeStarted, RunFinished
from swarm_nf_ros.ros.names import EPISODE, POSES, Status, reward_topic
from swarm_nf_ros.scenarios import get_scenario

PERIOD = 100_000_000
TYPES = {POSES: "geometry_msgs/msg/PoseArray", EPISODE: "diagnostic_msgs/msg/DiagnosticArray"}


def _pair_bag(root, name, custom, gap=0.8, steps=4):
    """Two agents side by side ``gap`` apart for one episode of ``steps`` steps; both arrive
    on the last step."""
    with BagWriter(root, name, custom) as w:
        topics = {**TYPES, **{reward_topic(i): "geometry_msgs/msg/Vector3Stamped" for i in (0, 1)}}
        for topic, type_name in topics.items():
            w.add_topic(topic, type_name, QosSpec())
        t = 1_000

        def put(topic, msg):
            nonlocal t
            w.write(topic, serialize_message(msg), t)
            t += 1

        put(EPISODE, convert.event_msg(0, EpisodeStarted(1)))
        for k in range(steps + 1):
            ns = k * PERIOD
            status = Status.START if k == 0 else Status.ARRIVED if k == steps else (
                Status.TRAVELLING)
            for i in (0, 1):
                put(reward_topic(i), convert.reward_msg(ns, 0.0 if k == 0 else -0.5, status, 1))
            put(POSES, convert.poses_msg(ns, [(float(k), 0.0), (float(k), gap)]))
        end = steps * PERIOD
        record = EpisodeRecord(1, steps, False, (steps, steps), 0)
        put(EPISODE, convert.event_msg(end, EpisodeEnded(record)))
        put(EPISODE, convert.event_msg(end, RunFinished(1, steps)))
    return root / name


def test_the_in_band_fraction_uses_the_band_the_recorded_run_had(tmp_path):
    narrow = RunDescription(scenario="t", agents=2, min_dis=0.5, max_dis=1.0).custom_data()
    (row,), damage = episodes(_pair_bag(tmp_path, "narrow", narrow))
    assert not damage and row.in_band_fraction == 1.0
    wide = RunDescription(scenario="t", agents=2, min_dis=1.5, max_dis=3.0).custom_data()
    (row,), _ = episodes(_pair_bag(tmp_path, "wide", wide))
    assert row.in_band_fraction == 0.0
    assert row.rewards == (-2.0, -2.0) and row.arrivals == (4, 4) and not row.capped


def test_without_a_recorded_band_there_is_no_in_band_fraction(tmp_path):
    """Not the band of some default scenario: a bag that does not say has no fraction."""
    (row,), damage = episodes(_pair_bag(tmp_path, "b", {"swarm_nf.scenario": "t"}))
    assert not damage and row.in_band_fraction is None
    assert row.steps == 4 and row.arrivals == (4, 4)  # the agents from the poses


def test_the_recorder_describes_the_run_as_before(tmp_path):
    """The keys and spellings bags on disk already carry."""
    scenario = get_scenario("paper-b-swarm")
    custom = RunDescription.of_scenario(scenario).custom_data()
    assert list(custom) == [f"swarm_nf.{k}" for k in (
        "scenario", "agents", "episodes", "seed", "min_dis", "max_dis", "world")]
    assert custom["swarm_nf.min_dis"] == repr(scenario.rewards.min_dis)
    back = RunDescription.from_custom({**custom, LOST_MESSAGES: '{"/clock": 3}'})
    assert back.band == (scenario.rewards.min_dis, scenario.rewards.max_dis)
    assert back.agents == 2 and back.lost_messages == {"/clock": 3}
    assert back.world == json.loads(custom["swarm_nf.world"])


def test_a_description_that_does_not_parse_names_its_key():
    with pytest.raises(BagError, match=r"swarm_nf.min_dis: cannot read 'wide'"):
        RunDescription.from_custom({"swarm_nf.min_dis": "wide"})


def test_export_writes_csv_or_json_lines(tmp_path, capsys):
    bag = _pair_bag(tmp_path, "b", {})
    text, damage = export(bag, POSES)
    lines = text.splitlines()
    assert not damage and len(lines) == 1 + 5
    assert lines[0].split(",")[:4] == [
        "log_time_ns", "header.stamp.sec", "header.stamp.nanosec", "header.frame_id"]
    text, _ = export(bag, POSES, "json")
    rows = [json.loads(line) for line in text.splitlines()]
    assert len(rows) == 5 and rows[2]["poses.1.position.y"] == 0.8
    assert rows[2]["header.stamp.nanosec"] == 2 * PERIOD
    assert main(["bag", "export", str(bag), "--topic", POSES, "--json"]) == 0
    assert capsys.readouterr().out.strip() == text
    assert main(["bag", "export", str(bag), "--topic", POSES, "--csv"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[0] == lines[0]


def test_export_refuses_two_formats_at_once(tmp_path, capsys):
    bag = _pair_bag(tmp_path, "b", {})
    assert main(["bag", "export", str(bag), "--topic", POSES, "--csv", "--json"]) == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_export_of_a_topic_with_no_messages_is_an_error(tmp_path, capsys):
    bag = _pair_bag(tmp_path, "b", {})
    assert main(["bag", "export", str(bag), "--topic", "/nope"]) == 2
    assert "no messages on topic /nope" in capsys.readouterr().err


def test_info_reads_the_description(tmp_path, capsys):
    custom = RunDescription(scenario="pair", agents=2, episodes=9).custom_data()
    assert main(["bag", "info", str(_pair_bag(tmp_path, "b", custom))]) == 0
    out = capsys.readouterr().out
    assert "Scenario:          pair" in out and "Agents:            2" in out
    assert "Episodes:          1 recorded (of 9 planned)" in out
    assert BagReader(tmp_path / "b").description.episodes == 9


def test_the_bag_tools_and_the_protocols_import_no_rclpy():
    """They read and describe bags where no ROS is installed, and are tested without one."""
    import subprocess
    import sys

    modules = ["swarm_nf_ros.bag.commands", "swarm_nf_ros.bag.plot", "swarm_nf_ros.bag.reader",
               "swarm_nf_ros.bag.writer_process", "swarm_nf_ros.ros.lockstep",
               "swarm_nf_ros.ros.pairing", "swarm_nf_ros.ros.events", "swarm_nf_ros.progress"]
    code = (f"import sys\nfor m in {modules!r}: __import__(m)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosidl_parser')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
