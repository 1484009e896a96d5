"""``recorder``: every topic of a run, as DDS delivered it, into a rosbag2-layout MCAP bag.

Subscriptions are serialized (``raw=True``): the CDR bytes are written untouched, never decoded
and re-encoded. The bag is finalised once the world has announced the end and the last messages
are in (or on SIGINT/SIGTERM).

The recording subscriptions ("taps") are not handed to the executor: a timer takes whatever
they hold every :data:`DRAIN_PERIOD_S` and writes it in order of reception, each message stamped
with the time DDS received it. Dispatching every message as a callback of its own cost the
lockstep rate about a third in one process (8 extra callbacks per step with 2 agents); a batch
costs a few microseconds per message. Signals do not interrupt a batch: the node scripts stop
on a flag, between callbacks (swarm_nf_ros.ros.runtime).

After each batch holding /clock messages the recorder publishes the last of them on
``/recorder/progress`` (not recorded), and a lockstep world holds its steps while it would run
more than ``recorder_window`` steps ahead of it (swarm_nf_ros.ros.world_node).

DDS keeps what the recorder has received but not yet taken (up to :data:`RECORD_DEPTH` messages
per topic); messages it reports lost (a recorder that fell further behind than the writers'
history) are counted, logged and written into the bag's metadata (``swarm_nf.lost_messages``).

With ``background: true`` (what ``swarm-nf run`` sets for the recorder's own process, unless
``--foreground-recorder``) the recorder moves every thread of its process, DDS's receive threads
included, into Linux's SCHED_IDLE class once it has matched every topic: it then runs only on a
core the lockstep nodes leave idle, which on two otherwise idle cores cut what recording costs
with two to eight agent processes from 15-26% of the lockstep rate to 3-5%
(benchmarks/bench_ros.py). It is set after start-up, not before: an idle-class recorder on a
busy machine took more than the world's 30 s start timeout to subscribe. Such a recorder keeps
up only because the world waits for it (the progress topic above): without that, one other busy
process on two cores made it fall further behind than the writers' history within a second and
lose messages. Where other work keeps every core busy, a background recorder slows the run
instead (two busy loops on two cores: 11 times slower than at normal priority), which is why
``swarm-nf run`` asks for it only on a CPU that is mostly idle (swarm_nf_ros.ros.launch).
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import sys
import time
from collections.abc import Iterator, Sequence
from functools import partial
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TwistStamped, Vector3Stamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.subscription import Subscription
from rclpy.task import Future
from rcl_interfaces.msg import ParameterDescriptor
from rosgraph_msgs.msg import Clock

from swarm_nf_ros.bag.writer import BagWriter, QosSpec
from swarm_nf_ros.bag.writer_process import BagWriterProcess
from swarm_nf_ros.config import to_mapping
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.params import _SCENARIO_PARAMS, _declare, _scenario
from swarm_nf_ros.ros.topics import (
    CLOCK,
    EPISODE,
    EVENT_QOS,
    POSES,
    PROGRESS_QOS,
    RECORDER_PROGRESS,
    STEP_QOS,
    action_topic,
    diagnostics_topic,
    reward_topic,
)

__all__ = ["RecorderNode", "default_bag_name", "main", "system_topics"]

_GRACE_S = 0.5
RECORD_DEPTH = 5000
DRAIN_PERIOD_S = 0.01


def _into_background() -> str:
    """Move every thread of this process into SCHED_IDLE (threads started later inherit it).

    Returns what was done, for the log."""
    idle = getattr(os, "SCHED_IDLE", None)
    if idle is None or not os.path.isdir("/proc/self/task"):
        return "background recording needs Linux's SCHED_IDLE; recording at normal priority"
    moved = 0
    for tid in os.listdir("/proc/self/task"):
        try:
            os.sched_setscheduler(int(tid), idle, os.sched_param(0))
            moved += 1
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
        except OSError as exc:
            return f"could not record in the background ({exc}); recording at normal priority"
    return f"recording in the background (SCHED_IDLE, {moved} threads)"


def _type_name(cls: type) -> str:
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def _record_qos(qos: QoSProfile) -> QoSProfile:
    """The offered QoS, with room for the messages a recorder that fell behind has not taken."""
    return QoSProfile(
        history=qos.history, depth=max(qos.depth, RECORD_DEPTH),
        reliability=qos.reliability, durability=qos.durability,
    )


def _spec(qos: QoSProfile) -> QosSpec:
    durable = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    return QosSpec(
        depth=qos.depth,
        reliability="reliable",
        durability="transient_local" if durable else "volatile",
    )


def system_topics(n_agents: int) -> list[tuple[str, type, QoSProfile]]:
    """Every topic of a run with N agents: (name, message class, QoS)."""
    topics: list[tuple[str, type, QoSProfile]] = [
        (CLOCK, Clock, STEP_QOS),
        (POSES, PoseArray, STEP_QOS),
        (EPISODE, DiagnosticArray, EVENT_QOS),
    ]
    for i in range(n_agents):
        topics += [
            (reward_topic(i), Vector3Stamped, STEP_QOS),
            (action_topic(i), TwistStamped, STEP_QOS),
            (diagnostics_topic(i), DiagnosticArray, STEP_QOS),
        ]
    return topics


def _clock_of(cdr: bytes) -> Clock:
    """The rosgraph_msgs/Clock in ``cdr`` (after the 4-byte encapsulation header: int32 sec,
    uint32 nanosec, in the byte order the header's second byte names)."""
    sec, nanosec = struct.unpack_from("<iI" if cdr[1] == 1 else ">iI", cdr, 4)
    return Clock(clock=Time(sec=sec, nanosec=nanosec))


def _drained(_msg: bytes) -> None:
    raise AssertionError("a recorder tap was dispatched by an executor")


def default_bag_name(scenario: str) -> str:
    return f"{scenario}-{time.strftime('%Y%m%d-%H%M%S')}"


class RecorderNode(Node):
    """Records the run's topics; ``done`` completes once the bag is closed."""

    def __init__(
        self,
        *,
        context: Any = None,
        parameter_overrides: Sequence[Parameter] | None = None,
    ) -> None:
        super().__init__("recorder", context=context,
                         parameter_overrides=list(parameter_overrides or []))
        values = _declare(self, _SCENARIO_PARAMS)
        scenario = _scenario(values)
        root = self.declare_parameter(
            "bag_root", "msg_bags", ParameterDescriptor(description="folder of the bags")
        ).value
        name = self.declare_parameter(
            "bag_name", "", ParameterDescriptor(description="bag name; default <scenario>-<time>")
        ).value or default_bag_name(scenario.name)
        self._background = bool(self.declare_parameter(
            "background", False, ParameterDescriptor(
                description="once every topic is matched, run this process's threads in "
                "SCHED_IDLE (only for a recorder in a process of its own)")
        ).value)
        in_child = bool(self.declare_parameter(
            "writer_process", False, ParameterDescriptor(
                description="write the bag from a child process (for a recorder that shares "
                "an executor with the lockstep nodes)")
        ).value)
        n = scenario.world.n_agents
        self.writer: BagWriter | BagWriterProcess = (BagWriterProcess if in_child else BagWriter)(
            root, name,
            custom_data={
                "swarm_nf.scenario": scenario.name,
                "swarm_nf.agents": str(n),
                "swarm_nf.episodes": str(scenario.experiment.episodes),
                "swarm_nf.seed": str(scenario.experiment.seed),
                "swarm_nf.min_dis": repr(scenario.rewards.min_dis),
                "swarm_nf.max_dis": repr(scenario.rewards.max_dis),
                "swarm_nf.world": json.dumps(to_mapping(scenario.world)),
            },
        )
        self.lost: dict[str, int] = {}
        """Messages DDS reported lost to the recorder, per topic (also in the bag's metadata)."""
        self._taps: list[tuple[str, Subscription]] = []
        self._tap_set: set[Subscription] = set()
        self._deferred: tuple[type, str, QoSProfile] | None = None
        self._optional = {diagnostics_topic(i) for i in range(n)}
        for topic, cls, qos in system_topics(n):
            self.writer.add_topic(topic, _type_name(cls), _spec(qos))
            if topic == POSES:
                self._deferred = (cls, topic, qos)
            else:
                self._tap(cls, topic, qos)
        self.create_subscription(DiagnosticArray, EPISODE, self._on_event, EVENT_QOS)
        self._progress = self.create_publisher(Clock, RECORDER_PROGRESS, PROGRESS_QOS)
        self.done: Future = Future()
        self.error: str | None = None
        self._ended_at: float | None = None
        self._last_message_at = time.monotonic()
        self._join_timer = self.create_timer(0.01, self._join_poses)
        self.create_timer(DRAIN_PERIOD_S, self._drain)
        self.create_timer(0.05, self._check_end)
        self.get_logger().info(f"recording {len(system_topics(n))} topics to {self.writer.folder}")

    def _tap(self, cls: type, topic: str, qos: QoSProfile) -> None:
        tap = self.create_subscription(
            cls, topic, _drained, _record_qos(qos), raw=True,
            event_callbacks=SubscriptionEventCallbacks(message_lost=partial(self._on_lost, topic)),
        )
        self._taps.append((topic, tap))
        self._tap_set.add(tap)

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """What executors dispatch: not the taps, which :meth:`_drain` empties."""
        for sub in super().subscriptions:
            if sub not in self._tap_set:
                yield sub

    def _drain(self) -> None:
        """Take every message the taps hold; write them in order of reception."""
        if self.done.done():
            return
        batch: list[tuple[int, int, str, bytes]] = []
        for topic, tap in self._taps:
            with tap.handle:
                while (got := tap.handle.take_message(tap.msg_type, True)) is not None:
                    data, info = got
                    batch.append((info["received_timestamp"], len(batch), topic, data))
        if not batch:
            return
        batch.sort()
        clock = None
        for received, _, topic, data in batch:
            self.writer.write(topic, data, received)
            if topic == CLOCK:
                clock = data
        self.writer.flush()
        self._last_message_at = time.monotonic()
        if clock is not None:
            self._progress.publish(_clock_of(clock))

    def _on_lost(self, topic: str, status: Any) -> None:
        """DDS reports messages this reader never got (its writer no longer held them)."""
        self.lost[topic] = status.total_count
        self.get_logger().warning(
            f"lost {sum(self.lost.values())} message(s) so far ({topic}: {status.total_count}): "
            "the recorder fell behind", throttle_duration_sec=1.0,
        )

    def _join_poses(self) -> None:
        """Subscribe to the poses once this recorder has matched every other topic's publisher.

        A world that records waits for the recorder (and for each agent) on the poses topic
        before its first step; joining it last makes that wait cover the agents' topics too,
        which the recorder may otherwise match only after the run has started, when their
        writers' short history no longer holds step 0. (The agents wait likewise until their
        writers have matched the recorder.) So the bag starts at step 0 on every topic.
        The agents' diagnostics are not waited for: an agent may publish none
        (``diagnostics: false``), and one that does waits for the recorder itself.
        """
        if self._deferred is None or any(
            t.get_publisher_count() < 1 for topic, t in self._taps if topic not in self._optional
        ):
            return
        self._tap(*self._deferred)
        self._deferred = None
        self._join_timer.cancel()
        if self._background:
            self.get_logger().info(_into_background())

    def _on_event(self, msg: DiagnosticArray) -> None:
        if convert.event_from_msg(msg)[1] in ("finished", "aborted") and self._ended_at is None:
            self._ended_at = time.monotonic()

    def _check_end(self) -> None:
        # Once nothing has come for a moment after the last event: the messages of the last
        # steps may still be on their way, or waiting for a recorder that fell behind.
        if self._ended_at is None:
            return
        if time.monotonic() - max(self._ended_at, self._last_message_at) > _GRACE_S:
            self.on_shutdown()

    def ready_to_exit(self) -> bool:
        return True

    def on_shutdown(self) -> None:
        """Finalise the bag (also on Ctrl-C and SIGTERM)."""
        if not self.done.done():
            self._drain()
            if self.lost:
                self.writer.set_custom("swarm_nf.lost_messages", json.dumps(self.lost))
                self.error = (f"{sum(self.lost.values())} message(s) lost "
                              f"({', '.join(f'{t}: {n}' for t, n in self.lost.items())}); "
                              "the bag holds the rest")
            self.writer.close()
            self.get_logger().info(f"closed {self.writer.folder}")
            self.done.set_result(None)


def main(argv: Sequence[str] | None = None, *, hard_exit: bool = False) -> int:
    from swarm_nf_ros.ros.runtime import node_main

    parser = argparse.ArgumentParser(
        prog="recorder",
        description="Record every topic of a run into msg_bags/<name>/ (rosbag2 layout, MCAP). "
        "ROS parameters after --ros-args: scenario/config/overrides (for the agent count), "
        "bag_root, bag_name.",
    )
    return node_main(parser, argv, lambda _args: (RecorderNode, "recorder"), hard_exit=hard_exit)


def script() -> None:
    sys.exit(main(hard_exit=True))


if __name__ == "__main__":
    script()
