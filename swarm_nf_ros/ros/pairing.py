"""An agent's pairing of rewards and poses by stamp. No rclpy: the agent node feeds it what it
hears and hands what comes out to the learner; tests/ros/test_pairing.py drives it directly.

The world sends, for each step, the agent's reward and everyone's poses, both stamped with the
step's sim time; DDS delivers the two topics independently, in either order. So rewards wait in
the order of their stamps (the order the world sent them), poses are kept by stamp, and a reward
comes out once the pose of its stamp is in, together with that pose; poses older than a reward
that came out can no longer be wanted and are dropped. An agent that joins mid-episode (its first
reward is not a start) waits for the next episode's start.

What cannot be the world's is refused and counted (:attr:`StampPairing.refused_poses`,
:attr:`StampPairing.refused_rewards`), never paired: a stamp at or before the last step paired
(stale, or a duplicate), a second message for a stamp already held (the first is kept), and,
given the step period, a stamp more than ``horizon`` steps ahead of the newest reward (at first,
of the run's start at 0: an agent must be there when the run starts, as the world waits for it). The buffers are bounded by ``max_unpaired``:
poses keep coming after the agent has arrived (the others still travel) with no reward to pair
them with, at most ``world.max_steps`` of them, and beyond the bound the *farthest* stamps go
first, so a flood of future stamps can never push out the step the agent waits for, which is
always the nearest.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Generic, TypeVar

from swarm_nf_ros.ros.names import Status

__all__ = ["MAX_UNPAIRED_POSES", "Paired", "StampPairing"]

MAX_UNPAIRED_POSES = 256
"""The default bound of each buffer (the agent node sets it from ``world.max_steps``)."""

X = TypeVar("X")
"""What the agent keeps of a pose message (its observation)."""

_Reward = tuple[int, float, Status, int, bool]


@dataclass(slots=True)
class Paired(Generic[X]):
    """A reward with the pose of its stamp: one step for the learner. (Not frozen: one is made
    per message, and a frozen dataclass costs three times as much to build.)"""

    ns: int
    reward: float
    status: Status
    episode: int
    x: X
    crashed: bool = False
    """The world judged the move a crash (the agent stayed where it was)."""


class StampPairing(Generic[X]):
    """Rewards in order of their stamps, each with the pose of its stamp; see the module
    docstring. ``horizon``: steps of ``period_ns`` ahead of the newest reward a stamp may be
    (None: no limit)."""

    def __init__(
        self,
        max_unpaired: int = MAX_UNPAIRED_POSES,
        horizon: int | None = None,
        period_ns: int | None = None,
    ) -> None:
        self.max_unpaired = max_unpaired
        self.horizon = horizon
        self.period_ns = period_ns
        self.in_episode = False
        """A start has been paired and the episode has not ended for this agent."""
        self.refused_poses = 0
        self.refused_rewards = 0
        self._rewards: list[_Reward] = []
        self._poses: dict[int, X] = {}
        self._paired_ns = -1
        """The stamp of the last step that came out."""
        self._newest_reward = 0

    @property
    def pending_rewards(self) -> int:
        """Rewards still waiting for their pose."""
        return len(self._rewards)

    @property
    def unpaired_poses(self) -> list[int]:
        """Stamps of the poses kept, oldest first."""
        return sorted(self._poses)

    def _acceptable(self, ns: int) -> bool:
        """Not stale, and (given a period) not beyond the horizon."""
        if ns <= self._paired_ns:
            return False
        if self.horizon is not None and self.period_ns is not None:
            return ns <= self._newest_reward + self.horizon * self.period_ns
        return True

    def add_reward(
        self, ns: int, reward: float, status: Status, episode: int, crashed: bool = False
    ) -> list[Paired[X]]:
        """A reward as the world sent it; returns the steps now complete, in order."""
        rewards = self._rewards
        if not self._acceptable(ns) or any(r[0] == ns for r in rewards):
            self.refused_rewards += 1
            return []
        bisect.insort(rewards, (ns, reward, status, episode, crashed), key=lambda r: r[0])
        if len(rewards) > self.max_unpaired:
            rewards.pop()
            self.refused_rewards += 1
        self._newest_reward = max(self._newest_reward, ns)
        return self._drain()

    def add_pose(self, ns: int, x: X) -> list[Paired[X]]:
        """The agent's observation of the poses stamped ``ns``; returns the steps now
        complete, in order."""
        poses = self._poses
        if ns in poses or not self._acceptable(ns):
            self.refused_poses += 1
            return []
        poses[ns] = x
        if len(poses) > self.max_unpaired:
            del poses[max(poses)]  # the farthest: never the step awaited
            self.refused_poses += 1
        return self._drain()

    def _drain(self) -> list[Paired[X]]:
        out: list[Paired[X]] = []
        rewards, poses = self._rewards, self._poses
        while rewards and rewards[0][0] in poses:
            ns, reward, status, episode, crashed = rewards.pop(0)
            x = poses.pop(ns)
            self._paired_ns = ns
            for old in [k for k in poses if k < ns]:
                del poses[old]
            if status is Status.START:
                self.in_episode = True
            elif not self.in_episode:
                continue  # joined mid-episode: wait for the next start
            elif status is not Status.TRAVELLING:
                self.in_episode = False  # arrived or truncated: the episode is over for it
            out.append(Paired(ns, reward, status, episode, x, crashed))
        return out
