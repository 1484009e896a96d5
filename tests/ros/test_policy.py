"""The publisher policy, without ROS: who may publish on each topic of a run."""

import pytest

from swarm_nf_ros.ros.policy import (
    RECORDER,
    UNKNOWN_NAME,
    UNKNOWN_NAMESPACE,
    WORLD,
    PublisherPolicy,
    agent_node_id,
)

POLICY = PublisherPolicy(n_agents=2)


@pytest.mark.parametrize("topic, node", [
    ("/clock", WORLD), ("/swarm/poses", WORLD), ("/swarm/episode", WORLD),
    ("/agent_1/reward", WORLD), ("/agent_0/action", agent_node_id(0)),
    ("/agent_1/diagnostics", agent_node_id(1)), ("/recorder/progress", RECORDER),
])
def test_every_topic_of_the_run_has_one_rightful_publisher(topic, node):
    assert POLICY.allowed(topic) == node
    assert topic in POLICY.topics()
    assert POLICY.judge(topic, [node]).ok


def test_a_topic_outside_the_run_has_no_rightful_publisher():
    assert POLICY.allowed("/agent_2/action") is None and POLICY.allowed("/chatter") is None
    with pytest.raises(ValueError, match="not a topic of the run"):
        POLICY.judge("/agent_2/action", [])


def test_another_node_on_an_action_topic_is_named_with_its_namespace():
    verdict = POLICY.judge("/agent_0/action", [agent_node_id(0), ("/evil", "rogue")])
    assert not verdict.ok and not verdict.pending
    (foreign,) = verdict.foreign
    assert foreign.describe() == ("/agent_0/action: foreign publisher: node 'rogue' in namespace "
                                  "'/evil' (only /agent_0/agent_0 may publish there)")


def test_agent_1_may_not_publish_agent_0s_action():
    (foreign,) = POLICY.judge("/agent_0/action", [agent_node_id(1)]).foreign
    assert foreign.name == "agent_1"


def test_a_second_world_is_foreign_on_the_worlds_topics():
    (foreign,) = POLICY.judge("/clock", [WORLD, WORLD]).foreign
    assert foreign.duplicate and "another run on this domain" in foreign.describe()


def test_an_unnamed_publisher_is_pending_until_settled_then_foreign():
    unnamed = (UNKNOWN_NAMESPACE, UNKNOWN_NAME)
    pending = POLICY.judge("/swarm/poses", [WORLD, unnamed])
    assert pending.pending and not pending.foreign and not pending.ok
    (foreign,) = POLICY.judge("/swarm/poses", [WORLD, unnamed], settled=True).foreign
    assert foreign.unnamed and "announced no ROS node name" in foreign.describe()


def test_the_world_has_two_writers_on_the_markers_and_a_third_is_foreign():
    policy = PublisherPolicy(2)
    world = ("/", "world")
    assert policy.judge("/swarm/markers", [world, world]).ok
    verdict = policy.judge("/swarm/markers", [world, world, world])
    assert len(verdict.foreign) == 1 and verdict.foreign[0].duplicate
    assert not policy.judge("/swarm/poses", [world, world]).ok
