"""``agent_node``: one agent, one learner, one rclpy node.

The node hears only the world: ``/swarm/poses`` (it reads its own pose from it), its own
``/agent_<i>/reward`` and ``/swarm/episode``. It pairs poses and rewards by stamp
(:class:`~swarm_nf_ros.ros.pairing.StampPairing`), feeds the learner exactly as the headless
runner does (reset, act, update), and publishes its action and its learner's diagnostics. It
never subscribes to another agent's topics.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from functools import partial
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TwistStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from swarm_nf_ros.core.actor_critic import FuzzyActorCritic
from swarm_nf_ros.core.observation import input_size, observe
from swarm_nf_ros.errors import ConfigError, describe_os_error
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import (
    AgentBack,
    AgentMissing,
    EventError,
    RunAborted,
    RunFinished,
)
from swarm_nf_ros.ros.guard import PublisherGuard, write_node_report
from swarm_nf_ros.ros.pairing import Paired, StampPairing
from swarm_nf_ros.ros.params import AgentSettings, read_agent_settings
from swarm_nf_ros.ros.policy import Foreign, PublisherPolicy
from swarm_nf_ros.ros.rejoin import RejoinGate, learner_digest
from swarm_nf_ros.ros.runtime import node_main
from swarm_nf_ros.ros.topics import (
    ACTION_QOS,
    EPISODE,
    EVENT_QOS,
    POSES,
    STEP_QOS,
    Status,
    agent_name,
    agent_namespace,
    input_qos,
    reward_topic,
)
from swarm_nf_ros.ros.watchdog import WorldWatchdog
from swarm_nf_ros.seeding import agent_rng

__all__ = ["AgentNode", "main"]

_ACK_GRACE_S = 0.3
_QUIET_S = 5.0
"""After a ``finished`` before this agent's last episode: how long nothing more must come."""


class AgentNode(Node):
    """Agent ``index``: node ``agent_<index>`` in namespace ``/agent_<index>``."""

    def __init__(
        self,
        index: int,
        *,
        context: Any = None,
        parameter_overrides: Sequence[Parameter] | None = None,
        cli_args: Sequence[str] | None = None,
    ) -> None:
        if index < 0:  # before it names a node: agent_-1 is no valid name
            raise ConfigError(f"index: must be >= 0, got {index}")
        super().__init__(
            agent_name(index),
            namespace=agent_namespace(index),
            context=context,
            parameter_overrides=list(parameter_overrides or []),
            cli_args=list(cli_args) if cli_args is not None else None,
        )
        self.settings: AgentSettings = read_agent_settings(self, index)
        s = self.settings
        seed = s.scenario.experiment.seed
        rng = agent_rng(seed, index)
        if s.resume_from:
            # A new process in a run in progress goes on with its predecessor's random stream.
            self.learner = FuzzyActorCritic.load(
                s.resume_from, s.scenario.learner, None if s.rejoin else rng)
        else:
            self.learner = FuzzyActorCritic(
                s.scenario.learner, input_size(s.scenario.learner.inputs), rng
            )
        self.learner.learning = s.learning and s.scenario.experiment.learning  # as train does
        self.index = index
        self.done: Future = Future()
        """Completes when the world announces the end of the run (result: the event kind)."""
        self.episodes_done = 0
        self._episode = 0
        # Bounded above what the world can send an agent in one episode (world.max_steps
        # steps): see swarm_nf_ros.ros.pairing.
        cap = s.scenario.world.max_steps + 2
        self._pairing: StampPairing[tuple[float, ...]] | RejoinGate[tuple[float, ...]] = (
            RejoinGate(index, s.rejoin) if s.rejoin else StampPairing(
                max_unpaired=cap + 8, horizon=cap, period_ns=s.step_period_ns))
        self._rejoining = s.rejoin > 0
        """The next step is where this new process comes in (see swarm_nf_ros.ros.rejoin)."""
        self._updates = 0
        self._episode_updates = 0
        """Updates in this episode: diagnostics go out after every ``diagnostics_every``-th and
        after the episode's last."""
        self._done_at: float | None = None
        self._finished_at: float | None = None
        self._last_heard = time.monotonic()
        self.refused: dict[str, int] = {}
        """Messages refused at the boundary, per topic (never learned from)."""
        self._save_failed = False
        self.error: str | None = None
        """Why this agent stopped before the end of the run (a foreign publisher, a world gone
        silent for ``world_timeout``), or None."""
        policy = PublisherPolicy(s.scenario.world.n_agents)
        self.guard = PublisherGuard(
            self, policy, policy.agent_reads(index),
            allow=s.guard.allow_foreign_publishers, on_foreign=self._on_foreign,
        )
        self._reward_topic = reward_topic(index)
        self._poses_sub: Any = None
        self._watchdog = WorldWatchdog(s.world_timeout, time.monotonic())
        if s.world_timeout:
            self.create_timer(min(0.25, s.world_timeout / 4), self._watch_world)

        self._action_pub = self.create_publisher(TwistStamped, "action", ACTION_QOS)
        self._diag_pub = (
            self.create_publisher(DiagnosticArray, "diagnostics", STEP_QOS)
            if s.diagnostics
            else None
        )
        self._reward_sub = self.create_subscription(
            Vector3Stamped, "reward", self._on_reward, input_qos(STEP_QOS))
        self._join_timer = None
        if s.recorder:
            self._join_timer = self.create_timer(0.01, self._join_poses)
        else:
            self._join_poses()
        self._event_sub = self.create_subscription(
            DiagnosticArray, EPISODE, self._on_event, input_qos(EVENT_QOS))
        self.create_timer(0.02, self._poll)
        self.get_logger().info(
            f"{s.scenario.name}: agent {index} of {s.scenario.world.n_agents}, seed {seed}, "
            f"learning {'on' if s.learning else 'off'}"
            + (f", resumed from {s.resume_from}" if s.resume_from else "")
            + (f"; new process {s.rejoin} of a run in progress, learner sha256 "
               f"{learner_digest(self.learner.state_arrays())}" if s.rejoin else "")
        )

    def _join_poses(self) -> None:
        """Subscribe to the poses: the world starts once every agent is on them.

        With a recorder, not before the recorder is matched on this agent's action and
        diagnostics: the recorder may hear these publishers before they hear it, and what a
        publisher sends before it has matched a reader reaches it only from its short history.
        """
        if self._join_timer is not None:
            wanted = [(self._action_pub, 2)] + ([(self._diag_pub, 1)] if self._diag_pub else [])
            if any(pub.get_subscription_count() < n for pub, n in wanted):
                return
            self._join_timer.cancel()
            self._join_timer = None
        # raw: an agent reads the poses out of the bytes (convert.poses_from_cdr), which costs
        # a fraction of rclpy's deserializing of every agent's pose into objects.
        raw = os.environ.get("SWARM_NF_POSES", "cdr") == "cdr"
        self._poses_sub = self.create_subscription(
            PoseArray, POSES, self._on_poses_cdr if raw else self._on_poses,
            input_qos(STEP_QOS), raw=raw)

    # --- messages in: each through the publisher guard ---------------------------------------

    def _on_poses_cdr(self, cdr: bytes) -> None:
        try:
            ns, poses = convert.poses_from_cdr(cdr)
            frame_id = convert.frame_id_from_cdr(cdr)
        except ValueError as exc:
            self._refuse(POSES, str(exc))
            return
        self._admit_poses(ns, frame_id, poses)

    def _on_poses(self, msg: PoseArray) -> None:
        """Deserialized poses (SWARM_NF_POSES=messages: the benchmarks' baseline)."""
        self._admit_poses(convert.stamp_ns(msg.header.stamp), msg.header.frame_id,
                          convert.poses_from_msg(msg))

    def _admit_poses(self, ns: int, frame_id: str, poses: list[tuple[float, float]]) -> None:
        self.guard.admit(POSES, self._poses_sub.get_publisher_count(),
                         partial(self._take_poses, ns, frame_id, poses))

    def _on_reward(self, msg: Vector3Stamped) -> None:
        self.guard.admit(self._reward_topic, self._reward_sub.get_publisher_count(),
                         partial(self._take_reward, msg))

    def _on_event(self, msg: DiagnosticArray) -> None:
        self.guard.admit(EPISODE, self._event_sub.get_publisher_count(),
                         partial(self._take_event, msg))

    def _on_foreign(self, foreign: Foreign) -> None:
        line = foreign.describe()
        if self.guard.allow:
            self.get_logger().warning(f"tolerated (allow_foreign_publishers): {line}")
            return
        self.error = f"{line}; stopped (--allow-foreign-publishers tolerates it)"
        self.get_logger().error(self.error)
        if not self.done.done():
            self._end("aborted")

    def _poll(self) -> None:
        self.guard.poll()
        self._check_finished()

    def _refuse(self, topic: str, why: str) -> None:
        """A message that cannot be the world's: counted, logged (throttled), not learned from."""
        self.refused[topic] = self.refused.get(topic, 0) + 1
        self.get_logger().warning(f"refused {self.refused[topic]} message(s) on {topic}: {why}",
                                  throttle_duration_sec=5.0)

    def _count_pairing_refusals(self, topic: str, before: int, after: int) -> None:
        if after > before:
            self._refuse(topic, "stale, duplicate or too far ahead of the current step")

    def _take_poses(self, ns: int, frame_id: str, poses: list[tuple[float, float]]) -> None:
        self._last_heard = time.monotonic()
        self._watchdog.heard(self._last_heard)
        world = self.settings.scenario.world
        try:
            poses = convert.checked_pose_list(frame_id, poses, world.n_agents, world.width,
                                              world.height)
        except convert.MessageError as exc:
            self._refuse(POSES, str(exc))
            return
        cfg = self.learner.config
        pairing = self._pairing
        before = pairing.refused_poses
        steps = pairing.add_pose(ns, observe(cfg.inputs, cfg.neighbour_clip, poses, self.index))
        self._count_pairing_refusals(POSES, before, pairing.refused_poses)
        self._learn(steps)

    def _take_reward(self, msg: Vector3Stamped) -> None:
        self._last_heard = time.monotonic()
        self._watchdog.heard(self._last_heard)
        try:
            reward = convert.checked_reward(msg)
        except convert.MessageError as exc:
            self._refuse(self._reward_topic, str(exc))
            return
        pairing = self._pairing
        before = pairing.refused_rewards
        steps = pairing.add_reward(*reward)
        self._count_pairing_refusals(self._reward_topic, before, pairing.refused_rewards)
        self._learn(steps)

    def _take_event(self, msg: DiagnosticArray) -> None:
        self._watchdog.heard(time.monotonic())
        try:
            _, event = convert.event_from_msg(msg)
        except EventError as exc:
            self._refuse(EPISODE, str(exc))
            return
        if isinstance(event, AgentMissing):
            self._watchdog.quiet_for(time.monotonic(), event.wait_s)
        if isinstance(event, AgentBack) and isinstance(self._pairing, RejoinGate):
            self._learn(self._pairing.on_back(event))
        if isinstance(event, RunFinished):
            # Believed once this agent has done every episode of the run; otherwise only once
            # nothing more comes for _QUIET_S (a finished that is not the world's changes nothing
            # while the run goes on).
            if event.episodes != self.settings.scenario.experiment.episodes:
                self._refuse(EPISODE, f"finished after {event.episodes} episodes, not "
                             f"{self.settings.scenario.experiment.episodes}")
            self._finished_at = time.monotonic()
            self._check_finished()
        elif isinstance(event, RunAborted) and not self.done.done():
            self._end(event.kind.value)

    def _check_finished(self) -> None:
        if self._finished_at is None or self.done.done():
            return
        if self.episodes_done >= self.settings.scenario.experiment.episodes or (
            time.monotonic() - max(self._finished_at, self._last_heard) > _QUIET_S
        ):
            self._end("finished")

    def _end(self, kind: str) -> None:
        self._save(last=True)
        self.done.set_result(kind)

    def _watch_world(self) -> None:
        """A world gone silent for ``world_timeout`` (killed, or on a host that went away)
        ends this agent: it saves its learner and exits with the reason (exit 1)."""
        watchdog = self._watchdog
        if self.done.done():
            return
        seen = not watchdog.contact and self.count_publishers(POSES) > 0
        silence = watchdog.expired(time.monotonic(), seen)
        if silence is None:
            return
        self._save()
        saved = f"; learner saved to {self.settings.checkpoint}" if self.settings.checkpoint else ""
        self.error = watchdog.reason(silence) + saved
        self.done.set_result("orphaned")

    # --- the learner ------------------------------------------------------------------------

    def _learn(self, steps: list[Paired[tuple[float, ...]]]) -> None:
        """Feed the learner as the headless runner does: reset and act on a start, update (and
        act while travelling) on every other step."""
        learner = self.learner
        for step in steps:
            if self._rejoining:
                self._rejoining = False
                self.get_logger().info(f"rejoined at episode {step.episode}, {step.ns} ns")
                if step.status is Status.TRAVELLING:  # mid-episode: from this state on
                    self._episode = step.episode
                    learner.reset(step.x)
                    self._act(step.ns)
                    continue
                if step.status is not Status.START:
                    continue
            if step.status is Status.START:
                self._episode = step.episode
                self._episode_updates = 0
                learner.reset(step.x)
                self._act(step.ns)
                continue
            learner.update(step.reward, step.x, step.status is Status.ARRIVED, step.crashed)
            self._updates += 1
            self._episode_updates += 1
            if step.status is Status.TRAVELLING:
                self._act(step.ns)  # first: the world is waiting for it
                if self._episode_updates % self.settings.diagnostics_every == 0:
                    self._publish_diagnostics(step.ns)
                every = self.settings.checkpoint_every
                if every and self._updates % every == 0:
                    self._save()
            else:
                self._publish_diagnostics(step.ns)
                self.episodes_done += 1
                self._save()
                self._check_finished()

    def _act(self, ns: int) -> None:
        action = self.learner.act(self.settings.greedy)
        self._action_pub.publish(convert.action_msg(ns, action))

    def _publish_diagnostics(self, ns: int) -> None:
        if self._diag_pub is None:
            return
        net = self.learner.net
        self._diag_pub.publish(
            convert.diagnostics_msg(
                ns, self.get_name(), self.learner.last_td, self.learner.last_value,
                net.mf_counts, net.n_rules, self._episode,
            )
        )

    def ready_to_exit(self) -> bool:
        """A moment after the end, so that DDS acknowledges what this reader received and the
        world need not wait for a reader that is gone."""
        if self._done_at is None:
            self._done_at = time.monotonic()
        return time.monotonic() - self._done_at >= _ACK_GRACE_S

    def on_shutdown(self) -> None:
        """Ctrl-C or SIGTERM: keep what was learned."""
        self._save(last=True)

    def _save(self, last: bool = False) -> None:
        """The checkpoint (and the report file). One that cannot be written (a full disk) is
        one line naming the path and the errno; the learner stays in memory and is tried
        again at the end (``last``), where a second failure fails the agent."""
        path = self.settings.checkpoint
        if path and (last or not self._save_failed):
            try:
                self.learner.save(path)
                self._save_failed = False
            except OSError as exc:
                line = f"cannot save the learner to {path}: {describe_os_error(exc)}"
                if last:
                    self.error = f"{line}; it is lost"
                    self.get_logger().error(self.error)
                elif not self._save_failed:
                    self.get_logger().error(f"{line}; kept in memory, tried again at the end")
                self._save_failed = True
        try:
            write_node_report(self.settings.guard.report_file, list(self.guard.foreign),
                              self.refused)
        except OSError as exc:
            self.get_logger().warning(f"cannot write the report file: {describe_os_error(exc)}")


def main(argv: Sequence[str] | None = None, *, hard_exit: bool = False) -> int:
    parser = argparse.ArgumentParser(
        prog="agent_node",
        description="One agent with its own fuzzy actor-critic. ROS parameters after --ros-args.",
    )
    parser.add_argument("--index", type=int, required=True, help="agent index i (node agent_<i>)")

    def build(args: argparse.Namespace) -> tuple[Any, str]:
        return (lambda: AgentNode(args.index)), f"agent_{args.index}"

    return node_main(parser, argv, build, hard_exit=hard_exit)


def script() -> None:
    """The console script: a process of its own, ended without DDS teardown."""
    sys.exit(main(hard_exit=True))


if __name__ == "__main__":
    script()
