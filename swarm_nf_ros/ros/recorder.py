"""``recorder``: every topic of a run, as DDS delivered it, into a rosbag2-layout MCAP bag.

Subscriptions are serialized (``raw=True``): the CDR bytes are written untouched, never decoded
and re-encoded. The bag is finalised once the world has announced the end and the last messages
are in, for at most :data:`_END_LIMIT_S` (or on SIGINT/SIGTERM). An end event is the world's
only while the graph shows the world alone on /swarm/episode, or once the world's own record
(``world_events_file``) holds it; every topic's publishers are checked again before closing.

The recording subscriptions ("taps") are not handed to the executor: a timer takes whatever
they hold every :data:`DRAIN_PERIOD_S` and writes it in order of reception, each message stamped
with the time DDS received it. A batch costs a few microseconds per message, far less than an
executor callback per message, and in one process the recorder shares its executor with the
lockstep nodes. Signals do not interrupt a batch: the node scripts stop on a flag, between
callbacks (swarm_nf_ros.ros.runtime).

After each batch the recorder publishes on ``/recorder/progress`` (not recorded) the stamp up
to which it has written every topic (each topic's reader can lag the others'): the /clock, the
poses, each travelling agent's actions, rewards and diagnostics (the diagnostics with their
period in mind), and, told the world's ``marker_every``, the arena's markers and the frames on
/swarm/markers and the episode events, which the rewards' statuses foretell
(:class:`swarm_nf_ros.ros.recorder_progress.RecorderProgress`, whose docstring says which
topics count when, and why that never waits on a topic gone silent). A lockstep world holds
what would overrun a writer's history past it (swarm_nf_ros.ros.lockstep). The progress takes
the events from the bag's own tap, in the batch; the subscription to them serves the end of
the run and the world's silences.

DDS keeps what the recorder has received but not yet taken (up to :data:`RECORD_DEPTH` messages
per topic). Messages it never got (a recorder that fell further behind than the writers'
history) are counted from the writers' sequence numbers
(swarm_nf_ros.ros.recorder_loss, which says why not from DDS's own event), logged, and written
into the bag's metadata (``swarm_nf.lost_messages``); the recorder then exits 1 naming them.

With ``background: true`` (what ``swarm-nf run`` sets for the recorder's own process, unless
``--foreground-recorder``) the recorder moves every thread of its process, DDS's receive threads
included, into Linux's SCHED_IDLE class once it has matched every topic, and back to normal
priority whenever it lags (swarm_nf_ros.ros.recorder_priority): in the background it runs only
on a core the lockstep nodes leave idle, which costs them little; when other work takes every
core it is not starved. It is set after start-up, not before, so that an idle-class recorder on
a busy machine cannot hold up the start. Where the kernel does not let a process leave
SCHED_IDLE (an ordinary user), it records at normal priority. ``benchmarks/bench_ros.py``
measures what recording costs.
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import sys
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TwistStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from swarm_nf_ros.bag.description import FOREIGN_LOST_MESSAGES, LOST_MESSAGES, RunDescription
from swarm_nf_ros.bag.writer import BagSink, BagWriter, QosSpec
from swarm_nf_ros.bag.writer_process import BagWriterProcess
from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import (
    AgentMissing,
    Event,
    EventError,
    EventFileReader,
    RunAborted,
    RunFinished,
    encode_event,
)
from swarm_nf_ros.ros.names import CRASH_FLAG, Status
from swarm_nf_ros.ros.guard import PublisherGuard
from swarm_nf_ros.ros.params import RecorderSettings, read_recorder_settings
from swarm_nf_ros.ros.recorder_loss import LostMessages
from swarm_nf_ros.ros.recorder_priority import PriorityWatch
from swarm_nf_ros.ros.recorder_progress import RecorderProgress
from swarm_nf_ros.ros.policy import FOREIGN_PUBLISHERS_KEY, WORLD, Foreign, PublisherPolicy
from swarm_nf_ros.errors import SwarmNfError, describe_os_error
from swarm_nf_ros.ros.runtime import node_main
from swarm_nf_ros.ros.topics import (
    CLOCK,
    EPISODE,
    EVENT_QOS,
    MARKERS,
    POSES,
    PROGRESS_QOS,
    RECORDER_PROGRESS,
    STEP_QOS,
    action_topic,
    diagnostics_topic,
    reward_topic,
)
from swarm_nf_ros.ros.watchdog import WorldWatchdog

__all__ = ["RecorderNode", "default_bag_name", "main", "system_topics"]

_GRACE_S = 0.5
_END_LIMIT_S = 5.0
"""After the run's end, the longest the recorder waits for its last messages: a node that goes
on publishing after the end does not keep the bag open."""
ARENA_NAMESPACE = b"arena"
"""The namespace of the arena's markers (swarm_nf_ros.ros.scene), told apart from the frames."""
RECORD_DEPTH = 5000
DRAIN_PERIOD_S = 0.01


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
        (MARKERS, MarkerArray, STEP_QOS),
    ]
    for i in range(n_agents):
        topics += [
            (reward_topic(i), Vector3Stamped, STEP_QOS),
            (action_topic(i), TwistStamped, STEP_QOS),
            (diagnostics_topic(i), DiagnosticArray, STEP_QOS),
        ]
    return topics


def _reward_from_cdr(cdr: bytes) -> tuple[int, Status, int] | None:
    """(stamp ns, status, episode) of a serialized reward (geometry_msgs/Vector3Stamped: the
    header, then x, y, z 8-aligned; swarm_nf_ros.ros.convert.reward_msg), or None."""
    try:
        order = "<" if cdr[1] == 1 else ">"
        sec, nanosec, length = struct.unpack_from(order + "iII", cdr, 4)
        at = 16 + length
        at += -(at - 4) % 8
        _x, y, z = struct.unpack_from(order + "ddd", cdr, at)
        return sec * 1_000_000_000 + nanosec, Status(int(y) & ~CRASH_FLAG), int(z)
    except (IndexError, struct.error, ValueError, OverflowError):
        return None


def _marker_from_cdr(cdr: bytes) -> tuple[int, bool] | None:
    """(stamp ns of its first marker, whether it is the arena's) of a serialized
    visualization_msgs/MarkerArray, or None (empty, or not one)."""
    try:
        order = "<" if cdr[1] == 1 else ">"
        count, sec, nanosec, length = struct.unpack_from(order + "IiII", cdr, 4)
        at = 20 + length
        at += -(at - 4) % 4
        (ns_length,) = struct.unpack_from(order + "I", cdr, at)
        namespace = cdr[at + 4:at + 3 + ns_length]
    except (IndexError, struct.error):
        return None
    if not count:
        return None
    return sec * 1_000_000_000 + nanosec, namespace == ARENA_NAMESPACE


def _event_key(ns: int, event: Event) -> str:
    """An episode event and its stamp, compared as the wire carries them."""
    kind, values = encode_event(event)
    return json.dumps([ns, kind.value, values], sort_keys=True)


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
        self.settings: RecorderSettings = read_recorder_settings(self)
        s = self.settings
        n = s.scenario.world.n_agents
        name = s.bag_name or default_bag_name(s.scenario.name)
        custom = RunDescription.of_scenario(s.scenario).custom_data()
        self.writer: BagSink = (
            BagWriterProcess(s.bag_root, name, custom, s.bag_compression) if s.writer_process
            else BagWriter(s.bag_root, name, custom, s.bag_compression)
        )
        self.losses = LostMessages()
        """Messages the recorder never got, per topic (also in the bag's metadata)."""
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
        self._end_heard = False
        """An end event came while other nodes than the world published on /swarm/episode."""
        self._record = (EventFileReader(Path(s.world_events_file)) if s.world_events_file
                        else None)
        self._record_ended = False
        self._events_written: Counter[str] = Counter()
        """The episode events in the bag, by :func:`_event_key`."""
        self._last_message_at = self._drained_at = time.monotonic()
        self._lag_s = 0.0
        """How old the oldest message of the last batch was when it was taken."""
        self._watch: PriorityWatch | None = None
        self.progress = RecorderProgress(n, s.step_period_ns, s.diagnostics_every,
                                         s.marker_every)
        """What ``/recorder/progress`` reports (swarm_nf_ros.ros.recorder_progress)."""
        self._reward_index = {reward_topic(i): i for i in range(n)}
        # The recorder keeps every message (DDS does not say who sent one) but names every
        # publisher the policy does not allow, in the log and in the bag's metadata.
        policy = PublisherPolicy(n)
        self.guard = PublisherGuard(self, policy, [t for t, _, _ in system_topics(n)],
                                    allow=True, on_foreign=self._on_foreign)
        self._watchdog = WorldWatchdog(s.world_timeout, self._last_message_at)
        if s.world_timeout:
            self.create_timer(min(0.25, s.world_timeout / 4), self._watch_world)
        self._join_timer = self.create_timer(0.01, self._join_poses)
        self.create_timer(DRAIN_PERIOD_S, self._drain)
        self.create_timer(0.05, self._check_end)
        self.get_logger().info(f"recording {len(system_topics(n))} topics to {self.writer.folder}")

    def _tap(self, cls: type, topic: str, qos: QoSProfile) -> None:
        # No message_lost event: losses are counted from the sequence numbers
        # (swarm_nf_ros.ros.recorder_loss says why).
        tap = self.create_subscription(cls, topic, _drained, _record_qos(qos), raw=True)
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
        self._drained_at = time.monotonic()
        if self._watch is not None:
            self._log_notices(self._watch)
        batch: list[tuple[int, int, str, bytes]] = []
        losses, lost, oldest = self.losses, 0, None
        for topic, tap in self._taps:
            first = True
            with tap.handle:
                while (got := tap.handle.take_message(tap.msg_type, True)) is not None:
                    data, info = got
                    batch.append((info["received_timestamp"], len(batch), topic, data))
                    lost += losses.taken(topic, info["publication_sequence_number"])
                    if first:  # a tap's first message is its oldest
                        sent = info["source_timestamp"]
                        oldest = sent if oldest is None else min(oldest, sent)
                        first = False
        self._lag_s = 0.0 if oldest is None else max(0.0, (time.time_ns() - oldest) / 1e9)
        if lost:
            self._report_lost()
        if not batch:
            return
        batch.sort()
        progress = self.progress
        newest: dict[str, bytes] = {}  # per counted per-step topic, the batch's last message
        markers: list[bytes] = []
        rewards: list[tuple[int, bytes]] = []
        events: list[bytes] = []
        sparse = {MARKERS: markers, EPISODE: events} if progress.counted(MARKERS) else {}
        try:
            for received, _, topic, data in batch:
                self.writer.write(topic, data, received)
                if topic == EPISODE:
                    events.append(data)
                elif topic in sparse:
                    sparse[topic].append(data)
                elif progress.counted(topic):
                    newest[topic] = data
                    if sparse and (i := self._reward_index.get(topic)) is not None:
                        rewards.append((i, data))
            self.writer.flush()
        except (OSError, SwarmNfError) as exc:
            self._fail(exc)
            return
        self._last_message_at = time.monotonic()
        if CLOCK in newest:  # /clock: only the world sends it
            self._watchdog.heard(self._last_message_at)
        for topic, data in newest.items():
            # The header stamps of the poses, rewards, actions and diagnostics sit where
            # /clock's does.
            try:
                progress.written(topic, convert.clock_ns_from_cdr(data))
            except (IndexError, struct.error):
                continue  # too short to be a message of this run (it is in the bag anyway)
        for data in markers:
            if (marker := _marker_from_cdr(data)) is not None:
                progress.marker(*marker)
        for i, data in rewards:
            reward = _reward_from_cdr(data)
            if reward is not None and reward[1] is not Status.TRAVELLING:
                progress.reward(i, *reward)
        for data in events:
            if (event := self._event_from_cdr(data)) is not None:
                self._events_written[_event_key(*event)] += 1
                if sparse:
                    progress.event(*event)
        self._report()

    def _report(self) -> None:
        """Publish the progress if it has moved on (after a batch, or an event)."""
        ns = self.progress.advance()
        if ns is not None:
            self._progress.publish(convert.clock_msg(ns))

    def _fail(self, exc: BaseException) -> None:
        """The bag cannot be written (a full disk, say): stop recording, keep what is on disk,
        and end with one line saying why and where (``swarm-nf run`` then stops the run)."""
        folder = self.writer.folder
        self.error = (f"cannot write the bag {folder}: {describe_os_error(exc)}; the partial "
                      f"bag stays there (swarm-nf bag recover {folder} OUT makes a valid one)")
        self.get_logger().error(self.error)
        self._stop_watch()
        try:
            self.writer.close()
        except (OSError, SwarmNfError):
            pass  # the disk is still full: the records written so far are what there is
        self.done.set_result(None)

    def _report_lost(self) -> None:
        """Messages the recorder never got (their writers no longer held them)."""
        counts = ", ".join(f"{t}: {n}" for t, n in self.losses.lost.items())
        self.get_logger().warning(
            f"lost {self.losses.total} message(s) so far ({counts}): the recorder fell behind",
            throttle_duration_sec=1.0,
        )

    def _world_losses(self) -> dict[str, int]:
        """The losses that may be the run's own: all of them, except on /swarm/episode with a
        foreign publisher there, where the world's own record (``world_events_file``) says
        whether any of the world's events is missing from the bag. If none is, the loss was
        the foreign publisher's: it goes into the metadata apart, and is not a failure."""
        lost = dict(self.losses.lost)
        if (EPISODE not in lost or self._record is None
                or not any(f.topic == EPISODE for f in self.guard.foreign.values())):
            return lost
        record = EventFileReader(self._record.path)
        world = Counter(_event_key(ns, event) for _, ns, event in record.read())
        if record.bad or not world or world - self._events_written:
            return lost
        foreign = lost.pop(EPISODE)
        self.writer.set_custom(FOREIGN_LOST_MESSAGES, json.dumps({EPISODE: foreign}))
        self.get_logger().warning(
            f"{foreign} message(s) lost on {EPISODE}, none of them the world's (all "
            f"{world.total()} events of its record are in the bag): a foreign publisher's")
        return lost

    def _observe(self, now: float) -> tuple[float, float]:
        """For the priority watch: seconds since the last drain, the last batch's lag."""
        return now - self._drained_at, self._lag_s

    def _log_notices(self, watch: PriorityWatch) -> None:
        while watch.notices:
            self.get_logger().info(watch.notices.popleft())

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
        if self.settings.background:
            self._watch = PriorityWatch(self._observe)
            self._watch.start()

    def _event_from_cdr(self, data: bytes) -> tuple[int, Event] | None:
        """An episode event as the bag holds it, for the progress (None: not one)."""
        try:
            msg = deserialize_message(data, DiagnosticArray)
        except Exception:  # rclpy raises several kinds for bytes that are not the message
            return None
        try:
            return convert.event_from_msg(msg)
        except EventError:
            return None  # the subscription below logs it

    def _on_event(self, msg: DiagnosticArray) -> None:
        """The end of the run and the world's silences (the progress takes the events from
        the bag, in :meth:`_drain`: what it counts must be written)."""
        self._watchdog.heard(time.monotonic())
        try:
            ns, event = convert.event_from_msg(msg)
        except EventError as exc:
            self.get_logger().warning(f"ignored episode event: {exc}", throttle_duration_sec=5.0)
            return
        if isinstance(event, AgentMissing):
            self._watchdog.quiet_for(time.monotonic(), event.wait_s)
        if isinstance(event, (RunFinished, RunAborted)) and self._ended_at is None:
            self._end_heard = True
            if self._world_ended():
                self._ended_at = time.monotonic()

    def _world_ended(self) -> bool:
        """An end event is the world's while the graph shows the world as the only publisher
        on /swarm/episode (messages carry no publisher identity), or once the world's own
        record (``world_events_file``) holds one."""
        if self.guard.publishers(EPISODE) == [WORLD]:
            return True
        if self._record is not None and not self._record_ended:
            self._record_ended = any(isinstance(e, (RunFinished, RunAborted))
                                     for _, _, e in self._record.read())
        return self._record_ended

    def _on_foreign(self, foreign: Foreign) -> None:
        self.get_logger().warning(f"recording a topic with a foreign publisher: "
                                  f"{foreign.describe()}")

    def _check_end(self) -> None:
        self.guard.poll()
        now = time.monotonic()
        if self._ended_at is None and self._end_heard and self._world_ended():
            self._ended_at = now
        # Once nothing has come for a moment after the end: the messages of the last steps may
        # still be on their way, or waiting for a recorder that fell behind. Every publisher
        # is checked (and named) before the bag closes; a name the graph has not resolved yet
        # is waited for (at most RESOLVE_S).
        if self._ended_at is None:
            return
        if (now - max(self._ended_at, self._last_message_at) > _GRACE_S
                or now - self._ended_at > _END_LIMIT_S) and self.guard.check_all(now):
            self.on_shutdown()

    def _watch_world(self) -> None:
        """A world gone silent for ``world_timeout`` ends the recording: the bag is closed
        with what it holds and the recorder exits with the reason (exit 1)."""
        watchdog = self._watchdog
        if self.done.done():
            return
        seen = not watchdog.contact and self.count_publishers(CLOCK) > 0
        silence = watchdog.expired(time.monotonic(), seen)
        if silence is None:
            return
        on_graph = self.guard.publishers(CLOCK) == [WORLD]
        self.on_shutdown()
        reason = f"{watchdog.reason(silence, on_graph)}; closed {self.writer.folder}"
        self.error = reason if self.error is None else f"{reason}; {self.error}"

    def ready_to_exit(self) -> bool:
        return True

    def _stop_watch(self) -> None:
        """Back to normal priority for good (the bag is to be finished), and the summary."""
        watch, self._watch = self._watch, None
        if watch is None:
            return
        watch.stop()
        self._log_notices(watch)
        summary = watch.summary(time.monotonic())
        if summary is not None:
            self.get_logger().info(summary)

    def on_shutdown(self) -> None:
        """Finalise the bag (also on Ctrl-C and SIGTERM)."""
        self._stop_watch()
        if not self.done.done():
            self._drain()
        if not self.done.done():
            self.guard.check_all(settle=True)  # a stop comes before the guard's next poll
            lost = self._world_losses()
            if lost:
                self.writer.set_custom(LOST_MESSAGES, json.dumps(lost))
                self.error = (f"{self.losses.total} message(s) lost "
                              f"({', '.join(f'{t}: {n}' for t, n in lost.items())}); "
                              "the bag holds the rest")
            if self.guard.foreign:
                self.writer.set_custom(FOREIGN_PUBLISHERS_KEY, json.dumps(list(self.guard.foreign)))
            try:
                self.writer.close()
            except (OSError, SwarmNfError) as exc:
                self._fail(exc)
                return
            self.get_logger().info(f"closed {self.writer.folder}")
            self.done.set_result(None)


def main(argv: Sequence[str] | None = None, *, hard_exit: bool = False) -> int:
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
