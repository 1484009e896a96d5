"""Topic and node names and the meaning of the numbers in the messages, without rclpy.

The nodes take these through :mod:`swarm_nf_ros.ros.topics` (which adds the QoS profiles); the
bag tools, which never import rclpy, read recorded runs with the same names from here.
"""

from __future__ import annotations

import re
from enum import IntEnum

__all__ = [
    "CLOCK",
    "CRASH_FLAG",
    "EPISODE",
    "EVENT_HISTORY",
    "FOXGLOVE_BRIDGE_NODE",
    "FRAME_ID",
    "MARKERS",
    "POSES",
    "RECORDER_PROGRESS",
    "STEP_HISTORY",
    "Status",
    "action_topic",
    "agent_name",
    "agent_namespace",
    "agent_topic",
    "diagnostics_topic",
    "reward_topic",
]

CLOCK = "/clock"
POSES = "/swarm/poses"
EPISODE = "/swarm/episode"
MARKERS = "/swarm/markers"
RECORDER_PROGRESS = "/recorder/progress"

FRAME_ID = "arena"
"""The frame of the poses, rewards, actions and markers: the arena's, z up."""

FOXGLOVE_BRIDGE_NODE = "swarm_foxglove_bridge"
"""The live bridge's node name: not ``foxglove_bridge``, the official bridge's, which may run
beside it."""

STEP_HISTORY = 100
"""Samples a per-step writer keeps (the depth of the "step" QoS): how far a reader may fall
behind before it loses messages, so the bound of the world's ``recorder_window``."""

EVENT_HISTORY = 100
"""Episode events the world's writer keeps (the depth of the events' QoS)."""

_REWARD = "reward"
_ACTION = "action"
_DIAGNOSTICS = "diagnostics"
_AGENT_TOPIC = re.compile(r"^/agent_(\d+)/(\w+)$")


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


CRASH_FLAG = 4
"""Added to ``reward.vector.y`` on a TRAVELLING or TRUNCATED step whose move the world judged a
crash (the agent stayed where it was): y is 5 or 7 then. The learner is told, not left to guess
(``crash_critic: skip``)."""


def agent_name(index: int) -> str:
    return f"agent_{index}"


def agent_namespace(index: int) -> str:
    return f"/agent_{index}"


def reward_topic(index: int) -> str:
    return f"{agent_namespace(index)}/{_REWARD}"


def action_topic(index: int) -> str:
    return f"{agent_namespace(index)}/{_ACTION}"


def diagnostics_topic(index: int) -> str:
    return f"{agent_namespace(index)}/{_DIAGNOSTICS}"


def agent_topic(topic: str) -> tuple[int, str] | None:
    """``/agent_<i>/<leaf>`` as (i, leaf) for the three per-agent topics; None for any other."""
    match = _AGENT_TOPIC.match(topic)
    if match is None or match.group(2) not in (_REWARD, _ACTION, _DIAGNOSTICS):
        return None
    return int(match.group(1)), match.group(2)
