"""env() and raw_env(): the worlds as PettingZoo AECEnvs, through PettingZoo's own checks."""

import warnings

import numpy as np
import pytest
from pettingzoo import AECEnv
from pettingzoo.test import api_test, render_test, state_test
from pettingzoo.utils import aec_to_parallel
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from swarm_nf_ros.env import EnvError, SwarmParallelEnv, env, parallel_env, raw_env
from swarm_nf_ros.scenarios import SCENARIOS

PRESETS = sorted(SCENARIOS)


@pytest.mark.parametrize("name", PRESETS)
def test_pettingzoo_aec_api_state_and_render_checks_pass(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checkers warn where they do not assert
        api_test(env(name), num_cycles=150)
        state_test(env(name), parallel_env(name), num_cycles=150)
        render_test(lambda render_mode=None: env(name, render_mode=render_mode))


def test_env_is_raw_env_in_the_order_enforcing_wrapper_around_the_parallel_env():
    raw = raw_env("paper-b-swarm")
    assert isinstance(raw, AECEnv) and not isinstance(raw, OrderEnforcingWrapper)
    assert isinstance(raw.unwrapped, SwarmParallelEnv)
    wrapped = env("paper-b-swarm", overrides=["world.max_steps=7"])
    assert isinstance(wrapped, OrderEnforcingWrapper)
    inner = aec_to_parallel(wrapped)  # PettingZoo hands back the parallel env it wraps
    assert isinstance(inner, SwarmParallelEnv) and inner.scenario.world.max_steps == 7
    assert wrapped.metadata["render_modes"] == ["human", "rgb_array"]
    with pytest.raises(AssertionError, match="reset"):  # the wrapper names a call out of order
        wrapped.step(0)


def test_the_world_moves_once_every_live_agent_has_acted_in_turn():
    aec = env("paper-b-individual")
    aec.reset(seed=0)
    assert aec.agent_selection == "agent_0"
    start = aec.state().copy()
    aec.step(3)  # agent_0 right: nothing moves until agent_1 has acted
    assert aec.agent_selection == "agent_1" and (aec.state() == start).all()
    aec.step(0)  # agent_1 up: now both move, as one parallel step
    assert aec.state().tolist() == [[2.0, 4.0], [3.0, 2.0]]
    assert aec.agent_selection == "agent_0"
    obs, reward, terminated, truncated, info = aec.last()
    assert obs.tolist() == [2.0, 4.0] and not terminated and not truncated
    assert set(info) == {"crash", "corner", "arrived", "in_band", "swarm_in_band"}


def test_an_action_outside_the_space_is_the_envs_own_error_through_the_aec_wrappers():
    aec = env("paper-a")
    aec.reset()
    with pytest.raises(EnvError, match="agent_0: a grid action is an integer 0-4"):
        aec.step(9)


def test_the_state_space_is_every_agents_place_in_the_arena():
    grid = parallel_env("paper-b-swarm")
    assert grid.state_space.shape == (2, 2)
    assert grid.state_space.low.tolist() == [[1, 1], [1, 1]]
    assert grid.state_space.high.tolist() == [[36, 36], [36, 36]]
    square = parallel_env("paper-II-swarm", overrides=["learner.inputs=position+neighbour"])
    assert square.state_space.low.tolist() == [[0, 0], [0, 0]]  # positions only, no offsets
    assert square.state_space.high.tolist() == [[36, 36], [36, 36]]
    square.reset()
    assert square.state_space.contains(square.state())
    assert np.array_equal(raw_env("paper-a").state_space.high, [[36, 36]])
