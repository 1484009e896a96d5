"""The 3D scene of a run as plain shapes, without rclpy: what ``/swarm/markers`` shows.

The world node converts these shapes to ``visualization_msgs/MarkerArray``
(:func:`swarm_nf_ros.ros.convert.markers_msg`), in frame ``arena``, z up, the arena on z = 0:

- once per episode (:meth:`Scene.arena`, namespace ``arena``): the arena's bounds (a line
  loop), its goal areas (flat translucent boxes), obstacles (grey boxes) and walls (lines);
- every ``marker_every`` steps (:meth:`Scene.frame`): each agent as a sphere (``agents``, id =
  agent index) with its index above it (``labels``), its band [min_dis, max_dis] of Eq. 14 as
  two rings around it (``band``, ids 2i and 2i+1), the swarm centre of the agents still travelling
  (``centre``) and each agent's last :data:`TRAIL` positions (``trails``). An agent that has
  arrived is drawn faded, where it arrived.

Every shape of a frame replaces the shape of the same namespace and id in the previous frame, so
a viewer shows the latest frame. The rings' points are relative to the agent (the marker's pose
is the agent's position), so they are built once.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

from swarm_nf_ros.config import RewardConfig, WorldConfig

__all__ = ["TRAIL", "Kind", "Scene", "Shape"]

TRAIL = 20
"""Positions in an agent's trail."""
_RING_POINTS = 48
Point3 = tuple[float, float, float]
Colour = tuple[float, float, float, float]

_PALETTE: tuple[Colour, ...] = (
    (0.12, 0.47, 0.71, 1.0), (0.84, 0.15, 0.16, 1.0), (0.17, 0.63, 0.17, 1.0),
    (0.58, 0.40, 0.74, 1.0), (1.00, 0.50, 0.05, 1.0), (0.55, 0.34, 0.29, 1.0),
    (0.89, 0.47, 0.76, 1.0), (0.09, 0.75, 0.81, 1.0),
)
_GOAL: Colour = (1.0, 0.84, 0.0, 0.35)
_OBSTACLE: Colour = (0.41, 0.41, 0.41, 0.9)
_BOUNDS: Colour = (0.0, 0.0, 0.0, 1.0)
_CENTRE: Colour = (0.0, 0.0, 0.0, 0.9)
_TEXT: Colour = (1.0, 1.0, 1.0, 1.0)


class Kind(IntEnum):
    """The ``visualization_msgs/Marker`` types used (their numbers in Marker.msg)."""

    CUBE = 1
    SPHERE = 2
    CYLINDER = 3
    LINE_STRIP = 4
    LINE_LIST = 5
    TEXT_VIEW_FACING = 9


@dataclass(frozen=True, slots=True)
class Shape:
    """One marker in plain numbers."""

    ns: str
    id: int
    kind: Kind
    position: Point3
    scale: Point3
    """Box or sphere size; for lines, x is the line width; for text, z is its height."""
    colour: Colour
    points: tuple[Point3, ...] = ()
    """Line vertices, relative to ``position``."""
    text: str = ""


def _faded(colour: Colour, alpha: float = 0.3) -> Colour:
    return (colour[0], colour[1], colour[2], alpha)


def agent_colour(index: int) -> Colour:
    return _PALETTE[index % len(_PALETTE)]


def _box(ns: str, i: int, x: tuple[float, float], y: tuple[float, float], height: float,
         colour: Colour, min_side: float) -> Shape:
    sx, sy = max(x[1] - x[0], min_side), max(y[1] - y[0], min_side)
    return Shape(ns, i, Kind.CUBE, ((x[0] + x[1]) / 2, (y[0] + y[1]) / 2, height / 2),
                 (sx, sy, height), colour)


class Scene:
    """The shapes of one run's arena and of its agents' latest steps."""

    def __init__(self, world: WorldConfig, rewards: RewardConfig) -> None:
        self.world = world
        self.n = len(world.starts)
        self.continuous = world.space == "continuous"
        self.radius = world.agent_radius if self.continuous else 0.3
        self.band = (rewards.min_dis, rewards.max_dis)
        self._trails: list[deque[Point3]] = [deque(maxlen=TRAIL) for _ in range(self.n)]
        self._arrived: set[int] = set()
        self._rings = [self._ring(r) for r in self.band]

    @staticmethod
    def _ring(radius: float) -> tuple[Point3, ...]:
        return tuple((radius * math.cos(2 * math.pi * k / _RING_POINTS),
                      radius * math.sin(2 * math.pi * k / _RING_POINTS), 0.0)
                     for k in range(_RING_POINTS + 1))

    def arena(self) -> list[Shape]:
        """Bounds, goal areas, obstacles and walls (namespace ``arena``)."""
        w = self.world
        pad = 0.0 if self.continuous else 0.5
        lo_x, hi_x = (0.0, float(w.width)) if self.continuous else (1.0 - pad, w.width + pad)
        lo_y, hi_y = (0.0, float(w.height)) if self.continuous else (1.0 - pad, w.height + pad)
        shapes = [Shape("arena", 0, Kind.LINE_STRIP, (0.0, 0.0, 0.0), (0.08, 0.0, 0.0), _BOUNDS,
                        ((lo_x, lo_y, 0.0), (hi_x, lo_y, 0.0), (hi_x, hi_y, 0.0),
                         (lo_x, hi_y, 0.0), (lo_x, lo_y, 0.0)))]
        next_id = 1
        for goal in w.goals:
            shapes.append(_box("arena", next_id, (goal.x[0] - pad, goal.x[1] + pad),
                               (goal.y[0] - pad, goal.y[1] + pad), 0.02, _GOAL, 0.0))
            next_id += 1
        for ob in w.obstacles:
            shapes.append(_box("arena", next_id, ob.x, ob.y, 1.0, _OBSTACLE, 0.15))
            next_id += 1
        if w.walls:
            points = tuple(p for seg in w.walls for p in
                           ((seg[0][0], seg[0][1], 0.0), (seg[1][0], seg[1][1], 0.0)))
            shapes.append(Shape("arena", next_id, Kind.LINE_LIST, (0.0, 0.0, 0.0),
                                (0.12, 0.0, 0.0), _OBSTACLE, points))
        return shapes

    def start_episode(self) -> None:
        """Forget the trails and the arrivals of the last episode."""
        for trail in self._trails:
            trail.clear()
        self._arrived.clear()

    def arrived(self, index: int) -> None:
        self._arrived.add(index)

    def step(self, positions: Sequence[tuple[float, float]]) -> None:
        """Record a step's positions in the trails (every step, drawn or not)."""
        for i, (x, y) in enumerate(positions[: self.n]):
            if i not in self._arrived or not self._trails[i]:
                self._trails[i].append((float(x), float(y), 0.0))

    def frame(self, positions: Sequence[tuple[float, float]]) -> list[Shape]:
        """The agents at ``positions`` (after :meth:`step` with them), with their bands, the
        swarm centre and the trails."""
        r = self.radius
        shapes: list[Shape] = []
        travelling: list[tuple[float, float]] = []
        for i, (x, y) in enumerate(positions[: self.n]):
            x, y = float(x), float(y)
            done = i in self._arrived
            colour = _faded(agent_colour(i)) if done else agent_colour(i)
            if not done:
                travelling.append((x, y))
            shapes.append(Shape("agents", i, Kind.SPHERE, (x, y, r), (2 * r, 2 * r, 2 * r),
                                colour))
            shapes.append(Shape("labels", i, Kind.TEXT_VIEW_FACING, (x, y, 2 * r + 0.4),
                                (0.0, 0.0, 0.6), _TEXT if not done else _faded(_TEXT),
                                text=str(i)))
            for k, ring in enumerate(self._rings):
                shapes.append(Shape("band", 2 * i + k, Kind.LINE_STRIP, (x, y, 0.02),
                                    (0.04, 0.0, 0.0), _faded(agent_colour(i), 0.15 if done else
                                                             0.6), ring))
            shapes.append(Shape("trails", i, Kind.LINE_STRIP, (0.0, 0.0, 0.01),
                                (0.06, 0.0, 0.0), _faded(agent_colour(i), 0.7),
                                tuple(self._trails[i])))
        if travelling:
            cx = sum(p[0] for p in travelling) / len(travelling)
            cy = sum(p[1] for p in travelling) / len(travelling)
            shapes.append(Shape("centre", 0, Kind.CYLINDER, (cx, cy, 0.05), (0.4, 0.4, 0.1),
                                _CENTRE))
        else:
            shapes.append(Shape("centre", 0, Kind.CYLINDER, (0.0, 0.0, 0.05), (0.4, 0.4, 0.1),
                                (0.0, 0.0, 0.0, 0.0)))
        return shapes
