"""``world_node``: the arena, the rewards and sim time, as one rclpy node named ``world``.

The stepping protocol (lockstep or realtime, timeouts, lost agents, holding for the recorder)
is :class:`~swarm_nf_ros.ros.lockstep.Lockstep`; this node is its adapter: it creates the
publishers, subscriptions and timers, asks the ROS graph who is matched, converts messages
(:mod:`swarm_nf_ros.ros.convert`) and publishes what the state machine returns.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import IO, Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TwistStamped, Vector3Stamped
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from swarm_nf_ros.errors import SwarmNfError, describe_os_error
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import EpisodeRecord, EpisodeStarted, Event, event_line
from swarm_nf_ros.ros.guard import RESOLVE_S, PublisherGuard, write_node_report
from swarm_nf_ros.ros.lockstep import (
    Done,
    Lockstep,
    Log,
    Output,
    Phase,
    SendEvent,
    SendReward,
    SendState,
)
from swarm_nf_ros.ros.markers import MarkerPublisher
from swarm_nf_ros.ros.params import WorldSettings, read_world_settings
from swarm_nf_ros.ros.policy import WORLD, Foreign, PublisherPolicy, agent_node_id, gid_pid
from swarm_nf_ros.ros.respawn import read_started
from swarm_nf_ros.ros.runtime import node_main
from swarm_nf_ros.ros.topics import (
    ACTION_QOS,
    CLOCK,
    EPISODE,
    EVENT_QOS,
    MARKERS,
    LIVELINESS_LEASE_S,
    POSES,
    PROGRESS_QOS,
    RECORDER_PROGRESS,
    STEP_QOS,
    action_topic,
    agent_name,
    agent_namespace,
    diagnostics_topic,
    input_qos,
    reward_topic,
)
from swarm_nf_ros.world import make_world

__all__ = ["WorldNode", "main"]

_TICK_S = 0.01
"""How often the timeouts are checked (and, before the start, the ROS graph)."""
_WRITERS_S = 0.1
"""Under respawn: how often the graph is asked for new agent processes."""


class WorldNode(Node):
    """Owns the arena (grid or continuous), hands out rewards, advances sim time."""

    def __init__(
        self,
        *,
        context: Any = None,
        parameter_overrides: Sequence[Parameter] | None = None,
        cli_args: Sequence[str] | None = None,
    ) -> None:
        super().__init__(
            "world",
            context=context,
            parameter_overrides=list(parameter_overrides or []),
            cli_args=list(cli_args) if cli_args is not None else None,
        )
        self.settings: WorldSettings = read_world_settings(self)
        sc = self.settings.scenario
        cfg = self.settings.lockstep
        env = make_world(sc.world, sc.rewards, sc.learner.gamma)
        env.reset(seed=np.random.SeedSequence(sc.experiment.seed, spawn_key=(0,)))
        self._continuous = sc.world.space == "continuous"
        self.lockstep = Lockstep(env, cfg, sc.experiment.episodes, time.monotonic())
        self.names = self.lockstep.names
        self.n_agents = len(self.names)
        self.done: Future = Future()
        """Completes at the end of the run; its result is None, or the error that stopped it."""
        self.refused: dict[str, int] = {}
        """Actions refused at the boundary (not a move of the arena), per topic."""

        self._clock_pub = self.create_publisher(Clock, CLOCK, STEP_QOS)
        self._poses_pub = self.create_publisher(PoseArray, POSES, STEP_QOS)
        self._event_pub = self.create_publisher(DiagnosticArray, EPISODE, EVENT_QOS)
        self._reward_pubs = [
            self.create_publisher(Vector3Stamped, reward_topic(i), STEP_QOS)
            for i in range(self.n_agents)
        ]
        self.markers = MarkerPublisher(self, sc, self.settings.marker_every)
        respawn = cfg.respawn and cfg.mode == "lockstep"
        self._events: IO[str] | None = None
        path = self.settings.events_file
        if path:
            try:
                self._events = open(path, "w", buffering=1)
            except OSError as exc:
                raise SwarmNfError(f"parameter events_file: cannot write {path}: "
                                   f"{describe_os_error(exc)}") from None
        # Every topic of the run is checked against the publisher policy: the world stops the
        # run. Its own inputs (the actions, the progress) are also checked per message.
        policy = PublisherPolicy(self.n_agents)
        self.guard = PublisherGuard(
            self, policy, policy.topics(), allow=self.settings.guard.allow_foreign_publishers,
            on_foreign=self._on_foreign,
        )
        self._action_subs = [
            self.create_subscription(
                TwistStamped, action_topic(i), partial(self._on_action, i), ACTION_QOS,
                event_callbacks=SubscriptionEventCallbacks(
                    liveliness=partial(self._on_liveliness, i)),
            )
            if respawn  # the liveliness of each agent's action writer tells a dead process
            else self.create_subscription(
                TwistStamped, action_topic(i), partial(self._on_action, i), input_qos(STEP_QOS)
            )
            for i in range(self.n_agents)
        ]
        self._writers: list[set[bytes]] | None = None
        """Under respawn: the action writers of each agent taken as its own so far."""
        self._unknown_since: dict[int, float] = {}
        """Under respawn: agents with an action writer not (yet) taken as theirs, and since when
        (their actions are not taken meanwhile)."""
        self._refused_writers: set[bytes] = set()
        self._pid_in_gid = False
        """The graph's GIDs carry the process id (:func:`gid_pid`), as this node's own does."""
        self._alive = [1] * self.n_agents
        """Under respawn: each agent's action writers that DDS reports alive."""
        self._back_at = [-math.inf] * self.n_agents
        if respawn:
            self.create_timer(_WRITERS_S, self._check_writers)
        self._progress_sub = (
            self.create_subscription(Clock, RECORDER_PROGRESS, self._on_progress, PROGRESS_QOS)
            if self.lockstep.gated else None
        )
        self.create_timer(_TICK_S, self._tick)
        if cfg.mode == "realtime":
            self.create_timer(1.0 / cfg.rate_hz, self._realtime_step)
        self.get_logger().info(
            f"{sc.name}: {self.n_agents} agent(s), {self.lockstep.episodes} episodes, seed "
            f"{sc.experiment.seed}, {cfg.mode}; waiting for {', '.join(self.names)}"
        )

    @property
    def records(self) -> list[EpisodeRecord]:
        """Every episode so far."""
        return self.lockstep.records

    @property
    def error(self) -> str | None:
        """Why the run was aborted, or None."""
        return self.lockstep.error

    @property
    def holds(self) -> int:
        """Steps the world held for the recorder."""
        return self.lockstep.holds

    # --- the ROS graph ----------------------------------------------------------------------

    def missing_agents(self) -> list[str]:
        """Agents (and the recorder) not yet matched on every one of their topics."""
        on_poses = {
            (info.node_namespace, info.node_name)
            for info in self.get_subscriptions_info_by_topic(POSES)
        }
        missing = []
        for i, name in enumerate(self.names):
            matched = (
                self._reward_pubs[i].get_subscription_count() >= 1
                and self.count_publishers(action_topic(i)) >= 1
                and (agent_namespace(i), agent_name(i)) in on_poses
            )
            if not matched:
                missing.append(name)
        if self.settings.lockstep.recorder and (
            ("/", "recorder") not in on_poses or not self._publishers_matched()
        ):
            missing.append("recorder")
        return missing

    def _publishers_matched(self) -> bool:
        """Each of the world's publishers has matched every reader the graph shows for its
        topic (the recorder among them), so nothing of step 0 depends on a history replay."""
        pubs = [(self._clock_pub, CLOCK), (self._poses_pub, POSES), (self._event_pub, EPISODE)]
        pubs += [(pub, reward_topic(i)) for i, pub in enumerate(self._reward_pubs)]
        pubs += [(pub, MARKERS) for pub in self.markers.publishers]
        return all(pub.get_subscription_count() >= self.count_subscribers(t) for pub, t in pubs)

    def ready_to_exit(self) -> bool:
        """After the run: once every reader has acknowledged the last episode event."""
        return bool(self._event_pub.wait_for_all_acked(Duration(nanoseconds=20_000_000)))

    def on_shutdown(self) -> None:
        """Ctrl-C or SIGTERM: the episode events already went out; the report file."""
        self._write_report()

    def _write_report(self) -> None:
        try:
            write_node_report(self.settings.guard.report_file, list(self.guard.foreign),
                              self.refused)
        except OSError as exc:
            self.get_logger().warning(f"cannot write the report file: {describe_os_error(exc)}")

    def _on_foreign(self, foreign: Foreign) -> None:
        line = foreign.describe()
        if self.guard.allow:
            self.get_logger().warning(f"tolerated (allow_foreign_publishers): {line}")
        else:
            self._apply(self.lockstep.abort(
                f"{line}; stopped (--allow-foreign-publishers tolerates it)"))

    # --- messages and timers in -------------------------------------------------------------

    def _tick(self) -> None:
        lockstep, now = self.lockstep, time.monotonic()
        if lockstep.phase is Phase.WAITING:
            self.guard.poll()
            missing = self.missing_agents()
            if not missing and not self.guard.check_all(now):
                missing = ["publishers the ROS graph has not named yet"]
            if lockstep.phase is Phase.WAITING:
                self._apply(lockstep.check_start(now, missing))
        else:
            self.guard.poll()
            self._apply(lockstep.tick(now))

    def _on_action(self, index: int, msg: TwistStamped) -> None:
        if index in self._unknown_since:
            return  # a writer of this agent's topic that is not (yet) known to be its own
        self.guard.admit(action_topic(index), self._action_subs[index].get_publisher_count(),
                         partial(self._take_action, index, msg))

    def _take_action(self, index: int, msg: TwistStamped) -> None:
        try:
            ns, action = convert.action_from_msg(msg, self._continuous)
        except ValueError as exc:
            topic = action_topic(index)
            self.refused[topic] = self.refused.get(topic, 0) + 1
            self.get_logger().warning(
                f"{self.names[index]}: refused {self.refused[topic]} action(s): {exc}",
                throttle_duration_sec=5.0)
            return
        self._apply(self.lockstep.on_action(time.monotonic(), index, ns, action))

    def _on_progress(self, msg: Clock) -> None:
        assert self._progress_sub is not None
        self.guard.admit(RECORDER_PROGRESS, self._progress_sub.get_publisher_count(),
                         partial(self._take_progress, msg))

    def _take_progress(self, msg: Clock) -> None:
        self._apply(self.lockstep.on_progress(time.monotonic(), convert.clock_from_msg(msg)))

    def _agent_writers(self, index: int, topic: str) -> set[bytes]:
        """The GIDs of the writers on ``topic`` under agent ``index``'s node name."""
        return {bytes(info.endpoint_gid) for info in self.get_publishers_info_by_topic(topic)
                if (info.node_namespace, info.node_name) == agent_node_id(index)}

    def _check_writers(self) -> None:
        """Under respawn: a new action writer of an agent is its next process only once the
        launcher lists that process as started (``respawn_file``; it starts one only after the
        dead one has left the graph) and, where GIDs carry process ids, it is in that process.
        Any other stays unknown (its agent's actions are not taken) and is foreign after
        RESOLVE_S. Those of the start are taken as they stand once the run is going."""
        if self.lockstep.phase is Phase.WAITING or self.guard.stopped:
            return
        writers = [self._agent_writers(i, action_topic(i)) for i in range(self.n_agents)]
        if self._writers is None:
            self._writers = writers
            own = [bytes(info.endpoint_gid) for info in self.get_publishers_info_by_topic(CLOCK)
                   if (info.node_namespace, info.node_name) == WORLD]
            self._pid_in_gid = any(gid_pid(g) == os.getpid() & 0xFFFF for g in own)
            return
        now = time.monotonic()
        for i, (known, seen) in enumerate(zip(self._writers, writers)):
            new = seen - known - self._refused_writers
            if new:
                self._new_writers(i, new, now)
            else:
                self._unknown_since.pop(i, None)
            # No writer alive, and not the lease of a process just replaced running out.
            if self._alive[i] == 0 and now - self._back_at[i] > LIVELINESS_LEASE_S:
                self._apply(self.lockstep.on_agent_lost(now, i))

    def _new_writers(self, index: int, new: set[bytes], now: float) -> None:
        process = self.lockstep.returns[index] + 1
        path = self.settings.respawn_file
        pid = read_started(Path(path)).get((self.names[index], process)) if path else None
        if pid is not None and (not self._pid_in_gid
                                or all(gid_pid(g) == pid & 0xFFFF for g in new)):
            assert self._writers is not None
            known = self._writers[index]
            self.guard.retired |= known  # the dead process's, which the graph may still show
            if self._pid_in_gid:  # its diagnostics writer too
                dead = {gid_pid(g) for g in known}
                self.guard.retired |= {
                    g for g in self._agent_writers(index, diagnostics_topic(index))
                    if gid_pid(g) in dead}
            known |= new
            self._unknown_since.pop(index, None)
            self._back_at[index] = now
            self._apply(self.lockstep.on_agent_back(now, index))
            return
        since = self._unknown_since.setdefault(index, now)
        if now - since >= RESOLVE_S:
            self._refused_writers |= new
            self._unknown_since.pop(index, None)
            namespace, name = agent_node_id(index)
            self.guard.report(Foreign(action_topic(index), namespace, name,
                                      agent_node_id(index), unstarted=True))

    def _on_liveliness(self, index: int, info: Any) -> None:
        """The agent's action writers alive: none means its process is gone."""
        self._alive[index] = info.alive_count
        if info.alive_count == 0:
            self._check_writers()
        elif info.alive_count_change > 0:
            self._check_writers()  # a new process (its writer is in the graph once matched)
            # Alive again after all (it was only stalled): only its own writer, still there.
            if self._writers is not None and index not in self._unknown_since and (
                    self._writers[index] - self.guard.retired
                    & self._agent_writers(index, action_topic(index))):
                self._apply(self.lockstep.on_agent_alive(time.monotonic(), index))

    def _realtime_step(self) -> None:
        self._apply(self.lockstep.realtime_step(time.monotonic()))

    # --- what the state machine asks for -----------------------------------------------------

    def _apply(self, outputs: list[Output]) -> None:
        started = False
        for out in outputs:
            if type(out) is SendReward:
                self._reward_pubs[out.index].publish(
                    convert.reward_msg(out.ns, out.reward, out.status, out.episode, out.crashed))
            elif type(out) is SendState:
                self._poses_pub.publish(convert.poses_msg(out.ns, out.positions))
                self._clock_pub.publish(convert.clock_msg(out.ns))  # no agent waits for it
                self.markers.on_state(out.ns, out.positions)  # nor for these
            elif type(out) is SendEvent:
                self._record(out.ns, out.event)
                self.markers.on_event(out.ns, out.event)
                self._event_pub.publish(convert.event_msg(out.ns, out.event))
                started = started or type(out.event) is EpisodeStarted
            elif type(out) is Log:
                self._log(out.level, out.text, out.throttle_s)
            elif type(out) is Done and not self.done.done():
                self._write_report()
                self.done.set_result(out.error)
        if started:
            self.guard.check_all()  # at every episode

    def _record(self, ns: int, event: Event) -> None:
        """The run's record (``events_file``), written before the event is sent."""
        if self._events is None:
            return
        try:
            self._events.write(event_line(event, ns, time.monotonic()))
        except OSError as exc:
            self.get_logger().error(f"cannot write {self.settings.events_file}: "
                                    f"{describe_os_error(exc)}; the run's record stops here")
            self._events = None

    def destroy_node(self) -> None:
        if self._events is not None:
            self._events.close()
            self._events = None
        super().destroy_node()

    def _log(self, level: str, text: str, throttle_s: float) -> None:
        logger = self.get_logger()
        if level == "error":
            logger.error(text)
        elif level == "warning":
            if throttle_s:
                logger.warning(text, throttle_duration_sec=throttle_s)
            else:
                logger.warning(text)
        else:
            logger.info(text)


def main(argv: Sequence[str] | None = None, *, hard_exit: bool = False) -> int:
    parser = argparse.ArgumentParser(
        prog="world_node",
        description="The arena, rewards and sim time. ROS parameters after --ros-args "
        "(-p scenario:=paper-a, --params-file FILE); see docs/ros.md.",
    )
    return node_main(parser, argv, lambda _args: (WorldNode, "world"), hard_exit=hard_exit)


def script() -> None:
    """The console script: a process of its own, ended without DDS teardown."""
    sys.exit(main(hard_exit=True))


if __name__ == "__main__":
    script()
