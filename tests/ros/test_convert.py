from geometry_msgs.msg import TwistStamped

import pytest

from swarm_nf_ros.ros import convert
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
    assert convert.reward_from_msg(msg) == (7, -1.5, Status.ARRIVED, 3)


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


def test_events_and_diagnostics_read_back():
    ns, kind, values = convert.event_from_msg(convert.event_msg(3, "end", {"episode": 2, "steps": 70}))
    assert (ns, kind, values) == (3, "end", {"episode": "2", "steps": "70"})
    diag = convert.diagnostics_msg(4, "agent_0", -0.1, 0.5, [36, 36], 1296, 2)
    _, kind, values = convert.event_from_msg(diag)
    assert float(values["td_error"]) == -0.1 and values["mfs"] == "36,36"
