import math

import pytest

from swarm_nf_ros.world.geometry import (
    closest_approach,
    segment_rect_entry,
    segment_segment_t,
)


def test_segment_enters_a_rectangle_where_the_slabs_overlap():
    assert segment_rect_entry((0.0, 0.5), (2.0, 0.0), (1.0, 2.0, 0.0, 1.0)) == pytest.approx(0.5)
    assert segment_rect_entry((0.0, 1.5), (2.0, 0.0), (1.0, 2.0, 0.0, 1.0)) is None
    # Short of the rectangle, or starting inside it.
    assert segment_rect_entry((0.0, 0.5), (0.9, 0.0), (1.0, 2.0, 0.0, 1.0)) is None
    assert segment_rect_entry((1.5, 0.5), (1.0, 1.0), (1.0, 2.0, 0.0, 1.0)) == 0.0


def test_touching_a_closed_rectangle_counts():
    # Ends exactly on the edge, and runs along it.
    assert segment_rect_entry((0.0, 0.5), (1.0, 0.0), (1.0, 2.0, 0.0, 1.0)) == 1.0
    assert segment_rect_entry((0.0, 1.0), (3.0, 0.0), (1.0, 2.0, 0.0, 1.0)) == pytest.approx(1 / 3)


@pytest.mark.parametrize("angle_deg", [0.001, 0.01, 0.5, 30.0, 89.9, 90.0])
def test_no_tunnelling_through_a_zero_width_wall_at_any_angle(angle_deg):
    """A wall of width 0 at x = 1, y in [-1, 1]; a unit move from just left of it, at a grazing
    angle or straight, must meet it (as a degenerate rectangle and as a segment)."""
    a = math.radians(angle_deg)
    p = (1.0 - 0.5 * math.sin(a), 0.0)
    d = (math.sin(a), math.cos(a))  # mostly along the wall for small angles
    t_rect = segment_rect_entry(p, d, (1.0, 1.0, -1.0, 1.0))
    t_seg = segment_segment_t(p, d, (1.0, -1.0), (1.0, 1.0))
    assert t_rect is not None and t_seg is not None
    assert t_rect == pytest.approx(0.5, abs=1e-9) and t_seg == pytest.approx(0.5, abs=1e-9)


def test_a_move_parallel_to_a_wall_does_not_hit_it():
    assert segment_rect_entry((0.0, 0.0), (0.0, 1.0), (0.5, 0.5, -5.0, 5.0)) is None
    assert segment_segment_t((0.0, 0.0), (0.0, 1.0), (0.5, -5.0), (0.5, 5.0)) is None


def test_segments_crossing_touching_and_collinear():
    assert segment_segment_t((0.0, 0.0), (2.0, 2.0), (0.0, 2.0), (2.0, 0.0)) == pytest.approx(0.5)
    assert segment_segment_t((0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (0.0, 2.0)) == 1.0  # touches
    assert segment_segment_t((0.0, 0.0), (0.9, 0.9), (2.0, 0.0), (0.0, 2.0)) is None
    # Collinear: overlapping, and disjoint on the same line.
    assert segment_segment_t((0.0, 0.0), (2.0, 0.0), (1.0, 0.0), (5.0, 0.0)) == pytest.approx(0.5)
    assert segment_segment_t((0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (5.0, 0.0)) is None
    # A move of length 0 lying on a wall.
    assert segment_segment_t((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), (2.0, 0.0)) == 0.0


def test_closest_approach_of_two_moving_points():
    # Head-on: they meet in the middle of the step.
    assert closest_approach((0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (-1.0, 0.0)) == pytest.approx(0.0)
    # Crossing paths one after the other: x moves through (1, 0) at t = 0.5, y is there at 1.
    d = closest_approach((0.5, 0.0), (1.0, 0.0), (1.0, -1.0), (0.0, 1.0))
    assert d == pytest.approx(math.sqrt(0.125))
    # Parallel, side by side: the distance never changes.
    assert closest_approach((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 0.0)) == pytest.approx(1.0)
    # Moving apart: the closest moment is the start.
    assert closest_approach((0.0, 0.0), (-1.0, 0.0), (1.0, 0.0), (1.0, 0.0)) == pytest.approx(1.0)
