"""An agent's pairing of rewards and poses by stamp, driven directly: no DDS, no rclpy."""

from swarm_nf_ros.ros.names import Status
from swarm_nf_ros.ros.pairing import MAX_UNPAIRED_POSES, Paired, StampPairing

START, TRAVELLING, ARRIVED, TRUNCATED = (
    Status.START, Status.TRAVELLING, Status.ARRIVED, Status.TRUNCATED)


def _steps(paired):
    return [(p.ns, p.status, p.x) for p in paired]


def test_a_reward_waits_for_the_pose_of_its_stamp():
    pairing = StampPairing()
    assert pairing.add_reward(0, 0.0, START, 1) == []
    assert pairing.pending_rewards == 1
    assert pairing.add_pose(0, "x0") == [Paired(0, 0.0, START, 1, "x0")]
    assert pairing.pending_rewards == 0 and pairing.in_episode


def test_a_pose_that_comes_first_waits_for_its_reward():
    pairing = StampPairing()
    assert pairing.add_pose(0, "x0") == []
    assert pairing.add_reward(0, 0.0, START, 1) == [Paired(0, 0.0, START, 1, "x0")]


def test_rewards_come_out_in_the_order_sent_whatever_order_the_poses_arrive_in():
    pairing = StampPairing()
    pairing.add_reward(0, 0.0, START, 1)
    pairing.add_pose(0, "x0")
    assert pairing.add_reward(10, -0.1, TRAVELLING, 1) == []
    assert pairing.add_reward(20, -0.2, TRAVELLING, 1) == []
    assert pairing.add_pose(20, "x20") == []  # the reward of stamp 10 is first in line
    out = pairing.add_pose(10, "x10")
    assert out == [Paired(10, -0.1, TRAVELLING, 1, "x10"), Paired(20, -0.2, TRAVELLING, 1, "x20")]
    assert pairing.unpaired_poses == []


def test_each_reward_gets_the_pose_of_its_own_stamp():
    pairing = StampPairing()
    for ns in (0, 10, 20):
        pairing.add_pose(ns, f"x{ns}")
    assert _steps(pairing.add_reward(0, 0.0, START, 1)) == [(0, START, "x0")]
    assert _steps(pairing.add_reward(10, 0.5, TRAVELLING, 1)) == [(10, TRAVELLING, "x10")]
    assert pairing.unpaired_poses == [20]


def test_poses_older_than_a_paired_reward_are_dropped():
    pairing = StampPairing()
    pairing.add_reward(0, 0.0, START, 1)
    pairing.add_pose(0, "x0")
    for ns in (10, 20, 30):
        pairing.add_pose(ns, f"x{ns}")
    # The rewards of stamps 10 and 20 never come (a world that skipped them cannot happen,
    # but a pose older than a reward handled can never be wanted again).
    assert _steps(pairing.add_reward(30, 1.0, TRAVELLING, 1)) == [(30, TRAVELLING, "x30")]
    assert pairing.unpaired_poses == []


def test_an_agent_that_joins_mid_episode_waits_for_the_next_start():
    pairing = StampPairing()
    pairing.add_pose(70, "x70")
    assert pairing.add_reward(70, -0.1, TRAVELLING, 4) == []
    pairing.add_pose(80, "x80")
    assert pairing.add_reward(80, 100.0, ARRIVED, 4) == []
    assert not pairing.in_episode
    pairing.add_pose(90, "x90")
    assert _steps(pairing.add_reward(90, 0.0, START, 5)) == [(90, START, "x90")]
    pairing.add_pose(100, "x100")
    assert _steps(pairing.add_reward(100, -0.1, TRAVELLING, 5)) == [(100, TRAVELLING, "x100")]


def test_the_episode_ends_for_the_agent_when_it_arrives_or_is_truncated():
    for end in (ARRIVED, TRUNCATED):
        pairing = StampPairing()
        for ns, status in ((0, START), (10, TRAVELLING), (20, end)):
            pairing.add_pose(ns, ns)
            assert len(pairing.add_reward(ns, 0.0, status, 1)) == 1
        assert not pairing.in_episode
        # Anything after the end and before the next start is not for the learner.
        pairing.add_pose(30, 30)
        assert pairing.add_reward(30, 0.0, TRAVELLING, 1) == []


def test_poses_without_rewards_are_kept_up_to_the_limit_farthest_dropped_first():
    """After the agent arrived the others still travel: poses keep coming, rewards do not (at
    most world.max_steps of them: the agent node sets the limit above that)."""
    pairing = StampPairing(max_unpaired=4)
    for ns in range(0, 60, 10):
        assert pairing.add_pose(ns, ns) == []
    assert pairing.unpaired_poses == [0, 10, 20, 30] and pairing.refused_poses == 2
    assert _steps(pairing.add_reward(30, 0.0, START, 2)) == [(30, START, 30)]
    assert StampPairing().max_unpaired == MAX_UNPAIRED_POSES


def _started(horizon=None, max_unpaired=MAX_UNPAIRED_POSES):
    """A pairing (period: 100 ns) that has paired a start at 0 and a step at 100."""
    pairing = StampPairing(max_unpaired=max_unpaired, horizon=horizon, period_ns=100)
    pairing.add_reward(0, 0.0, START, 1)
    pairing.add_pose(0, "x0")
    pairing.add_reward(100, 0.5, TRAVELLING, 1)
    pairing.add_pose(100, "x1")
    return pairing


def test_a_flood_of_future_stamps_cannot_push_out_the_step_awaited():
    pairing = _started(max_unpaired=8)
    for k in range(300):
        pairing.add_pose(10_000 + 100 * k, "fake")
    assert pairing.refused_poses == 300 - 8
    assert _steps(pairing.add_reward(200, 0.5, TRAVELLING, 1)) == []
    assert _steps(pairing.add_pose(200, "x2")) == [(200, TRAVELLING, "x2")]


def test_stamps_beyond_the_horizon_are_refused():
    pairing = _started(horizon=5)
    assert pairing.add_pose(100 + 6 * 100, "far") == [] and pairing.refused_poses == 1
    assert pairing.add_reward(10**12, 9.0, TRAVELLING, 1) == [] and pairing.refused_rewards == 1
    pairing.add_pose(100 + 5 * 100, "near")
    assert pairing.unpaired_poses == [600] and pairing.pending_rewards == 0


def test_stale_and_duplicate_stamps_are_refused_and_the_first_kept():
    pairing = _started()
    pairing.add_pose(100, "replayed")
    pairing.add_reward(0, 0.0, START, 1)
    assert (pairing.refused_poses, pairing.refused_rewards) == (1, 1)
    pairing.add_pose(200, "first")
    pairing.add_pose(200, "second")
    assert _steps(pairing.add_reward(200, 0.5, TRAVELLING, 1)) == [(200, TRAVELLING, "first")]
    assert pairing.refused_poses == 2


def test_before_the_first_step_the_horizon_counts_from_the_start_of_the_run():
    pairing = StampPairing(horizon=5, period_ns=100)
    assert pairing.add_reward(10**15, 5.0, START, 1) == []
    assert pairing.add_pose(10**15, "fake") == []
    assert (pairing.refused_rewards, pairing.refused_poses) == (1, 1)
    assert _steps(pairing.add_reward(0, 0.0, START, 1)) == []
    assert _steps(pairing.add_pose(0, "x0")) == [(0, START, "x0")]


def test_a_reward_stamped_ahead_waits_behind_the_real_next_one():
    pairing = _started()
    assert pairing.add_reward(500, 9.0, TRAVELLING, 1) == []
    pairing.add_reward(200, 0.5, TRAVELLING, 1)
    assert _steps(pairing.add_pose(200, "x2")) == [(200, TRAVELLING, "x2")]
