"""A new process of an agent joining a run in progress: what it lets through, no DDS."""

import numpy as np

from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.ros.names import Status
from swarm_nf_ros.ros.rejoin import RejoinGate, learner_digest
from tests.ros.test_lockstep import PERIOD
from tests.ros.test_respawn import _back


def test_a_new_process_acts_first_on_the_step_the_world_announces():
    gate = RejoinGate(1, process=1)
    # The history it hears at once: an old start, old steps, the held step 40.
    for t in range(30, 41):
        assert gate.add_pose(t * PERIOD, f"x{t}") == []
    assert gate.add_reward(30 * PERIOD, 0.0, Status.START, 2) == []
    for t in range(31, 41):
        assert gate.add_reward(t * PERIOD, -0.1, Status.TRAVELLING, 2) == []
    assert gate.on_back(_back(40 * PERIOD, returns=0)) == []  # an earlier process's event
    assert gate.on_back(_back(40 * PERIOD, agent=0)) == []  # another agent's
    (first,) = gate.on_back(_back(40 * PERIOD))
    assert (first.ns, first.status, first.x) == (40 * PERIOD, Status.TRAVELLING, "x40")
    assert gate.add_reward(39 * PERIOD, -0.1, Status.TRAVELLING, 2) == []  # late history
    assert gate.add_pose(41 * PERIOD, "x41") == []
    (nxt,) = gate.add_reward(41 * PERIOD, 1.0, Status.ARRIVED, 2)
    assert (nxt.ns, nxt.status) == (41 * PERIOD, Status.ARRIVED)


def test_a_new_process_whose_action_was_in_starts_on_the_next_step():
    gate = RejoinGate(1, process=1)
    gate.add_pose(40 * PERIOD, "x40")
    gate.add_reward(40 * PERIOD, -0.1, Status.TRAVELLING, 2)
    assert gate.on_back(_back(40 * PERIOD, acting=False)) == []
    gate.add_reward(41 * PERIOD, -0.1, Status.TRAVELLING, 2)
    (first,) = gate.add_pose(41 * PERIOD, "x41")
    assert (first.ns, first.status) == (41 * PERIOD, Status.TRAVELLING)


def test_the_learner_digest_tells_learners_apart(tmp_path):
    from swarm_nf_ros.config import LearnerConfig

    a = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(0))
    a.reset((0.0, 0.0))
    a.act()
    a.update(-0.1, (1.0, 0.0), False)
    path = a.save(tmp_path / "a.npz")
    assert learner_digest(FuzzyActorCritic.load(path).state_arrays()) == learner_digest(
        a.state_arrays())
    b = FuzzyActorCritic(LearnerConfig(), 2, np.random.default_rng(0))
    assert learner_digest(b.state_arrays()) != learner_digest(a.state_arrays())
