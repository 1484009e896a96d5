"""Plane geometry for the continuous arena: swept moves against walls, goals and other agents.

A move is the segment p + t d, t in [0, 1]. Every test here is on that whole segment, never on its
end point alone, so a move cannot tunnel through a wall, however thin the wall and whatever the
direction. Rectangles are closed: touching one counts. The functions are the compiled ones the
world's step uses (``_physics.pyx``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from swarm_nf_ros._compiled import load

if TYPE_CHECKING:
    from swarm_nf_ros.world._physics import (
        closest_approach,
        segment_hits_segment,
        segment_rect_entry,
        segment_segment_t,
    )
else:
    _physics = load("world._physics")
    closest_approach = _physics.closest_approach
    segment_hits_segment = _physics.segment_hits_segment
    segment_rect_entry = _physics.segment_rect_entry
    segment_segment_t = _physics.segment_segment_t

__all__ = [
    "Point",
    "closest_approach",
    "segment_hits_segment",
    "segment_rect_entry",
    "segment_segment_t",
]

Point = tuple[float, float]
