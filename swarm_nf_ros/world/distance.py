"""The distance to the goal over the arena, for ``swarm_rule: progress``.

The grid has no obstacles: a cell's distance is its Manhattan gap to the nearest goal cell. On
the continuous arena the distance is a shortest path over nodes ``spacing`` apart, each joined to
its eight neighbours by a straight move that touches no wall, obstacle or the arena's edge (the
world's own segment test); goal nodes are those inside a goal area. The 8-neighbour metric
overestimates a free straight line by at most 1 / cos(22.5 deg) - 1 (8%), which is the same for
every step of a route and so leaves "nearer than ever" unchanged where it matters.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from swarm_nf_ros.config import WorldConfig

CONTINUOUS_SPACING = 0.25
"""Node spacing on the continuous arena, in arena units (a quarter of a move)."""

_NEIGHBOURS = tuple(
    (dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)
)


def goal_distance_field(
    world: WorldConfig, physics: Any
) -> tuple[npt.NDArray[np.float64], float]:
    """The field and its node spacing (``Physics.set_goal_distance_field``'s arguments)."""
    if world.space == "grid":
        return _grid_field(world), 1.0
    return _continuous_field(world, physics, CONTINUOUS_SPACING), CONTINUOUS_SPACING


def _grid_field(world: WorldConfig) -> npt.NDArray[np.float64]:
    xs = np.arange(world.width + 2, dtype=np.float64)[:, None]
    ys = np.arange(world.height + 2, dtype=np.float64)[None, :]
    field = np.full((world.width + 2, world.height + 2), np.inf)
    for g in world.goals:
        lo_x, hi_x = math.ceil(g.x[0]), math.floor(g.x[1])
        lo_y, hi_y = math.ceil(g.y[0]), math.floor(g.y[1])
        gap = np.maximum(np.maximum(lo_x - xs, xs - hi_x), 0.0) + np.maximum(
            np.maximum(lo_y - ys, ys - hi_y), 0.0
        )
        field = np.minimum(field, gap)
    return field


def _continuous_field(
    world: WorldConfig, physics: Any, spacing: float
) -> npt.NDArray[np.float64]:
    nx = int(math.floor(world.width / spacing)) + 1
    ny = int(math.floor(world.height / spacing)) + 1
    blocked = np.zeros((nx, ny), dtype=bool)
    goal = np.zeros((nx, ny), dtype=bool)
    px = np.arange(nx) * spacing
    py = np.arange(ny) * spacing
    for o in world.obstacles:
        blocked |= ((px[:, None] >= o.x[0]) & (px[:, None] <= o.x[1])
                    & (py[None, :] >= o.y[0]) & (py[None, :] <= o.y[1]))
    for g in world.goals:
        goal |= ((px[:, None] >= g.x[0]) & (px[:, None] <= g.x[1])
                 & (py[None, :] >= g.y[0]) & (py[None, :] <= g.y[1]))
    goal &= ~blocked
    field = np.full((nx, ny), np.inf)
    heap: list[tuple[float, int, int]] = []
    for kx, ky in zip(*np.nonzero(goal)):
        field[kx, ky] = 0.0
        heap.append((0.0, int(kx), int(ky)))
    heapq.heapify(heap)
    contact = physics.wall_contact
    while heap:
        d, kx, ky = heapq.heappop(heap)
        if d > field[kx, ky]:
            continue
        x, y = kx * spacing, ky * spacing
        for dx, dy in _NEIGHBOURS:
            mx, my = kx + dx, ky + dy
            if not (0 <= mx < nx and 0 <= my < ny) or blocked[mx, my]:
                continue
            nd = d + spacing * math.hypot(dx, dy)
            if nd >= field[mx, my]:
                continue
            if contact(x, y, dx * spacing, dy * spacing) is not None:
                continue
            field[mx, my] = nd
            heapq.heappush(heap, (nd, mx, my))
    return field
