"""A new process of an agent joining a run in progress (``swarm-nf run --respawn``). No rclpy:
the agent node feeds it what it hears, as it feeds :class:`~swarm_nf_ros.ros.pairing.StampPairing`;
tests/ros/test_rejoin.py drives it directly.

The new process hears the world's recent history at once (the per-step topics are
transient-local, 100 deep): rewards and poses of steps its predecessor already learned from,
and episode events. It must act on none of them. The world says where the new process comes in:
once it sees the new process's action writer it announces ``back`` (:class:`AgentBack`) with
the step it goes on from, and whether it waits for this agent's action on that step (the
predecessor may have sent it before it died). Until that event the gate keeps what comes; then
it lets through only the steps from there on, into a pairing that treats the first of them as
the episode it is in. :meth:`RejoinGate.on_back` takes the event of this process only: the world
numbers the processes of each agent that joined (``returns``), and the launcher tells the new
process its number (the ``rejoin`` parameter).
"""

from __future__ import annotations

import hashlib
from collections import deque
from typing import Generic, TypeVar

import numpy as np

from swarm_nf_ros.ros.events import AgentBack
from swarm_nf_ros.ros.names import Status
from swarm_nf_ros.ros.pairing import MAX_UNPAIRED_POSES, Paired, StampPairing

__all__ = ["RejoinGate", "learner_digest"]

X = TypeVar("X")


def learner_digest(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 over a learner's state arrays (``FuzzyActorCritic.state_arrays()``: weights, net,
    the random stream and the configuration), to show which learner a process resumed with."""
    h = hashlib.sha256()
    for key in sorted(arrays):
        value = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(value.dtype).encode() + str(value.shape).encode())
        h.update(value.tobytes())
    return h.hexdigest()


class RejoinGate(Generic[X]):
    """Agent ``index``'s ``process``-th new process (1, 2, ...): nothing comes out before the
    world's ``back`` event for it; then the steps from the one it announced on."""

    def __init__(self, index: int, process: int, max_kept: int = MAX_UNPAIRED_POSES) -> None:
        if process < 1:
            raise ValueError(f"process: must be >= 1, got {process}")
        self.index = index
        self.process = process
        self.refused_poses = 0
        self.refused_rewards = 0
        """As :class:`StampPairing`'s (this gate refuses nothing by stamp)."""
        self.back: AgentBack | None = None
        """The world's event this process came back on, once it has come."""
        self.pairing: StampPairing[X] = StampPairing()
        self._from_ns = 0
        self._rewards: deque[tuple[int, float, Status, int, bool]] = deque(maxlen=max_kept)
        self._poses: dict[int, X] = {}
        self._max_kept = max_kept

    def add_reward(
        self, ns: int, reward: float, status: Status, episode: int, crashed: bool = False
    ) -> list[Paired[X]]:
        if self.back is None:
            self._rewards.append((ns, reward, status, episode, crashed))
            return []
        if ns < self._from_ns:
            return []
        return self.pairing.add_reward(ns, reward, status, episode, crashed)

    def add_pose(self, ns: int, x: X) -> list[Paired[X]]:
        if self.back is None:
            self._poses[ns] = x
            if len(self._poses) > self._max_kept:
                del self._poses[min(self._poses)]
            return []
        if ns < self._from_ns:
            return []
        return self.pairing.add_pose(ns, x)

    def on_back(self, event: AgentBack) -> list[Paired[X]]:
        """A ``back`` event; returns the steps now complete (the first one is where this
        process comes in). Events of other agents or of earlier processes are ignored."""
        if self.back is not None or event.agent != self.index or event.returns < self.process:
            return []
        self.back = event
        # The step announced, if the world waits for this agent's action on it; else the next.
        self._from_ns = event.ns if event.acting else event.ns + 1
        self.pairing.in_episode = True  # the first step may be a travelling one
        out: list[Paired[X]] = []
        for ns in sorted(self._poses):
            if ns >= self._from_ns:
                out += self.pairing.add_pose(ns, self._poses[ns])
        for reward in self._rewards:
            if reward[0] >= self._from_ns:
                out += self.pairing.add_reward(*reward)
        self._poses.clear()
        self._rewards.clear()
        return out
