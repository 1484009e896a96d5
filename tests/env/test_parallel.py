import warnings

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.test import parallel_api_test, parallel_seed_test

from swarm_nf_ros.env import STAY, EnvError, SwarmParallelEnv, parallel_env
from swarm_nf_ros.errors import ConfigError
from swarm_nf_ros.scenarios import SCENARIOS

PRESETS = sorted(SCENARIOS)


def test_every_preset_is_a_pettingzoo_parallel_env_with_its_agents():
    for name in PRESETS:
        env = parallel_env(scenario=name)
        assert isinstance(env, ParallelEnv)
        assert env.possible_agents == [f"agent_{i}" for i in range(SCENARIOS[name].world.n_agents)]
        assert env.agents == []
    assert {len(parallel_env(n).possible_agents) for n in PRESETS} == {1, 2, 3, 4}
    assert {SCENARIOS[n].world.space for n in PRESETS} == {"grid", "continuous"}


@pytest.mark.parametrize("name", PRESETS)
def test_pettingzoo_api_and_seed_checks_pass(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checkers warn where they do not assert
        parallel_api_test(parallel_env(scenario=name), num_cycles=150)
        parallel_seed_test(lambda: parallel_env(scenario=name), num_cycles=150)


def test_api_check_passes_through_arrivals_and_the_cap():
    # one step from the goal: random moves arrive within the few cycles, or hit the cap of 6
    near = ["world.starts=[[35, 36], [36, 34]]", "world.goals=[{x: [36, 36], y: [36, 36]}]",
            "world.max_steps=6"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for seed in range(5):
            env = parallel_env("paper-b-individual", overrides=near)
            env.action_space("agent_0").seed(seed)
            env.action_space("agent_1").seed(seed + 10)
            parallel_api_test(env, num_cycles=20)


def test_grid_spaces_are_the_arena_cells_and_five_moves():
    env = parallel_env("paper-b-swarm")
    box = env.observation_space("agent_0")
    assert isinstance(box, spaces.Box) and box.shape == (2,) and box.dtype == np.float64
    assert box.low.tolist() == [1.0, 1.0] and box.high.tolist() == [36.0, 36.0]
    assert env.action_space("agent_1") == spaces.Discrete(5)
    assert env.observation_spaces["agent_0"] is box  # PettingZoo's dict attributes, the same objects
    assert env.action_spaces["agent_1"] is env.action_space("agent_1")
    obs, infos = env.reset(seed=0)
    assert obs["agent_0"].tolist() == [1.0, 4.0] and obs["agent_1"].tolist() == [3.0, 1.0]
    assert all(box.contains(o) for o in obs.values()) and infos == {"agent_0": {}, "agent_1": {}}


def test_continuous_spaces_are_the_square_and_a_direction():
    env = parallel_env("paper-II-individual")
    box = env.observation_space("agent_1")
    assert box.low.tolist() == [0.0, 0.0] and box.high.tolist() == [36.0, 36.0]
    box = parallel_env("paper-II-swarm").observation_space("agent_1")  # and the partner's offset
    assert box.low.tolist() == [0.0, 0.0, -3.0, -3.0] and box.high.tolist() == [36, 36, 3, 3]
    act = env.action_space("agent_0")
    assert isinstance(act, spaces.Box) and act.shape == (2,)
    assert act.low.tolist() == [-1.0, -1.0] and act.high.tolist() == [1.0, 1.0]


def test_neighbour_inputs_add_the_clipped_offset():
    env = parallel_env("paper-b-swarm", overrides=["learner.inputs=position+neighbour",
                                                   "learner.neighbour_clip=1.5"])
    box = env.observation_space("agent_0")
    assert box.low.tolist() == [1.0, 1.0, -1.5, -1.5] and box.high.tolist() == [36, 36, 1.5, 1.5]
    obs, _ = env.reset(seed=0)
    # agent_0 at (1, 4), agent_1 at (3, 1): offsets (2, -3) and (-2, 3), clipped to 1.5
    assert obs["agent_0"].tolist() == [1.0, 4.0, 1.5, -1.5]
    assert obs["agent_1"].tolist() == [3.0, 1.0, -1.5, 1.5]


def test_a_grid_step_moves_stays_and_crashes_as_the_world_says():
    env = parallel_env("paper-b-individual")
    env.reset(seed=0)
    obs, rew, term, trunc, infos = env.step({"agent_0": 2, "agent_1": STAY})  # left into the wall
    assert obs["agent_0"].tolist() == [1.0, 4.0] and obs["agent_1"].tolist() == [3.0, 1.0]
    assert rew == {"agent_0": -1.0, "agent_1": 0.0}
    assert infos["agent_0"]["crash"] and not infos["agent_1"]["crash"]
    assert term == trunc == {"agent_0": False, "agent_1": False}
    obs, *_ = env.step({"agent_0": np.int64(3)})  # right; agent_1 given nothing stays
    assert obs["agent_0"].tolist() == [2.0, 4.0] and obs["agent_1"].tolist() == [3.0, 1.0]


def test_arrival_terminates_and_the_cap_truncates():
    env = parallel_env("paper-b-individual", overrides=[
        "world.starts=[[35, 36], [1, 1]]", "world.goals=[{x: [36, 36], y: [36, 36]}]",
        "world.max_steps=3"])
    env.reset()
    _, rew, term, trunc, _ = env.step({"agent_0": 3, "agent_1": 0})
    assert term == {"agent_0": True, "agent_1": False} and rew["agent_0"] == 100.0
    assert not any(trunc.values()) and env.agents == ["agent_1"]
    env.step({"agent_1": 0})
    obs, _, term, trunc, _ = env.step({"agent_1": 0})
    assert list(obs) == ["agent_1"] and term == {"agent_1": False} and trunc == {"agent_1": True}
    assert env.agents == []
    with pytest.raises(EnvError, match="finished episode"):
        env.step({"agent_1": 0})


def test_a_continuous_step_goes_step_length_along_the_direction():
    env = parallel_env("paper-I-individual")
    env.reset(seed=1)
    obs, rew, *_ = env.step({"agent_0": np.array([0.0, 0.5]), "agent_1": (0.0, 0.0)})
    assert obs["agent_0"].tolist() == [1.0, 2.0] and obs["agent_1"].tolist() == [2.0, 1.0]
    assert rew == {"agent_0": 0.0, "agent_1": 0.0}


@pytest.mark.parametrize(
    ("name", "action", "message"),
    [
        ("paper-a", 5, "integer 0-4"),
        ("paper-a", (0, 1), "integer 0-4"),
        ("paper-a", True, "integer 0-4"),
        ("paper-I-individual", 1, "finite direction"),
        ("paper-I-individual", (np.nan, 1.0), "finite direction"),
    ],
)
def test_an_action_outside_the_space_is_one_clear_error(name, action, message):
    env = parallel_env(name)
    env.reset()
    with pytest.raises(EnvError, match=message) as info:
        env.step({"agent_0": action})
    assert str(info.value).startswith("agent_0: ") and "\n" not in str(info.value)


def test_bad_scenario_arguments_are_config_errors():
    with pytest.raises(ConfigError, match="render_mode"):
        parallel_env("paper-a", render_mode="ansi")
    with pytest.raises(ConfigError, match="unknown scenario"):
        parallel_env("paper-z")
    with pytest.raises(ConfigError, match="learner.gamma"):
        parallel_env("paper-a", overrides=["learner.gamma=3"])


def test_a_yaml_arena_and_reset_options(tmp_path):
    path = tmp_path / "small.yaml"
    path.write_text("world: {width: 5, height: 4, starts: [[1, 1]], goals: [{x: [5, 5], y: [4, 4]}]}\n")
    env = parallel_env(config=path)
    assert isinstance(env, SwarmParallelEnv)
    assert env.observation_space("agent_0").high.tolist() == [5.0, 4.0]
    obs, _ = env.reset(options={"starts": [(2.0, 3.0)]})
    assert obs["agent_0"].tolist() == [2.0, 3.0] and env.state().tolist() == [[2.0, 3.0]]
