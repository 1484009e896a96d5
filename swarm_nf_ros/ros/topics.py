"""Topic names, QoS and the meaning of the numbers in the messages (the topic table in README.md).

Every per-step message carries the step's sim-time stamp; an agent pairs its pose and its reward
by stamp, never by arrival order. The names live in :mod:`swarm_nf_ros.ros.names` (no rclpy, so
the bag tools share them); this module adds the QoS profiles.
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from swarm_nf_ros.ros.names import (
    CLOCK,
    EPISODE,
    EVENT_HISTORY,
    MARKERS,
    POSES,
    RECORDER_PROGRESS,
    STEP_HISTORY,
    Status,
    action_topic,
    agent_name,
    agent_namespace,
    diagnostics_topic,
    reward_topic,
)

__all__ = [
    "ACTION_QOS",
    "CLOCK",
    "EPISODE",
    "EVENT_QOS",
    "INPUT_DEPTH",
    "input_qos",
    "MARKERS",
    "LIVELINESS_LEASE_S",
    "POSES",
    "SCENE_QOS",
    "PROGRESS_QOS",
    "RECORDER_PROGRESS",
    "STEP_QOS",
    "Status",
    "action_topic",
    "agent_name",
    "agent_namespace",
    "diagnostics_topic",
    "reward_topic",
]

STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STEP_HISTORY,
    reliability=ReliabilityPolicy.RELIABLE,
    # A reader matched a moment late still gets the samples it missed: no lost first step.
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Per-step traffic: poses, rewards, actions, diagnostics, /clock."""

LIVELINESS_LEASE_S = 2
"""An agent's action writer is alive while its process is: DDS asserts it at least this often."""

ACTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STEP_HISTORY,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S),
)
"""The agents' actions: the step profile with a liveliness lease, so that a world that respawns
agents (``respawn``) learns within the lease that an agent's process is gone. Writers offer it
always; a reader asking for no lease (the recorder, a world without ``respawn``) is
compatible with it."""

EVENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=EVENT_HISTORY,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Episode events: few, and none may be lost."""

PROGRESS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""The recorder's progress: only the latest matters."""

INPUT_DEPTH = 1000
"""The history of a node's own subscriptions (the writers keep :data:`STEP_HISTORY`). A DDS
reader's history is shared by all the writers it matches, so a burst from a foreign writer pushes
the oldest samples out before the node takes them; this deep, a burst of a few hundred messages
(the floods of tests/ros/test_guard.py) cannot push out the world's. A larger one still can: the
world then declares the agent lost and the run stops (docs/security.md)."""


def input_qos(qos: QoSProfile) -> QoSProfile:
    """``qos`` with the reader history :data:`INPUT_DEPTH` (reliability and durability kept,
    so it matches the same writers)."""
    return QoSProfile(history=qos.history, depth=max(qos.depth, INPUT_DEPTH),
                      reliability=qos.reliability, durability=qos.durability)
SCENE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""The arena's markers on /swarm/markers, sent once per episode by a writer of their own: a
viewer that joins late still gets the latest (the per-step markers go with STEP_QOS)."""
