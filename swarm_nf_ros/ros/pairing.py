"""An agent's pairing of rewards and poses by stamp. No rclpy: the agent node feeds it what it
hears and hands what comes out to the learner; tests/ros/test_pairing.py drives it directly.

The world sends, for each step, the agent's reward and everyone's poses, both stamped with the
step's sim time; DDS delivers the two topics independently, in either order. So rewards queue in
the order the world sent them, poses are kept by stamp, and a reward comes out once the pose of
its stamp is in, together with that pose; poses older than a reward that came out can no longer
be wanted and are dropped. An agent that joins mid-episode (its first reward is not a start)
waits for the next episode's start. Poses keep coming after the agent has arrived (the others
still travel) with no reward to pair them with, so at most :data:`MAX_UNPAIRED_POSES` are kept.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Generic, TypeVar

from swarm_nf_ros.ros.names import Status

__all__ = ["MAX_UNPAIRED_POSES", "Paired", "StampPairing"]

MAX_UNPAIRED_POSES = 256

X = TypeVar("X")
"""What the agent keeps of a pose message (its observation)."""


@dataclass(slots=True)
class Paired(Generic[X]):
    """A reward with the pose of its stamp: one step for the learner. (Not frozen: one is made
    per message, and a frozen dataclass costs three times as much to build.)"""

    ns: int
    reward: float
    status: Status
    episode: int
    x: X


class StampPairing(Generic[X]):
    """Rewards in order of sending, each with the pose of its stamp; see the module docstring."""

    def __init__(self, max_unpaired: int = MAX_UNPAIRED_POSES) -> None:
        self.max_unpaired = max_unpaired
        self.in_episode = False
        """A start has been paired and the episode has not ended for this agent."""
        self._rewards: deque[tuple[int, float, Status, int]] = deque()
        self._poses: dict[int, X] = {}

    @property
    def pending_rewards(self) -> int:
        """Rewards still waiting for their pose."""
        return len(self._rewards)

    @property
    def unpaired_poses(self) -> list[int]:
        """Stamps of the poses kept, oldest first."""
        return sorted(self._poses)

    def add_reward(self, ns: int, reward: float, status: Status, episode: int) -> list[Paired[X]]:
        """A reward as the world sent it; returns the steps now complete, in order."""
        self._rewards.append((ns, reward, status, episode))
        return self._drain()

    def add_pose(self, ns: int, x: X) -> list[Paired[X]]:
        """The agent's observation of the poses stamped ``ns``; returns the steps now
        complete, in order."""
        poses = self._poses
        poses[ns] = x
        if len(poses) > self.max_unpaired:
            for old in sorted(poses)[: len(poses) - self.max_unpaired]:
                del poses[old]
        return self._drain()

    def _drain(self) -> list[Paired[X]]:
        out: list[Paired[X]] = []
        rewards, poses = self._rewards, self._poses
        while rewards and rewards[0][0] in poses:
            ns, reward, status, episode = rewards.popleft()
            x = poses.pop(ns)
            for old in [k for k in poses if k < ns]:
                del poses[old]
            if status is Status.START:
                self.in_episode = True
            elif not self.in_episode:
                continue  # joined mid-episode: wait for the next start
            elif status is not Status.TRAVELLING:
                self.in_episode = False  # arrived or truncated: the episode is over for it
            out.append(Paired(ns, reward, status, episode, x))
        return out
