"""The continuous arena of Section 3.2, shaped like PettingZoo's ``ParallelEnv``.

Rules (the paper states none of them; these are ours, docs/departures.md):

* Positions are real, in the closed square [0, width] x [0, height]. An action is a direction
  (dx, dy), scaled to a move of ``step_length`` (a grid move index 0-3 is taken as that axis
  direction); ``None`` or (0, 0) stays.
* A move is the straight segment from where the agent is to where it would end. If the segment
  leaves the arena or touches an obstacle (closed rectangle) or a wall segment, at any point, the
  move is a crash: the agent stays where it was and gets r_o. No move tunnels through a wall.
* A crash is a corner crash (Table II's r_c) when the move's x part alone and its y part alone
  would each have crashed: the agent drove into a corner where two walls meet.
* A move whose segment enters a goal area before touching any wall arrives: the agent stops
  where its path enters the goal.
* Agents are discs of radius ``agent_radius`` for each other (points for walls). All move at once
  in straight lines over the step; two whose centres come closer than 2 * agent_radius at any
  moment of it crash: each of them that moved stays where it was and gets r_o (one that stayed is
  not penalised). Blocking may cascade and is resolved until no pair conflicts.
* Goals, the swarm terms and the episode's end: :mod:`swarm_nf_ros.world.base`.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

from swarm_nf_ros.config import RewardConfig, WorldConfig
from swarm_nf_ros.world.base import Position, SwarmWorld

__all__ = ["ContinuousWorld"]

_EPS = 1e-6
"""How far outside a wall's corner the shortest-route search puts its way points."""


class ContinuousWorld(SwarmWorld):
    """N agents in a continuous square with obstacles, goal areas and Table II's rewards."""

    metadata: dict[str, Any] = {"name": "swarm_nf_continuous_v0", "is_parallelizable": True}

    def __init__(
        self, world: WorldConfig, rewards: RewardConfig, gamma: float | None = None
    ) -> None:
        super().__init__(world, rewards, gamma)
        self._rects = [o.bounds for o in world.obstacles]
        self._segments: list[tuple[Position, Position]] = [
            ((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))) for a, b in world.walls
        ]
        self._goals = [g.bounds for g in world.goals]

    # --- geometry ---------------------------------------------------------------------------

    def wall_contact(self, p: Position, d: Position) -> float | None:
        """The first t in [0, 1] at which the move p + t d leaves the arena or touches an
        obstacle or wall; None if it touches none."""
        return self._physics.wall_contact(p[0], p[1], d[0], d[1])

    def _goal_entry(self, p: Position, d: Position) -> float | None:
        return self._physics.goal_entry(p[0], p[1], d[0], d[1])

    # --- the shortest route -----------------------------------------------------------------

    def shortest_length(self, start: Position) -> float:
        """The length of the shortest route from ``start`` into a goal area that touches no wall
        (Dijkstra on the visibility graph of the walls' corners)."""
        points = [start]
        for x0, x1, y0, y1 in self._rects:
            for cx, sx in ((x0, -1.0), (x1, 1.0)):
                for cy, sy in ((y0, -1.0), (y1, 1.0)):
                    points.append((cx + sx * _EPS, cy + sy * _EPS))
        for a, b in self._segments:
            ux, uy = b[0] - a[0], b[1] - a[1]
            n = math.hypot(ux, uy) or 1.0
            ux, uy = ux / n, uy / n
            for (ex, ey), s in ((a, -1.0), (b, 1.0)):
                for side in (-1.0, 1.0):
                    points.append(
                        (ex + (s * ux - side * uy) * _EPS, ey + (s * uy + side * ux) * _EPS)
                    )
        goal_points: list[Position] = []
        for gx0, gx1, gy0, gy1 in self._goals:
            goal_points += [(gx0, gy0), (gx0, gy1), (gx1, gy0), (gx1, gy1)]

        def free(p: Position, q: Position) -> bool:
            return self.wall_contact(p, (q[0] - p[0], q[1] - p[1])) is None

        def to_goal(p: Position) -> float:
            best = math.inf
            for gx0, gx1, gy0, gy1 in self._goals:
                q = (min(max(p[0], gx0), gx1), min(max(p[1], gy0), gy1))
                for target in (q, *goal_points):
                    d = self._goal_entry(p, (target[0] - p[0], target[1] - p[1]))
                    if d is not None:
                        hit = (p[0] + d * (target[0] - p[0]), p[1] + d * (target[1] - p[1]))
                        if free(p, hit):
                            best = min(best, math.dist(p, hit))
            return best

        dist = [math.inf] * len(points)
        dist[0] = 0.0
        heap = [(0.0, 0)]
        best = math.inf
        while heap:
            d, i = heapq.heappop(heap)
            if d > dist[i] or d >= best:
                continue
            best = min(best, d + to_goal(points[i]))
            for j, q in enumerate(points):
                if j != i and d + math.dist(points[i], q) < dist[j] and free(points[i], q):
                    dist[j] = d + math.dist(points[i], q)
                    heapq.heappush(heap, (dist[j], j))
        return best

    def shortest_steps(self) -> list[int]:
        """Per agent, the fewest moves from its start into a goal area (walls only)."""
        step = self.world.step_length
        return [
            math.ceil(self.shortest_length((float(x), float(y))) / step - 1e-9)
            for x, y in self.world.starts
        ]
