"""What a learner takes as its input x (the state of Eq. 1-3), from the poses the world publishes.

* ``position`` (the paper): the agent's own position (x, y).
* ``position+neighbour``: also (dx, dy), the offset from the agent to its nearest other agent
  (Euclidean; the lower index on a tie), each component clipped to [-clip, clip]. An agent with
  no other agent sees (clip, clip): nobody near. This is the "local observation" the paper's
  conclusion names as future work; the swarm band (Eq. 13-15) is a function of this offset
  whenever both components are within the clip, so the swarm reward becomes a function of the
  agent's own input instead of a moving part of its world. paper-II-swarm uses it, its two
  offset dimensions with membership functions of their own width (``neighbour_sigma``;
  docs/departures.md, departure 22).

Every agent uses the poses of all agents as published (an arrived agent stays at its goal), so
the headless runner and the ROS agent nodes compute the same inputs from the same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from swarm_nf_ros.config import Inputs

__all__ = ["input_size", "observe"]


def input_size(inputs: Inputs) -> int:
    return 2 if inputs == "position" else 4


def observe(
    inputs: Inputs, clip: float, poses: Sequence[tuple[float, float]], index: int
) -> tuple[float, ...]:
    """The input x of agent ``index`` given every agent's (x, y)."""
    x, y = poses[index]
    if inputs == "position":
        return (x, y)
    best: tuple[float, float] | None = None
    best_d = math.inf
    for j, (ox, oy) in enumerate(poses):
        if j != index:
            d = math.hypot(ox - x, oy - y)
            if d < best_d:
                best, best_d = (ox - x, oy - y), d
    if best is None:
        return (x, y, clip, clip)
    dx, dy = best
    return (x, y, min(max(dx, -clip), clip), min(max(dy, -clip), clip))
