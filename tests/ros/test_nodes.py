"""World and agents spun in-process, each test on its own Context and domain id."""

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from swarm_nf_ros.cli import load_scenario
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.ros.agent_node import AgentNode
from swarm_nf_ros.ros.runtime import make_executor, run_in_process, spin_until
from swarm_nf_ros.ros.topics import action_topic, diagnostics_topic, reward_topic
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
    s = load_scenario(scenario, None, [*overrides, f"experiment.seed={seed}"])
    env, learners = make_run(s, seed)
    return [run_episode(env, learners).steps for _ in range(episodes)], learners


def test_lockstep_episodes_match_the_headless_runner(domain_id):
    overrides = ["world.max_steps=400"]
    run = run_in_process(_params("paper-b-swarm", 4, 3, overrides), domain_id=domain_id)
    try:
        assert run.spin(timeout_s=60), "run did not finish within 60 s"
        steps, learners = _headless_steps("paper-b-swarm", 4, 3, overrides)
        assert [r["steps"] for r in run.world.records] == steps
        for node, learner in zip(run.agents, learners):
            assert np.array_equal(node.learner.v, learner.v)
            assert np.array_equal(node.learner.w, learner.w)
            assert node.episodes_done == 4
    finally:
        run.close()


def test_no_agent_subscribes_to_another_agents_topics(domain_id):
    run = run_in_process(_params("paper-c3", 1, 0, ["world.max_steps=50"]), domain_id=domain_id)
    try:
        world = run.world
        assert spin_until(run.executor, lambda: not world.missing_agents(), 20)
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
        assert run.spin(timeout_s=30)
    finally:
        run.close()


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


def test_a_silent_agent_times_out_and_is_declared_lost(domain_id):
    run = run_in_process(
        _params("paper-b-individual", 3, 0, ["world.max_steps=2000"]),
        domain_id=domain_id,
        world_params=[Parameter("action_timeout", value=0.2), Parameter("max_missed", value=3)],
    )
    try:
        world = run.world
        assert spin_until(run.executor, lambda: world._t >= 20, 30)
        # agent_1 stops answering: it leaves the executor, as a hung or dead process would.
        run.executor.remove_node(run.agents[1])
        assert spin_until(run.executor, world.done.done, 20)
        assert world.error is not None and world.error.startswith("agent_1 lost")
        assert world._timeouts >= 3
    finally:
        run.agents = [run.agents[0]]
        run.close()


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


def test_checkpoint_and_resume_from(domain_id, tmp_path):
    ckpt = tmp_path / "agent_0.npz"
    run = run_in_process(
        _params("paper-a", 2, 0, ["world.max_steps=300"]),
        domain_id=domain_id,
        agent_params={0: [Parameter("checkpoint", value=str(ckpt))]},
    )
    try:
        assert run.spin(timeout_s=30)
        trained_v = run.agents[0].learner.v.tolist()
    finally:
        run.close()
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


def test_realtime_mode_runs_episodes(domain_id):
    run = run_in_process(
        _params("paper-a", 2, 0, ["world.max_steps=30"]),
        domain_id=domain_id,
        world_params=[Parameter("mode", value="realtime"), Parameter("rate_hz", value=200.0)],
    )
    try:
        assert run.spin(timeout_s=30)
        # From (1,1) the goal (36,36) is 70 steps away: both episodes run into the cap.
        assert [r["steps"] for r in run.world.records] == [30, 30]
        assert all(r["capped"] for r in run.world.records)
    finally:
        run.close()
