"""A seeded episode through the ParallelEnv is the headless runner's episode."""

import numpy as np
import pytest

from swarm_nf_ros.core.observation import observe
from swarm_nf_ros.env import parallel_env
from swarm_nf_ros.env.episode import run_env_episode
from swarm_nf_ros.scenarios import resolve
from swarm_nf_ros.train import make_run, run_episode
from swarm_nf_ros.world import make_world

CASES = [
    ("paper-b-swarm", ["world.max_steps=1500"]),
    ("paper-a", ["world.max_steps=3000"]),
    ("paper-b-swarm", ["world.max_steps=800", "learner.inputs=position+neighbour",
                       "world.starts=[[24, 27], [27, 24]]"]),
    ("paper-I-swarm", ["world.max_steps=800", "world.starts=[[28, 28], [29, 28]]"]),
    ("paper-II-swarm", ["world.max_steps=800", "world.starts=[[32, 33], [33, 33]]"]),
    ("paper-II-individual", ["world.max_steps=800", "learner.actions=discrete",
                             "world.starts=[[28, 30], [29, 30]]"]),
]


@pytest.mark.parametrize(("name", "overrides"), CASES)
def test_seeded_episodes_through_the_env_equal_the_headless_runners(name, overrides):
    scenario = resolve(name, None, overrides)
    world, headless = make_run(scenario, 3)
    env = parallel_env(name, overrides=overrides)
    _, through_env = make_run(scenario, 3)
    arrived = 0
    for _ in range(4):
        a = run_episode(world, headless, record_route=True)
        b = run_env_episode(env, through_env, record_route=True)
        assert a == b  # routes (every position), summed rewards, arrivals, band counts
        arrived += sum(s is not None for s in a.arrivals)
    assert arrived > 0  # the episodes include arrivals (terminations), not only the cap
    for x, y in zip(headless, through_env):
        assert np.array_equal(x.v, y.v) and np.array_equal(x.w, y.w)
    greedy_a = run_episode(world, headless, greedy=True, record_route=True)
    greedy_b = run_env_episode(env, through_env, greedy=True, record_route=True)
    assert greedy_a == greedy_b


@pytest.mark.parametrize("name", ["paper-c4", "paper-II-swarm"])
def test_each_step_through_the_env_is_the_worlds_step(name):
    """Rewards, terminations and truncations per step, as the world class hands them out."""
    scenario = resolve(name, None, ["world.max_steps=300"])
    world = make_world(scenario.world, scenario.rewards, scenario.learner.gamma)
    env = parallel_env(name, overrides=["world.max_steps=300"])
    rng = np.random.default_rng(0)
    pos, _ = world.reset()
    obs, _ = env.reset(seed=0)
    steps = 0
    while world.agents:
        assert env.agents == world.agents
        every = [pos[a] for a in world.agents]
        learner = scenario.learner
        assert {a: tuple(o) for a, o in obs.items()} == {
            a: observe(learner.inputs, learner.neighbour_clip, every, k)
            for k, a in enumerate(world.agents)}
        if scenario.world.space == "grid":
            moves = {a: int(rng.integers(4)) for a in world.agents}
            env_moves = moves
        else:
            d = {a: tuple(rng.uniform(-1, 1, 2)) for a in world.agents}
            moves, env_moves = d, {a: np.array(v) for a, v in d.items()}
        pos, rew, term, trunc, info = world.step(moves)
        obs, env_rew, env_term, env_trunc, env_info = env.step(env_moves)
        assert (env_rew, env_term, env_trunc) == (rew, term, trunc)
        assert {a: i["in_band"] for a, i in env_info.items()} == {a: s.in_band for a, s in info.items()}
        steps += 1
    assert env.agents == [] and steps <= 300
