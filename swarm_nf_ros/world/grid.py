"""The discrete arena of Section 3.1, shaped like PettingZoo's ``ParallelEnv``.

Rules (the paper leaves the collision rules unstated; these are ours, see the README):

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

from swarm_nf_ros.config import RewardConfig, WorldConfig
from swarm_nf_ros.world.base import Action, Moves, Position, StepInfo, SwarmWorld

__all__ = ["MOVES", "GridWorld", "Position", "StepInfo"]

MOVES: tuple[tuple[int, int], ...] = ((0, 1), (0, -1), (-1, 0), (1, 0))
"""Action j as a cell offset: up, down, left, right."""


class GridWorld(SwarmWorld):
    """N agents on a grid with walls, goal areas and the rewards of Table I."""

    metadata: dict[str, Any] = {"name": "swarm_nf_grid_v0", "is_parallelizable": True}

    def __init__(
        self, world: WorldConfig, rewards: RewardConfig, gamma: float | None = None
    ) -> None:
        super().__init__(world, rewards, gamma)
        self._goal_cells = frozenset(
            (float(x), float(y))
            for g in world.goals
            for x in range(math.ceil(g.x[0]), math.floor(g.x[1]) + 1)
            for y in range(math.ceil(g.y[0]), math.floor(g.y[1]) + 1)
        )

    def _move(self, actions: dict[str, Action]) -> Moves:
        active = self.agents
        pos = self.positions
        width, height = self.world.width, self.world.height
        targets: dict[str, Position] = {}
        crashed: set[str] = set()
        staying: set[str] = set()
        for a in active:
            action = actions.get(a)
            if action is None:
                staying.add(a)
                continue
            if isinstance(action, tuple):
                raise TypeError(f"{a}: a grid move is an index 0-3, got {action!r}")
            dx, dy = MOVES[action]
            x, y = pos[a]
            tx, ty = x + dx, y + dy
            if 1 <= tx <= width and 1 <= ty <= height:
                targets[a] = (tx, ty)
            else:
                crashed.add(a)
                staying.add(a)
        if len(active) > 1:
            self._resolve_collisions(targets, staying, crashed)
        goal_cells = self._goal_cells
        arrived = {a for a in active if targets.get(a, pos[a]) in goal_cells}
        return Moves(targets, crashed, set(), arrived)

    def _resolve_collisions(
        self, targets: dict[str, Position], staying: set[str], crashed: set[str]
    ) -> None:
        pos = self.positions
        changed = True
        while changed:
            changed = False
            claims: dict[Position, int] = {}
            for t in targets.values():
                claims[t] = claims.get(t, 0) + 1
            held = {pos[a] for a in staying}
            for a, t in list(targets.items()):
                blocked = claims[t] > 1 or t in held
                if not blocked:
                    for b, tb in targets.items():
                        if b != a and t == pos[b] and tb == pos[a]:
                            blocked = True  # a swap
                            break
                if blocked:
                    del targets[a]
                    staying.add(a)
                    crashed.add(a)
                    changed = True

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
