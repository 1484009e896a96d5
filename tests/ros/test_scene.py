"""The scene of /swarm/markers as plain shapes (no ROS)."""

import math

import pytest

from swarm_nf_ros.config import Rect, WorldConfig
from swarm_nf_ros.ros.scene import TRAIL, Kind, Scene
from swarm_nf_ros.scenarios import resolve


def _by(shapes):
    return {(s.ns, s.id): s for s in shapes}


def test_the_arena_of_the_grid_and_of_the_maze():
    grid = resolve("paper-b-swarm", None, [])
    arena = _by(Scene(grid.world, grid.rewards).arena())
    bounds = arena[("arena", 0)]
    assert bounds.kind is Kind.LINE_STRIP
    xs = {p[0] for p in bounds.points}
    assert xs == {0.5, grid.world.width + 0.5}  # cells 1..width drawn as unit squares
    (goal,) = grid.world.goals
    box = arena[("arena", 1)]
    assert box.kind is Kind.CUBE and box.colour[3] < 1  # translucent
    assert box.scale[0] == goal.x[1] - goal.x[0] + 1
    maze = resolve("paper-II-swarm", None, [])
    shapes = Scene(maze.world, maze.rewards).arena()
    cubes = [s for s in shapes if s.kind is Kind.CUBE]
    assert len(cubes) == len(maze.world.goals) + len(maze.world.obstacles) == 4
    for ob, cube in zip(maze.world.obstacles, cubes[1:]):
        assert cube.position[:2] == ((ob.x[0] + ob.x[1]) / 2, (ob.y[0] + ob.y[1]) / 2)
    walled = WorldConfig(space="continuous", width=10, height=10, starts=((1.0, 1.0),),
                         goals=(Rect(x=(8.0, 9.0), y=(8.0, 9.0)),),
                         walls=(((5.0, 0.0), (5.0, 6.0)),))
    lines = [s for s in Scene(walled, maze.rewards).arena() if s.kind is Kind.LINE_LIST]
    assert [s.points for s in lines] == [((5.0, 0.0, 0.0), (5.0, 6.0, 0.0))]


def test_a_frame_draws_each_agent_its_band_the_centre_and_a_short_trail():
    sc = resolve("paper-b-swarm", None, [])
    scene = Scene(sc.world, sc.rewards)
    scene.start_episode()
    route = [((1.0 + k, 1.0), (3.0, 1.0 + k)) for k in range(TRAIL + 5)]
    for positions in route:
        scene.step(positions)
    shapes = _by(scene.frame(route[-1]))
    assert {ns for ns, _ in shapes} == {"agents", "labels", "band", "centre", "trails"}
    for i in range(2):
        sphere = shapes[("agents", i)]
        assert sphere.kind is Kind.SPHERE and sphere.position[:2] == route[-1][i]
        assert shapes[("labels", i)].text == str(i)
        radii = [max(math.hypot(x, y) for x, y, _ in shapes[("band", 2 * i + k)].points)
                 for k in range(2)]
        assert radii == pytest.approx([sc.rewards.min_dis, sc.rewards.max_dis])
        trail = shapes[("trails", i)].points
        assert [p[:2] for p in trail] == [r[i] for r in route[-TRAIL:]]
    centre = shapes[("centre", 0)]
    assert centre.position[:2] == ((route[-1][0][0] + 3.0) / 2, (1.0 + route[-1][1][1]) / 2)
    scene.arrived(1)  # arrived: faded, out of the centre, its trail stops
    scene.step(((30.0, 1.0), (9.0, 9.0)))
    shapes = _by(scene.frame(((30.0, 1.0), (9.0, 9.0))))
    assert shapes[("agents", 1)].colour[3] < 0.5 and shapes[("agents", 0)].colour[3] == 1
    assert shapes[("centre", 0)].position[:2] == (30.0, 1.0)
    assert shapes[("trails", 1)].points[-1][:2] == route[-1][1]
    scene.start_episode()
    scene.step(((1.0, 1.0), (2.0, 2.0)))
    assert len(_by(scene.frame(((1.0, 1.0), (2.0, 2.0))))[("trails", 0)].points) == 1
