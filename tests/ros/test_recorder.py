"""The recorder in a real run: the bag holds every topic, decodable by two outside readers."""

import json
import time

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from swarm_nf_ros.bag.commands import episodes
from swarm_nf_ros.bag.reader import BagReader, decoded
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.ros.events import EpisodeRecord
from swarm_nf_ros.ros.testing import running_system


def _recorded_run(tmp_path, domain_id, name, seed=4, agent_params=None, recorder_params=None):
    with running_system("paper-b-individual", episodes=3, seed=seed,
                        overrides=["world.max_steps=150"], domain_id=domain_id,
                        agent_params=agent_params, bag_root=tmp_path, bag_name=name,
                        recorder_params=recorder_params) as system:
        result = system.wait_finished(timeout_s=60)
    assert result.error is None and result.bag == tmp_path / name
    return result.bag, list(result.episodes)


def test_recorded_bag_decodes_and_matches_the_episode_events(tmp_path, domain_id):
    before = time.time_ns()
    bag, records = _recorded_run(tmp_path, domain_id, "rec")
    after = time.time_ns()
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        topics = {c.topic for c in reader.connections}
        counts = {}
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert topics == {"/clock", "/swarm/poses", "/swarm/episode", "/swarm/markers", *(
        f"/agent_{i}/{t}" for i in range(2) for t in ("reward", "action", "diagnostics"))}
    steps = sum(r.steps for r in records)
    # One pose per step plus one per episode start.
    assert counts["/swarm/poses"] == steps + len(records)
    assert len(list(decoded(BagReader(bag)))) == sum(counts.values())
    # Drained in batches, written in order of reception, stamped when DDS received each one.
    times: dict[str, list[int]] = {}
    for m in BagReader(bag).messages():
        times.setdefault(m.topic, []).append(m.log_time)
    for topic, ts in times.items():
        assert ts == sorted(ts), topic
        assert before <= ts[0] and ts[-1] <= after, topic
    rows, damage = episodes(bag)
    assert not damage
    # The bag's summaries extend the world's records of the same episodes.
    assert [EpisodeRecord(r.episode, r.steps, r.capped, r.arrivals, r.timeouts)
            for r in rows] == records
    assert all(r.in_band_fraction is not None for r in rows)  # the band is in the metadata


def test_agents_without_diagnostics_are_recorded(tmp_path, domain_id):
    """The recorder does not wait for diagnostics that no agent publishes (it did: the world's
    start timeout named the recorder)."""
    quiet = {i: {"diagnostics": False} for i in range(2)}
    bag, records = _recorded_run(tmp_path, domain_id, "quiet", agent_params=quiet)
    counts: dict[str, int] = {}
    for m in BagReader(bag).messages():
        counts[m.topic] = counts.get(m.topic, 0) + 1
    assert "/agent_0/diagnostics" not in counts and "/agent_1/diagnostics" not in counts
    assert counts["/swarm/poses"] == sum(r.steps for r in records) + len(records)


def test_same_seed_same_payloads(tmp_path, domain_id):
    def payloads(bag):
        out = {}
        for msg, content in decoded(BagReader(bag)):
            out.setdefault(msg.topic, []).append(repr(content))
        return out

    a, _ = _recorded_run(tmp_path, domain_id, "a")
    b, _ = _recorded_run(tmp_path, domain_id, "b")
    pa, pb = payloads(a), payloads(b)
    assert pa.keys() == pb.keys()
    for topic in pa:
        assert pa[topic] == pb[topic], topic


def test_bag_plot_and_export_from_a_recorded_run(tmp_path, domain_id, capsys):
    from swarm_nf_ros.cli import main

    bag, records = _recorded_run(tmp_path, domain_id, "pics")
    assert main(["bag", "plot", str(bag), "--out", str(tmp_path / "png"), "--episodes", "1,3"]) == 0
    for name in ("learning_curve", "routes_ep1", "routes_ep3", "fuzzy_growth", "distance",
                 "markers_ep1", "markers_ep3"):
        assert (tmp_path / "png" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    # The markers drawn are the recorded ones: every 10th step of the episode and its last.
    from swarm_nf_ros.bag.plot import _episode_markers

    found = _episode_markers(bag, {1, 3})
    for e in (1, 3):
        arena, frames = found[e]
        steps = records[e - 1].steps
        assert [k for k, _ in frames] == sorted({*range(0, steps + 1, 10), steps})
        assert {m.ns for m in arena} == {"arena"}
        assert {m.ns for _, ms in frames for m in ms} == {"agents", "labels", "band", "centre",
                                                        "trails"}
    capsys.readouterr()
    assert main(["bag", "export", str(bag), "--topic", "/agent_0/reward", "--csv"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("log_time_ns,header.stamp.sec,header.stamp.nanosec")
    # One reward per step agent 0 travelled, plus one start per episode.
    travelled = sum(r.arrivals[0] or r.steps for r in records)
    assert len(lines) - 1 == travelled + len(records)
    assert main(["bag", "episodes", str(bag), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["steps"] for r in rows] == [r.steps for r in records]
    assert main(["bag", "export", str(bag), "--topic", "/agent_0/reward", "--json"]) == 0
    objects = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(objects) == travelled + len(records)
    assert objects[0]["vector.y"] == 0.0 and objects[0]["header.stamp.sec"] == 0


def test_the_recorder_compresses_as_asked_also_from_its_writer_process(tmp_path, domain_id):
    from mcap.reader import make_reader

    def chunk_compressions(bag):
        with open(next(bag.glob("*.mcap")), "rb") as fh:
            return {c.compression for c in make_reader(fh).get_summary().chunk_indexes}

    zstd, records = _recorded_run(tmp_path, domain_id, "zstd")  # the default
    lz4, _ = _recorded_run(tmp_path, domain_id, "lz4", recorder_params={
        "bag_compression": "lz4", "writer_process": True})
    assert chunk_compressions(zstd) == {"zstd"} and chunk_compressions(lz4) == {"lz4"}
    rows, damage = episodes(lz4)
    assert not damage and [r.steps for r in rows] == [r.steps for r in records]


def test_a_bad_bag_compression_parameter_is_refused(tmp_path, domain_id):
    with pytest.raises(ConfigError, match="parameter bag_compression: must be one of zstd, lz4, "
                       "none, got 'gzip'"):
        _recorded_run(tmp_path, domain_id, "bad", recorder_params={"bag_compression": "gzip"})


def test_the_recorder_reads_a_rewards_status_and_a_markers_writer_from_their_bytes():
    """What the progress needs of a reward (its stamp, status, episode) and of a marker array
    (its stamp, the arena's or a frame), read from the CDR the nodes send."""
    from rclpy.serialization import serialize_message

    from swarm_nf_ros.ros import convert
    from swarm_nf_ros.ros.names import Status
    from swarm_nf_ros.ros.recorder import _marker_from_cdr, _reward_from_cdr
    from swarm_nf_ros.ros.scene import Scene
    from swarm_nf_ros.scenarios import get_scenario

    for status, crashed in ((Status.START, False), (Status.ARRIVED, False),
                            (Status.TRUNCATED, True), (Status.TRAVELLING, True)):
        cdr = serialize_message(convert.reward_msg(12_300_000_000, -0.5, status, 7, crashed))
        assert _reward_from_cdr(cdr) == (12_300_000_000, status, 7)
    sc = get_scenario("paper-b-swarm")
    scene = Scene(sc.world, sc.rewards)
    assert _marker_from_cdr(convert.markers_cdr(5 * 10**8, scene.arena())) == (5 * 10**8, True)
    scene.start_episode()
    frame = convert.markers_cdr(6 * 10**8, scene.frame([(1.0, 2.0), (3.0, 4.0)]))
    assert _marker_from_cdr(frame) == (6 * 10**8, False)
    for junk in (b"", b"\x00\x01\x00\x00", b"\x00\x01\x00\x00" + bytes(7), b"\xff" * 40):
        assert _reward_from_cdr(junk) is None
        assert _marker_from_cdr(junk) is None


def test_a_flood_lost_on_the_episode_topic_is_the_foreigners_only_if_the_worlds_record_is_in(
    tmp_path,
):
    """Losses on /swarm/episode with a foreign publisher there are set apart (metadata, not a
    failure) only when every event of the world's own record is in the bag; one missing world
    event, no foreign publisher there, or a loss on another topic stays the recorder's loss."""
    from collections import Counter
    from types import SimpleNamespace

    from swarm_nf_ros.ros.events import EventFileReader, EpisodeStarted, RunFinished, event_line
    from swarm_nf_ros.ros.policy import WORLD, Foreign
    from swarm_nf_ros.ros.recorder import RecorderNode, _event_key
    from swarm_nf_ros.ros.recorder_loss import LostMessages
    from swarm_nf_ros.ros.topics import EPISODE, POSES

    world = [(100, EpisodeStarted(1, 0)), (900, RunFinished(1, 8))]

    def node(lost, in_bag, foreign_topic=EPISODE):
        path = tmp_path / "world.events.jsonl"
        path.write_text("".join(event_line(e, ns, 0.0) for ns, e in world))
        losses = LostMessages()
        losses.lost.update(lost)
        custom: dict[str, str] = {}
        foreign = Foreign(foreign_topic, "/", "forger", WORLD)
        fake = SimpleNamespace(
            losses=losses, _record=EventFileReader(path),
            guard=SimpleNamespace(foreign={foreign.describe(): foreign}),
            _events_written=Counter(_event_key(ns, e) for ns, e in in_bag),
            writer=SimpleNamespace(set_custom=custom.__setitem__),
            get_logger=lambda: SimpleNamespace(warning=lambda _line: None),
        )
        return RecorderNode._world_losses(fake), custom

    forged = (0, RunFinished(1, 1))
    left, custom = node({EPISODE: 40}, [*world, forged, world[0]])
    assert left == {} and json.loads(custom["swarm_nf.foreign_lost_messages"]) == {EPISODE: 40}
    left, custom = node({EPISODE: 40, POSES: 2}, world)
    assert left == {POSES: 2} and "swarm_nf.foreign_lost_messages" in custom
    assert node({EPISODE: 40}, [world[0], forged])[0] == {EPISODE: 40}
    assert node({EPISODE: 40}, world, foreign_topic=POSES)[0] == {EPISODE: 40}
