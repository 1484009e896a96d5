"""The publisher policy on a live graph: foreign publishers on a run's topics, real nodes on a
domain of the test's own."""

import json
import threading
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from swarm_nf_ros.cli import main
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.runtime import make_executor
from swarm_nf_ros.ros.topics import CLOCK, STEP_QOS, action_topic


class Rogue:
    """A plain rclpy node in a context of its own on the run's domain: it reads /clock and
    answers every step with a valid move on ``topic`` (the hijack of issue 18)."""

    def __init__(self, domain_id, topic, name="rogue", namespace="/"):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, namespace=namespace, context=self.context)
        self.sent = []
        self._stop = threading.Event()
        self.created_at = time.monotonic()
        self._pub = self.node.create_publisher(TwistStamped, topic, STEP_QOS)
        self.node.create_subscription(Clock, CLOCK, self._on_clock, STEP_QOS)
        self._executor = make_executor(self.context, "single")
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on_clock(self, msg):
        ns = convert.clock_from_msg(msg)
        self._pub.publish(convert.action_msg(ns, 0))
        self.sent.append(ns)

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
