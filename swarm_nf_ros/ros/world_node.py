"""``world_node``: the arena, the rewards and sim time, as one rclpy node named ``world``.

Lockstep protocol (``mode: lockstep``): the world starts only when every agent is matched on
every topic; then, for each step t, it publishes each travelling agent's reward (with a
:class:`Status`) and all poses, stamped with sim time t * step_period, and waits for every
travelling agent's action stamped t. An action missing after ``action_timeout`` counts as
"stay"; after ``max_missed`` in a row the agent is declared lost and the run is aborted with a
report. In ``mode: realtime`` the world steps at ``rate_hz`` with each agent's latest action.

When a recorder records the run (``recorder: true``), the lockstep world also holds a step while
it would run more than ``recorder_window`` steps ahead of the last /clock the recorder reports
written on ``/recorder/progress``: a recorder starved of CPU then slows the run instead of
falling further behind than the writers' history and losing messages. A recorder that reports
nothing for ``recorder_timeout`` seconds while the world holds is no longer waited for.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TwistStamped, Vector3Stamped
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.params import WorldSettings, read_world_settings
from swarm_nf_ros.ros.topics import (
    CLOCK,
    EPISODE,
    EVENT_QOS,
    POSES,
    PROGRESS_QOS,
    RECORDER_PROGRESS,
    STEP_QOS,
    Status,
    action_topic,
    agent_name,
    agent_namespace,
    reward_topic,
)
from swarm_nf_ros.world import Action, make_world

__all__ = ["EpisodeRecord", "WorldNode", "main"]

_TICK_S = 0.01


class EpisodeRecord(dict[str, Any]):
    """What the world reports of one episode: episode, steps, capped, arrivals, timeouts."""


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
        s = self.settings
        sc = s.scenario
        self.env = make_world(sc.world, sc.rewards, sc.learner.gamma)
        self._continuous = sc.world.space == "continuous"
        self.env.reset(seed=np.random.SeedSequence(sc.experiment.seed, spawn_key=(0,)))
        self.names = list(self.env.possible_agents)
        self.n_agents = len(self.names)
        self.episodes = sc.experiment.episodes
        self.records: list[EpisodeRecord] = []
        self.done: Future = Future()
        """Completes at the end of the run; its result is None, or the error that stopped it."""
        self.error: str | None = None

        self._clock_pub = self.create_publisher(Clock, CLOCK, STEP_QOS)
        self._poses_pub = self.create_publisher(PoseArray, POSES, STEP_QOS)
        self._event_pub = self.create_publisher(DiagnosticArray, EPISODE, EVENT_QOS)
        self._reward_pubs = [
            self.create_publisher(Vector3Stamped, reward_topic(i), STEP_QOS)
            for i in range(self.n_agents)
        ]
        for i in range(self.n_agents):
            self.create_subscription(
                TwistStamped, action_topic(i), partial(self._on_action, i), STEP_QOS
            )

        self._phase = "waiting"
        self._created = time.monotonic()
        self._t = 0
        """Global step counter: sim time is t * step_period and never goes back."""
        self._episode = 0
        self._actions: dict[str, Action] = {}
        self._waiting: set[str] = set()
        self._sent_at = 0.0
        self._missed = [0] * self.n_agents
        self._timeouts = 0
        self._arrivals: list[int | None] = []
        self._latest: dict[str, Action] = {}
        self._gated = s.recorder and s.recorder_window > 0 and s.mode == "lockstep"
        """Whether steps wait for the recorder (see the module docstring)."""
        self._recorded_t = -1
        """The last step the recorder reports written (its /clock)."""
        self._recorded_at = time.monotonic()
        self._held_since: float | None = None
        self.holds = 0
        """Steps the world held for the recorder."""
        if self._gated:
            self.create_subscription(Clock, RECORDER_PROGRESS, self._on_progress, PROGRESS_QOS)
        self.create_timer(_TICK_S, self._tick)
        if s.mode == "realtime":
            self.create_timer(1.0 / s.rate_hz, self._realtime_step)
        self.get_logger().info(
            f"{sc.name}: {self.n_agents} agent(s), {self.episodes} episodes, seed "
            f"{sc.experiment.seed}, {s.mode}; waiting for {', '.join(self.names)}"
        )

    # --- start ------------------------------------------------------------------------------

    def missing_agents(self) -> list[str]:
        """Agents not yet matched on every one of their topics."""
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
        if self.settings.recorder and (
            ("/", "recorder") not in on_poses or not self._publishers_matched()
        ):
            missing.append("recorder")
        return missing

    def _publishers_matched(self) -> bool:
        """Each of the world's publishers has matched every reader the graph shows for its
        topic (the recorder among them), so nothing of step 0 depends on a history replay."""
        pubs = [(self._clock_pub, CLOCK), (self._poses_pub, POSES), (self._event_pub, EPISODE)]
        pubs += [(pub, reward_topic(i)) for i, pub in enumerate(self._reward_pubs)]
        return all(pub.get_subscription_count() >= self.count_subscribers(t) for pub, t in pubs)

    def agents_present(self) -> bool:
        """Any agent still has its action publisher in the graph."""
        return any(self.count_publishers(action_topic(i)) for i in range(self.n_agents))

    def ready_to_exit(self) -> bool:
        """After the run: once every reader has acknowledged the last episode event."""
        return bool(self._event_pub.wait_for_all_acked(Duration(nanoseconds=20_000_000)))

    def on_shutdown(self) -> None:
        """Ctrl-C or SIGTERM: nothing to save; the episode events already went out."""

    def _tick(self) -> None:
        if self._phase == "waiting":
            missing = self.missing_agents()
            if not missing:
                self._phase = "running"
                self._start_episode()
            elif time.monotonic() - self._created > self.settings.start_timeout:
                self._abort(
                    f"start timeout after {self.settings.start_timeout:g} s: "
                    f"not matched on every topic: {', '.join(missing)}"
                )
        elif self._phase == "running" and self.settings.mode == "lockstep":
            if self._waiting and time.monotonic() - self._sent_at > self.settings.action_timeout:
                self._time_out()
            elif self._held_since is not None:
                quiet = time.monotonic() - max(self._held_since, self._recorded_at)
                if quiet > self.settings.recorder_timeout:
                    self.get_logger().warning(
                        f"the recorder reported nothing for {quiet:.1f} s: stepping on without "
                        "waiting for it (it may lose messages)"
                    )
                    self._gated = False
                    self._release()

    # --- stepping ---------------------------------------------------------------------------

    def _ns(self) -> int:
        return self._t * self.settings.step_period_ns

    def _start_episode(self) -> None:
        if self._episode:
            self._t += 1
        self._episode += 1
        obs, _ = self.env.reset()
        self._timeouts = 0
        self._arrivals = [None] * self.n_agents
        ns = self._ns()
        self._event("start", {"episode": self._episode, "step": 0})
        for i, pub in enumerate(self._reward_pubs):
            pub.publish(convert.reward_msg(ns, 0.0, Status.START, self._episode))
        self._publish_state(ns)
        self._await_actions()

    def _await_actions(self) -> None:
        self._actions = {}
        self._waiting = set(self.env.agents)
        self._sent_at = time.monotonic()

    def _on_action(self, index: int, msg: TwistStamped) -> None:
        name = self.names[index]
        try:
            ns, action = convert.action_from_msg(msg, self._continuous)
        except ValueError as exc:
            self.get_logger().warning(f"{name}: ignored action: {exc}", throttle_duration_sec=5.0)
            return
        if self._phase != "running":
            return
        if self.settings.mode == "realtime":
            self._latest[name] = action
            return
        if ns != self._ns() or name not in self._waiting:
            return  # late (already counted as stay) or duplicate
        self._actions[name] = action
        self._missed[index] = 0
        self._waiting.discard(name)
        if not self._waiting:
            self._advance()

    def _time_out(self) -> None:
        for name in sorted(self._waiting):
            i = self.names.index(name)
            self._actions[name] = None
            self._missed[i] += 1
            self._timeouts += 1
            self.get_logger().warning(
                f"{name}: no action within {self.settings.action_timeout:g} s, counted as stay",
                throttle_duration_sec=10.0,
            )
            if self._missed[i] >= self.settings.max_missed:
                self._abort(
                    f"{name} lost: no action for {self._missed[i]} steps in a row "
                    f"(episode {self._episode}, step {self.env.step_count})"
                )
                return
        self._waiting.clear()
        self._advance()

    def _ahead_of_recorder(self) -> bool:
        """The next step would be more than ``recorder_window`` steps past the recorder's."""
        return self._gated and self._t + 1 - self._recorded_t > self.settings.recorder_window

    def _advance(self) -> None:
        """Step, unless that would run too far ahead of the recorder: then hold until it
        reports progress (:meth:`_on_progress`)."""
        if self._ahead_of_recorder():
            self._held_since = time.monotonic()
            self.holds += 1
            return
        self._step()

    def _on_progress(self, msg: Clock) -> None:
        self._recorded_t = convert.stamp_ns(msg.clock) // self.settings.step_period_ns
        self._recorded_at = time.monotonic()
        if self._held_since is not None and self._phase == "running" and (
            not self._ahead_of_recorder()
        ):
            self._release()

    def _release(self) -> None:
        """Take the step that was held for the recorder."""
        self._held_since = None
        self._step()

    def _realtime_step(self) -> None:
        if self._phase == "running":
            self._actions = {a: self._latest.get(a) for a in self.env.agents}
            self._step()

    def _step(self) -> None:
        env = self.env
        _obs, rewards, terms, truncs, _ = env.step(self._actions)
        self._t += 1
        ns = self._ns()
        arrived = []
        for name, r in rewards.items():
            i = self.names.index(name)
            status = (
                Status.ARRIVED if terms[name]
                else Status.TRUNCATED if truncs[name]
                else Status.TRAVELLING
            )
            self._reward_pubs[i].publish(convert.reward_msg(ns, r, status, self._episode))
            if terms[name]:
                arrived.append(i)
        self._publish_state(ns)
        for i in arrived:
            self._arrivals[i] = env.step_count
            self._event("arrival", {"episode": self._episode, "agent": i, "step": env.step_count})
        if env.agents:
            self._await_actions()
        else:
            self._end_episode()

    def _publish_state(self, ns: int) -> None:
        positions = [self.env.positions[a] for a in self.names]
        self._poses_pub.publish(convert.poses_msg(ns, positions))
        self._clock_pub.publish(convert.clock_msg(ns))  # last: no agent waits for /clock

    def _end_episode(self) -> None:
        record = EpisodeRecord(
            episode=self._episode,
            steps=self.env.step_count,
            capped=any(a is None for a in self._arrivals),
            arrivals=list(self._arrivals),
            timeouts=self._timeouts,
        )
        self.records.append(record)
        self._event("end", {**record, "arrivals": ",".join(
            "" if a is None else str(a) for a in self._arrivals)})
        if self._episode >= self.episodes:
            self._finish()
        else:
            self._start_episode()

    # --- the end ----------------------------------------------------------------------------

    def _event(self, kind: str, values: dict[str, Any]) -> None:
        self._event_pub.publish(convert.event_msg(self._ns(), kind, values))

    def _finish(self) -> None:
        self._phase = "done"
        self._event("finished", {"episodes": self._episode, "steps": self._t})
        held = f" (held {self.holds} times for the recorder)" if self.holds else ""
        self.get_logger().info(f"finished {self._episode} episodes, {self._t} steps{held}")
        if not self.done.done():
            self.done.set_result(None)

    def _abort(self, error: str) -> None:
        self._phase = "done"
        self.error = error
        self.get_logger().error(error)
        self._event("aborted", {"error": error, "episode": self._episode})
        if not self.done.done():
            self.done.set_result(error)


def main(argv: Sequence[str] | None = None, *, hard_exit: bool = False) -> int:
    from swarm_nf_ros.ros.runtime import node_main

    parser = argparse.ArgumentParser(
        prog="world_node",
        description="The arena, rewards and sim time. ROS parameters after --ros-args "
        "(-p scenario:=paper-a, --params-file FILE); see the README.",
    )
    return node_main(parser, argv, lambda _args: (WorldNode, "world"), hard_exit=hard_exit)


def script() -> None:
    """The console script: a process of its own, ended without DDS teardown."""
    sys.exit(main(hard_exit=True))


if __name__ == "__main__":
    script()
