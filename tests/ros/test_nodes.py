"""World and agents spun in-process, each test on its own Context and domain id."""

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.parameter import Parameter

from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.ros.agent_node import AgentNode
from swarm_nf_ros.ros.convert import event_from_msg
from swarm_nf_ros.ros.events import AgentArrived, EpisodeEnded, EpisodeStarted, RunFinished
from swarm_nf_ros.ros.runtime import make_executor, spin_until
from swarm_nf_ros.ros.testing import SystemTimeout
from swarm_nf_ros.ros.topics import (
    EPISODE,
    EVENT_QOS,
    STEP_QOS,
    action_topic,
    diagnostics_topic,
    reward_topic,
)
from swarm_nf_ros.ros.world_node import WorldNode
from swarm_nf_ros.train import make_run, run_episode


def _params(scenario, episodes, seed=0, overrides=()):
    return [
        Parameter("scenario", value=scenario),
        Parameter("episodes", value=episodes),
        Parameter("seed", value=seed),
        *([Parameter("overrides", value=list(overrides))] if overrides else []),
    ]


def _headless_steps(scenario, episodes, seed, overrides=()):
    s = resolve(scenario, None, [*overrides, f"experiment.seed={seed}"])
    env, learners = make_run(s, seed)
    return [run_episode(env, learners).steps for _ in range(episodes)], learners


def test_lockstep_episodes_match_the_headless_runner(swarm_system):
    overrides = ["world.max_steps=400"]
    with swarm_system("paper-b-swarm", episodes=4, seed=3, overrides=overrides) as system:
        result = system.wait_finished(timeout_s=60)
        steps, learners = _headless_steps("paper-b-swarm", 4, 3, overrides)
        assert [e.steps for e in result.episodes] == steps and result.error is None
        for node, learner in zip(system.agents, learners):
            assert np.array_equal(node.learner.v, learner.v)
            assert np.array_equal(node.learner.w, learner.w)
            assert node.episodes_done == 4


def test_no_agent_subscribes_to_another_agents_topics(swarm_system):
    with swarm_system("paper-c3", episodes=1, overrides=["world.max_steps=50"]) as system:
        world = system.world
        system.wait_until(lambda: not world.missing_agents(), 20, "every agent matched")
        for i in range(3):
            for topic in (action_topic(i), reward_topic(i), diagnostics_topic(i)):
                subscribers = {
                    (info.node_namespace, info.node_name)
                    for info in world.get_subscriptions_info_by_topic(topic)
                }
                others = {(f"/agent_{j}", f"agent_{j}") for j in range(3) if j != i}
                assert not subscribers & others, f"{topic} heard by {subscribers & others}"
            # Each agent subscribes to exactly the world's poses, its reward and the events.
            subs = dict(world.get_subscriber_names_and_types_by_node(f"agent_{i}", f"/agent_{i}"))
            assert set(subs) == {"/swarm/poses", reward_topic(i), "/swarm/episode"}
        system.wait_finished(timeout_s=30)


def test_start_timeout_names_the_missing_agents(domain_id):
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        world = WorldNode(
            context=context,
            parameter_overrides=[*_params("paper-b-swarm", 1), Parameter("start_timeout", value=0.5)],
        )
        executor = make_executor(context)
        executor.add_node(world)
        assert spin_until(executor, world.done.done, 10)
        assert "start timeout" in world.error and "agent_0, agent_1" in world.error
        world.destroy_node()
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_a_silent_agent_times_out_and_is_declared_lost(swarm_system):
    with swarm_system("paper-b-individual", episodes=3, overrides=["world.max_steps=2000"],
                      world_params={"action_timeout": 0.2, "max_missed": 3}) as system:
        world = system.world
        system.wait_until(lambda: world.lockstep.t >= 20, 30, "20 steps")
        # agent_1 stops answering: it leaves the executor, as a hung or dead process would.
        run = system.run
        run.executor.remove_node(run.agents[1])
        run.agents = [run.agents[0]]
        system.wait_until(world.done.done, 20, "the world's end")
        assert world.error is not None and world.error.startswith("agent_1 lost")
        assert world.lockstep.timeouts >= 3


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ([Parameter("scenario", value="nope")], "unknown scenario 'nope'"),
        ([Parameter("episodes", value=-3)], "parameter episodes: must be >= 0"),
        ([Parameter("overrides", value=["learner.gamma=3"])], "learner.gamma"),
        ([Parameter("temperature", value=-1.0)], "parameter temperature"),
        ([Parameter("episodes", value="many")], "parameter episodes: must be of type int"),
    ],
)
def test_bad_agent_parameters_refuse_to_start(domain_id, params, message):
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        with pytest.raises(ConfigError, match=message):
            AgentNode(0, context=context, parameter_overrides=params)
    finally:
        rclpy.try_shutdown(context=context)


def test_bad_world_mode_refuses_to_start(domain_id):
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        with pytest.raises(ConfigError, match="parameter mode"):
            WorldNode(context=context, parameter_overrides=[Parameter("mode", value="fast")])
        with pytest.raises(ConfigError, match=r"parameter recorder_window: must be 0\.\.99"):
            WorldNode(context=context, parameter_overrides=[Parameter("recorder_window", value=100)])
        with pytest.raises(ConfigError, match="index: must be 0..1"):
            AgentNode(5, context=context)
    finally:
        rclpy.try_shutdown(context=context)


def test_checkpoint_and_resume_from(domain_id, swarm_system, tmp_path):
    ckpt = tmp_path / "agent_0.npz"
    with swarm_system("paper-a", episodes=2, overrides=["world.max_steps=300"],
                      agent_params={0: {"checkpoint": str(ckpt)}}) as system:
        system.wait_finished(timeout_s=30)
        trained_v = system.agents[0].learner.v.tolist()
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = AgentNode(
            0, context=context,
            parameter_overrides=[Parameter("resume_from", value=str(ckpt)),
                                 Parameter("learning", value=False)],
        )
        assert node.learner.v.tolist() == trained_v and node.learner.learning is False
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_realtime_mode_runs_episodes(swarm_system):
    with swarm_system("paper-a", episodes=2, overrides=["world.max_steps=30"],
                      world_params={"mode": "realtime", "rate_hz": 200.0}) as system:
        result = system.wait_finished(timeout_s=30)
    # From (1,1) the goal (36,36) is 70 steps away: both episodes run into the cap.
    assert [e.steps for e in result.episodes] == [30, 30]
    assert all(e.capped for e in result.episodes)


def test_the_world_announces_every_event_of_the_run_in_order(swarm_system):
    """What the launcher, the recorder and the agents follow on /swarm/episode."""
    heard = []
    with swarm_system("paper-b-individual", episodes=2, overrides=["world.max_steps=60"]) as system:
        system.world.create_subscription(
            DiagnosticArray, EPISODE, lambda m: heard.append(event_from_msg(m)[1]), EVENT_QOS)
        result = system.wait_finished(timeout_s=30)
        system.wait_until(lambda: bool(heard) and isinstance(heard[-1], RunFinished), 5,
                          "the finished event")
        with pytest.raises(SystemTimeout, match=r"never: not within 0\.1 s \(world done"):
            system.wait_until(lambda: False, 0.1, "never")
    ends = [e.record for e in heard if isinstance(e, EpisodeEnded)]
    assert ends == list(result.episodes)
    assert [type(e) for e in heard if not isinstance(e, AgentArrived)] == [
        EpisodeStarted, EpisodeEnded, EpisodeStarted, EpisodeEnded, RunFinished]
    arrivals = [e for e in heard if isinstance(e, AgentArrived)]
    assert {(a.episode, a.agent, a.step) for a in arrivals} == {
        (r.episode, i, step) for r in ends for i, step in enumerate(r.arrivals) if step}
    assert heard[-1] == RunFinished(episodes=2, steps=sum(r.steps for r in ends) + 1)


def test_diagnostics_every_k_updates_and_after_each_episodes_last(swarm_system):
    every = 7
    heard: list[int] = []
    with swarm_system("paper-b-individual", episodes=3, overrides=["world.max_steps=60"],
                      agent_params={1: {"diagnostics_every": every}}) as system:
        system.world.create_subscription(
            DiagnosticArray, diagnostics_topic(1), lambda m: heard.append(
                int(next(kv.value for kv in m.status[0].values if kv.key == "episode"))),
            STEP_QOS)
        result = system.wait_finished(timeout_s=60)
        expected = [e.episode for e in result.episodes
                    for _ in range(((e.arrivals[1] or e.steps) - 1) // every + 1)]
        system.wait_until(lambda: len(heard) >= len(expected), 5, "the diagnostics")
    assert heard == expected  # agent_1: after updates 7, 14, ... and the last of each episode
