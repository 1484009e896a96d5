"""The publisher policy on a live graph: foreign publishers on a run's topics, real nodes on a
domain of the test's own."""

import json
import threading
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TwistStamped, Vector3Stamped
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from swarm_nf_ros.cli import main
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import RunAborted, RunFinished
from swarm_nf_ros.ros.runtime import make_executor
from swarm_nf_ros.ros.testing import poll_until
from swarm_nf_ros.ros.topics import (
    ACTION_QOS,
    CLOCK,
    EPISODE,
    EVENT_QOS,
    POSES,
    STEP_QOS,
    Status,
    action_topic,
    reward_topic,
)
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.train import make_run, run_episode


class _Intruder:
    """A plain rclpy node in a context of its own on the run's domain, spun in a thread of its
    own once the subclass has made its publishers and subscriptions (``_start``)."""

    def __init__(self, domain_id, name, namespace="/"):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, namespace=namespace, context=self.context)
        self._stop = threading.Event()

    def _start(self):
        self._executor = make_executor(self.context, "single")
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.02)

    def close(self):
        self._stop.set()
        self._thread.join(5)
        self._executor.remove_node(self.node)
        self.node.destroy_node()
        self._executor.shutdown()
        rclpy.try_shutdown(context=self.context)


class Rogue(_Intruder):
    """It reads /clock and answers every step with a valid move on ``topic`` (the hijack of
    issue 18)."""

    def __init__(self, domain_id, topic, name="rogue", namespace="/", qos=STEP_QOS):
        super().__init__(domain_id, name, namespace)
        self.sent = []
        self.created_at = time.monotonic()
        self._pub = self.node.create_publisher(TwistStamped, topic, qos)
        self.node.create_subscription(Clock, CLOCK, self._on_clock, STEP_QOS)
        self._start()

    def _on_clock(self, msg):
        ns = convert.clock_from_msg(msg)
        self._pub.publish(convert.action_msg(ns, 0))
        self.sent.append(ns)


def _wait_until_seen(domain_id, name, timeout_s=10.0):
    """Until a fresh participant on ``domain_id`` sees the node ``name`` (discovery done)."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        probe = Node("probe", context=context)
        # discovery runs in rmw's own threads: nothing to spin, so the graph is polled
        poll_until(lambda: name in [n for n, _ in probe.get_node_names_and_namespaces()],
                   timeout_s, f"{name} seen", interval_s=0.02)
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def _spy_actions(system):
    """(stamp, action) the lockstep took for agent 0, and what agent 0 itself sent."""
    world, agent = system.world, system.agents[0]
    taken, sent = [], []
    lockstep = world.lockstep
    on_action = lockstep.on_action

    def spy(now, index, ns, action):
        if index == 0 and ns == lockstep.ns and "agent_0" in lockstep.awaited:
            taken.append((ns, action))
        return on_action(now, index, ns, action)

    lockstep.on_action = spy
    publish = agent._action_pub.publish

    def spy_publish(msg):
        sent.append(convert.action_from_msg(msg))
        publish(msg)

    agent._action_pub.publish = spy_publish
    return taken, sent


def test_a_rogue_on_an_action_topic_stops_the_run_naming_it_before_its_move_is_used(
    swarm_system, domain_id
):
    with swarm_system("paper-b-swarm", episodes=200, seed=1, domain_id=domain_id,
                      overrides=["world.max_steps=400"]) as system:
        world = system.world
        taken, sent = _spy_actions(system)
        system.wait_until(lambda: world.lockstep.t >= 30, 30, "30 steps")
        rogue = Rogue(domain_id, action_topic(0))
        try:
            result = system.wait_finished(timeout_s=10)
            stopped_after = time.monotonic() - rogue.created_at
        finally:
            rogue.close()
    assert result.error is not None
    assert result.error.startswith(
        "/agent_0/action: foreign publisher: node 'rogue' in namespace '/'"), result.error
    assert stopped_after < 1.0, f"stopped {stopped_after:.2f} s after the rogue appeared"
    # Every action the world took for agent 0 is the one agent 0 sent for that step.
    assert taken == sent[:len(taken)] and len(taken) >= 30


def test_a_run_refuses_to_start_where_another_world_is_on_its_domain(
    domain_id, monkeypatch, tmp_path, capsys
):
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    other = Node("world", context=context)
    try:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
        code = main(["run", "--scenario", "paper-a", "--episodes", "1", "--no-record",
                     "--quiet", "--in-process", "--out", str(tmp_path / "out")])
    finally:
        other.destroy_node()
        rclpy.try_shutdown(context=context)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err == [f"ERROR: ROS_DOMAIN_ID={domain_id}: another run's world (/world) is already "
                   "on this domain; give this run another ROS_DOMAIN_ID"]
    assert not (tmp_path / "out" / "run.json").exists()


def test_a_second_world_on_the_domain_is_refused_by_the_world_itself(swarm_system, domain_id):
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    other = Node("world", context=context)
    other.create_publisher(Clock, CLOCK, STEP_QOS)
    try:
        with swarm_system("paper-a", episodes=1, domain_id=domain_id) as system:
            result = system.wait_finished(timeout_s=20)
    finally:
        other.destroy_node()
        rclpy.try_shutdown(context=context)
    assert result.episodes == () and result.error is not None
    assert result.error.startswith(
        "/clock: a second publisher from a node named 'world' in namespace '/' "
        "(another run on this domain"), result.error


def test_allowed_foreign_publishers_are_counted_in_run_json(domain_id, monkeypatch, tmp_path):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    out = tmp_path / "out"
    rogue = Rogue(domain_id, action_topic(1), name="intruder", namespace="/lab")
    try:
        code = main(["run", "--scenario", "paper-b-swarm", "--episodes", "10", "--set",
                     "world.max_steps=150", "--no-record", "--quiet", "--in-process",
                     "--no-eval", "--allow-foreign-publishers", "--out", str(out)])
    finally:
        rogue.close()
    report = json.loads((out / "run.json").read_text())
    assert code == 0 and report["end"] == "finished", report
    assert report["foreign_publishers"] == [
        "/agent_1/action: foreign publisher: node 'intruder' in namespace '/lab' "
        "(only /agent_1/agent_1 may publish there)"]


class Forger(_Intruder):
    """An intruder that reads /clock and, every step, sends what cannot be the world's: NaN,
    out-of-arena and wrongly counted poses for the next step, a replay of the last step's poses,
    every 30 steps a flood of far-future poses, bad rewards, and fake or malformed episode events (a
    ``finished`` with the run's own episode count among them)."""

    def __init__(self, domain_id, episodes):
        super().__init__(domain_id, "forger")
        self.episodes = episodes
        self.steps = 0
        self._poses = self.node.create_publisher(PoseArray, POSES, STEP_QOS)
        self._reward = self.node.create_publisher(Vector3Stamped, reward_topic(0), STEP_QOS)
        self._events = self.node.create_publisher(DiagnosticArray, EPISODE, EVENT_QOS)
        self.node.create_subscription(Clock, CLOCK, self._on_clock, STEP_QOS)
        self._start()

    def _on_clock(self, msg):
        ns, period = convert.clock_from_msg(msg), 100_000_000
        nxt = ns + period
        self._poses.publish(convert.poses_msg(nxt, [(float("nan"), 1.0), (1.0, 1.0)]))
        self._poses.publish(convert.poses_msg(nxt, [(-5.0, 1.0), (1.0, 99.0)]))
        self._poses.publish(convert.poses_msg(nxt, [(2.0, 2.0)]))
        self._poses.publish(convert.poses_msg(ns - period, [(2.0, 2.0), (3.0, 3.0)]))
        self._reward.publish(convert.reward_msg(nxt, float("nan"), Status.TRAVELLING, 1))
        self._reward.publish(convert.reward_msg(ns + 10**15, 5.0, Status.TRAVELLING, 1))
        if self.steps % 30 == 0:
            for k in range(300):
                self._poses.publish(convert.poses_msg(ns + 10**15 + k, [(2.0, 2.0), (3.0, 3.0)]))
            self._events.publish(convert.event_msg(ns, RunFinished(self.episodes, 1)))
            bad = convert.event_msg(ns, RunFinished(self.episodes, 1))
            bad.status[0].message = "begin"
            self._events.publish(bad)
        self.steps += 1


def test_forged_poses_rewards_floods_and_a_fake_finished_change_nothing_and_are_counted(
    swarm_system, domain_id
):
    episodes, seed, overrides = 3, 5, ["world.max_steps=120"]
    allow = {"allow_foreign_publishers": True}
    # Under this traffic DDS now and then delivers a step's rewards seconds late (at one step
    # in each of two 750-step runs); the default action_timeout would count that as stay and
    # change the run. What is tested is that nothing forged is learned from, so the world
    # waits long enough.
    world_params = {**allow, "action_timeout": 60.0}
    forger = Forger(domain_id, episodes)
    try:
        _wait_until_seen(domain_id, "forger")  # so that it hears most of the run
        with swarm_system("paper-b-swarm", episodes=episodes, seed=seed, domain_id=domain_id,
                          overrides=overrides, world_params=world_params,
                          agent_params={0: allow, 1: allow}) as system:
            agent = system.agents[0]
            result = system.wait_finished(timeout_s=120)
            learners = [(a.learner.v.copy(), a.learner.w.copy()) for a in system.agents]
            refused = dict(agent.refused)
            foreign = list(system.world.guard.foreign)
    finally:
        forger.close()
    assert result.error is None and forger.steps > 200, (result.error, forger.steps)
    assert all(e.timeouts == 0 for e in result.episodes)
    s = resolve("paper-b-swarm", None, [*overrides, f"experiment.seed={seed}"])
    env, headless = make_run(s, seed)
    assert [e.steps for e in result.episodes] == [run_episode(env, headless).steps
                                                  for _ in range(episodes)]
    for (v, w), learner in zip(learners, headless):
        assert np.isfinite(v).all() and np.array_equal(v, learner.v)
        assert np.array_equal(w, learner.w)
    assert refused[POSES] > 4 * 200 and refused[reward_topic(0)] > 2 * 200, refused
    assert refused[EPISODE] >= 2, refused
    assert any("node 'forger'" in line for line in foreign), foreign


def test_under_respawn_a_second_agent_0_beside_the_real_one_stops_the_run_before_its_move_is_used(
    swarm_system, domain_id
):
    """Respawn does not allow two writers of an agent: an impostor that takes agent 0's name
    beside the live agent is refused as without respawn (issue 33)."""
    with swarm_system("paper-b-swarm", episodes=200, seed=1, domain_id=domain_id,
                      overrides=["world.max_steps=400"],
                      world_params={"respawn": True}) as system:
        world = system.world
        taken, sent = _spy_actions(system)
        system.wait_until(lambda: world.lockstep.t >= 30, 30, "30 steps")
        rogue = Rogue(domain_id, action_topic(0), name="agent_0", namespace="/agent_0",
                      qos=ACTION_QOS)  # the agents' QoS under respawn: its moves reach the world
        try:
            result = system.wait_finished(timeout_s=10)
        finally:
            rogue.close()
    assert result.error is not None
    assert result.error.startswith(
        "/agent_0/action: a second publisher from a node named 'agent_0' in namespace "
        "'/agent_0'"), result.error
    assert taken == sent[:len(taken)] and len(taken) >= 30


class EventForger(_Intruder):
    """On /swarm/episode: ``aborted`` events every 50 ms (``kind="aborted"``), or ``finished``
    ones (``kind="finished"``) and, with ``replay``, each event it hears again 5 times (its own
    among them, up to 3000)."""

    def __init__(self, domain_id, kind, episodes, replay=False):
        super().__init__(domain_id, "forger")
        self.kind, self.episodes, self.replay, self.sent = kind, episodes, replay, 0
        self._pub = self.node.create_publisher(DiagnosticArray, EPISODE, EVENT_QOS)
        if replay:
            self.node.create_subscription(DiagnosticArray, EPISODE, self._on_event, EVENT_QOS)
        self.node.create_timer(0.05, self._forge)
        self._start()

    def _forge(self):
        event = (RunAborted(error="forged", episode=1) if self.kind == "aborted"
                 else RunFinished(episodes=self.episodes, steps=1))
        self._pub.publish(convert.event_msg(0, event))
        self.sent += 1

    def _on_event(self, msg):
        for _ in range(5):
            if self.sent < 3000:
                self._pub.publish(msg)
                self.sent += 1


def _foreign_in_bag(bag):
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return json.loads(meta["custom_data"].get("swarm_nf.foreign_publishers", "[]"))


@pytest.mark.parametrize("intruder", ["rogue moves", "forged aborted events"])
def test_the_bag_names_an_intruder_however_fast_the_run_stops(
    intruder, swarm_system, domain_id, tmp_path, monkeypatch
):
    """The world stops the run within a second of the intruder's coming; the recorder checks
    every topic's publishers before it closes the bag, so the bag names it even with the
    recorder's once-a-second check switched off here. Forged ``aborted`` events do not end the
    recording: the world's own record does (its events file)."""
    record = str(tmp_path / "world.events.jsonl")
    with swarm_system("paper-b-swarm", episodes=200, seed=1, domain_id=domain_id,
                      overrides=["world.max_steps=400"], bag_root=tmp_path, bag_name="b",
                      world_params={"events_file": record},
                      recorder_params={"world_events_file": record}) as system:
        world = system.world
        assert system.run.recorder is not None
        monkeypatch.setattr(system.run.recorder.guard, "poll", lambda: None)
        system.wait_until(lambda: world.lockstep.t >= 30, 60, "30 steps")
        stopped_at = world.lockstep.t
        intruder_node = (Rogue(domain_id, action_topic(0)) if intruder == "rogue moves"
                         else EventForger(domain_id, "aborted", 200))
        try:
            result = system.wait_finished(timeout_s=30)
            steps = world.lockstep.t
        finally:
            intruder_node.close()
    name = "rogue" if intruder == "rogue moves" else "forger"
    topic = action_topic(0) if intruder == "rogue moves" else EPISODE
    assert result.error is not None and result.error.startswith(
        f"{topic}: foreign publisher: node {name!r} in namespace '/'"), result.error
    assert steps - stopped_at < 400  # it stopped within the episode
    assert _foreign_in_bag(tmp_path / "b") == [
        f"{topic}: foreign publisher: node {name!r} in namespace '/' (only "
        f"{'/agent_0/agent_0' if topic != EPISODE else '/world'} may publish there)"]
    from swarm_nf_ros.bag.commands import episodes

    rows, damage = episodes(tmp_path / "b")  # the recording went on until the world stopped
    assert not damage and [r.steps for r in rows] == [e.steps for e in result.episodes]
