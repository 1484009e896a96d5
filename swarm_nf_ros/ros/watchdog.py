"""How long a node has not heard from the world. No rclpy: the agent node and the recorder feed it
the time of every message from the world and ask it, on a timer, whether the world is gone; the
tests drive it directly (tests/ros/test_watchdog.py).

A node whose world has died would otherwise wait for it for ever: nothing in DDS tells a reader
that a writer it has heard from will never send again (a killed process stays in the ROS graph
until its participant's lease runs out). So an agent or a recorder that has heard nothing from
the world for ``world_timeout`` seconds ends by itself. Before the world's first message, a
world that is only visible in the ROS graph counts as heard: a world still waiting for every
agent to be matched (its ``start_timeout``) sends nothing, and no node should give up on it
while it is there. A world that holds the lockstep for a missing agent says so (its
``missing`` event, with how long it waits at most), and the silence counts from the end of that.
"""

from __future__ import annotations

import math

from swarm_nf_ros.errors import ConfigError

__all__ = ["WorldWatchdog", "check_world_timeout"]


def check_world_timeout(value: float) -> float:
    """``world_timeout`` as a parameter: seconds >= 0 (0: never give up on the world)."""
    if not (math.isfinite(value) and value >= 0):
        raise ConfigError(
            f"parameter world_timeout: must be a number of seconds >= 0, got {value!r}")
    return float(value)


class WorldWatchdog:
    """Silence from the world since the last message (or since ``now`` at creation)."""

    def __init__(self, timeout_s: float, now: float) -> None:
        self.timeout_s = timeout_s
        """0 never expires."""
        self.contact = False
        """A message from the world has come."""
        self._last = now

    def heard(self, now: float) -> None:
        """A message from the world came at ``now``."""
        self._last = now
        self.contact = True

    def quiet_for(self, now: float, seconds: float) -> None:
        """The world said it will be silent for up to ``seconds`` (it holds the lockstep for a
        missing agent): the silence counts from then on."""
        self.heard(now + seconds)

    def expired(self, now: float, world_seen: bool = False) -> float | None:
        """The seconds of silence if they exceed the timeout, else None. ``world_seen``: the
        world is in the ROS graph (counts as heard only before its first message)."""
        if not self.contact and world_seen:
            self._last = now
        silence = now - self._last
        return silence if self.timeout_s and silence > self.timeout_s else None

    def reason(self, silence: float, on_graph: bool = False) -> str:
        """The one line a node ends with; ``on_graph``: the world is still in the ROS graph,
        so its messages stopped reaching this node (docs/bags.md: the cut-off)."""
        why = ("while it is still on the graph: the recorder was cut off from it" if on_graph
               else "it is gone")
        return (f"no message from the world for {silence:.1f} s (world_timeout "
                f"{self.timeout_s:g} s){' ' if on_graph else ': '}{why}, exiting")
