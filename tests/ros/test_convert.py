from geometry_msgs.msg import TwistStamped

import re

import pytest

from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import (
    AgentArrived,
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    EventError,
    EventKind,
    RunAborted,
    RunFinished,
    decode_event,
    encode_event,
)
from swarm_nf_ros.ros.topics import Status


def test_stamps_are_exact_nanoseconds():
    ns = 12_345 * 100_000_000
    t = convert.stamp(ns)
    assert (t.sec, t.nanosec) == (1234, 500_000_000)
    assert convert.stamp_ns(t) == ns


def test_poses_round_trip():
    msg = convert.poses_msg(5, [(1.0, 4.0), (3.0, 1.0)])
    assert msg.header.frame_id == "arena"
    assert convert.poses_from_msg(msg) == [(1.0, 4.0), (3.0, 1.0)]


def test_reward_round_trip():
    msg = convert.reward_msg(7, -1.5, Status.ARRIVED, 3)
    assert convert.reward_from_msg(msg) == (7, -1.5, Status.ARRIVED, 3, False)


@pytest.mark.parametrize("action", [0, 1, 2, 3, None])
def test_action_round_trip(action):
    assert convert.action_from_msg(convert.action_msg(9, action)) == (9, action)


@pytest.mark.parametrize("direction", [(0.6, 0.8), (-1e-300, 1.0), (0.1234567890123, -0.9)])
def test_continuous_direction_round_trips_exactly(direction):
    assert convert.action_from_msg(convert.action_msg(9, direction), True) == (9, direction)
    assert convert.action_from_msg(convert.action_msg(9, None), True) == (9, None)


def test_continuous_direction_must_be_finite():
    msg = convert.action_msg(9, (float("nan"), 1.0))
    with pytest.raises(ValueError, match="not a direction"):
        convert.action_from_msg(msg, True)


def test_action_that_is_not_a_grid_move():
    msg = TwistStamped()
    msg.twist.linear.x = 0.5
    with pytest.raises(ValueError, match="not a grid move"):
        convert.action_from_msg(msg)


EVENTS = [
    EpisodeStarted(episode=1),
    AgentArrived(episode=2, agent=1, step=57),
    EpisodeEnded(EpisodeRecord(episode=2, steps=70, capped=True, arrivals=(None, 57), timeouts=1)),
    EpisodeEnded(EpisodeRecord(episode=3, steps=9, capped=False, arrivals=(9,), timeouts=0)),
    RunFinished(episodes=3, steps=82),
    RunAborted(error="agent_1 lost: no action for 3 steps in a row", episode=3),
]


@pytest.mark.parametrize("event", EVENTS, ids=lambda e: type(e).__name__)
def test_every_event_round_trips(event):
    assert convert.event_from_msg(convert.event_msg(3, event)) == (3, event)


def test_events_keep_the_wire_format_of_the_topic_table():
    """The recorded bags and outside tools read these keys and spellings."""
    msg = convert.event_msg(5, EVENTS[2])
    assert convert.status_from_msg(msg) == (5, "end", {
        "episode": "2", "steps": "70", "capped": "True", "arrivals": ",57", "timeouts": "1"})
    assert encode_event(EVENTS[0]) == (EventKind.START, {"episode": "1", "step": "0"})
    assert encode_event(EVENTS[5])[1] == {"error": EVENTS[5].error, "episode": "3"}


@pytest.mark.parametrize(("kind", "values", "message"), [
    ("begin", {}, "not an episode event: 'begin'"),
    ("end", {"episode": "1"}, "end event: no key 'steps'"),
    ("end", {"episode": "1", "steps": "4", "capped": "yes", "arrivals": "", "timeouts": "0"},
     "capped is not True or False: 'yes'"),
    ("arrival", {"episode": "x", "agent": "0", "step": "1"}, "episode is not an integer: 'x'"),
])
def test_an_event_that_is_none_is_refused_with_its_fault(kind, values, message):
    with pytest.raises(EventError, match=re.escape(message)):
        decode_event(kind, values)


def test_diagnostics_read_back():
    diag = convert.diagnostics_msg(4, "agent_0", -0.1, 0.5, [36, 36], 1296, 2)
    ns, name, values = convert.status_from_msg(diag)
    assert ns == 4 and name == ""
    assert float(values["td_error"]) == -0.1 and values["mfs"] == "36,36"


def test_a_serialized_clock_reads_back_without_deserializing():
    from rclpy.serialization import serialize_message

    ns = 12_345 * 100_000_000 + 7
    assert convert.clock_ns_from_cdr(serialize_message(convert.clock_msg(ns))) == ns


@pytest.mark.parametrize(("positions", "message"), [
    ([(float("nan"), 1.0), (1.0, 1.0)], "agent 0 at (nan, 1.0), outside the arena [0, 36] x [0, 36]"),
    ([(1.0, 1.0), (1.0, 37.0)], "agent 1 at (1.0, 37.0), outside the arena"),
    ([(1.0, float("inf")), (1.0, 1.0)], "agent 0 at (1.0, inf)"),
    ([(1.0, 1.0)], "1 poses for 2 agents"),
])
def test_poses_that_cannot_be_the_worlds_are_refused(positions, message):
    with pytest.raises(convert.MessageError, match=re.escape(message)):
        convert.checked_poses(convert.poses_msg(0, positions), 2, 36, 36)
    assert convert.checked_poses(convert.poses_msg(0, [(0.0, 36.0), (1.0, 1.0)]), 2, 36, 36) == [
        (0.0, 36.0), (1.0, 1.0)]


def test_a_pose_in_another_frame_is_refused():
    msg = convert.poses_msg(0, [(1.0, 1.0)])
    msg.header.frame_id = "map"
    with pytest.raises(convert.MessageError, match="frame 'map'"):
        convert.checked_poses(msg, 1, 36, 36)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("x", float("nan"), "not finite"), ("y", 8.0, "not a status: 8.0"),
    ("y", 6.0, "not a status: 6.0"), ("y", 4.0, "not a status"),
    ("y", 1.5, "not a status"), ("z", 0.0, "not an episode number"),
    ("z", float("inf"), "not an episode number"),
])
def test_rewards_that_cannot_be_the_worlds_are_refused(field, value, message):
    msg = convert.reward_msg(5, -1.0, Status.TRAVELLING, 2)
    setattr(msg.vector, field, value)
    with pytest.raises(convert.MessageError, match=message):
        convert.checked_reward(msg)
    assert convert.checked_reward(convert.reward_msg(5, -1.0, Status.ARRIVED, 2)) == (
        5, -1.0, Status.ARRIVED, 2, False)


@pytest.mark.parametrize("status", [Status.TRAVELLING, Status.TRUNCATED])
def test_a_crash_travels_with_the_reward_as_a_flag_on_the_status(status):
    msg = convert.reward_msg(5, -10.0, status, 2, crashed=True)
    assert msg.vector.y == float(status) + 4
    assert convert.checked_reward(msg) == (5, -10.0, status, 2, True)
    assert convert.checked_reward(convert.reward_msg(5, -10.0, status, 2)) == (
        5, -10.0, status, 2, False)


def test_an_event_with_a_key_too_many_or_not_named_episode_is_refused():
    with pytest.raises(EventError, match="finished event: unknown key\\(s\\) 'reset'"):
        decode_event("finished", {"episodes": "3", "steps": "9", "reset": "1"})
    msg = convert.event_msg(3, RunFinished(episodes=3, steps=9))
    msg.status[0].name = "other"
    with pytest.raises(EventError, match="want one status named 'episode'"):
        convert.event_from_msg(msg)


def test_markers_cdr_is_what_rclpy_serializes():
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    from swarm_nf_ros.ros.scene import Kind, Scene, Shape
    from swarm_nf_ros.scenarios import resolve

    sc = resolve("paper-II-swarm", None, [])
    scene = Scene(sc.world, sc.rewards)
    scene.step(((1.5, 2.25), (3.0, 4.0)))
    odd = [Shape("n" * k, k, Kind.TEXT_VIEW_FACING, (k, -k, 0.5), (0, 0, 1), (1, 0.5, 0.25, 1),
                 ((0.1, 0.2, 0.3),) * (k % 3), "t" * (k * 3 % 7)) for k in range(9)]
    for ns, shapes, constant in ((123_400_000_000, scene.arena(), frozenset()),
                                 (7, scene.frame(((1.5, 2.25), (3.0, 4.0))), frozenset({"band"})),
                                 (2**33 + 5, odd, frozenset())):
        ours = convert.markers_cdr(ns, shapes, constant)
        theirs = serialize_message(convert.markers_msg(ns, shapes))
        assert len(ours) == len(theirs)  # the same bytes but for the padding's (rclpy's is junk)
        assert deserialize_message(ours, MarkerArray) == deserialize_message(theirs, MarkerArray)
        decoded = deserialize_message(ours, MarkerArray)
        assert [(m.ns, m.id, m.type, m.text, len(m.points)) for m in decoded.markers] == [
            (s.ns, s.id, int(s.kind), s.text, len(s.points)) for s in shapes]
        assert all(convert.stamp_ns(m.header.stamp) == ns and m.header.frame_id == "arena"
                   for m in decoded.markers)


@pytest.mark.parametrize("frame_id", ["", "a", "arena", "abcdefg", "a" * 12])
@pytest.mark.parametrize("n", [1, 2, 32])
def test_poses_read_from_the_bytes_equal_the_deserialized_message(n, frame_id):
    from geometry_msgs.msg import PoseArray
    from rclpy.serialization import deserialize_message, serialize_message

    from swarm_nf_ros.ros.convert import poses_from_cdr, poses_from_msg, poses_msg, stamp_ns

    positions = tuple((0.25 * i + 0.1, 36.0 - 0.5 * i) for i in range(n))
    msg = poses_msg(1_234_500_000_000 + 7, positions)
    msg.header.frame_id = frame_id
    cdr = serialize_message(msg)
    decoded = deserialize_message(cdr, PoseArray)
    assert poses_from_cdr(cdr) == (stamp_ns(decoded.header.stamp), poses_from_msg(decoded))
    assert poses_from_cdr(cdr)[1] == list(positions)
    with pytest.raises(ValueError, match="not a serialized PoseArray"):
        poses_from_cdr(cdr[:-8])
