import math

import pytest

from swarm_nf_ros.config import Rect, RewardConfig, WorldConfig
from swarm_nf_ros.world.grid import GridWorld

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def _world(starts, goal=((36, 36), (36, 36)), swarm=False, max_steps=100, **rewards):
    cfg = WorldConfig(
        starts=tuple((float(x), float(y)) for x, y in starts),
        goals=(Rect(x=tuple(map(float, goal[0])), y=tuple(map(float, goal[1]))),),
        max_steps=max_steps,
    )
    env = GridWorld(cfg, RewardConfig(swarm=swarm, **rewards))
    env.reset(seed=0)
    return env


def test_moves_and_wall_crash():
    env = _world([(1, 1)])
    obs, rew, term, trunc, info = env.step({"agent_0": UP})
    assert obs["agent_0"] == (1.0, 2.0) and rew["agent_0"] == 0.0 and not info["agent_0"].crash
    obs, rew, _, _, info = env.step({"agent_0": LEFT})
    assert obs["agent_0"] == (1.0, 2.0) and rew["agent_0"] == -1.0 and info["agent_0"].crash
    obs, _, _, _, _ = env.step({"agent_0": RIGHT})
    assert obs["agent_0"] == (2.0, 2.0)
    obs, _, _, _, _ = env.step({"agent_0": DOWN})
    assert obs["agent_0"] == (2.0, 1.0)


def test_arrival_gives_the_goal_reward_and_removes_the_agent():
    env = _world([(35, 36), (1, 1)])
    obs, rew, term, trunc, _ = env.step({"agent_0": RIGHT, "agent_1": UP})
    assert rew["agent_0"] == 100.0 and term["agent_0"] and not term["agent_1"]
    assert env.agents == ["agent_1"]
    obs, _, _, _, _ = env.step({"agent_1": UP})
    assert list(obs) == ["agent_1"]


def test_two_agents_moving_into_one_cell_both_crash():
    env = _world([(1, 1), (3, 1)])
    obs, rew, _, _, info = env.step({"agent_0": RIGHT, "agent_1": LEFT})
    assert obs == {"agent_0": (1.0, 1.0), "agent_1": (3.0, 1.0)}
    assert rew == {"agent_0": -1.0, "agent_1": -1.0}


def test_swapping_cells_is_a_crash():
    env = _world([(1, 1), (2, 1)])
    obs, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": LEFT})
    assert obs == {"agent_0": (1.0, 1.0), "agent_1": (2.0, 1.0)} and rew["agent_0"] == -1.0


def test_following_an_agent_that_moves_away_is_allowed():
    env = _world([(1, 1), (2, 1)])
    obs, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": RIGHT})
    assert obs == {"agent_0": (2.0, 1.0), "agent_1": (3.0, 1.0)} and rew["agent_0"] == 0.0


def test_blocking_cascades_behind_a_wall_crash():
    env = _world([(34, 1), (35, 1), (36, 1)])
    obs, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": RIGHT, "agent_2": RIGHT})
    assert obs == {"agent_0": (34.0, 1.0), "agent_1": (35.0, 1.0), "agent_2": (36.0, 1.0)}
    assert rew == {"agent_0": -1.0, "agent_1": -1.0, "agent_2": -1.0}


def test_moving_into_a_staying_agent_crashes_only_the_mover():
    env = _world([(1, 1), (2, 1)])
    obs, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": None})
    assert obs["agent_0"] == (1.0, 1.0) and rew == {"agent_0": -1.0, "agent_1": 0.0}


def test_swarm_reward_in_and_out_of_band():
    env = _world([(1, 1), (3, 1)], swarm=True)  # D = 2: in [1.5, 3]
    _, rew, _, _, info = env.step({"agent_0": UP, "agent_1": UP})
    assert rew == {"agent_0": 1.0, "agent_1": 1.0} and env.swarm_in_band
    _, rew, _, _, info = env.step({"agent_0": LEFT, "agent_1": RIGHT})  # crash + D = 3
    assert rew == {"agent_0": -1.0 + 1.0, "agent_1": 0.0 + 1.0}
    _, rew, _, _, info = env.step({"agent_0": UP, "agent_1": RIGHT})  # D = sqrt(10)
    assert rew == {"agent_0": -1.0, "agent_1": -1.0} and not info["agent_0"].in_band


def test_swarm_reward_too_close():
    env = _world([(1, 1), (1, 2)], swarm=True)  # D = 1 < 1.5
    _, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": RIGHT})
    assert rew == {"agent_0": -1.0, "agent_1": -1.0}


def test_swarm_distance_with_three_agents_is_to_the_nearest():
    env = _world([(1, 1), (3, 1), (20, 20)], swarm=True)
    assert env.nearest_distance("agent_0", env.agents) == 2.0
    assert env.nearest_distance("agent_2", env.agents) == pytest.approx(math.hypot(17, 19))
    _, rew, _, _, _ = env.step({"agent_0": None, "agent_1": None, "agent_2": None})
    assert rew == {"agent_0": 1.0, "agent_1": 1.0, "agent_2": -1.0}


def test_an_agent_travelling_alone_gets_no_swarm_term():
    env = _world([(35, 36), (1, 1)], swarm=True)
    _, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": UP})
    assert rew["agent_0"] == 100.0 - 1.0  # arrival step still counts the distance
    _, rew, _, _, _ = env.step({"agent_1": UP})
    assert rew == {"agent_1": 0.0}


def test_truncation_at_the_cap():
    env = _world([(1, 1)], max_steps=3)
    for _ in range(2):
        _, _, _, trunc, _ = env.step({"agent_0": LEFT})
        assert not trunc["agent_0"]
    _, _, term, trunc, _ = env.step({"agent_0": LEFT})
    assert trunc["agent_0"] and not term["agent_0"] and env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"agent_0": UP})


def test_reset_returns_to_the_starts():
    env = _world([(1, 4), (3, 1)])
    env.step({"agent_0": UP, "agent_1": UP})
    obs, infos = env.reset()
    assert obs == {"agent_0": (1.0, 4.0), "agent_1": (3.0, 1.0)} and env.step_count == 0
    assert set(infos) == {"agent_0", "agent_1"}


def test_shortest_steps_match_the_paper():
    assert _world([(1, 1)]).shortest_steps() == [70]
    assert _world([(1, 4), (3, 1)], goal=((31, 36), (31, 36))).shortest_steps() == [57, 58]


# --- rewards.swarm_rule ---------------------------------------------------------------------


def test_transition_rule_rewards_entering_and_leaving_only():
    env = _world([(1, 1), (5, 1)], swarm=True, swarm_rule="transition")  # D = 4: out of band
    _, rew, _, _, info = env.step({"agent_0": UP, "agent_1": UP})  # staying out: D = 4
    assert rew == {"agent_0": 0.0, "agent_1": 0.0} and info["agent_0"].in_band is False
    _, rew, _, _, info = env.step({"agent_0": RIGHT, "agent_1": None})  # into band: D = 3
    assert rew == {"agent_0": 1.0, "agent_1": 1.0} and info["agent_0"].in_band
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # staying in band: D = 3
    assert rew == {"agent_0": 0.0, "agent_1": 0.0} and env.swarm_in_band
    _, rew, _, _, _ = env.step({"agent_0": LEFT, "agent_1": UP})  # leaving: D = 4
    assert rew == {"agent_0": -1.0, "agent_1": -1.0} and not env.swarm_in_band


def test_transition_rule_uses_the_configured_magnitudes_and_adds_to_a_crash():
    env = _world(
        [(1, 1), (5, 1)], swarm=True, swarm_rule="transition", r_swarm=0.1, r_a_swarm=-0.1
    )
    _, rew, _, _, _ = env.step({"agent_0": LEFT, "agent_1": LEFT})  # crash; into band D = 3
    assert rew == {"agent_0": pytest.approx(-1.0 + 0.1), "agent_1": pytest.approx(0.1)}
    _, rew, _, _, _ = env.step({"agent_0": DOWN, "agent_1": RIGHT})  # crash; leaving D = 4
    assert rew == {"agent_0": pytest.approx(-1.0 - 0.1), "agent_1": pytest.approx(-0.1)}


def test_transition_rule_starting_in_band_gives_nothing_for_staying():
    env = _world([(1, 1), (3, 1)], swarm=True, swarm_rule="transition")  # D = 2 at the start
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})
    assert rew == {"agent_0": 0.0, "agent_1": 0.0}


def test_transition_rule_gives_nothing_to_an_agent_travelling_alone():
    env = _world([(35, 36), (33, 36)], swarm=True, swarm_rule="transition")  # D = 2
    _, rew, term, _, _ = env.step({"agent_0": RIGHT, "agent_1": DOWN})  # D = sqrt(10): leaving
    assert term["agent_0"] and rew == {"agent_0": 100.0 - 1.0, "agent_1": -1.0}
    _, rew, _, _, info = env.step({"agent_1": DOWN})
    assert rew == {"agent_1": 0.0} and info["agent_1"].in_band is None


def test_shaping_rule_is_gamma_phi_next_minus_phi():
    env = GridWorld(
        WorldConfig(starts=((1.0, 1.0), (5.0, 1.0)), goals=(Rect(x=(36, 36), y=(36, 36)),)),
        RewardConfig(swarm=True, swarm_rule="shaping"),
        gamma=0.9,
    )
    env.reset(seed=0)  # D = 4: Phi = -1
    _, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": None})  # into band: Phi' = 1
    assert rew["agent_0"] == pytest.approx(0.9 * 1 + 1) and rew["agent_1"] == rew["agent_0"]
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # staying in band
    assert rew["agent_0"] == pytest.approx(0.9 - 1)
    _, rew, _, _, _ = env.step({"agent_0": LEFT, "agent_1": UP})  # leaving
    assert rew["agent_0"] == pytest.approx(-0.9 - 1)
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # staying out
    assert rew["agent_0"] == pytest.approx(-0.9 + 1)


def test_shaping_rule_ends_at_phi_zero_on_arrival_and_for_the_one_left_alone():
    env = _world([(35, 36), (33, 36)], swarm=True, swarm_rule="shaping", shaping_gamma=0.5)
    _, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": None})  # Phi was 1 for both
    assert rew == {"agent_0": pytest.approx(100.0 - 1.0), "agent_1": pytest.approx(-1.0)}
    _, rew, _, _, _ = env.step({"agent_1": DOWN})
    assert rew == {"agent_1": 0.0}


def test_shaping_rule_needs_a_gamma():
    cfg = WorldConfig(starts=((1.0, 1.0), (3.0, 1.0)))
    with pytest.raises(ValueError, match="gamma"):
        GridWorld(cfg, RewardConfig(swarm=True, swarm_rule="shaping"))
    assert GridWorld(cfg, RewardConfig(swarm=True, swarm_rule="shaping", shaping_gamma=0.5),
                     gamma=0.9).shaping_gamma == 0.5


def test_new_cell_rule_pays_only_for_cells_not_visited_this_episode():
    env = _world([(1, 1), (3, 1)], swarm=True, swarm_rule="new_cell")  # D = 2: in band
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # new cells, in band
    assert rew == {"agent_0": 1.0, "agent_1": 1.0}
    _, rew, _, _, _ = env.step({"agent_0": DOWN, "agent_1": DOWN})  # back: visited, in band
    assert rew == {"agent_0": 0.0, "agent_1": 0.0}
    _, rew, _, _, _ = env.step({"agent_0": LEFT, "agent_1": RIGHT})  # crash stays; (4,1) new, D=3
    assert rew == {"agent_0": -1.0, "agent_1": 1.0}
    _, rew, _, _, _ = env.step({"agent_0": None, "agent_1": RIGHT})  # (5,1) new, D = 4: out
    assert rew == {"agent_0": 0.0, "agent_1": -1.0}
    env.reset()
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # a new episode forgets
    assert rew == {"agent_0": 1.0, "agent_1": 1.0}


def test_progress_rule_pays_only_on_steps_nearer_the_goal_than_ever():
    env = _world([(1, 1), (3, 1)], swarm=True, swarm_rule="progress")  # D = 2: in band
    assert env.goal_distance("agent_0") == 70.0
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # nearer, in band
    assert rew == {"agent_0": 1.0, "agent_1": 1.0}
    _, rew, _, _, _ = env.step({"agent_0": DOWN, "agent_1": DOWN})  # back: farther
    assert rew == {"agent_0": 0.0, "agent_1": 0.0}
    _, rew, _, _, _ = env.step({"agent_0": RIGHT, "agent_1": None})  # as near as before: nothing
    assert rew == {"agent_0": 0.0, "agent_1": 0.0}
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # only agent_0 nearer; D = 1: out
    assert rew == {"agent_0": -1.0, "agent_1": 0.0}
    env.reset()
    _, rew, _, _, _ = env.step({"agent_0": UP, "agent_1": UP})  # a new episode starts afresh
    assert rew == {"agent_0": 1.0, "agent_1": 1.0}
