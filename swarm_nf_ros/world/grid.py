"""The discrete arena of Section 3.1, shaped like PettingZoo's ``ParallelEnv``.

Rules (the paper leaves the collision rules unstated; these are ours, docs/departures.md):

* Cells are 1..width by 1..height with walls on four sides. Action 0, 1, 2, 3 moves one cell up
  (+y), down (-y), left (-x), right (+x); ``None`` stays (the ROS world's missing action).
* All agents move at once. A move out of the arena is a wall crash. A move into a cell another
  agent also moves into, into the cell of an agent that stays, or a swap of two agents' cells is an
  agent crash. Crashed agents stay where they were and get r_o; blocking may cascade and is
  resolved until no move conflicts. Following an agent that moves away is allowed.
* Goals, the swarm terms and the episode's end: :mod:`swarm_nf_ros.world.base`.
"""

from __future__ import annotations

import math
from typing import Any

from swarm_nf_ros.world.base import Position, StepInfo, SwarmWorld

__all__ = ["MOVES", "GridWorld", "Position", "StepInfo"]

MOVES: tuple[tuple[int, int], ...] = ((0, 1), (0, -1), (-1, 0), (1, 0))
"""Action j as a cell offset: up, down, left, right."""


class GridWorld(SwarmWorld):
    """N agents on a grid with walls, goal areas and the rewards of Table I."""

    metadata: dict[str, Any] = {"name": "swarm_nf_grid_v0", "is_parallelizable": True}

    def shortest_steps(self) -> list[int]:
        """Per agent, the fewest moves from its start into a goal area (walls only)."""
        out = []
        for sx, sy in self.world.starts:
            best = min(
                _axis_gap(sx, g.x) + _axis_gap(sy, g.y) for g in self.world.goals
            )
            out.append(int(best))
        return out


def _axis_gap(v: float, span: tuple[float, float]) -> float:
    lo, hi = math.ceil(span[0]), math.floor(span[1])
    return max(lo - v, 0.0, v - hi)
