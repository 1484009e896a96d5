import math

import pytest

from swarm_nf_ros.config import Rect, RewardConfig, WorldConfig
from swarm_nf_ros.scenarios import get_scenario
from swarm_nf_ros.world import ContinuousWorld, make_world

S = math.sqrt(0.5)


def _world(starts, obstacles=(), walls=(), goal=((35, 36), (35, 36)), radius=0.25, **rewards):
    cfg = WorldConfig(
        space="continuous",
        starts=tuple((float(x), float(y)) for x, y in starts),
        goals=(Rect(x=tuple(map(float, goal[0])), y=tuple(map(float, goal[1]))),),
        obstacles=tuple(Rect(x=o[0], y=o[1]) for o in obstacles),
        walls=walls,
        agent_radius=radius,
        max_steps=100,
    )
    env = ContinuousWorld(cfg, RewardConfig(crash=-10.0, corner=-20.0, **rewards))
    env.reset(seed=0)
    return env


def test_moves_one_step_length_in_any_direction():
    env = _world([(5, 5)])
    obs, rew, _, _, info = env.step({"agent_0": (3.0, 4.0)})
    assert obs["agent_0"] == pytest.approx((5.6, 5.8)) and rew["agent_0"] == 0.0
    obs, _, _, _, _ = env.step({"agent_0": 2})  # a grid index is that axis direction: left
    assert obs["agent_0"] == pytest.approx((4.6, 5.8))
    obs, rew, _, _, info = env.step({"agent_0": (0.0, 0.0)})  # stays, no crash
    assert obs["agent_0"] == pytest.approx((4.6, 5.8)) and not info["agent_0"].crash


def test_leaving_the_arena_is_a_crash_and_the_agent_stays():
    env = _world([(0.5, 5)])
    obs, rew, _, _, info = env.step({"agent_0": (-1.0, 0.0)})
    assert obs["agent_0"] == (0.5, 5.0) and rew["agent_0"] == -10.0
    assert info["agent_0"].crash and not info["agent_0"].corner
    # Ending exactly on the boundary is inside the closed square.
    env = _world([(1.0, 5)])
    obs, rew, _, _, _ = env.step({"agent_0": (-1.0, 0.0)})
    assert obs["agent_0"] == (0.0, 5.0) and rew["agent_0"] == 0.0


def test_a_corner_crash_is_blocked_on_both_axes():
    env = _world([(0.5, 0.5)])
    _, rew, _, _, info = env.step({"agent_0": (-1.0, -1.0)})
    assert rew["agent_0"] == -20.0 and info["agent_0"].corner
    # Diagonally into one wall only: an ordinary crash.
    env = _world([(0.5, 5)])
    _, rew, _, _, info = env.step({"agent_0": (-1.0, 1.0)})
    assert rew["agent_0"] == -10.0 and not info["agent_0"].corner
    # The inside corner of an obstacle against the arena wall.
    env = _world([(10.5, 0.5)], obstacles=[((11.0, 12.0), (0.0, 5.0))])
    _, rew, _, _, info = env.step({"agent_0": (1.0, -1.0)})
    assert rew["agent_0"] == -20.0 and info["agent_0"].corner


@pytest.mark.parametrize("angle_deg", [0.01, 1.0, 45.0, 89.0, 90.0])
def test_no_tunnelling_through_a_thin_obstacle_or_a_wall_segment(angle_deg):
    a = math.radians(angle_deg)
    d = (math.sin(a), math.cos(a))
    start = (10.0 - 0.5 * math.sin(a), 5.0)
    for kwargs in (
        {"obstacles": [((10.0, 10.0), (0.0, 20.0))]},
        {"walls": (((10.0, 0.0), (10.0, 20.0)),)},
    ):
        env = _world([start], **kwargs)
        obs, rew, _, _, info = env.step({"agent_0": d})
        assert info["agent_0"].crash and obs["agent_0"] == start


def test_a_diagonal_wall_segment_blocks_a_move_across_it():
    env = _world([(5, 5)], walls=(((5.0, 6.0), (6.0, 5.0)),))
    obs, _, _, _, info = env.step({"agent_0": (1.0, 1.0)})
    assert info["agent_0"].crash and obs["agent_0"] == (5.0, 5.0)
    obs, _, _, _, info = env.step({"agent_0": (-1.0, -1.0)})
    assert not info["agent_0"].crash


def test_arrival_stops_where_the_path_enters_the_goal():
    env = _world([(34.5, 35.5)])
    obs, rew, term, _, _ = env.step({"agent_0": (1.0, 0.0)})
    assert term["agent_0"] and rew["agent_0"] == 100.0
    assert obs["agent_0"] == pytest.approx((35.0, 35.5)) and env.agents == []


def test_a_path_through_the_goal_corner_arrives_even_if_it_ends_outside():
    env = _world([(34.4, 34.6)], goal=((35, 36), (35, 36)))
    # From (34.4, 34.6) along (1, 1)/sqrt2: passes (35, 35.2), ends near (35.11, 35.31) -> in.
    obs, _, term, _, _ = env.step({"agent_0": (1.0, 1.0)})
    assert term["agent_0"] and obs["agent_0"][0] == pytest.approx(35.0)


def test_agents_crossing_paths_crash_even_when_their_end_points_are_apart():
    # Agent 0 goes right through (6, 5) at t = 0.5; agent 1 goes down through it at t = 0.5.
    env = _world([(5.5, 5), (6, 5.5)])
    obs, rew, _, _, info = env.step({"agent_0": (1.0, 0.0), "agent_1": (0.0, -1.0)})
    assert info["agent_0"].crash and info["agent_1"].crash
    assert obs == {"agent_0": (5.5, 5.0), "agent_1": (6.0, 5.5)}
    assert rew == {"agent_0": -10.0, "agent_1": -10.0}


def test_moving_into_a_staying_agent_crashes_only_the_mover():
    env = _world([(5, 5), (6.2, 5)])
    obs, rew, _, _, info = env.step({"agent_0": (1.0, 0.0), "agent_1": None})
    assert info["agent_0"].crash and not info["agent_1"].crash and rew["agent_1"] == 0.0


def test_following_an_agent_that_moves_away_is_allowed():
    env = _world([(5, 5), (6, 5)])
    obs, _, _, _, info = env.step({"agent_0": (1.0, 0.0), "agent_1": (1.0, 0.0)})
    assert not info["agent_0"].crash and obs["agent_0"] == (6.0, 5.0)


def test_table_ii_swarm_terms_pay_minus_the_distance_out_of_band():
    env = _world([(5, 5), (8, 5)], swarm=True, swarm_rule="printed", a_swarm_distance=True)
    _, rew, _, _, _ = env.step({"agent_0": (-1.0, 0.0), "agent_1": (1.0, 0.0)})
    assert rew == {"agent_0": pytest.approx(-5.0), "agent_1": pytest.approx(-5.0)}
    _, rew, _, _, _ = env.step({"agent_0": (1.0, 0.0), "agent_1": (-1.0, 0.0)})
    assert rew == {"agent_0": 1.0, "agent_1": 1.0}  # D = 3: in band


def test_transition_rule_with_distance_penalty_on_leaving_the_band():
    env = _world([(5, 5), (7, 5)], swarm=True, swarm_rule="transition", a_swarm_distance=True)
    _, rew, _, _, _ = env.step({"agent_0": (0.0, 1.0), "agent_1": (0.0, 1.0)})
    assert rew == {"agent_0": 0.0, "agent_1": 0.0}  # stays in band
    _, rew, _, _, _ = env.step({"agent_0": (-1.0, 0.0), "agent_1": (1.0, 0.0)})
    assert rew == {"agent_0": pytest.approx(-4.0), "agent_1": pytest.approx(-4.0)}
    _, rew, _, _, _ = env.step({"agent_0": (1.0, 0.0), "agent_1": None})
    assert rew == {"agent_0": pytest.approx(1.0), "agent_1": pytest.approx(1.0)}


def test_shortest_route_goes_around_the_walls():
    open_ = get_scenario("paper-I-individual")
    maze = get_scenario("paper-II-individual")
    env = make_world(open_.world, open_.rewards)
    # (1, 1) to the goal corner (35, 35) in a straight line.
    assert env.shortest_length((1.0, 1.0)) == pytest.approx(34 * math.sqrt(2), abs=1e-4)
    assert env.shortest_steps() == [49, 48]
    maze_env = make_world(maze.world, maze.rewards)
    assert maze_env.shortest_length((1.0, 1.0)) > env.shortest_length((1.0, 1.0)) + 20


MAZE = (((8.0, 9.0), (0.0, 28.0)), ((17.0, 18.0), (8.0, 36.0)), ((26.0, 27.0), (0.0, 28.0)))


def test_goal_distance_follows_the_free_space_around_obstacles():
    open_arena = _world([(1, 1), (2, 1)], swarm=True, swarm_rule="progress")
    straight = math.hypot(34.0, 34.0)
    assert straight <= open_arena.goal_distance("agent_0") <= straight * 1.001  # diagonal: exact
    maze = _world([(1, 1), (2, 1)], obstacles=MAZE, swarm=True, swarm_rule="progress")
    shortest = maze.shortest_steps()[0]
    assert shortest * 0.98 <= maze.goal_distance("agent_0") <= shortest * 1.09
    # inside the last corridor, beyond the third wall, the goal is near
    assert maze.goal_distance("agent_0") > 3 * straight / 2
    blocked = _world([(1, 1), (2, 1)], swarm=False)
    assert blocked.goal_distance("agent_0") == math.inf  # no field without the progress rule


def test_progress_rule_pays_the_swarm_term_only_when_nearer_than_ever():
    env = _world([(1, 1), (3, 1)], swarm=True, swarm_rule="progress", r_swarm=0.5, r_a_swarm=-0.5)
    towards = (1.0, 1.0)
    _, rew, _, _, _ = env.step({"agent_0": towards, "agent_1": towards})
    assert rew == {"agent_0": 0.5, "agent_1": 0.5}
    away = (-1.0, -1.0)
    _, rew, _, _, _ = env.step({"agent_0": away, "agent_1": away})
    assert rew == {"agent_0": 0.0, "agent_1": 0.0}
