"""Plane geometry for the continuous arena: swept moves against walls, goals and other agents.

A move is the segment p + t d, t in [0, 1]. Every test here is on that whole segment, never on its
end point alone, so a move cannot tunnel through a wall, however thin the wall and whatever the
direction. Rectangles are closed: touching one counts.
"""

from __future__ import annotations

import math

__all__ = [
    "Point",
    "closest_approach",
    "segment_hits_segment",
    "segment_rect_entry",
    "segment_segment_t",
]

Point = tuple[float, float]
RectBounds = tuple[float, float, float, float]
"""(x_min, x_max, y_min, y_max), bounds inclusive."""


def segment_rect_entry(p: Point, d: Point, rect: RectBounds) -> float | None:
    """The smallest t in [0, 1] with p + t d inside the closed ``rect``; None if none.

    Slab method: on each axis, the t interval for which the coordinate lies within the bounds;
    the segment meets the rectangle where the intervals of both axes overlap within [0, 1].
    """
    t_lo, t_hi = 0.0, 1.0
    for pi, di, lo, hi in ((p[0], d[0], rect[0], rect[1]), (p[1], d[1], rect[2], rect[3])):
        if di == 0.0:
            if pi < lo or pi > hi:
                return None
            continue
        t0 = (lo - pi) / di
        t1 = (hi - pi) / di
        if t0 > t1:
            t0, t1 = t1, t0
        if t0 > t_lo:
            t_lo = t0
        if t1 < t_hi:
            t_hi = t1
        if t_lo > t_hi:
            return None
    return t_lo


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def segment_segment_t(p: Point, d: Point, a: Point, b: Point) -> float | None:
    """The smallest t in [0, 1] at which the move p + t d touches the wall segment a-b; None if
    it never does. Collinear overlaps count (a move along a wall touches it)."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    qx, qy = a[0] - p[0], a[1] - p[1]
    denom = _cross(d[0], d[1], ex, ey)
    if denom != 0.0:
        t = _cross(qx, qy, ex, ey) / denom
        u = _cross(qx, qy, d[0], d[1]) / denom
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            return t
        return None
    if _cross(qx, qy, d[0], d[1]) != 0.0:
        return None  # parallel, on different lines
    # Collinear: project the wall's ends on the move and intersect [0, 1] with their span.
    dd = d[0] * d[0] + d[1] * d[1]
    if dd == 0.0:
        # A move of length 0: touching iff p lies on a-b.
        if _cross(qx, qy, ex, ey) != 0.0:
            return None
        ee = ex * ex + ey * ey
        if ee == 0.0:
            return 0.0 if (qx, qy) == (0.0, 0.0) else None
        s = -(qx * ex + qy * ey) / ee
        return 0.0 if 0.0 <= s <= 1.0 else None
    s0 = (qx * d[0] + qy * d[1]) / dd
    s1 = ((b[0] - p[0]) * d[0] + (b[1] - p[1]) * d[1]) / dd
    lo, hi = min(s0, s1), max(s0, s1)
    if hi < 0.0 or lo > 1.0:
        return None
    return max(lo, 0.0)


def segment_hits_segment(p: Point, d: Point, a: Point, b: Point) -> bool:
    return segment_segment_t(p, d, a, b) is not None


def closest_approach(p: Point, dp: Point, q: Point, dq: Point) -> float:
    """The least distance between two points moving at once, p + t dp and q + t dq, t in [0, 1]."""
    rx, ry = q[0] - p[0], q[1] - p[1]
    vx, vy = dq[0] - dp[0], dq[1] - dp[1]
    vv = vx * vx + vy * vy
    t = 0.0 if vv == 0.0 else min(1.0, max(0.0, -(rx * vx + ry * vy) / vv))
    return math.hypot(rx + t * vx, ry + t * vy)
