"""Topic names, QoS and the meaning of the numbers in the messages (the README's topic table).

Every per-step message carries the step's sim-time stamp; an agent pairs its pose and its reward
by stamp, never by arrival order.
"""

from __future__ import annotations

from enum import IntEnum

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

__all__ = [
    "CLOCK",
    "EPISODE",
    "EVENT_QOS",
    "POSES",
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

CLOCK = "/clock"
POSES = "/swarm/poses"
EPISODE = "/swarm/episode"
RECORDER_PROGRESS = "/recorder/progress"

STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    # A reader matched a moment late still gets the samples it missed: no lost first step.
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Per-step traffic: poses, rewards, actions, diagnostics, /clock."""

EVENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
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


class Status(IntEnum):
    """``reward.vector.y``: what the step means for the agent that receives it."""

    START = 0
    """A new episode: the pose is the start; no reward yet, act."""
    TRAVELLING = 1
    """The reward of the last action; act again."""
    ARRIVED = 2
    """Reached the goal (terminal); the episode is over for this agent."""
    TRUNCATED = 3
    """The episode was cut at the step cap (not terminal); do not act."""


def agent_name(index: int) -> str:
    return f"agent_{index}"


def agent_namespace(index: int) -> str:
    return f"/agent_{index}"


def reward_topic(index: int) -> str:
    return f"{agent_namespace(index)}/reward"


def action_topic(index: int) -> str:
    return f"{agent_namespace(index)}/action"


def diagnostics_topic(index: int) -> str:
    return f"{agent_namespace(index)}/diagnostics"
