# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
# cython: cdivision=True, nonecheck=False, embedsignature=True
"""The worlds' step, compiled: moves, crashes, arrivals, the rewards and the swarm terms.

The rules are stated in ``swarm_nf_ros.world`` (grid.py, continuous.py, base.py), whose classes
wrap this one with the ParallelEnv API; this is their only implementation. Agents are numbered
as ``possible_agents``; every loop runs over them in that order, and every number is computed as
the rules state it (distances by Python's correctly rounded ``math.hypot``), so a run is the same
on every machine.

Plane geometry: a move is the segment p + t d, t in [0, 1]; every test is on that whole segment,
so no move tunnels through a wall, however thin. Rectangles are closed: touching one counts.
"""

from libc.math cimport INFINITY, floor, isfinite

import math

import numpy as np

cdef extern from *:
    """
    #ifndef SWARM_NF_SOURCE_SHA256
    #define SWARM_NF_SOURCE_SHA256 ""
    #endif
    """
    const char* SWARM_NF_SOURCE_SHA256

SOURCE_SHA256 = SWARM_NF_SOURCE_SHA256.decode("ascii")
"""The SHA-256 of this file when it was compiled (``swarm_nf_ros._compiled`` compares it)."""

_py_hypot = math.hypot
from operator import index as _index

cdef double _NONE = -1.0
"""A segment parameter t is in [0, 1]; -1 stands for "never"."""

cdef int[4][2] _MOVES = [[0, 1], [0, -1], [-1, 0], [1, 0]]
"""Action j as a cell offset: up, down, left, right."""

cdef enum:
    STAY = -1
    DIRECTION = 4

cdef enum Rule:
    PRINTED = 0
    TRANSITION = 1
    SHAPING = 2
    NEW_CELL = 3
    PROGRESS = 4

_RULES = {
    "printed": PRINTED, "transition": TRANSITION, "shaping": SHAPING, "new_cell": NEW_CELL,
    "progress": PROGRESS,
}


cdef inline double _hypot(double x, double y):
    return _py_hypot(x, y)


# --- plane geometry -------------------------------------------------------------------------------

cdef double _rect_entry(double px, double py, double dx, double dy,
                        double x0, double x1, double y0, double y1) noexcept:
    """The smallest t in [0, 1] with p + t d inside the closed rectangle; -1 if none.

    Slab method: on each axis, the t interval for which the coordinate lies within the bounds;
    the segment meets the rectangle where the intervals of both axes overlap within [0, 1]."""
    cdef double t_lo = 0.0, t_hi = 1.0, t0, t1, tmp
    if dx == 0.0:
        if px < x0 or px > x1:
            return _NONE
    else:
        t0 = (x0 - px) / dx
        t1 = (x1 - px) / dx
        if t0 > t1:
            tmp = t0; t0 = t1; t1 = tmp
        if t0 > t_lo:
            t_lo = t0
        if t1 < t_hi:
            t_hi = t1
        if t_lo > t_hi:
            return _NONE
    if dy == 0.0:
        if py < y0 or py > y1:
            return _NONE
    else:
        t0 = (y0 - py) / dy
        t1 = (y1 - py) / dy
        if t0 > t1:
            tmp = t0; t0 = t1; t1 = tmp
        if t0 > t_lo:
            t_lo = t0
        if t1 < t_hi:
            t_hi = t1
        if t_lo > t_hi:
            return _NONE
    return t_lo


cdef inline double _cross(double ax, double ay, double bx, double by) noexcept:
    return ax * by - ay * bx


cdef double _segment_t(double px, double py, double dx, double dy,
                       double ax, double ay, double bx, double by) noexcept:
    """The smallest t in [0, 1] at which the move p + t d touches the wall segment a-b; -1 if it
    never does. Collinear overlaps count (a move along a wall touches it)."""
    cdef double ex = bx - ax, ey = by - ay
    cdef double qx = ax - px, qy = ay - py
    cdef double denom = _cross(dx, dy, ex, ey), t, u, dd, ee, s, s0, s1, lo, hi
    if denom != 0.0:
        t = _cross(qx, qy, ex, ey) / denom
        u = _cross(qx, qy, dx, dy) / denom
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            return t
        return _NONE
    if _cross(qx, qy, dx, dy) != 0.0:
        return _NONE  # parallel, on different lines
    # Collinear: project the wall's ends on the move and intersect [0, 1] with their span.
    dd = dx * dx + dy * dy
    if dd == 0.0:
        # A move of length 0: touching iff p lies on a-b.
        if _cross(qx, qy, ex, ey) != 0.0:
            return _NONE
        ee = ex * ex + ey * ey
        if ee == 0.0:
            return 0.0 if (qx == 0.0 and qy == 0.0) else _NONE
        s = -(qx * ex + qy * ey) / ee
        return 0.0 if 0.0 <= s <= 1.0 else _NONE
    s0 = (qx * dx + qy * dy) / dd
    s1 = ((bx - px) * dx + (by - py) * dy) / dd
    lo = s1 if s1 < s0 else s0  # Python's min(s0, s1) and max(s0, s1), ties to s0
    hi = s1 if s1 > s0 else s0
    if hi < 0.0 or lo > 1.0:
        return _NONE
    return 0.0 if 0.0 > lo else lo


cdef double _closest_approach(double px, double py, double dpx, double dpy,
                              double qx, double qy, double dqx, double dqy):
    """The least distance between two points moving at once, p + t dp and q + t dq, t in [0, 1]."""
    cdef double rx = qx - px, ry = qy - py, vx = dqx - dpx, vy = dqy - dpy
    cdef double vv = vx * vx + vy * vy, t = 0.0, s
    if vv != 0.0:
        s = -(rx * vx + ry * vy) / vv
        t = s if s > 0.0 else 0.0
        t = t if t < 1.0 else 1.0
    return _hypot(rx + t * vx, ry + t * vy)


def segment_rect_entry(p, d, rect):
    """The smallest t in [0, 1] with p + t d inside the closed ``rect`` (x_min, x_max, y_min,
    y_max); None if none."""
    cdef double t = _rect_entry(p[0], p[1], d[0], d[1], rect[0], rect[1], rect[2], rect[3])
    return None if t < 0.0 else t


def segment_segment_t(p, d, a, b):
    """The smallest t in [0, 1] at which the move p + t d touches the wall segment a-b; None if
    it never does. Collinear overlaps count (a move along a wall touches it)."""
    cdef double t = _segment_t(p[0], p[1], d[0], d[1], a[0], a[1], b[0], b[1])
    return None if t < 0.0 else t


def segment_hits_segment(p, d, a, b):
    return _segment_t(p[0], p[1], d[0], d[1], a[0], a[1], b[0], b[1]) >= 0.0


def closest_approach(p, dp, q, dq):
    """The least distance between two points moving at once, p + t dp and q + t dq, t in [0, 1]."""
    return _closest_approach(p[0], p[1], dp[0], dp[1], q[0], q[1], dq[0], dq[1])


# --- the step -------------------------------------------------------------------------------------

cdef class Physics:
    """N agents in an arena: their positions, who is travelling, and one step at a time.

    ``set_action`` gives each travelling agent its action, ``step`` moves them all at once and
    fills the per-agent outcome (``reward``, ``arrived``, ``crashed``, ``corner``, ``band``)."""

    cdef readonly int n
    cdef readonly bint grid
    cdef readonly int step_count
    cdef readonly bint swarm_in_band
    cdef readonly bint truncated
    cdef int _max_steps
    cdef double _width, _height, _step_length, _reach
    cdef double _goal, _crash, _corner_cost, _r_swarm, _r_a_swarm, _min_dis, _max_dis
    cdef double _shaping_gamma
    cdef bint _swarm, _a_swarm_distance, _tracks_band, _tracks_cells, _tracks_progress
    cdef int _rule
    cdef double[:, ::1] _rects
    cdef double[:, ::1] _segments
    cdef double[:, ::1] _goals
    cdef unsigned char[:, ::1] _goal_cell
    cdef double[:, ::1] pos
    cdef unsigned char[::1] active
    cdef int[::1] _kind
    cdef double[:, ::1] _dir
    cdef double[:, ::1] _move_d
    cdef unsigned char[::1] _moving
    cdef unsigned char[::1] _will_arrive
    cdef double[::1] reward
    cdef unsigned char[::1] arrived
    cdef unsigned char[::1] crashed
    cdef unsigned char[::1] corner
    cdef signed char[::1] band
    """Eq. 14 for each agent's nearest travelling neighbour: 1 in band, 0 out, -1 alone."""
    cdef signed char[::1] _band_before_in
    cdef double[::1] _band_before_d
    cdef signed char[::1] _band_after_in
    cdef double[::1] _band_after_d
    cdef double[::1] _band_now_d
    cdef unsigned char[:, :, ::1] _visited
    cdef unsigned char[::1] _among
    cdef unsigned char[::1] _stays
    cdef int[::1] _claims
    cdef double[:, ::1] _field
    cdef double _spacing
    cdef double[::1] _best
    cdef unsigned char[::1] _nearer

    def __init__(self, world, rewards, double shaping_gamma):
        self.n = len(world.starts)
        self.grid = world.space == "grid"
        self._width = world.width
        self._height = world.height
        self._max_steps = world.max_steps
        self._step_length = world.step_length
        self._reach = 2.0 * world.agent_radius
        self._goal = rewards.goal
        self._crash = rewards.crash
        self._corner_cost = rewards.crash if rewards.corner is None else rewards.corner
        self._swarm = rewards.swarm
        self._rule = _RULES[rewards.swarm_rule]
        self._r_swarm = rewards.r_swarm
        self._r_a_swarm = rewards.r_a_swarm
        self._a_swarm_distance = rewards.a_swarm_distance
        self._min_dis = rewards.min_dis
        self._max_dis = rewards.max_dis
        self._shaping_gamma = shaping_gamma
        self._tracks_band = self._swarm and self._rule in (TRANSITION, SHAPING)
        self._tracks_cells = self._swarm and self._rule == NEW_CELL
        self._tracks_progress = False
        self._rects = np.array([o.bounds for o in world.obstacles], dtype=np.float64).reshape(-1, 4)
        self._segments = np.array(
            [[a[0], a[1], b[0], b[1]] for a, b in world.walls], dtype=np.float64
        ).reshape(-1, 4)
        self._goals = np.array([g.bounds for g in world.goals], dtype=np.float64).reshape(-1, 4)
        cells = np.zeros((world.width + 2, world.height + 2), dtype=np.uint8)
        for g in world.goals:
            for x in range(math.ceil(g.x[0]), math.floor(g.x[1]) + 1):
                for y in range(math.ceil(g.y[0]), math.floor(g.y[1]) + 1):
                    if 0 <= x <= world.width + 1 and 0 <= y <= world.height + 1:
                        cells[x, y] = 1
        self._goal_cell = cells
        n = self.n
        self.pos = np.zeros((n, 2))
        self.active = np.zeros(n, dtype=np.uint8)
        self._kind = np.full(n, STAY, dtype=np.int32)
        self._dir = np.zeros((n, 2))
        self._move_d = np.zeros((n, 2))
        self._moving = np.zeros(n, dtype=np.uint8)
        self._will_arrive = np.zeros(n, dtype=np.uint8)
        self.reward = np.zeros(n)
        self.arrived = np.zeros(n, dtype=np.uint8)
        self.crashed = np.zeros(n, dtype=np.uint8)
        self.corner = np.zeros(n, dtype=np.uint8)
        self.band = np.full(n, -1, dtype=np.int8)
        self._band_before_in = np.full(n, -1, dtype=np.int8)
        self._band_before_d = np.zeros(n)
        self._band_after_in = np.full(n, -1, dtype=np.int8)
        self._band_after_d = np.zeros(n)
        self._band_now_d = np.zeros(n)
        self._among = np.zeros(n, dtype=np.uint8)
        self._stays = np.zeros(n, dtype=np.uint8)
        self._claims = np.zeros(n, dtype=np.int32)
        self._visited = np.zeros(
            (n if self._tracks_cells else 0, world.width + 1, world.height + 1), dtype=np.uint8
        )
        self._field = np.zeros((0, 0))
        self._spacing = 1.0
        self._best = np.full(n, np.inf)
        self._nearer = np.zeros(n, dtype=np.uint8)
        self.step_count = 0
        self.swarm_in_band = False
        self.truncated = False

    # --- Python API ------------------------------------------------------------------------------

    def reset(self, starts):
        """Every agent on its start, travelling."""
        cdef int i
        for i in range(self.n):
            self.pos[i, 0] = float(starts[i][0])
            self.pos[i, 1] = float(starts[i][1])
            self.active[i] = 1
            self._kind[i] = STAY
        self.step_count = 0
        self.truncated = False
        self.swarm_in_band = self._all_in_band()
        self._band_states(self._band_before_in, self._band_before_d, 0)
        if self._tracks_cells:
            self._visited[:, :, :] = 0
            for i in range(self.n):
                self._visit(i)
        if self._tracks_progress:
            for i in range(self.n):
                self._best[i] = self._goal_distance(i)
                self._nearer[i] = 0

    def set_goal_distance_field(self, field, double spacing):
        """The distance to the goal at the nodes (k * spacing, l * spacing): field[k, l]
        (inf where no route leads); ``swarm_rule: progress`` judges progress by it."""
        if spacing <= 0.0:
            raise ValueError(f"spacing must be > 0, got {spacing}")
        self._field = np.ascontiguousarray(field, dtype=np.float64)
        self._spacing = spacing
        self._tracks_progress = self._swarm and self._rule == PROGRESS

    def goal_distance(self, int i):
        """Agent i's distance to the goal by the field: on the grid its cell's; on the plane the
        min over the four nodes around it of the node's distance plus the straight line to it
        (inf without a field or a route)."""
        return self._goal_distance(i)

    def position(self, int i):
        return (self.pos[i, 0], self.pos[i, 1])

    def is_active(self, int i):
        return bool(self.active[i])

    def set_action(self, int i, action):
        """Agent i's action for the next step: None (stay), a move index 0-3, or on the
        continuous arena a direction (dx, dy)."""
        cdef double dx, dy
        if action is None:
            self._kind[i] = STAY
        elif isinstance(action, tuple):
            if self.grid:
                raise TypeError(f"agent_{i}: a grid move is an index 0-3, got {action!r}")
            dx = float(action[0])
            dy = float(action[1])
            if not (isfinite(dx) and isfinite(dy)):
                raise ValueError(f"direction must be finite, got {action!r}")
            self._kind[i] = DIRECTION
            self._dir[i, 0] = dx
            self._dir[i, 1] = dy
        else:
            self._kind[i] = _move_index(action)

    def outcome(self, int i):
        """(reward, arrived, crashed, corner, band) of agent i in the latest step; band is True
        or False for Eq. 14, None when it travelled alone."""
        b = self.band[i]
        return (self.reward[i], bool(self.arrived[i]), bool(self.crashed[i]),
                bool(self.corner[i]), None if b < 0 else bool(b))

    def nearest_distance(self, int i, among):
        """D of Eq. 13 from agent i to its nearest other agent of ``among`` (indices); None if
        there is none."""
        cdef int j
        for j in range(self.n):
            self._among[j] = 0
        for j in among:
            self._among[j] = 1
        cdef double d = self._nearest(i, &self._among[0])
        return None if d < 0.0 else d

    def wall_contact(self, double px, double py, double dx, double dy):
        """The first t in [0, 1] at which the move p + t d leaves the arena or touches an obstacle
        or wall; None if it touches none."""
        cdef double t = self._wall_t(px, py, dx, dy)
        return None if t < 0.0 else t

    def goal_entry(self, double px, double py, double dx, double dy):
        """The first t in [0, 1] at which the move p + t d enters a goal area; None if never."""
        cdef double t = self._goal_t(px, py, dx, dy)
        return None if t < 0.0 else t

    def step(self):
        """Move every travelling agent at once with the actions set, and hand out the rewards."""
        cdef int i, j, n = self.n
        cdef int travelling = 0
        for i in range(n):
            travelling += self.active[i]
            self.reward[i] = 0.0
            self.arrived[i] = self.crashed[i] = self.corner[i] = 0
            self.band[i] = -1
        if travelling == 0:
            raise RuntimeError("step() on a finished episode: call reset()")
        if self.grid:
            self._move_grid(travelling)
        else:
            self._move_continuous(travelling)
        for i in range(n):
            if self.active[i] and self._moving[i]:
                self.pos[i, 0] = self.pos[i, 0] + self._move_d[i, 0]
                self.pos[i, 1] = self.pos[i, 1] + self._move_d[i, 1]
        self.step_count += 1
        cdef double crash
        for i in range(n):
            if not self.active[i]:
                continue
            self.arrived[i] = self._will_arrive[i]
            crash = 0.0
            if self.crashed[i]:
                crash = self._corner_cost if self.corner[i] else self._crash
            self.reward[i] = crash + (self._goal if self.arrived[i] else 0.0)
        self._swarm_terms(travelling)
        self.truncated = self.step_count >= self._max_steps
        for i in range(n):
            if self.active[i] and self.arrived[i]:
                self.active[i] = 0
        if self.truncated:
            for i in range(n):
                self.active[i] = 0

    # --- moves ----------------------------------------------------------------------------------

    cdef int _move_grid(self, int travelling) except -1:
        cdef int i, j, n = self.n, a
        cdef double tx, ty
        for i in range(n):
            self._moving[i] = 0
            self._will_arrive[i] = 0
            if not self.active[i] or self._kind[i] == STAY:
                continue
            a = self._kind[i]
            tx = self.pos[i, 0] + _MOVES[a][0]
            ty = self.pos[i, 1] + _MOVES[a][1]
            if 1 <= tx <= self._width and 1 <= ty <= self._height:
                self._moving[i] = 1
                self._move_d[i, 0] = _MOVES[a][0]
                self._move_d[i, 1] = _MOVES[a][1]
            else:
                self.crashed[i] = 1
        if travelling > 1:
            self._grid_collisions()
        for i in range(n):
            if not self.active[i]:
                continue
            if self._moving[i]:
                tx = self.pos[i, 0] + self._move_d[i, 0]
                ty = self.pos[i, 1] + self._move_d[i, 1]
            else:
                tx = self.pos[i, 0]
                ty = self.pos[i, 1]
            if self._goal_cell[<Py_ssize_t>tx, <Py_ssize_t>ty]:
                self._will_arrive[i] = 1
        return 0

    cdef int _grid_collisions(self) except -1:
        """A move into a cell another agent also moves into, into the cell of an agent that
        stays, or a swap of two agents' cells is an agent crash; resolved until none is left."""
        cdef int i, j, n = self.n, claims
        cdef bint changed = True, blocked
        cdef double tx, ty, ux, uy
        cdef unsigned char[::1] stays = self._stays
        cdef int[::1] targets_x = self._claims
        while changed:
            changed = False
            # who stays, as of the start of this pass
            for i in range(n):
                stays[i] = self.active[i] and not self._moving[i]
            for i in range(n):
                targets_x[i] = 0
                if not (self.active[i] and self._moving[i]):
                    continue
                tx = self.pos[i, 0] + self._move_d[i, 0]
                ty = self.pos[i, 1] + self._move_d[i, 1]
                claims = 0
                for j in range(n):
                    if self.active[j] and self._moving[j] and (
                        self.pos[j, 0] + self._move_d[j, 0] == tx
                        and self.pos[j, 1] + self._move_d[j, 1] == ty
                    ):
                        claims += 1
                targets_x[i] = claims
            for i in range(n):
                if not (self.active[i] and self._moving[i]) or targets_x[i] == 0:
                    continue
                tx = self.pos[i, 0] + self._move_d[i, 0]
                ty = self.pos[i, 1] + self._move_d[i, 1]
                blocked = targets_x[i] > 1
                if not blocked:
                    for j in range(n):
                        if stays[j] and self.pos[j, 0] == tx and self.pos[j, 1] == ty:
                            blocked = True
                            break
                if not blocked:
                    for j in range(n):
                        if j == i or not (self.active[j] and self._moving[j]):
                            continue
                        ux = self.pos[j, 0] + self._move_d[j, 0]
                        uy = self.pos[j, 1] + self._move_d[j, 1]
                        if (tx == self.pos[j, 0] and ty == self.pos[j, 1]
                                and ux == self.pos[i, 0] and uy == self.pos[i, 1]):
                            blocked = True  # a swap
                            break
                if blocked:
                    self._moving[i] = 0
                    self.crashed[i] = 1
                    changed = True
        return 0

    cdef int _move_continuous(self, int travelling) except -1:
        cdef int i, n = self.n, k
        cdef double dx, dy, norm, scale, px, py, t_wall, t_goal
        for i in range(n):
            self._moving[i] = 0
            self._will_arrive[i] = 0
            if not self.active[i] or self._kind[i] == STAY:
                continue
            k = self._kind[i]
            if k == DIRECTION:
                dx = self._dir[i, 0]
                dy = self._dir[i, 1]
            else:
                dx = <double>_MOVES[k][0]
                dy = <double>_MOVES[k][1]
            norm = _hypot(dx, dy)
            if norm == 0.0:
                continue
            scale = self._step_length / norm
            dx = dx * scale
            dy = dy * scale
            px = self.pos[i, 0]
            py = self.pos[i, 1]
            t_wall = self._wall_t(px, py, dx, dy)
            t_goal = self._goal_t(px, py, dx, dy)
            if t_goal >= 0.0 and (t_wall < 0.0 or t_goal <= t_wall):
                # arrives: stops where its path enters the goal
                self._will_arrive[i] = 1
                self._moving[i] = 1
                self._move_d[i, 0] = dx * t_goal
                self._move_d[i, 1] = dy * t_goal
            elif t_wall >= 0.0:
                self.crashed[i] = 1
                if (dx != 0.0 and dy != 0.0 and self._wall_t(px, py, dx, 0.0) >= 0.0
                        and self._wall_t(px, py, 0.0, dy) >= 0.0):
                    self.corner[i] = 1
            else:
                self._moving[i] = 1
                self._move_d[i, 0] = dx
                self._move_d[i, 1] = dy
        if travelling > 1:
            self._continuous_collisions()
        return 0

    cdef int _continuous_collisions(self) except -1:
        """Two agents whose centres come closer than 2 * agent_radius at any moment of the step
        crash: each of them that moved stays where it was. Resolved until no pair conflicts."""
        cdef int i, j, c, n = self.n
        cdef bint changed = True
        cdef double dax, day, dbx, dby
        while changed:
            changed = False
            for i in range(n):
                if not self.active[i]:
                    continue
                for j in range(i + 1, n):
                    if not self.active[j]:
                        continue
                    if not self._moving[i] and not self._moving[j]:
                        continue
                    dax = self._move_d[i, 0] if self._moving[i] else 0.0
                    day = self._move_d[i, 1] if self._moving[i] else 0.0
                    dbx = self._move_d[j, 0] if self._moving[j] else 0.0
                    dby = self._move_d[j, 1] if self._moving[j] else 0.0
                    if _closest_approach(self.pos[i, 0], self.pos[i, 1], dax, day,
                                         self.pos[j, 0], self.pos[j, 1], dbx, dby) < self._reach:
                        for c in (i, j):
                            if self._moving[c]:
                                self._moving[c] = 0
                                self._will_arrive[c] = 0
                                self.crashed[c] = 1
                        changed = True
        return 0

    cdef double _wall_t(self, double px, double py, double dx, double dy) noexcept:
        cdef double first = _NONE, t, hit, ex = px + dx, ey = py + dy, v
        cdef Py_ssize_t r
        if not (0.0 <= ex <= self._width and 0.0 <= ey <= self._height):
            t = 1.0
            if dx > 0.0:
                v = (self._width - px) / dx
                if v < t:
                    t = v
            elif dx < 0.0:
                v = (0.0 - px) / dx
                if v < t:
                    t = v
            if dy > 0.0:
                v = (self._height - py) / dy
                if v < t:
                    t = v
            elif dy < 0.0:
                v = (0.0 - py) / dy
                if v < t:
                    t = v
            first = 0.0 if 0.0 > t else t  # max(t, 0.0)
        for r in range(self._rects.shape[0]):
            hit = _rect_entry(px, py, dx, dy, self._rects[r, 0], self._rects[r, 1],
                              self._rects[r, 2], self._rects[r, 3])
            if hit >= 0.0 and (first < 0.0 or hit < first):
                first = hit
        for r in range(self._segments.shape[0]):
            hit = _segment_t(px, py, dx, dy, self._segments[r, 0], self._segments[r, 1],
                             self._segments[r, 2], self._segments[r, 3])
            if hit >= 0.0 and (first < 0.0 or hit < first):
                first = hit
        return first

    cdef double _goal_t(self, double px, double py, double dx, double dy) noexcept:
        cdef double first = _NONE, t
        cdef Py_ssize_t g
        for g in range(self._goals.shape[0]):
            t = _rect_entry(px, py, dx, dy, self._goals[g, 0], self._goals[g, 1],
                            self._goals[g, 2], self._goals[g, 3])
            if t >= 0.0 and (first < 0.0 or t < first):
                first = t
        return first

    # --- Eq. 13-15 ------------------------------------------------------------------------------

    cdef double _nearest(self, int i, unsigned char* among) except? -2.0:
        """D of Eq. 13 from agent i to its nearest other agent of ``among``; -1 if alone."""
        cdef double best = -1.0, d
        cdef int j
        for j in range(self.n):
            if j != i and among[j]:
                d = _hypot(self.pos[i, 0] - self.pos[j, 0], self.pos[i, 1] - self.pos[j, 1])
                if best < 0.0 or d < best:
                    best = d
        return best

    cdef int _band_states(self, signed char[::1] inside, double[::1] dist, bint exclude_arrived) except -1:
        """Per agent travelling (and with ``exclude_arrived`` not arriving now): Eq. 14 among
        those agents, or -1 when it is alone or not among them."""
        cdef int i, count = 0
        cdef unsigned char[::1] among = self._among
        for i in range(self.n):
            among[i] = self.active[i] and not (exclude_arrived and self.arrived[i])
            count += among[i]
        cdef double d
        for i in range(self.n):
            inside[i] = -1
            if among[i] and count > 1:
                d = self._nearest(i, &among[0])
                dist[i] = d
                inside[i] = self._min_dis <= d <= self._max_dis  # Eq. 14
        return 0

    cdef bint _all_in_band(self) except -1:
        cdef int i, count = 0
        for i in range(self.n):
            count += self.active[i]
        if count < 2:
            return False
        self._band_states(self._band_after_in, self._band_after_d, 0)
        for i in range(self.n):
            if self.active[i] and self._band_after_in[i] != 1:
                return False
        return True

    cdef double _term(self, bint inside, double d) noexcept:
        """The swarm term: r_swarm in band, r_a-swarm (or r_a-swarm * D) out of it."""
        if inside:
            return self._r_swarm
        return self._r_a_swarm * d if self._a_swarm_distance else self._r_a_swarm

    cdef double _potential(self, signed char inside, double d) noexcept:
        """Phi of ``swarm_rule: shaping``: 0 when alone or arrived."""
        return 0.0 if inside < 0 else self._term(inside, d)

    cdef int _visit(self, int i) except -1:
        cdef Py_ssize_t cx, cy
        if self.grid:
            cx = <Py_ssize_t>self.pos[i, 0]
            cy = <Py_ssize_t>self.pos[i, 1]
        else:
            cx = <Py_ssize_t>floor(self.pos[i, 0])
            cy = <Py_ssize_t>floor(self.pos[i, 1])
        cdef bint new = not self._visited[i, cx, cy]
        self._visited[i, cx, cy] = 1
        return new

    cdef bint _visited_now(self, int i) noexcept:
        cdef Py_ssize_t cx, cy
        if self.grid:
            cx = <Py_ssize_t>self.pos[i, 0]
            cy = <Py_ssize_t>self.pos[i, 1]
        else:
            cx = <Py_ssize_t>floor(self.pos[i, 0])
            cy = <Py_ssize_t>floor(self.pos[i, 1])
        return self._visited[i, cx, cy]

    cdef double _goal_distance(self, int i) noexcept:
        cdef Py_ssize_t kx, ky, cx, cy, nx = self._field.shape[0], ny = self._field.shape[1]
        cdef double x = self.pos[i, 0], y = self.pos[i, 1], s = self._spacing, best = INFINITY, d
        if nx == 0:
            return INFINITY
        if self.grid:
            return self._field[<Py_ssize_t>x, <Py_ssize_t>y]
        kx = <Py_ssize_t>floor(x / s)
        ky = <Py_ssize_t>floor(y / s)
        for cx in range(kx, kx + 2):
            for cy in range(ky, ky + 2):
                if 0 <= cx < nx and 0 <= cy < ny and isfinite(self._field[cx, cy]):
                    d = self._field[cx, cy] + _hypot(x - cx * s, y - cy * s)
                    if d < best:
                        best = d
        return best

    cdef int _swarm_terms(self, int travelling) except -1:
        """The band after the moves among the agents travelling at the start of the step, and
        the swarm term of ``rewards.swarm_rule`` (see ``swarm_nf_ros.world.base``)."""
        cdef int i
        cdef double d
        cdef bint together = travelling > 1
        if together:
            self._band_states(self.band, self._band_now_d, 0)
            self.swarm_in_band = True
            for i in range(self.n):
                if self.active[i] and self.band[i] != 1:
                    self.swarm_in_band = False
        else:
            self.swarm_in_band = False
        if self._tracks_band:
            self._band_states(self._band_after_in, self._band_after_d, 1)
        if self._tracks_progress:
            for i in range(self.n):
                self._nearer[i] = 0
                if self.active[i]:
                    d = self._goal_distance(i)
                    if d < self._best[i]:
                        self._nearer[i] = 1
                        self._best[i] = d
        if self._swarm:
            for i in range(self.n):
                if not self.active[i]:
                    continue
                if together:
                    if self._rule == PRINTED:
                        self.reward[i] += self._term(self.band[i], self._band_now_d[i])  # Eq. 15
                    elif self._rule == TRANSITION:
                        if self._band_before_in[i] >= 0 and self.band[i] != self._band_before_in[i]:
                            self.reward[i] += self._term(self.band[i], self._band_now_d[i])
                    elif self._rule == NEW_CELL:
                        if not self._visited_now(i):
                            self.reward[i] += self._term(self.band[i], self._band_now_d[i])
                    elif self._rule == PROGRESS:
                        if self._nearer[i]:
                            self.reward[i] += self._term(self.band[i], self._band_now_d[i])
                if self._rule == SHAPING:
                    self.reward[i] += (
                        self._shaping_gamma
                        * self._potential(self._band_after_in[i], self._band_after_d[i])
                        - self._potential(self._band_before_in[i], self._band_before_d[i])
                    )
        if self._tracks_band:
            self._band_before_in[:] = self._band_after_in
            self._band_before_d[:] = self._band_after_d
        if self._tracks_cells:
            for i in range(self.n):
                if self.active[i]:
                    self._visit(i)
        return 0


cdef int _move_index(action) except -9:
    """A move index 0-3 as the Python tuple MOVES[action] would take it (negative from the end)."""
    cdef Py_ssize_t k = _index(action)
    if k < -4 or k > 3:
        raise IndexError(f"move index {action!r} out of range (0-3)")
    return k + 4 if k < 0 else k
