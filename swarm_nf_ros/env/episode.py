"""The episode loop (:mod:`swarm_nf_ros.episode`) through the ``ParallelEnv`` API.

Any learner with the fuzzy actor-critic's calls (``reset``, ``act``, ``update``; see
:class:`swarm_nf_ros.episode.Learner`) runs here on the env's observations, rewards and
terminations: :class:`swarm_nf_ros.core.actor_critic.FuzzyActorCritic` and the tabular
baselines (:mod:`swarm_nf_ros.baselines`). ``tests/env/test_episode.py`` checks that an episode
through the env equals the headless runner's, step for step, for the same seed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from swarm_nf_ros.env.parallel import SwarmParallelEnv
from swarm_nf_ros.episode import Learner, StepOut, evaluate_greedy, run_episode
from swarm_nf_ros.results import EpisodeResult
from swarm_nf_ros.world import MOVES, StepInfo

__all__ = ["EnvStepper", "Learner", "evaluate_env_greedy", "run_env_episode"]


class EnvStepper:
    """A :class:`SwarmParallelEnv` as the episode loop's stepper. A discrete learner's move
    index on the continuous arena becomes its unit direction."""

    def __init__(self, env: SwarmParallelEnv) -> None:
        self.env = env
        self.state = env.world
        self.possible_agents: Sequence[str] = env.possible_agents
        self._continuous = env.scenario.world.space == "continuous"

    def start(self) -> Mapping[str, Any]:
        obs, _ = self.env.reset()
        return obs

    def step(self, actions: dict[str, Any]) -> StepOut:
        if self._continuous:
            actions = {a: MOVES[m] if not isinstance(m, tuple) else m for a, m in actions.items()}
        obs, rewards, arrived, truncated, infos = self.env.step(actions)
        steps = {a: StepInfo(i["crash"], i["arrived"], i["in_band"], i["corner"])
                 for a, i in infos.items()}
        return obs, rewards, arrived, truncated, steps


def run_env_episode(
    env: SwarmParallelEnv,
    learners: Sequence[Learner],
    *,
    greedy: bool = False,
    record_route: bool = False,
) -> EpisodeResult:
    """One episode from the starts until every agent arrived or the cap, the learners fed
    through ``env``'s observations, rewards and terminations."""
    return run_episode(EnvStepper(env), learners, greedy=greedy, record_route=record_route)


def evaluate_env_greedy(env: SwarmParallelEnv, learners: Sequence[Learner]) -> EpisodeResult:
    """:func:`swarm_nf_ros.episode.evaluate_greedy` through ``env``."""
    return evaluate_greedy(EnvStepper(env), learners)
